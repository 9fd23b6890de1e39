"""``glide evaluate``: ground demonstrations and score them against their truth."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from glide_plan.cli import limits as lim
from glide_plan.cli.support import (
    BeamOpt,
    Method,
    MethodOpt,
    ParamsOpt,
    command_app,
    params_model,
    progress_bar,
    reports_errors,
)
from perception.errors import OptionError

app = command_app()


@app.command("evaluate")
@reports_errors
def evaluate(
    folder: Annotated[Path, typer.Argument(help="A demo folder, or a folder of demo folders.")],
    method: MethodOpt = Method.exact,
    params: ParamsOpt = None,
    samples: Annotated[
        int,
        typer.Option("--samples", min=1, max=lim.MAX_IS_SAMPLES, help="Samples (method is)."),
    ] = 10_000,
    figure: Annotated[
        Path | None, typer.Option("--figure", help="Error histogram (PNG, the paper's Fig. 7).")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
    beam: BeamOpt = None,
    dask: Annotated[
        bool, typer.Option("--dask", help="Run the demos as tasks on a local Dask cluster.")
    ] = False,
    scheduler: Annotated[
        str | None,
        typer.Option("--scheduler", help="Run them on this Dask scheduler (tcp://HOST:PORT)."),
    ] = None,
    workers: Annotated[
        int | None, typer.Option("--workers", min=1, help="--dask: worker processes (cores).")
    ] = None,
    grounded_dir: Annotated[
        Path | None,
        typer.Option("--grounded-dir", help="Write each demo's grounded.json under this folder."),
    ] = None,
    leave_one_out: Annotated[
        bool,
        typer.Option(
            "--leave-one-out",
            help="Each subfolder of FOLDER is a group (a participant): score each with the "
            "model fitted on the others' labelled demos (--params: the model to fit).",
        ),
    ] = False,
    role_prior: Annotated[
        bool, typer.Option("--role-prior", help="--leave-one-out: also fit the role prior.")
    ] = False,
    places: Annotated[
        Path | None,
        typer.Option(
            "--places",
            help="Known places for every demo (TOML; glide simulate --places writes one).",
        ),
    ] = None,
) -> None:
    """Ground every demonstration in FOLDER and score it against its ground truth."""
    from dataclasses import asdict

    from glide_plan.jobs.demo_jobs import evaluate as evaluate_demos
    from grounding.demos.scoring import DemoScore, summarise_scores
    from perception.io.json_toml import dumps_json

    model_params = params_model(params)
    if method is Method.is_ and beam is not None:
        raise OptionError("--beam applies to --method exact")
    scored: list[tuple[Path, DemoScore]] = []
    n_failed = 0
    if role_prior and not leave_one_out:
        raise OptionError("--role-prior applies to --leave-one-out")
    if places is not None and leave_one_out:
        raise OptionError("--places does not apply to --leave-one-out")
    if dask or scheduler is not None or grounded_dir is not None or leave_one_out:
        from glide_plan.jobs.corpus import LOCAL, SERIAL, evaluate_corpus, write_grounded_dir

        where = scheduler or (LOCAL if dask else SERIAL)
        if leave_one_out:
            outcomes = _held_out(
                folder, method, model_params, role_prior, beam, samples, where, workers
            )
        else:
            with progress_bar("evaluating") as progress:
                outcomes = evaluate_corpus(
                    folder,
                    method.value,
                    model_params,
                    beam=beam,
                    samples=samples,
                    scheduler=where,
                    workers=workers,
                    progress=progress,
                    places=places,
                )
        for o in outcomes:
            if o.error is not None:
                n_failed += 1
                typer.echo(f"glide: {o.error}", err=True)
        scored = [(o.folder, o.score) for o in outcomes if o.score is not None]
        if grounded_dir is not None:
            n = write_grounded_dir(grounded_dir, folder, outcomes)
            typer.echo(f"wrote {n} grounded plans -> {grounded_dir}", err=True)
        if not scored:
            raise typer.Exit(1)
    else:
        with progress_bar("evaluating") as progress:
            results = evaluate_demos(
                folder,
                method.value,
                model_params,
                beam=beam,
                samples=samples,
                progress=progress,
                places=places,
            )
        scored = [(r.folder, r.score) for r in results]
    summary = summarise_scores([s for _, s in scored])
    if figure is not None:
        from grounding.report.figures import plot_error_histogram

        plot_error_histogram(summary.errors_m, figure, title=f"{folder.name}: {method.value}")
    if as_json:
        data = asdict(summary)
        data["demos"] = [{"folder": str(d), **asdict(sc)} for d, sc in scored]
        typer.echo(dumps_json(data))  # a NaN figure is null, never a bare NaN
        if n_failed:
            raise typer.Exit(1)
        return
    typer.echo(f"demos: {summary.n_demos}   objects: {summary.n_objects}   method: {method.value}")
    typer.echo(
        f"objects up to renaming (k-th pick vs k-th true pick): within 10 cm: "
        f"{summary.within_10cm:.1%}   within 5 cm: {summary.within_5cm:.1%}   "
        f"median error: {summary.median_error_m * 100:.2f} cm"
        if summary.n_objects
        else "objects up to renaming: no pick steps (the person looks at no object)"
    )
    for what, n, within, median in (
        ("objects", summary.n_object_symbols, summary.object_symbol_within_10cm,
         summary.object_symbol_median_error_m),
        ("locations", summary.n_location_symbols, summary.location_symbol_within_10cm,
         summary.location_symbol_median_error_m),
    ):  # fmt: skip
        typer.echo(
            f"{what} by name (symbol error, {n} symbols): within 10 cm: {within:.1%}   "
            f"median error: {median * 100:.2f} cm"
            if n
            else f"{what} by name (symbol error): none grounded"
        )
    typer.echo(
        f"plan identified: {summary.plan_exact_rate:.1%} exactly, "
        f"{summary.plan_equivalent_rate:.1%} up to gaze-indistinguishable renamings"
    )
    typer.echo(f"median boundary error: {summary.median_boundary_error_s:.3f} s")
    if n_failed:
        typer.echo(f"glide: {n_failed} demo{'s' if n_failed > 1 else ''} failed", err=True)
        raise typer.Exit(1)


def _held_out(
    folder: Path,
    method: Method,
    params: Any,
    role_prior: bool,
    beam: int | None,
    samples: int,
    scheduler: str,
    workers: int | None,
) -> list[Any]:
    """``evaluate --leave-one-out``: the demos' outcomes of every split, a failed fit named."""
    from glide_plan.jobs.corpus import leave_one_group_out
    from grounding.methods.registry import DEFAULT_PARAMS

    groups = sorted(p for p in folder.iterdir() if p.is_dir()) if folder.is_dir() else []
    base = params if params is not None else DEFAULT_PARAMS[method.value]
    with progress_bar("fitting and evaluating") as progress:
        held = leave_one_group_out(
            groups, base, role_prior=role_prior, method=method.value, beam=beam,
            samples=samples, scheduler=scheduler, workers=workers, progress=progress,
        )  # fmt: skip
    for h in held:
        if h.error is not None:
            typer.echo(f"glide: {h.group}: fit on the other groups failed: {h.error}", err=True)
    return [o for h in held for o in h.outcomes]
