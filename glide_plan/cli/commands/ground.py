"""``glide ground``: ground a fixation program against a task."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from glide_plan.cli import limits as lim
from glide_plan.cli.support import (
    BeamOpt,
    DomainOpt,
    Estimate,
    Method,
    MethodOpt,
    ParamsOpt,
    ProblemOpt,
    RolesOpt,
    SlackOpt,
    TableRadiusOpt,
    TableRectOpt,
    command_app,
    is_stdout,
    params_model,
    progress_bar,
    reports_errors,
)
from perception.errors import OptionError

if TYPE_CHECKING:
    from perception.fixations.program import FixationProgram

app = command_app()


@app.command("ground")
@reports_errors
def ground(
    fixations: Annotated[
        list[Path],
        typer.Argument(
            help="Fixation program CSV (t,x,y; s, m) or a demo folder (its fixations.csv); "
            "several: demonstrations of one scene, "
            "grounded jointly (--out is then a folder)."
        ),
    ],
    problem: ProblemOpt,
    out: Annotated[Path, typer.Option("--out", help="Grounded-plan JSON to write (- : stdout).")],
    domain: DomainOpt = None,
    table_radius: TableRadiusOpt = None,
    table_rect: TableRectOpt = None,
    method: MethodOpt = Method.exact,
    params: ParamsOpt = None,
    samples: Annotated[
        int,
        typer.Option(
            "--samples", min=1, max=lim.MAX_IS_SAMPLES, help="Importance samples (method is)."
        ),
    ] = 10_000,
    seed: Annotated[
        int, typer.Option("--seed", min=0, max=lim.MAX_SEED, help="Seed (method is).")
    ] = 0,
    estimate: Annotated[
        Estimate, typer.Option("--estimate", help="exact: instances from the MAP or posterior.")
    ] = Estimate.map,
    figure: Annotated[
        Path | None, typer.Option("--figure", help="Draw the grounding (PNG, the paper's Fig. 6).")
    ] = None,
    roles: RolesOpt = None,
    slack: SlackOpt = 0,
    beam: BeamOpt = None,
    places: Annotated[
        Path | None,
        typer.Option("--places", help="Known places (TOML; default: places.toml beside PROBLEM)."),
    ] = None,
    no_places: Annotated[bool, typer.Option("--no-places", help="Ignore known places.")] = False,
    appearance: Annotated[
        Path | None,
        typer.Option(
            "--appearance",
            help="Learnt appearances (glide learn's folder): colours seen at each step "
            "tell apart plans gaze cannot.",
        ),
    ] = None,
    attributes: Annotated[
        Path | None,
        typer.Option(
            "--attributes",
            help='Declared colours beyond the problem\'s (TOML: [colour] c1 = "red").',
        ),
    ] = None,
) -> None:
    """Ground a fixation program against a task: bind every plan symbol to an instance."""
    from glide_plan.task.loading import load_task
    from perception.geometry.table import parse_table

    table = parse_table(table_radius, table_rect)
    model_params = params_model(params)
    if method is Method.is_ and beam is not None:
        raise OptionError("--beam applies to --method exact")
    with progress_bar("grounding the PDDL task") as pddl_progress:
        task = load_task(
            domain, problem, roles, slack=slack, options=("--slack",), progress=pddl_progress
        )
    if len(fixations) > 1:
        from glide_plan.jobs.ground_fused import ground_several

        if appearance is not None or attributes is not None:
            raise OptionError("--appearance grounds one demonstration at a time")
        if method is not Method.exact or figure is not None or is_stdout(out):
            raise OptionError("several demonstrations: --method exact, no --figure, --out a folder")
        fused, results = ground_several(
            task, fixations, table, out, model_params, places, not no_places, beam
        )
        typer.echo(
            f"grounded {len(fixations)} demonstrations jointly, {len(fused.instances)} "
            f"fused instances -> {out}/",
            err=True,
        )
        for i, (path, one) in enumerate(zip(fixations, results, strict=True)):
            if one.fit is not None and one.fit.warning:
                typer.echo(f"warning: demo-{i} ({path}): {one.fit.warning}", err=True)
        return
    program: FixationProgram | None = None
    if method is Method.exact and beam is None:  # too large a posterior: say so in < 1 s
        from glide_plan.jobs.posterior_bound import refuse_if_too_large

        program = refuse_if_too_large(task, fixations[0], table, places, not no_places)
    from glide_plan.jobs.ground_demo import ground as ground_demo
    from glide_plan.jobs.ground_demo import write_grounded

    with progress_bar("grounding", counted=method is Method.is_) as progress:
        result = ground_demo(
            task,
            program if program is not None else fixations[0],
            table,
            method.value,
            model_params,
            estimate=estimate.value,
            beam=beam,
            samples=samples,
            seed=seed,
            progress=progress,
            places=places,
            use_places=not no_places,
            appearance=appearance,
            attributes=attributes,
        )
    title = f"{fixations[0].parent.name}/{fixations[0].name} against {problem.stem}: {method.value}"
    text = write_grounded(out, result, figure=figure, title=title)
    if is_stdout(out):
        typer.echo(text, nl=False)
    post = result.model.posterior
    cls = ""
    if post.map_class_size and post.map_class_size > 1:
        others = post.map_class_size - 1
        cls = (
            f", or {post.map_class_probability:.3g} together with the {others:,} other "
            f"plan{'s' if others > 1 else ''} gaze cannot tell from it"
        )
    typer.echo(
        f"grounded {len(result.model.plan.steps)} steps, {len(result.model.instances)} instances "
        f"from {result.model.fixations.n_used} fixations; the MAP plan (of {post.num_plans:,}) "
        f"has probability {post.top[0].probability:.3g}{cls}"
        + (f" (approximate: beam of {post.beam:,})" if post.approximate else "")
        + f" -> {'stdout' if is_stdout(out) else out}",
        err=True,
    )
    if post.map_ties is not None and post.map_ties > 1:
        typer.echo(ties_sentence(post, appearance is not None), err=True)
    if result.fit is not None and result.fit.warning:
        typer.echo(f"warning: {result.fit.warning}", err=True)


def ties_sentence(post: Any, with_appearance: bool) -> str:
    """One line: the plans tied with the MAP plan, raw and up to task symmetry."""
    bound = "" if post.map_ties_complete else "at least "
    groups = ", ".join(" = ".join(g) for g in post.interchangeable or []) or "none"
    seen = "gaze and appearance" if with_appearance else "gaze"
    return (
        f"{bound}{post.map_ties:,} plans tie with the MAP plan ({seen} cannot tell them apart): "
        f"{bound}{post.map_orbits:,} up to renaming interchangeable objects ({groups})"
    )
