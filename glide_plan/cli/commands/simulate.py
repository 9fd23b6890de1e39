"""``glide simulate``: simulated demonstrations of a task."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from glide_plan.cli import limits as lim
from glide_plan.cli.support import (
    DomainOpt,
    ProblemOpt,
    RolesOpt,
    TableRadiusOpt,
    TableRectOpt,
    command_app,
    progress_bar,
    reports_errors,
)
from perception.errors import OptionError

app = command_app()


@app.command("simulate")
@reports_errors
def simulate(
    problem: ProblemOpt,
    out: Annotated[Path, typer.Option("--out", help="Demo folder to write.")],
    domain: DomainOpt = None,
    seed: Annotated[
        int, typer.Option("--seed", min=0, max=lim.MAX_SEED, help="Seed of layout and gaze.")
    ] = 0,
    count: Annotated[
        int,
        typer.Option(
            "--count", min=1, max=lim.MAX_DEMOS, help="Write N demos (seeds seed..seed+N-1)."
        ),
    ] = 1,
    plan_index: Annotated[
        int | None,
        typer.Option("--plan-index", min=0, help="Execute this plan (default: random)."),
    ] = None,
    glances: Annotated[
        int,
        typer.Option(
            "--glances", min=0, max=lim.MAX_GLANCES, help="Max searching glances per pick."
        ),
    ] = 0,
    distractors: Annotated[
        int,
        typer.Option("--distractors", min=0, max=lim.MAX_DISTRACTORS, help="Objects no step uses."),
    ] = 0,
    table_radius: TableRadiusOpt = None,
    table_rect: TableRectOpt = None,
    rate: Annotated[
        float,
        typer.Option(
            "--rate",
            callback=lim.in_range(*lim.RATE_RANGE_HZ, unit="Hz"),
            help="Samples per second.",
        ),
    ] = 60.0,
    no_drift: Annotated[
        bool, typer.Option("--no-drift", help="No view-ray drift at the tower.")
    ] = False,
    keep_out: Annotated[
        float,
        typer.Option(
            "--keep-out",
            callback=lim.in_range(0.0, lim.TABLE_RANGE_M[1], unit="m"),
            help="Keep objects this far from the robot's base axis (m).",
        ),
    ] = 0.25,
    robot_pose: Annotated[
        str | None,
        typer.Option(
            "--robot-pose",
            help="The robot's base X,Y,YAW_DEG in the table frame (default: on the "
            "table's edge on the person's side, facing the centre; 0,0,0: at the centre).",
        ),
    ] = None,
    roles: RolesOpt = None,
    places: Annotated[
        bool,
        typer.Option(
            "--places",
            help="Place the fixed locations once for all demos and write their known "
            "places to OUT/places.toml (for glide evaluate --places).",
        ),
    ] = False,
) -> None:
    """Simulate a demonstration: fixations.csv, truth.json and scene.json in OUT.

    Objects start where the problem's initial state puts them (at a location, on
    another object, in a container).
    """
    import math

    from glide_plan.execution.targets import parse_robot_pose
    from glide_plan.jobs.demo_jobs import simulate_demos
    from glide_plan.task.loading import load_task
    from grounding.demos.simulator import SimConfig
    from perception.geometry.table import CircleTable, parse_table

    table = parse_table(
        0.6 if table_radius is None and table_rect is None else table_radius, table_rect
    )
    if not isinstance(table, CircleTable):
        raise OptionError("glide simulate draws round tables only: give --table-radius R")
    if not (math.isfinite(rate) and rate > 0):
        raise OptionError(f"--rate must be a positive number of samples per second, got {rate}")
    config = SimConfig(
        glances=glances,
        distractors=distractors,
        table_radius_m=table.radius_m,
        rate_hz=rate,
        tower_drift=not no_drift,
        keep_out_m=keep_out,
        robot=None if robot_pose is None else parse_robot_pose(robot_pose),
    )
    with progress_bar("grounding the PDDL task") as pddl_progress:
        task = load_task(domain, problem, roles, progress=pddl_progress)
    with progress_bar("simulating", enabled=count > 1) as progress:
        run = simulate_demos(
            task, out, config, seed, count, plan_index, places=places, progress=progress
        )
    typer.echo(f"wrote {count} demo{'s' if count > 1 else ''} to {out}", err=True)
    if places:
        if run.places_path is None:
            typer.echo("no fixed locations: no known places written", err=True)
        else:
            n = len(run.places.places) if run.places is not None else 0
            typer.echo(
                f"wrote the known places of {n} fixed locations to {run.places_path}", err=True
            )
