"""``glide live``: ground while the person works, one update line per sample."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from glide_plan.cli.support import (
    BeamOpt,
    DomainOpt,
    ParamsOpt,
    ProblemOpt,
    RolesOpt,
    SlackOpt,
    TableRadiusOpt,
    TableRectOpt,
    command_app,
    params_model,
    reports_errors,
)
from perception.errors import OptionError

if TYPE_CHECKING:
    from collections.abc import Iterator

    from perception.geometry.table import TableOutline

app = command_app()


@app.command("live")
@reports_errors
def live(
    problem: ProblemOpt,
    out: Annotated[
        Path, typer.Option("--out", help="Updates to write, one JSON line per sample (JSONL).")
    ],
    replay: Annotated[
        Path | None,
        typer.Option(
            "--replay",
            help="Replay a fixation CSV (t,x,y) or a demo folder (its fixations.csv).",
        ),
    ] = None,
    speed: Annotated[
        str,
        typer.Option(
            "--speed", help="--replay: 'max' (as fast as possible) or a pace, 1.0 = as recorded."
        ),
    ] = "max",
    follow: Annotated[
        Path | None,
        typer.Option(
            "--follow",
            help="Read a t,x,y CSV another program appends to; stops at a line 'end' or "
            "after --idle-timeout seconds without a new line.",
        ),
    ] = None,
    stdin: Annotated[
        bool, typer.Option("--stdin", help="Read t,x,y lines from standard input (until 'end').")
    ] = False,
    idle_timeout: Annotated[
        float,
        typer.Option(
            "--idle-timeout", min=0.1, max=3600.0, help="--follow: stop after S idle seconds."
        ),
    ] = 5.0,
    lag: Annotated[
        float,
        typer.Option(
            "--lag",
            min=0.0,
            max=60.0,
            help="Report the step under way S seconds back (smoother lag).",
        ),
    ] = 0.0,
    grounded: Annotated[
        Path | None,
        typer.Option(
            "--grounded", help="At the end, the grounded-plan JSON (as glide ground writes)."
        ),
    ] = None,
    domain: DomainOpt = None,
    table_radius: TableRadiusOpt = None,
    table_rect: TableRectOpt = None,
    params: ParamsOpt = None,
    roles: RolesOpt = None,
    slack: SlackOpt = 0,
    beam: BeamOpt = None,
) -> None:
    """Ground while the person works: the step under way, the plan so far, the next target."""
    import sys

    from glide_plan.jobs.ground_demo import write_grounded
    from glide_plan.jobs.ground_live import run_live
    from glide_plan.task.loading import load_task
    from perception.fixations import stream

    given = [replay is not None, follow is not None, stdin]
    if sum(given) != 1:
        raise OptionError("give one source: --replay FILE_OR_DEMO, --follow FILE or --stdin")
    pace = _speed(speed)
    if pace is not None and replay is None:
        raise OptionError("--speed applies to --replay")
    table = _table(table_radius, table_rect, replay)
    model_params = params_model(params)
    task = load_task(domain, problem, roles, slack=slack, options=("--slack",))
    rows: Iterator[tuple[float, float, float]]
    if replay is not None:
        path = replay / "fixations.csv" if replay.is_dir() else replay
        rows, source = stream.replay_rows(path, pace), str(path)
    elif follow is not None:
        rows, source = stream.follow_rows(follow, idle_timeout), str(follow)
    else:
        rows, source = stream.line_rows(sys.stdin), "<stdin>"
    run = run_live(task, rows, table, out, model_params, lag, source, beam=beam)
    if grounded is not None:
        write_grounded(grounded, run.result)
    median = float(sorted(run.compute_ms)[len(run.compute_ms) // 2]) if run.updates else 0.0
    plan = run.result.model.plan.steps
    typer.echo(
        f"{run.updates:,} updates (median {median:.2f} ms) -> {out}; the final plan has "
        f"{len(plan)} steps" + (f" -> {grounded}" if grounded is not None else ""),
        err=True,
    )


def _speed(text: str) -> float | None:
    """``--speed``: ``None`` for ``max``, else a positive pace."""
    if text.strip().lower() == "max":
        return None
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0.01 <= value <= 1000:
        raise OptionError(f"--speed must be 'max' or a pace from 0.01 to 1000, got '{text}'")
    return value


def _table(radius: float | None, rect: str | None, replay: Path | None) -> TableOutline:
    """The table: from the options, else a demo folder's truth.json."""
    from perception.geometry.table import parse_table

    if radius is None and rect is None and replay is not None and replay.is_dir():
        truth = replay / "truth.json"
        if truth.is_file():
            from grounding.demos.demo_folder import read_truth

            return read_truth(truth).table.outline()
    return parse_table(radius, rect)
