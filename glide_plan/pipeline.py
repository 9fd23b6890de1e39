"""The jobs the CLI runs, wired from the layers below: plan set, fixations, grounding."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from glide_plan.planner import PlanProblem, load_plan_set
from grounding.demo import (
    DemoTruth,
    Scene,
    SceneObject,
    TableModel,
    TruthSegment,
    read_truth,
    relative_to,
    resolve,
    write_model,
)
from grounding.evaluate import DemoScore, score_demo
from grounding.fit import FitReport, LabelledProgram, fit_params
from grounding.grounded_plan import GroundedPlan, to_model
from grounding.method import Grounding
from grounding.methods import DEFAULT_PARAMS, METHODS, method_name
from grounding.params import ModelParams
from grounding.plans import Step
from grounding.simulate import LayoutError, SimConfig, simulate
from perception.errors import GlideError, InputFileError, OptionError
from perception.files import atomic_write_text, read_json_model
from perception.fixations import (
    TableOutline,
    read_fixations,
    read_labelled_fixations,
    write_fixations_csv,
)

logger = logging.getLogger(__name__)

Progress = Callable[[int, int], None]


DOMAIN_PARAMS_FILENAME = "params.json"


def domain_params_path(domain: str | Path) -> Path:
    """``params.json`` beside a domain: the model a task ships (e.g. a learnt role prior)."""
    return Path(domain).with_name(DOMAIN_PARAMS_FILENAME)


def default_params(domain: str | Path, method: str) -> ModelParams:
    """The model for ``method`` on a task: its ``params.json`` for ``exact``, if it has one."""
    name = method_name(method)
    path = domain_params_path(domain)
    if name == "exact" and path.exists():
        logger.info("model parameters from %s", path)
        return read_params(path, name)
    return DEFAULT_PARAMS[name]


def read_params(path: str | Path | None, method: str) -> ModelParams:
    """Model parameters from a JSON file (``glide fit`` writes one), or the method's defaults.

    Raises:
        InputFileError: unreadable or invalid parameter file.
        OptionError: unknown method.
    """
    name = method_name(method)
    if path is None:
        return DEFAULT_PARAMS[name]
    return read_json_model(path, ModelParams, "parameter file")


@dataclass(frozen=True)
class GroundJob:
    """A grounding run: its in-memory result and its file model."""

    grounding: Grounding
    model: GroundedPlan
    problem: PlanProblem


def ground_fixations(
    fixations: str | Path,
    domain: str | Path,
    problem: str | Path,
    table: TableOutline,
    method: str = "exact",
    params: ModelParams | None = None,
    options: dict[str, Any] | None = None,
    roles: str | Path | None = None,
    slack: int = 0,
    progress: Progress | None = None,
    loaded: PlanProblem | None = None,
) -> GroundJob:
    """Ground a fixation file against a task.

    Args:
        fixations: the ``t,x,y`` CSV file.
        domain: the PDDL domain.
        problem: the PDDL problem.
        table: the table outline.
        method: ``"exact"`` or ``"is"``.
        params: the model (default: the task's ``params.json`` for ``exact``, if
            any, else the method's defaults).
        options: method options (``n_samples``, ``seed`` for ``is``; ``estimate``
            for ``exact``).
        roles: the roles file (default: beside the domain).
        slack: plan-set slack.
        progress: progress callback.
        loaded: an already loaded plan set of the same task (saves re-planning).
    """
    if method not in METHODS:
        raise OptionError(f"unknown method '{method}' (choose from {', '.join(METHODS)})")
    params = params or default_params(domain, method)
    plan_problem = loaded or load_plan_set(domain, problem, roles, slack=slack)
    program = read_fixations(fixations, table)
    n_before = len(program)  # before despiking
    grounding = METHODS[method](
        program, plan_problem.graph.as_plan_set(), params, progress=progress, **(options or {})
    )
    model = to_model(
        grounding,
        domain=str(domain),
        problem=str(problem),
        original_rows=program.n_rows,
        n_missing=program.n_missing,
        n_off_table=program.n_off_table,
        n_before_despike=n_before,
        options=options,
    )
    return GroundJob(grounding, model, plan_problem)


def write_grounded(path: str | Path, model: GroundedPlan) -> None:
    """Write a grounded plan atomically."""
    atomic_write_text(path, model.model_dump_json(indent=2) + "\n")


def simulate_demo(
    domain: str | Path,
    problem: str | Path,
    out_dir: str | Path,
    config: SimConfig,
    seed: int,
    plan_index: int | None = None,
    roles: str | Path | None = None,
    loaded: PlanProblem | None = None,
) -> DemoTruth:
    """Simulate a demonstration and write ``fixations.csv``, ``truth.json``, ``scene.json``.

    Args:
        domain: the PDDL domain.
        problem: the PDDL problem.
        out_dir: the demo folder (created).
        config: the synthetic demonstrator.
        seed: the seed of everything random.
        plan_index: execute the plan of this index in the planner's fixed order
            (default: one drawn uniformly).
        roles: the roles file.
        loaded: an already loaded plan set of the same task.
    """
    plan_problem = loaded or load_plan_set(domain, problem, roles)
    graph = plan_problem.graph
    rng = np.random.default_rng(seed)
    if plan_index is None:
        plan = graph.sample(rng)
    else:
        total = graph.count()
        if not 0 <= plan_index < total:
            raise OptionError(f"--plan-index must be in 0..{total - 1}, got {plan_index}")
        plan = graph.plan_at(plan_index)
    try:
        demo = simulate(plan, config, rng)
    except LayoutError as err:
        raise OptionError(
            f"{err}: {len({s.item for s in plan} | {s.object for s in plan})} symbols do not fit "
            f"on a table of radius {config.table_radius_m:g} m outside --keep-out "
            f"{config.keep_out_m:g} m (use a larger --table-radius or a smaller --keep-out)"
        ) from err
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table = TableModel(radius_m=config.table_radius_m)
    truth = DemoTruth(
        domain=relative_to(domain, out),
        problem=relative_to(problem, out),
        table=table,
        plan=[s.pddl for s in plan],
        steps=[(s.action, s.object, s.location) for s in plan],
        items=[s.item for s in plan],
        positions_m={k: (float(v[0]), float(v[1])) for k, v in demo.positions_m.items()},
        targets_m=[(float(x), float(y)) for x, y in demo.targets_m],
        segments=[
            TruthSegment(step=j, item=plan[j].item, t_start_s=a, t_end_s=b)
            for j, a, b in demo.segments
        ],
        distractors_m={k: (float(v[0]), float(v[1])) for k, v in demo.distractors_m.items()},
        person_xy_m=config.person_xy_m,
        rate_hz=config.rate_hz,
        seed=seed,
    )
    moved = {s.object for s in plan}
    scene = Scene(
        table=table,
        objects={
            s: SceneObject(
                xy_m=(float(demo.positions_m[s][0]), float(demo.positions_m[s][1])),
                size_m=config.cube_size_m,
                colour=s.split("-")[0],
            )
            for s in demo.positions_m
            if s in moved
        },
        locations={
            s: (float(v[0]), float(v[1])) for s, v in demo.positions_m.items() if s not in moved
        },
    )
    write_fixations_csv(out / "fixations.csv", demo.t_s, demo.table_xy_m, demo.labels)
    write_model(out / "scene.json", scene)
    write_model(out / "truth.json", truth)
    return truth


def demo_dirs(folder: str | Path) -> list[Path]:
    """Demo folders under ``folder`` (or ``folder`` itself), sorted.

    Raises:
        InputFileError: no demo (a folder with ``fixations.csv`` and ``truth.json``).
    """
    root = Path(folder)
    if not root.is_dir():
        raise InputFileError("demo folder not found", root)
    if (root / "truth.json").exists():
        return [root]
    found = sorted(
        p.parent for p in root.rglob("truth.json") if (p.parent / "fixations.csv").exists()
    )
    if not found:
        raise InputFileError("no demonstrations (folders with fixations.csv and truth.json)", root)
    return found


def executed_steps(truth: DemoTruth, problem: PlanProblem) -> list[Step]:
    """The executed plan of a truth file as steps of the loaded task."""
    by_name = {op.name: op.step for op in problem.strips.operators}
    try:
        return [by_name[a] for a in truth.plan]
    except KeyError as err:
        raise InputFileError(f"executed plan has an action the task lacks: {err.args[0]}") from err


def task_files(truth: DemoTruth, folder: Path) -> tuple[Path, Path]:
    """The domain and problem files a demo's ``truth.json`` names, resolved.

    Raises:
        InputFileError: one of them does not exist (paths in ``truth.json`` are
            relative to its folder, so a demo copied elsewhere loses them).
    """
    files = resolve(truth.domain, folder), resolve(truth.problem, folder)
    for kind, stored, path in zip(
        ("domain", "problem"), (truth.domain, truth.problem), files, strict=True
    ):
        if not path.is_file():
            raise InputFileError(
                f"{kind} file '{stored}' not found (paths here are relative to this "
                "folder: was the demo moved without its task?)",
                folder / "truth.json",
            )
    return files


def evaluate_dir(
    folder: str | Path,
    method: str = "exact",
    params: ModelParams | None = None,
    options: dict[str, Any] | None = None,
    progress: Progress | None = None,
) -> list[tuple[Path, DemoScore, GroundJob]]:
    """Ground every demonstration under ``folder`` and score it against its truth."""
    dirs = demo_dirs(folder)
    cache: dict[tuple[Path, Path], PlanProblem] = {}
    out = []
    for i, d in enumerate(dirs):
        truth = read_truth(d / "truth.json")
        domain, problem = task_files(truth, d)
        key = (domain, problem)
        if key not in cache:
            cache[key] = load_plan_set(domain, problem)
        job = ground_fixations(
            d / "fixations.csv",
            domain,
            problem,
            truth.table.outline(),
            method,
            params,
            options,
            loaded=cache[key],
        )
        score = score_demo(job.grounding, truth, executed_steps(truth, cache[key]))
        out.append((d, score, job))
        if progress is not None:
            progress(i + 1, len(dirs))
    return out


def fit_dir(
    folder: str | Path | list[Path], base: ModelParams, role_prior: bool = False
) -> FitReport:
    """Fit the model's parameters on every labelled demonstration under ``folder``.

    ``folder`` may also be a list of folders (for a split by participant).
    """
    folders = folder if isinstance(folder, list) else [Path(folder)]
    programs = []
    for d in (d for f in folders for d in demo_dirs(f)):
        truth = read_truth(d / "truth.json")
        table = truth.table.outline()
        program, labels = read_labelled_fixations(d / "fixations.csv", table)
        if labels is None:
            raise InputFileError("no 'label' column to fit from", d / "fixations.csv")
        roles = [
            "object" if item == step[1] else "location"
            for item, step in zip(truth.items, truth.steps, strict=True)
        ]
        extent = table.bounds_m
        programs.append(
            LabelledProgram(
                program.t_s,
                program.table_xy_m,
                labels,
                table.d_max_m,
                np.asarray(truth.targets_m),
                roles,
                extent,
                program.start_s,
            )
        )
    try:
        return fit_params(programs, base, role_prior=role_prior)
    except GlideError as err:
        raise GlideError(f"{folders[0]}: {err}") from err
