"""``glide export ros2``: a grounded plan and its robot targets as a ROS 2 bag."""

from __future__ import annotations

import enum
from pathlib import Path
from typing import Annotated

import typer

from glide_plan.cli.support import (
    FrameIdOpt,
    MaxSigmaOpt,
    ObjectSizeOpt,
    TablePoseOpt,
    command_app,
    reports_errors,
)

app = command_app(help="Export a grounded plan for other tools (a ROS 2 bag).")


class Distro(enum.StrEnum):
    """ROS 2 distros whose message definitions a bag can hold."""

    humble = "humble"
    jazzy = "jazzy"


class Storage(enum.StrEnum):
    """rosbag2 storage plugins."""

    mcap = "mcap"
    sqlite3 = "sqlite3"


@app.callback()
def export() -> None:
    """Export a grounded plan for other tools (a ROS 2 bag)."""


@app.command("ros2")
@reports_errors
def ros2(
    grounded: Annotated[Path, typer.Argument(help="Grounded plan JSON (from glide ground).")],
    out: Annotated[Path, typer.Option("--out", help="The bag folder to write.")],
    distro: Annotated[
        Distro, typer.Option("--distro", help="ROS 2 distro of the message definitions.")
    ] = Distro.jazzy,
    storage: Annotated[
        Storage, typer.Option("--storage", help="rosbag2 storage: mcap or sqlite3.")
    ] = Storage.mcap,
    strict: Annotated[
        bool, typer.Option("--strict", help="Refuse steps whose instance is too uncertain.")
    ] = False,
    max_sigma: MaxSigmaOpt = None,
    table_pose: TablePoseOpt = None,
    frame_id: FrameIdOpt = "world",
    object_size: ObjectSizeOpt = None,
) -> None:
    """Write a rosbag2 folder: tf, the targets, MoveIt grasps and places, markers, the plan.

    The targets are those of glide execute --backend dry-run with the same options.
    """
    from glide_plan.execution.targets import make_targets, parse_table_pose, sizes_of
    from glide_plan.export.rosbag_writer import require_rosbags, write_ros2_bag
    from grounding.report.grounded_plan import read_grounded

    require_rosbags(out)
    plan_file = read_grounded(grounded)
    targets = make_targets(
        plan_file,
        parse_table_pose(table_pose),
        sizes_of(plan_file, object_size),
        frame_id=frame_id,
        max_sigma_m=max_sigma,
        strict=strict,
    )
    summary = write_ros2_bag(
        plan_file, out, targets=targets, distro=distro.value, storage=storage.value
    )
    for flagged in targets.uncertain_steps:
        typer.echo(
            f"warning: step {flagged} is uncertain (instance 1-sigma above --max-sigma)", err=True
        )
    counts = ", ".join(f"{n} {topic}" for topic, n in summary.counts.items())
    typer.echo(
        f"wrote {out} ({summary.storage}, {summary.distro}, {summary.size_bytes / 1024:.0f} KiB, "
        f"{summary.duration_s:.1f} s): {counts}",
        err=True,
    )
