"""Demonstrations with ground truth: simulate them, evaluate grounding on them, fit the model.

A demo folder holds ``fixations.csv`` (with a ``label`` column), ``truth.json`` and
``scene.json`` (:mod:`grounding.demos.demo_folder`). ``glide simulate`` writes them;
``glide import gaipat`` writes them from real recordings.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from glide_plan.execution.palette import assign_colours
from glide_plan.jobs.ground_demo import GroundResult, ground
from glide_plan.task.loading import Task, load_task
from glide_plan.task.start_places import fixed_locations, start_places
from grounding.demos.demo_folder import (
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
from grounding.demos.fitting import FitReport, LabelledProgram, fit_params
from grounding.demos.scoring import DemoScore, score_demo
from grounding.demos.simulator import LayoutError, SimConfig, StartPlace, simulate
from grounding.methods.registry import MethodName
from grounding.model.params import ModelParams, with_values
from grounding.priors.known_places import PLACES_FILENAME, KnownPlace, KnownPlaces
from perception.errors import GlideError, InputFileError, OptionError
from perception.fixations.program import read_labelled_fixations, write_fixations_csv
from perception.io.output_files import atomic_write_text, staged_folder

Progress = Callable[[int, int], None]


#: The files of a demo folder (an existing demo folder holding only these is replaced).
DEMO_FILES = ("fixations.csv", "scene.json", "truth.json", "problem.pddl", PLACES_FILENAME)

#: The standard deviation per axis of a simulated fixed location's known place (m).
SIMULATED_PLACE_SIGMA_M = 0.01


def simulate_demo(
    task: Task,
    out_dir: str | Path,
    config: SimConfig,
    seed: int,
    plan_index: int | None = None,
    *,
    starts: Mapping[str, StartPlace] | None = None,
    fixed: Mapping[str, tuple[float, float]] | None = None,
    places_text: Callable[[DemoTruth], str | None] | None = None,
) -> DemoTruth:
    """Simulate a demonstration and write ``fixations.csv``, ``truth.json``, ``scene.json``.

    Objects start where the problem's initial state puts them (at a location, on
    another object, in a container: :mod:`glide_plan.task.start_places`); the other
    symbols are drawn on the table.

    Args:
        task: the task.
        out_dir: the demo folder (created).
        config: the synthetic demonstrator.
        seed: the seed of everything random.
        plan_index: execute the plan of this index in the planner's fixed order
            (default: one drawn uniformly).
        starts: where the initial state puts objects (default: computed from
            ``task``; :func:`~glide_plan.task.start_places.start_places`).
        fixed: positions already decided (table frame, metres), such as the fixed
            locations of an earlier demo of the same run; the rest is drawn around them.
        places_text: given the demo's truth, the text of a ``places.toml`` to write in
            the demo folder with its other files (``None``: none).

    Raises:
        OptionError: a plan index out of range, or objects that do not fit the table.
    """
    task.require_steps()
    if starts is None:
        starts = start_places(task.strips)
    graph = task.graph
    rng = np.random.default_rng(seed)
    if plan_index is None:
        plan = graph.sample(rng)
    else:
        total = graph.count()
        if not 0 <= plan_index < total:
            raise OptionError(
                f"{{param}} must be in 0..{total - 1}, got {plan_index}", parameter="plan_index"
            )
        plan = graph.plan_at(plan_index)
    try:
        at = None if fixed is None else {k: np.asarray(v, dtype=float) for k, v in fixed.items()}
        demo = simulate(plan, config, rng, starts=starts, fixed=at)
    except LayoutError as err:
        raise OptionError(
            f"{err}: {len({s.item for s in plan} | {s.object for s in plan})} symbols do not fit "
            f"on a table of radius {config.table_radius_m:g} m within the robot's reach "
            f"({config.keep_out_m:g} to {config.max_reach_m or math.inf:g} m from its base "
            f"axis, {config.robot_pose().describe()}; use a larger table radius or a "
            "smaller {param})",
            parameter="keep_out_m",
        ) from err
    out = Path(out_dir)
    table = TableModel(radius_m=config.table_radius_m)
    truth = DemoTruth(
        domain=relative_to(task.files.domain, out),
        problem=relative_to(task.files.problem, out),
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
    shapes = task.object_shapes
    colours = assign_colours(s for s in demo.positions_m if s in moved)
    scene = Scene(
        table=table,
        objects={
            s: SceneObject(
                xy_m=(float(demo.positions_m[s][0]), float(demo.positions_m[s][1])),
                size_m=max(shapes[s].size_m) if s in shapes else task.geometry.size_of(s),
                colour=colours[s],
                shape=shapes.get(s),
            )
            for s in demo.positions_m
            if s in moved
        },
        containers={
            s: shapes[s]
            for s in demo.positions_m
            if s not in moved and s in shapes and shapes[s].kind == "bin"
        },
        locations={
            s: (float(v[0]), float(v[1])) for s, v in demo.positions_m.items() if s not in moved
        },
        robot=config.robot_pose(),
    )
    with staged_folder(out, replaces=DEMO_FILES) as folder:  # the demo as a unit
        write_fixations_csv(folder / "fixations.csv", demo.t_s, demo.table_xy_m, demo.labels)
        write_model(folder / "scene.json", scene)
        write_model(folder / "truth.json", truth)
        text = places_text(truth) if places_text is not None else None
        if text is not None:
            atomic_write_text(folder / PLACES_FILENAME, text)
    return truth


@dataclass(frozen=True)
class SimulatedRun:
    """What :func:`simulate_demos` wrote.

    Attributes:
        folders: the demo folders, in seed order.
        places: the known places of the fixed locations (``None``: not written).
        places_path: the ``places.toml`` written (``None``: none).
    """

    folders: list[Path]
    places: KnownPlaces | None
    places_path: Path | None


def simulate_demos(
    task: Task,
    out: str | Path,
    config: SimConfig,
    seed: int = 0,
    count: int = 1,
    plan_index: int | None = None,
    *,
    places: bool = False,
    progress: Progress | None = None,
) -> SimulatedRun:
    """Simulate ``count`` demonstrations of ``task`` (seeds ``seed..seed+count-1``).

    One demo is written to ``out`` itself, several to ``out/demo-SEED`` (four digits).
    With ``places``, the task's fixed locations (those some step puts things at and no
    step moves: :func:`~glide_plan.task.start_places.fixed_locations`) are placed once,
    where the first demo that uses each draws it, and reused by every later demo; their
    known places (table frame, metres, ``sigma_m`` 1 cm) are written to
    ``out/places.toml`` (the format :mod:`grounding.priors.known_places` reads), for
    ``glide evaluate --places``. Without it, each demo draws its own layout.

    Args:
        task: the task.
        out: the demo folder, or the folder of the demo folders.
        config: the synthetic demonstrator.
        seed: the first demo's seed.
        count: how many demos.
        plan_index: execute this plan (default: one drawn per demo).
        places: share the fixed locations and write their known places.
        progress: called as ``progress(done, total)`` per demo.

    Raises:
        OptionError: a plan index out of range, or objects that do not fit the table.
        OutputFileError: a folder or file cannot be written.
    """
    root = Path(out)
    starts = start_places(task.strips)
    fixed_names = fixed_locations(task.plan_set) if places else []
    fixed: dict[str, tuple[float, float]] = {}
    header = f"glide simulate: the fixed locations of {task.name}, seed {seed}"

    def known() -> KnownPlaces:
        return KnownPlaces(
            places={
                n: KnownPlace(xy_m=xy, sigma_m=SIMULATED_PLACE_SIGMA_M) for n, xy in fixed.items()
            }
        )

    def share(truth: DemoTruth) -> str | None:
        """Keep the demo's newly placed fixed locations; one demo: its places.toml text."""
        for name in fixed_names:
            if name not in fixed and name in truth.positions_m:
                fixed[name] = truth.positions_m[name]
        return known().to_toml(header) if count == 1 and fixed else None

    folders = []
    for i in range(count):
        folder = root if count == 1 else root / f"demo-{seed + i:04d}"
        shared = dict(fixed) if places else None
        simulate_demo(
            task, folder, config, seed + i, plan_index, starts=starts, fixed=shared,
            places_text=share if places else None,
        )  # fmt: skip
        folders.append(folder)
        if progress is not None:
            progress(i + 1, count)
    if not places or not fixed:
        return SimulatedRun(folders, None, None)
    path = root / PLACES_FILENAME
    if count > 1:
        atomic_write_text(path, known().to_toml(header))
    return SimulatedRun(folders, known(), path)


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


def task_files(truth: DemoTruth, folder: Path) -> tuple[Path, Path]:
    """The domain and problem files a demo's ``truth.json`` names, resolved.

    Raises:
        InputFileError: one of them does not exist (paths in ``truth.json`` are
            relative to its folder, so a demo copied elsewhere loses them).
    """
    try:
        files = resolve(truth.domain, folder), resolve(truth.problem, folder)
        found = [p.is_file() for p in files]
    except (OSError, ValueError) as err:
        why = getattr(err, "strerror", None) or str(err)
        raise InputFileError(
            f"the domain or problem path cannot be used ({why})", folder / "truth.json"
        ) from err
    for kind, stored, is_file in zip(
        ("domain", "problem"), (truth.domain, truth.problem), found, strict=True
    ):
        if not is_file:
            raise InputFileError(
                f"{kind} file '{stored[:200]}' not found (paths here are relative to this "
                "folder: was the demo moved without its task?)",
                folder / "truth.json",
            )
    return files


class TaskCache:
    """Tasks loaded once per (domain, problem) pair, for many demos of few tasks."""

    def __init__(self) -> None:
        self._tasks: dict[tuple[Path, Path], Task] = {}

    def of(self, truth: DemoTruth, folder: Path) -> Task:
        """The task a demo's ``truth.json`` names (loaded on first use)."""
        key = task_files(truth, folder)
        if key not in self._tasks:
            self._tasks[key] = load_task(*key)
        return self._tasks[key]


@dataclass(frozen=True)
class DemoResult:
    """One evaluated demonstration: its folder, score and grounding."""

    folder: Path
    score: DemoScore
    result: GroundResult


def evaluate(
    folder: str | Path,
    method: MethodName = "exact",
    params: ModelParams | None = None,
    *,
    beam: int | None = None,
    samples: int = 10_000,
    progress: Progress | None = None,
    places: str | Path | None = None,
) -> list[DemoResult]:
    """Ground every demonstration under ``folder`` and score it against its truth.

    Args:
        folder: a demo folder, or a folder of them.
        method: the inference method.
        params: the model (default: each task's, see :meth:`Task.params_for`).
        beam: ``exact``: the plan posterior's beam width.
        samples: ``is``: importance samples.
        progress: called as ``progress(done, total)`` per demo.
        places: a known-places file for every demo (default: each problem's own,
            if it has one; :mod:`grounding.priors.known_places`).
    """
    dirs = demo_dirs(folder)
    tasks = TaskCache()
    out = []
    for i, d in enumerate(dirs):
        out.append(
            evaluate_demo(d, tasks, method, params, beam=beam, samples=samples, places=places)
        )
        if progress is not None:
            progress(i + 1, len(dirs))
    return out


def evaluate_demo(
    folder: Path,
    tasks: TaskCache,
    method: MethodName = "exact",
    params: ModelParams | None = None,
    *,
    beam: int | None = None,
    samples: int = 10_000,
    places: str | Path | None = None,
) -> DemoResult:
    """Ground one demo folder (``fixations.csv``, ``truth.json``) and score it.

    Args:
        folder: the demo folder.
        tasks: the tasks loaded so far (each demo's task is loaded once).
        method: the inference method.
        params: the model (default: the task's, see :meth:`Task.params_for`).
        beam: ``exact``: the plan posterior's beam width.
        samples: ``is``: importance samples.
        places: a known-places file (default: the problem's own, if it has one).

    Raises:
        GlideError: the folder's files cannot be read, or the demo cannot be grounded.
    """
    truth = read_truth(folder / "truth.json")
    task = tasks.of(truth, folder)
    result = ground(
        task,
        folder / "fixations.csv",
        truth.table.outline(),
        method,
        params,
        beam=beam,
        samples=samples,
        places=places,
    )
    score = score_demo(result.grounding, truth, task.steps_of(truth.plan))
    return DemoResult(folder, score, result)


def fit(folder: str | Path | list[Path], base: ModelParams, role_prior: bool = False) -> FitReport:
    """Fit the model's parameters on every labelled demonstration under ``folder``.

    Args:
        folder: a demo folder, a folder of them, or a list of those (a split by
            participant).
        base: the model whose switches are kept (its fitted values are replaced).
        role_prior: also learn where each role's fixations fall.

    Raises:
        GlideError: no labelled demonstrations, or nothing to fit from.
    """
    folders = folder if isinstance(folder, list) else [Path(folder)]
    programs = []
    looks: list[tuple[np.ndarray, int, str]] = []  # labelled looks at levelled known places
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
        programs.append(
            LabelledProgram(
                program.t_s,
                program.table_xy_m,
                labels,
                table.d_max_m,
                np.asarray(truth.targets_m),
                roles,
                table.bounds_m,
                program.start_s,
            )
        )
        if base.instances.level_drift_m is not None:
            looks += _place_looks(d, truth, program.t_s, program.table_xy_m, labels)
    try:
        report = fit_params(programs, base, role_prior=role_prior)
        if base.instances.level_drift_m is not None:
            from grounding.priors.known_places import fit_level_drift

            drift = fit_level_drift(
                np.asarray([o for o, _, _ in looks]).reshape(-1, 2),
                np.asarray([k for _, k, _ in looks], dtype=int),
                np.asarray([n for _, _, n in looks]),
            )
            report = replace(
                report, params=with_values(report.params, {"instances.level_drift_m": drift})
            )
        return report
    except GlideError as err:
        raise GlideError(f"{folders[0]}: {err}") from err


def _place_looks(
    d: Path, truth: DemoTruth, t_s: np.ndarray, xy_m: np.ndarray, labels: np.ndarray
) -> list[tuple[np.ndarray, int, str]]:
    """Labelled looks at the demo's known places that have a level.

    Returns:
        ``(look minus place, level, demo folder)`` per look; a look is the median of
        its step's labelled fixations (m).
    """
    from grounding.priors.known_places import places_path, read_places

    path = places_path(d / truth.problem)
    if path is None:
        return []
    places = read_places(path)
    out = []
    for j, item in enumerate(truth.items):
        place = places.get(item)
        inside = labels == j
        if place is None or place.level is None or not inside.any():
            continue
        look = np.median(xy_m[inside], axis=0)
        out.append((look - np.asarray(place.xy_m), place.level, str(d)))
    return out
