"""``glide import``: the group of importers (vendor formats and GAIPAT trials)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from glide_plan.cli import limits as lim
from glide_plan.cli.commands.import_formats import register as register_vendor_imports
from glide_plan.cli.support import command_app, progress_bar, reports_errors

app = command_app(help="Import recordings of other formats as GLIDE demonstrations.")
register_vendor_imports(app)


@app.command("gaipat")
@reports_errors
def import_gaipat(
    trials: Annotated[
        Path, typer.Argument(help="A <figure>/table folder, or a folder of participants.")
    ],
    setup: Annotated[Path, typer.Option("--setup", help="GAIPAT setup folder.")],
    out: Annotated[Path, typer.Option("--out", help="Demo folder (or a folder of them).")],
    min_confidence: Annotated[
        float,
        typer.Option(
            "--min-confidence",
            callback=lim.in_range(0.0, 1.0),
            help="Drop samples below this pupil confidence.",
        ),
    ] = 0.6,
    domain: Annotated[
        Path | None,
        typer.Option("--domain", help="Duplo domain (default: the bundled duplo domain)."),
    ] = None,
) -> None:
    """Import GAIPAT trials: fixations in metres, a Duplo problem, truth and labels."""
    from glide_plan.jobs.gaipat_trials import import_many
    from glide_plan.task.bundled import bundled_domains
    from perception.errors import GlideError

    dom = domain or bundled_domains()["duplo"] / "domain.pddl"
    with progress_bar("importing") as progress:
        done, skipped = import_many(trials, setup, out, dom, min_confidence, progress)
    if not done and len(skipped) == 1:  # one trial, and it failed: its one line
        raise GlideError(skipped[0][1])
    for d, why in skipped:
        typer.echo(f"skipped {d}: {why.removeprefix(f'{d}: ')}", err=True)
    plural = "s" if len(done) != 1 else ""
    typer.echo(f"imported {len(done)} trial{plural}, skipped {len(skipped)} -> {out}", err=True)
    if not done:
        raise typer.Exit(1)
