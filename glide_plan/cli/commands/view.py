"""``glide view``: a demonstration on its own clock as an MCAP file for Foxglove."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from glide_plan.cli.support import command_app, reports_errors

app = command_app()


@app.command("view")
@reports_errors
def view(
    source: Annotated[
        Path,
        typer.Argument(help="Grounded plan JSON, or a demo folder holding grounded.json."),
    ],
    out: Annotated[Path, typer.Option("--out", help="The MCAP file to write.")],
    fixations: Annotated[
        Path | None,
        typer.Option(
            "--fixations",
            help="The demo's fixations.csv (default: fixations.csv beside the grounded plan).",
        ),
    ] = None,
    gaze_hz: Annotated[
        float,
        typer.Option(
            "--gaze-hz",
            help="The rate (Hz) the gaze trail is drawn at (a slower recording: its own).",
        ),
    ] = 30.0,
) -> None:
    """Write a demonstration as an MCAP file for Foxglove: gaze, steps, instances, targets."""
    from glide_plan.export.foxglove_view import write_view
    from glide_plan.jobs.ground_demo import load_fixations
    from grounding.report.grounded_plan import read_grounded
    from perception.geometry.table import CircleTable, RectTable

    grounded_path = source / "grounded.json" if source.is_dir() else source
    plan_file = read_grounded(grounded_path)
    csv = fixations or grounded_path.parent / "fixations.csv"
    gaze_t = gaze_xy = None
    if csv.exists() or fixations is not None:
        radius = plan_file.table.get("radius_m")
        table = (
            CircleTable(radius)
            if radius is not None
            else RectTable(tuple(plan_file.table["rect_m"]))
        )
        program = load_fixations(csv, table)
        gaze_t, gaze_xy = program.t_s, program.table_xy_m
    else:
        typer.echo(f"note: no {csv}: the view has no gaze trail (give --fixations)", err=True)
    summary = write_view(plan_file, out, gaze_t_s=gaze_t, gaze_xy_m=gaze_xy, gaze_hz=gaze_hz)
    counts = ", ".join(f"{n} {topic}" for topic, n in summary.counts.items())
    typer.echo(
        f"wrote {out} ({summary.size_bytes / 1024:.0f} KiB, {summary.t_start_s:.1f}-"
        f"{summary.t_end_s:.1f} s): {counts}",
        err=True,
    )
