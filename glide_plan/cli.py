"""The ``glide`` command line: parse, call one library function, render.

A :class:`~perception.errors.GlideError` becomes one line on stderr and exit code 1;
anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer

from glide_plan.enumerate import DEFAULT_MAX_STATES
from perception.errors import GlideError, OptionError

app = typer.Typer(
    name="glide",
    help="GLIDE: ground PDDL plan symbols to table-top instances from eye-tracking demos.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

F = TypeVar("F", bound=Callable[..., Any])

#: Plans listed without --limit at most; more must be asked for explicitly.
MAX_LIST_WITHOUT_LIMIT = 1000


def reports_errors(func: F) -> F:
    """Turn a GlideError raised by ``func`` into one line on stderr and exit 1."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except GlideError as err:
            typer.echo(f"glide: {err}", err=True)
            raise typer.Exit(1) from None

    return wrapper  # type: ignore[return-value]


@app.callback()
def main(
    verbose: Annotated[bool, typer.Option("--verbose", "-v", help="Log progress details.")] = False,
) -> None:
    """GLIDE command line."""
    logging.basicConfig(
        level=logging.INFO if verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )


DomainArg = Annotated[Path, typer.Argument(help="PDDL domain file.")]
ProblemArg = Annotated[Path, typer.Argument(help="PDDL problem file.")]
RolesOpt = Annotated[
    Path | None, typer.Option("--roles", help="Roles file (default: roles.toml beside DOMAIN).")
]
SlackOpt = Annotated[
    int, typer.Option("--slack", min=0, help="Admit plans up to K steps longer than the shortest.")
]


@app.command()
@reports_errors
def plans(
    domain: DomainArg,
    problem: ProblemArg,
    count: Annotated[bool, typer.Option("--count", help="Print only the number of plans.")] = False,
    limit: Annotated[
        int | None, typer.Option("--limit", min=1, help="List at most N plans.")
    ] = None,
    slack: SlackOpt = 0,
    sample: Annotated[
        int | None, typer.Option("--sample", min=1, help="Draw N plans uniformly at random.")
    ] = None,
    seed: Annotated[int, typer.Option("--seed", min=0, help="Seed of --sample.")] = 0,
    as_json: Annotated[bool, typer.Option("--json", help="Write the plans as JSON.")] = False,
    roles: RolesOpt = None,
    max_states: Annotated[
        int, typer.Option("--max-states", min=1, help="Give up after this many states.")
    ] = DEFAULT_MAX_STATES,
) -> None:
    """List the plan set P_T of a task as (action object location) steps."""
    import numpy as np

    from glide_plan.planner import load_plan_set
    from glide_plan.plans_json import PlanListModel, StepModel

    loaded = load_plan_set(domain, problem, roles, slack=slack, max_states=max_states)
    graph = loaded.graph
    total = graph.count()
    if count:
        typer.echo(f"{total}")
        return
    if sample is not None:
        rng = np.random.default_rng(seed)
        chosen = [graph.sample(rng) for _ in range(sample)]
        selection, status = "sample", "complete"
    else:
        if limit is None and total > MAX_LIST_WITHOUT_LIMIT:
            raise OptionError(
                f"{total:,} plans: too many to list; use --limit N, --sample N or --count",
                problem,
            )
        listed = graph.list_plans(limit)
        chosen = listed.plans
        selection = "all" if listed.status.value == "complete" else "first"
        status = listed.status.value
    if as_json:
        model = PlanListModel(
            domain=str(domain),
            problem=str(problem),
            count=total,
            shortest_length=graph.shortest_length,
            slack=slack,
            selection=selection,
            status=status,
            seed=seed if sample is not None else None,
            plans=[[StepModel.of(s) for s in plan] for plan in chosen],
        )
        typer.echo(model.model_dump_json(indent=2))
        return
    for plan in chosen:
        typer.echo(" ".join(str(s) for s in plan))
    what = "sampled uniformly" if sample is not None else status
    typer.echo(
        f"# {len(chosen)} of {total:,} plans ({what}); shortest plan {graph.shortest_length} steps",
        err=True,
    )


def _progress(label: str, enabled: bool = True, counted: bool = True) -> Any:
    """A rich progress bar on stderr, as a context manager yielding a callback.

    The bar appears once the work has been reporting for half a second (quick work
    shows none); ``counted``: show done/total, else a percentage.
    """
    import contextlib
    import time

    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TaskProgressColumn,
        TimeElapsedColumn,
    )

    @contextlib.contextmanager
    def bar() -> Any:
        console = Console(stderr=True)
        if not enabled or not console.is_terminal:
            yield None
            return
        first_s: float | None = None  # when the work first reported
        shown: tuple[Progress, Any] | None = None  # made once it has reported for 0.5 s

        def update(done: int, total: int) -> None:
            nonlocal first_s, shown
            if shown is None:
                now = time.monotonic()
                if first_s is None:
                    first_s = now
                if now - first_s <= 0.5:
                    return
                count = MofNCompleteColumn() if counted else TaskProgressColumn()
                prog = Progress(label, BarColumn(), count, TimeElapsedColumn(), console=console)
                prog.start()
                shown = (prog, prog.add_task(label, total=None))
            shown[0].update(shown[1], completed=done, total=total)

        try:
            yield update
        finally:
            if shown is not None:
                shown[0].stop()

    return bar()


TableRadiusOpt = Annotated[
    float | None, typer.Option("--table-radius", help="Round table of radius R metres.")
]
TableRectOpt = Annotated[
    str | None, typer.Option("--table-rect", help="Rectangular table XMIN,YMIN,XMAX,YMAX (m).")
]
MethodOpt = Annotated[str, typer.Option("--method", help="Inference method: exact or is.")]
BeamOpt = Annotated[
    int | None,
    typer.Option(
        "--beam",
        min=1,
        help="exact: keep this many partial plans per plan-graph node (approximate; "
        "for tasks whose steps share instances in too many ways).",
    ),
]
ParamsOpt = Annotated[
    Path | None, typer.Option("--params", help="Model parameters (JSON, from glide fit).")
]


@app.command()
@reports_errors
def ground(
    fixations: Annotated[Path, typer.Argument(help="Fixation program CSV (t,x,y; s, m).")],
    domain: Annotated[Path, typer.Option("--domain", help="PDDL domain file.")],
    problem: Annotated[Path, typer.Option("--problem", help="PDDL problem file.")],
    out: Annotated[Path, typer.Option("--out", help="Grounded-plan JSON to write.")],
    table_radius: TableRadiusOpt = None,
    table_rect: TableRectOpt = None,
    method: MethodOpt = "exact",
    params: ParamsOpt = None,
    samples: Annotated[
        int, typer.Option("--samples", min=1, help="Importance samples (method is).")
    ] = 10_000,
    seed: Annotated[int, typer.Option("--seed", min=0, help="Seed (method is).")] = 0,
    estimate: Annotated[
        str, typer.Option("--estimate", help="exact: instances from 'map' or 'posterior'.")
    ] = "map",
    figure: Annotated[
        Path | None, typer.Option("--figure", help="Draw the grounding (PNG, the paper's Fig. 6).")
    ] = None,
    roles: RolesOpt = None,
    slack: SlackOpt = 0,
    beam: BeamOpt = None,
) -> None:
    """Ground a fixation program against a task: bind every plan symbol to an instance."""
    from glide_plan.pipeline import ground_fixations, read_params, write_grounded
    from grounding.figures import plot_grounding
    from perception.table import parse_table

    table = parse_table(table_radius, table_rect)
    model_params = read_params(params, method) if params is not None else None
    if model_params is None and method not in ("exact", "is"):
        raise OptionError(f"unknown method '{method}' (choose from exact, is)")
    if method == "is":
        if beam is not None:
            raise OptionError("--beam applies to --method exact")
        options: dict[str, Any] = {"n_samples": samples, "seed": seed}
    else:
        if estimate not in ("map", "posterior"):
            raise OptionError(f"--estimate must be 'map' or 'posterior', got '{estimate}'")
        options = {"estimate": estimate, "beam": beam}
    with _progress("grounding", counted=method == "is") as progress:
        job = ground_fixations(
            fixations, domain, problem, table, method, model_params, options, roles, slack, progress
        )
    if figure is not None:
        plot_grounding(
            job.grounding,
            figure,
            title=f"{fixations.parent.name}/{fixations.name} against {problem.stem}: {method}",
        )
    write_grounded(out, job.model)
    post = job.model.posterior
    cls = ""
    if post.map_class_size and post.map_class_size > 1:
        others = post.map_class_size - 1
        cls = (
            f", or {post.map_class_probability:.3g} together with the {others:,} other "
            f"plan{'s' if others > 1 else ''} gaze cannot tell from it"
        )
    typer.echo(
        f"grounded {len(job.model.plan.steps)} steps, {len(job.model.instances)} instances "
        f"from {job.model.fixations.n_used} fixations; the MAP plan (of {post.num_plans:,}) "
        f"has probability {post.top[0].probability:.3g}{cls}"
        + (f" (approximate: beam of {post.beam:,})" if post.approximate else "")
        + f" -> {out}",
        err=True,
    )


@app.command()
@reports_errors
def schema(
    out: Annotated[Path | None, typer.Option("--out", help="Write to a file.")] = None,
) -> None:
    """Print the JSON schema of the grounded-plan file."""
    import json

    from grounding.grounded_plan import GroundedPlan
    from perception.files import atomic_write_text

    text = json.dumps(GroundedPlan.model_json_schema(), indent=2)
    if out is None:
        typer.echo(text)
    else:
        atomic_write_text(out, text + "\n")


@app.command(name="simulate")
@reports_errors
def simulate_cmd(
    domain: DomainArg,
    problem: ProblemArg,
    out: Annotated[Path, typer.Option("--out", help="Demo folder to write.")],
    seed: Annotated[int, typer.Option("--seed", min=0, help="Seed of layout and gaze.")] = 0,
    count: Annotated[
        int, typer.Option("--count", min=1, help="Write N demos (seeds seed..seed+N-1).")
    ] = 1,
    plan_index: Annotated[
        int | None, typer.Option("--plan-index", help="Execute this plan (default: random).")
    ] = None,
    glances: Annotated[
        int, typer.Option("--glances", min=0, help="Max searching glances per pick.")
    ] = 0,
    distractors: Annotated[
        int, typer.Option("--distractors", min=0, help="Objects no step uses.")
    ] = 0,
    table_radius: Annotated[float, typer.Option("--table-radius", help="Table radius (m).")] = 0.6,
    rate: Annotated[float, typer.Option("--rate", help="Samples per second.")] = 60.0,
    no_drift: Annotated[
        bool, typer.Option("--no-drift", help="No view-ray drift at the tower.")
    ] = False,
    keep_out: Annotated[
        float,
        typer.Option(
            "--keep-out",
            min=0,
            help="Keep objects this far from the centre (m): room for a robot base there.",
        ),
    ] = 0.25,
    roles: RolesOpt = None,
) -> None:
    """Simulate a demonstration: fixations.csv, truth.json and scene.json in OUT."""
    from glide_plan.pipeline import simulate_demo
    from glide_plan.planner import load_plan_set
    from grounding.simulate import SimConfig

    if table_radius <= 0 or rate <= 0:
        raise OptionError("--table-radius and --rate must be positive")
    config = SimConfig(
        glances=glances,
        distractors=distractors,
        table_radius_m=table_radius,
        rate_hz=rate,
        tower_drift=not no_drift,
        keep_out_m=keep_out,
    )
    loaded = load_plan_set(domain, problem, roles)
    with _progress("simulating", enabled=count > 1) as progress:
        for i in range(count):
            folder = out if count == 1 else out / f"demo-{seed + i:04d}"
            simulate_demo(domain, problem, folder, config, seed + i, plan_index, roles, loaded)
            if progress is not None:
                progress(i + 1, count)
    typer.echo(f"wrote {count} demo{'s' if count > 1 else ''} to {out}", err=True)


@app.command()
@reports_errors
def evaluate(
    folder: Annotated[Path, typer.Argument(help="A demo folder, or a folder of demo folders.")],
    method: MethodOpt = "exact",
    params: ParamsOpt = None,
    samples: Annotated[int, typer.Option("--samples", min=1, help="Samples (method is).")] = 10_000,
    figure: Annotated[
        Path | None, typer.Option("--figure", help="Error histogram (PNG, the paper's Fig. 7).")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
    beam: BeamOpt = None,
) -> None:
    """Ground every demonstration in FOLDER and score it against its ground truth."""
    import json
    from dataclasses import asdict

    from glide_plan.pipeline import evaluate_dir, read_params
    from grounding.evaluate import summarise_scores
    from grounding.figures import plot_error_histogram

    model_params = read_params(params, method) if params is not None else None
    if method == "is" and beam is not None:
        raise OptionError("--beam applies to --method exact")
    options: dict[str, Any] = {"n_samples": samples} if method == "is" else {"beam": beam}
    with _progress("evaluating") as progress:
        results = evaluate_dir(folder, method, model_params, options, progress)
    summary = summarise_scores([s for _, s, _ in results])
    if figure is not None:
        plot_error_histogram(summary.errors_m, figure, title=f"{folder.name}: {method}")
    if as_json:
        data = asdict(summary)
        data["demos"] = [
            {"folder": str(d), **{k: v for k, v in asdict(s).items()}} for d, s, _ in results
        ]
        typer.echo(json.dumps(data, indent=2))
        return
    typer.echo(f"demos: {summary.n_demos}   objects: {summary.n_objects}   method: {method}")
    typer.echo(f"within 10 cm: {summary.within_10cm:.1%}   within 5 cm: {summary.within_5cm:.1%}")
    typer.echo(f"median error: {summary.median_error_m * 100:.2f} cm")
    typer.echo(
        f"plan identified: {summary.plan_exact_rate:.1%} exactly, "
        f"{summary.plan_equivalent_rate:.1%} up to gaze-indistinguishable renamings"
    )
    typer.echo(f"median boundary error: {summary.median_boundary_error_s:.3f} s")


@app.command()
@reports_errors
def fit(
    folder: Annotated[
        Path, typer.Argument(help="Labelled demos (fixations.csv with a label column).")
    ],
    out: Annotated[Path, typer.Option("--out", help="Parameter JSON to write.")],
    method: MethodOpt = "exact",
    params: ParamsOpt = None,
    role_prior: Annotated[
        bool, typer.Option("--role-prior", help="Also learn where each role's fixations fall.")
    ] = False,
    only: Annotated[
        str | None,
        typer.Option(
            "--only", help="Keep only these fitted parameters (comma list), the rest from --params."
        ),
    ] = None,
) -> None:
    """Learn lambda_m, lambda_s and the robust model's parameters from labelled demos."""
    from glide_plan.pipeline import fit_dir, read_params
    from grounding.params import value_at, with_values
    from perception.files import atomic_write_text

    base = read_params(params, method)
    report = fit_dir(folder, base, role_prior=role_prior)
    p = report.params
    if only is not None:
        names = [n.strip() for n in only.split(",") if n.strip()]
        try:
            p = with_values(base, {n: value_at(report.params, n) for n in names})
        except KeyError as err:
            raise OptionError(f"--only: unknown parameter '{err.args[0]}'") from None
    atomic_write_text(out, p.model_dump_json(indent=2) + "\n")
    typer.echo(
        f"lambda_m = {p.likelihood.lambda_m_m * 100:.3f} cm, "
        f"lambda_s = {p.likelihood.lambda_s_m * 100:.3f} cm ({p.likelihood.kind} likelihood) "
        f"from {report.n_item_pairs} item and "
        f"{report.n_transition_pairs} transition steps in {report.n_dwells} dwells -> {out}"
    )


@app.command()
@reports_errors
def execute(
    grounded: Annotated[Path, typer.Argument(help="Grounded plan JSON (from glide ground).")],
    backend: Annotated[str, typer.Option("--backend", help="dry-run or pybullet.")] = "dry-run",
    scene: Annotated[
        Path | None, typer.Option("--scene", help="Objects on the table (scene.json).")
    ] = None,
    out: Annotated[Path | None, typer.Option("--out", help="Write the targets (JSON).")] = None,
    strict: Annotated[
        bool, typer.Option("--strict", help="Refuse steps whose instance is too uncertain.")
    ] = False,
    max_sigma: Annotated[
        float | None,
        typer.Option(
            "--max-sigma",
            min=0.0,
            help="Grasp threshold on an instance's 1-sigma (m) (default: half the object size).",
        ),
    ] = None,
    table_pose: Annotated[
        str | None,
        typer.Option(
            "--table-pose",
            help="Table frame in the robot's world: X,Y,Z,YAW_DEG (default: 0,0,0,0).",
        ),
    ] = None,
    object_size: Annotated[
        float | None,
        typer.Option("--object-size", help="Object size (m) (default: from geometry.toml)."),
    ] = None,
    no_refine: Annotated[
        bool, typer.Option("--no-refine", help="pybullet: act on the grounded positions only.")
    ] = False,
) -> None:
    """Turn a grounded plan into robot pick/place targets and execute them."""
    import json

    from glide_plan.backends import get_backend
    from glide_plan.targets import make_targets, parse_table_pose, read_geometry, read_grounded
    from grounding.demo import read_scene
    from perception.files import atomic_write_text

    run = get_backend(backend)
    plan_file = read_grounded(grounded)
    sizes = read_geometry(plan_file.domain, object_size)
    targets = make_targets(
        plan_file, parse_table_pose(table_pose), sizes, max_sigma_m=max_sigma, strict=strict
    )
    scene_model = read_scene(scene) if scene is not None else None
    options: dict[str, Any] = {"refine": not no_refine} if backend == "pybullet" else {}
    report = run(targets, scene_model, options)
    if out is not None:
        atomic_write_text(out, targets.model_dump_json(indent=2) + "\n")
    for flagged in targets.uncertain_steps:
        typer.echo(
            f"warning: step {flagged} is uncertain (instance 1-sigma above --max-sigma)", err=True
        )
    if backend == "dry-run":
        typer.echo(f"{len(targets.targets)} targets" + (f" -> {out}" if out else ""), err=True)
        if out is None:
            typer.echo(targets.model_dump_json(indent=2))
        return
    for o in report.steps:
        status = "ok  " if o.success else "FAIL"
        typer.echo(f"step {o.step:2d} {o.kind:5s} {o.object:12s} {status} {o.message}")
    typer.echo(
        json.dumps(
            {
                "success": report.success,
                "message": report.message,
                "stacks": report.stacks,
                "wall_s": round(report.wall_s, 2),
                "sim_s": round(report.sim_s, 2),
            }
        )
    )
    if not report.success:
        raise typer.Exit(2)


import_app = typer.Typer(help="Import recordings of other formats as GLIDE demonstrations.")
app.add_typer(import_app, name="import")


@import_app.command("gaipat")
@reports_errors
def import_gaipat(
    trials: Annotated[
        Path, typer.Argument(help="A <figure>/table folder, or a folder of participants.")
    ],
    setup: Annotated[Path, typer.Option("--setup", help="GAIPAT setup folder.")],
    out: Annotated[Path, typer.Option("--out", help="Demo folder (or a folder of them).")],
    min_confidence: Annotated[
        float, typer.Option("--min-confidence", help="Drop samples below this pupil confidence.")
    ] = 0.6,
    domain: Annotated[
        Path | None,
        typer.Option("--domain", help="Duplo domain (default: domains/duplo/domain.pddl)."),
    ] = None,
) -> None:
    """Import GAIPAT trials: fixations in metres, a Duplo problem, truth and labels."""
    from glide_plan.gaipat import import_many

    dom = domain or Path(__file__).resolve().parent.parent / "domains" / "duplo" / "domain.pddl"
    with _progress("importing") as progress:
        done, skipped = import_many(trials, setup, out, dom, min_confidence, progress)
    if not done and len(skipped) == 1:  # one trial, and it failed: its one line
        raise GlideError(skipped[0][1])
    for d, why in skipped:
        typer.echo(f"skipped {d}: {why.removeprefix(f'{d}: ')}", err=True)
    plural = "s" if len(done) != 1 else ""
    typer.echo(f"imported {len(done)} trial{plural}, skipped {len(skipped)} -> {out}", err=True)
    if not done:
        raise typer.Exit(1)
