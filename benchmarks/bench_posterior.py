"""Plan posterior benchmark: this checkout against a git revision (``--baseline``), same run.

Run: ``python benchmarks/bench_posterior.py`` (``--baseline REV``, default 329d7ba, see
below; ``--demos N`` per task, default 3; ``--repeat R`` timings per call, default 5;
``--tasks a,b``: a subset for parts 1 and 2; ``--parts 1,2,3``; ``--model robust|paper``;
``--baseline-sort10``: also time the baseline refusing sort-10, about a minute with the
default baseline).

Each side runs in its own worker process with ``PYTHONPATH`` set to its tree: *before*,
the packages and domains of ``--baseline`` (``git archive REV glide_plan grounding
perception domains`` into a temporary folder); *after*, this checkout. Both workers stay
up for the whole run and are given the same job in turn, task by task, so the ratio is
measured in one run under one machine load. A worker uses only ``load_task`` (or the
older ``load_plan_set``), the simulator, ``ground_exact`` and ``plan_posterior``, found
in the flat layout (``grounding/exact.py``, ``grounding/plan_posterior.py``, ...) or the
subpackage one (``grounding/methods/exact.py``, ``grounding/posterior/plan_posterior.py``,
...). The demonstrations are simulated by this checkout (``glide simulate``'s
demonstrator, seeded) and handed to both sides as fixation arrays, so both ground the
same fixations. ``--model robust`` (default) grounds with each tree's default model
(``ground_exact(program, graph)``); ``--model paper`` with ``ModelParams()`` on both
sides, for a baseline whose robust model differs. Times are CPU seconds of the worker.

The default baseline, 329d7ba, holds the plan posterior that merges partial plans
state by state in Python dictionaries (before the interned signatures and the layered
numpy pass over a state lattice); its robust model has no jump term and counts glances
differently, so with ``--model robust`` its evidence, and therefore its results,
differ from this checkout's.

1. The plan posteriors that ``ground_exact`` asks for on each demo (each plan length,
   then the MAP plan's class) are recomputed by each side's own ``plan_posterior``,
   exact and with ``beam=10``, each call timed ``--repeat`` times (median per call)
   and each starting cold (no lattice handed in, as a lone call does). Printed:
   merged states, CPU seconds per demo, microseconds per merged state of each side
   and their ratio, the share of the after side's pass spent laying out the merged
   states from the plan graph (``lattice``, when the tree has one), and whether the
   results agree: plan and state counts, ``log_z`` within 1e-12, bit-identical top
   scores, and in how many calls the top plans are the same plans (the rest differ
   only among plans of equal score, which each pass may rank differently).
2. Whole demos of small and large tasks: the plan posterior work of one
   ``ground_exact`` (every call) and the whole ``ground_exact`` (segmentation too) on
   a task's first demo (no lattice kept) and on a later one (this checkout keeps the
   lattice); target: sort-9 <= 0.4 s CPU. Identical: log evidence within 1e-12
   (relative to max(1, |log evidence|)) and the same MAP plan.
3. sort-10, sort-11, sort-12 without ``--beam``: CPU seconds until ``glide ground``
   refuses, whole process (a subprocess, its CPU time from the OS, median of the
   repeats; target <= 1 s), and the in-process ``ground_exact`` time of this checkout;
   the peer is the baseline on sort-10 (``--baseline-sort10``); the floors are ``glide
   --help`` and ``glide plans sort-N --count`` (start-up and building the plan graph,
   which any refusal from the plan graph comes after).
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from types import ModuleType
from typing import IO, Any

from common import extract_tree, table

ROOT = Path(__file__).resolve().parent.parent

#: The plan posterior that merges partial plans state by state in Python dictionaries.
BASELINE = "329d7ba"
#: The folders of a revision a worker needs.
PACKAGES = ("glide_plan", "grounding", "perception", "domains")
TABLE_RADIUS_M = 0.6

TASKS = [
    "tower-5",
    "tower-free-5",
    "tower-free-6",
    "tower-free-7",
    "tower-free-8",
    "tower-free-9",
    "sort-6",
    "sort-7",
    "sort-8",
    "sort-9",
    "duplo:car",
    "duplo:tb",
    "duplo:tc",
    "duplo:tsb",
    "duplo:house",
    "duplo:sc",
]
WHOLE_TASKS = ["duplo:tb", "sort-6", "duplo:car", "tower-free-7", "sort-8", "sort-9"]


def task_files(name: str) -> tuple[str, str]:
    """The domain and problem files of a task, relative to a tree's root."""
    if ":" in name:
        folder, name = name.split(":")
    else:
        folder = "sort" if name.startswith("sort") else "tower"
    return f"domains/{folder}/domain.pddl", f"domains/{folder}/problems/{name}.pddl"


# --- the worker: runs with PYTHONPATH set to one tree, imports only from it ---------------

#: Where each public function lives, newest layout first.
LOCATIONS: dict[str, tuple[str, ...]] = {
    "load_task": ("glide_plan.task.loading", "glide_plan.task"),
    "load_plan_set": ("glide_plan.planner",),
    "SimConfig": ("grounding.demos.simulator", "grounding.simulate", "grounding.simulator"),
    "simulate": ("grounding.demos.simulator", "grounding.simulate", "grounding.simulator"),
    "ground_exact": ("grounding.methods.exact", "grounding.methods", "grounding.exact"),
    "plan_posterior": ("grounding.posterior.plan_posterior", "grounding.plan_posterior"),
    "FixationProgram": ("perception.fixations.program", "perception.fixations"),
    "CircleTable": ("perception.geometry.table", "perception.table"),
    "ModelParams": ("grounding.model.params", "grounding.params"),
    # optional: only trees that lay out a state lattice have them
    "forget_lattices": ("grounding.posterior.state_lattice", "grounding.state_lattice"),
    "StateLattice": ("grounding.posterior.state_lattice", "grounding.state_lattice"),
    "DEFAULT_MAX_STATES": ("grounding.posterior.plan_posterior", "grounding.plan_posterior"),
}


def _find(name: str) -> Any:
    """The object ``name`` from the first module of :data:`LOCATIONS` that has it, or None."""
    for module_name in LOCATIONS[name]:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as err:
            missing = err.name or ""
            if module_name == missing or module_name.startswith(missing + "."):
                continue  # this layout has no such module
            raise
        if hasattr(module, name):
            return getattr(module, name)
    return None


class Tree:
    """The public functions of the tree on ``sys.path``."""

    def __init__(self) -> None:
        self.load_task = _find("load_task")
        self.load_plan_set = _find("load_plan_set")
        self.sim_config = _find("SimConfig")
        self.simulate = _find("simulate")
        self.ground_exact = _find("ground_exact")
        self.plan_posterior = _find("plan_posterior")
        self.program_type = _find("FixationProgram")
        self.table = _find("CircleTable")(TABLE_RADIUS_M)
        self.model_params = _find("ModelParams")
        self.forget_lattices = _find("forget_lattices")
        self.state_lattice = _find("StateLattice")
        self.max_states = _find("DEFAULT_MAX_STATES")
        needed = {
            "load_task or load_plan_set": self.load_task or self.load_plan_set,
            "SimConfig": self.sim_config,
            "simulate": self.simulate,
            "ground_exact": self.ground_exact,
            "plan_posterior": self.plan_posterior,
            "FixationProgram": self.program_type,
        }
        lost = [name for name, found in needed.items() if found is None]
        if lost:
            raise SystemExit(f"this tree has no {', '.join(lost)} in any known module")
        self.graphs: dict[str, Any] = {}

    def graph(self, root: Path, name: str) -> Any:
        """The plan graph of task ``name`` from the tree's own domain files (kept)."""
        if name not in self.graphs:
            domain, problem = (root / part for part in task_files(name))
            if self.load_task is not None:
                self.graphs[name] = self.load_task(domain, problem).graph
            else:
                self.graphs[name] = self.load_plan_set(domain, problem).graph
        return self.graphs[name]

    def demo(self, graph: Any, seed: int) -> dict[str, Any]:
        """A simulated demonstration, its on-table fixations as plain lists."""
        import numpy as np

        rng = np.random.default_rng(seed)
        demo = self.simulate(graph.sample(rng), self.sim_config(), rng)
        ok = np.isfinite(demo.table_xy_m).all(axis=1) & self.table.contains(demo.table_xy_m)
        return {
            "seed": seed,
            "n_rows": len(ok),
            "t_s": demo.t_s[ok].tolist(),
            "table_xy_m": demo.table_xy_m[ok].tolist(),
        }

    def program(self, demo: dict[str, Any]) -> Any:
        """The fixation program of a demonstration from :meth:`demo`."""
        import numpy as np

        t_s = np.asarray(demo["t_s"], dtype=float)
        xy = np.asarray(demo["table_xy_m"], dtype=float).reshape(-1, 2)
        return self.program_type(t_s, xy, self.table, "sim", demo["n_rows"], 0, 0)

    def ground(self, program: Any, graph: Any, model: str) -> Any:
        """``ground_exact`` with the tree's default model, or ``ModelParams()``."""
        if model == "paper":
            return self.ground_exact(program, graph, self.model_params())
        return self.ground_exact(program, graph)

    def cold(self, program: Any, graph: Any, model: str) -> Any:
        """:meth:`ground` with no lattice kept from an earlier demo."""
        if self.forget_lattices is not None:
            self.forget_lattices()
        return self.ground(program, graph, model)

    def calls(self, program: Any, graph: Any, model: str) -> list[tuple[tuple, dict]]:
        """The ``plan_posterior`` calls ``ground_exact`` makes on this demo, arguments kept.

        The lattice and progress callback it hands in are left out: a replay starts cold.
        """
        real = self.plan_posterior
        calls: list[tuple[tuple, dict]] = []

        def record(*args: Any, **kwargs: Any) -> Any:
            kept = {k: v for k, v in kwargs.items() if k not in ("lattice", "progress")}
            calls.append((args, kept))
            return real(*args, **kwargs)

        holders = [m for m in list(sys.modules.values()) if _holds(m, "plan_posterior", real)]
        for module in holders:
            module.plan_posterior = record  # type: ignore[attr-defined]
        try:
            self.cold(program, graph, model)
        finally:
            for module in holders:
                module.plan_posterior = real  # type: ignore[attr-defined]
        return calls

    def lattice_s(self, graph: Any, length: int, repeat: int) -> float | None:
        """CPU s to lay out and count the merged states of ``length``-step plans, if any."""
        if self.state_lattice is None or self.max_states is None or graph.count() == 1:
            return None
        _, used = cpu(
            lambda: self.state_lattice(graph, length).count_states(self.max_states), repeat
        )
        return used


def _editable(hook: object) -> bool:
    module = getattr(hook, "__module__", None) or type(hook).__module__
    return str(module).startswith("__editable__")


def _holds(module: ModuleType | None, name: str, value: object) -> bool:
    try:
        return module is not None and vars(module).get(name) is value
    except TypeError:
        return False


def cpu(func: Callable[[], Any], repeat: int = 1) -> tuple[Any, float]:
    """The last result and the median CPU seconds of ``repeat`` runs of ``func``."""
    times = []
    out = None
    for _ in range(repeat):
        start = time.process_time()
        out = func()
        times.append(time.process_time() - start)
    return out, statistics.median(times)


def _steps(plan: Any) -> list[str]:
    return [getattr(step, "pddl", None) or repr(step) for step in plan]


def _posterior(result: Any) -> dict[str, Any]:
    return {
        "num_plans": result.num_plans,
        "num_states": result.num_states,
        "pruned": bool(getattr(result, "pruned", False)),
        "log_z": result.log_z,
        "scores": [p.score for p in result.top],
        "plans": [_steps(p.steps) for p in result.top],
    }


def job_calls(tree: Tree, root: Path, job: dict[str, Any]) -> dict[str, Any]:
    """Part 1: every plan posterior call of each demo, exact and with a beam, timed."""
    graph = tree.graph(root, job["task"])
    demos = job["demos"] or [tree.demo(graph, seed) for seed in range(job["n_demos"])]
    repeat = job["repeat"]
    out: dict[str, Any] = {"plans": graph.count(), "demos": demos, "passes": {}, "lattice_s": []}
    recorded = [tree.calls(tree.program(d), graph, job["model"]) for d in demos]
    for beam in (None, 10):
        per_demo = []
        for calls in recorded:
            results = []
            for args, kwargs in calls:
                if kwargs.get("same_groups_as") is None:
                    kwargs = {**kwargs, "beam": beam}
                elif beam is not None:
                    continue
                result, used = cpu(partial(tree.plan_posterior, *args, **kwargs), repeat)
                results.append({"cpu_s": used, **_posterior(result)})
                if beam is None and kwargs.get("same_groups_as") is None:
                    lattice = tree.lattice_s(graph, args[1], repeat)
                    if lattice is not None:
                        out["lattice_s"].append(lattice)
            per_demo.append(results)
        out["passes"]["exact" if beam is None else f"beam {beam}"] = per_demo
    return out


def job_whole(tree: Tree, root: Path, job: dict[str, Any]) -> dict[str, Any]:
    """Part 2: the plan posterior work of ``ground_exact`` and all of it, per demo."""
    graph = tree.graph(root, job["task"])
    demos = job["demos"] or [tree.demo(graph, seed) for seed in range(job["n_demos"])]
    repeat, model = job["repeat"], job["model"]
    rows = []
    for demo in demos:
        program = tree.program(demo)
        calls = tree.calls(program, graph, model)

        def passes(c: list[tuple[tuple, dict]] = calls) -> None:
            for args, kwargs in c:
                tree.plan_posterior(*args, **kwargs)

        _, posterior_s = cpu(passes, repeat)
        grounding, cold_s = cpu(partial(tree.cold, program, graph, model), repeat)
        tree.ground(program, graph, model)  # a later demo of the task: the lattice is kept
        _, warm_s = cpu(partial(tree.ground, program, graph, model), repeat)
        rows.append(
            {
                "posterior_s": posterior_s,
                "cold_s": cold_s,
                "warm_s": warm_s,
                "log_evidence": grounding.log_evidence,
                "map_log_prob": grounding.top[0].log_prob,
                "map_class_probability": grounding.details.get("map_class_probability"),
                "map_class_size": grounding.details.get("map_class_size"),
                "map_plan": _steps(grounding.plan),
            }
        )
    return {"plans": graph.count(), "demos": demos, "rows": rows}


def job_refuse(tree: Tree, root: Path, job: dict[str, Any]) -> dict[str, Any]:
    """Part 3: CPU s until ``ground_exact`` refuses a demo without a beam, and its message."""
    graph = tree.graph(root, job["task"])
    demos = job["demos"] or [tree.demo(graph, 0)]
    program = tree.program(demos[0])

    def refuse() -> str:
        try:
            tree.cold(program, graph, job["model"])
        except Exception as err:  # the tree's GroundingError, whichever module holds it
            if type(err).__name__ != "GroundingError":
                raise
            return str(getattr(err, "message", err))
        return "grounded (unexpected)"

    message, used = cpu(refuse, job["repeat"])
    return {"demos": demos, "cpu_s": used, "message": message}


JOBS = {"calls": job_calls, "whole": job_whole, "refuse": job_refuse}


def worker() -> None:
    """Answer job lines on stdin with result lines on stdout, in the tree on PYTHONPATH."""
    root = Path(os.environ["PYTHONPATH"].split(os.pathsep)[0])
    # an editable install of the package would answer for modules the tree lacks
    sys.meta_path[:] = [f for f in sys.meta_path if not _editable(f)]
    sys.path_hooks[:] = [h for h in sys.path_hooks if not _editable(h)]
    sys.path_importer_cache.clear()
    tree = Tree()
    ready = {"ground_exact": sys.modules[tree.ground_exact.__module__].__file__}
    ready["plan_posterior"] = sys.modules[tree.plan_posterior.__module__].__file__
    print(json.dumps({"ready": ready}), flush=True)
    for line in sys.stdin:
        job = json.loads(line)
        print(json.dumps(JOBS[job["op"]](tree, root, job)), flush=True)


# --- the driver ---------------------------------------------------------------------------


class Side:
    """A worker process serving one tree, one job at a time."""

    def __init__(self, label: str, root: Path) -> None:
        self.label, self.root = label, root
        env = {**os.environ, "PYTHONPATH": str(root)}
        self.proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "--worker"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
        )
        ready = self._read()["ready"]
        for name, path in ready.items():
            if not str(path).startswith(str(root)):
                raise SystemExit(f"the {label} worker imported {name} from {path}, not {root}")

    def _read(self) -> dict[str, Any]:
        stdout: IO[str] | None = self.proc.stdout
        line = stdout.readline() if stdout is not None else ""
        if not line:
            raise SystemExit(f"the {self.label} worker ({self.root}) stopped; its error is above")
        answer: dict[str, Any] = json.loads(line)
        return answer

    def ask(self, op: str, task: str, demos: list[dict] | None, **job: Any) -> dict[str, Any]:
        """Run job ``op`` on ``task`` (on ``demos``, or demos it simulates) and wait."""
        stdin: IO[str] | None = self.proc.stdin
        assert stdin is not None
        stdin.write(json.dumps({"op": op, "task": task, "demos": demos, **job}) + "\n")
        stdin.flush()
        return self._read()

    def has(self, task: str) -> bool:
        """Whether the tree holds the task's problem file."""
        return (self.root / task_files(task)[1]).is_file()

    def close(self) -> None:
        """Stop the worker (end of its input) and wait for it."""
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        self.proc.wait()


def both(before: Side, after: Side, op: str, task: str, **job: Any) -> tuple[dict, dict]:
    """The same job on both sides: this checkout first (it simulates the demos)."""
    new = after.ask(op, task, None, **job)
    if not before.has(task):
        raise SystemExit(f"revision {before.label} has no {task_files(task)[1]}")
    return before.ask(op, task, new["demos"], **job), new


def close(a: float, b: float) -> bool:
    """``a`` and ``b`` within 1e-12 relative to max(1, |a|) (equal infinities too)."""
    return a == b or abs(a - b) <= 1e-12 * max(1.0, abs(a))


def agree(a: dict[str, Any], b: dict[str, Any]) -> tuple[bool, bool, float]:
    """(counts, log_z to 1e-12 and scores agree; the same top plans; |delta log_z|)."""
    dz = abs(a["log_z"] - b["log_z"]) if a["num_plans"] and b["num_plans"] else 0.0
    same = all(a[k] == b[k] for k in ("num_plans", "num_states", "pruned", "scores")) and close(
        a["log_z"], b["log_z"]
    )
    return same, a["plans"] == b["plans"], dz


def part1(
    before: Side, after: Side, tasks: list[str], n_demos: int, repeat: int, model: str
) -> None:
    rows = []
    for name in tasks:
        old, new = both(before, after, "calls", name, n_demos=n_demos, repeat=repeat, model=model)
        for label, new_demos in new["passes"].items():
            old_demos = old["passes"][label]
            n_calls, n_plans, dz_max = 0, 0, 0.0
            identical = len(old_demos) == len(new_demos)
            for old_calls, new_calls in zip(old_demos, new_demos, strict=False):
                identical &= len(old_calls) == len(new_calls)
                for a, b in zip(old_calls, new_calls, strict=False):
                    ok, plans, dz = agree(a, b)
                    identical &= ok
                    n_calls += 1
                    n_plans += plans
                    dz_max = max(dz_max, dz)
            t_old = [sum(c["cpu_s"] for c in calls) for calls in old_demos]
            t_new = [sum(c["cpu_s"] for c in calls) for calls in new_demos]
            states_old = max(sum(c["num_states"] for d in old_demos for c in d), 1)
            states_new = max(sum(c["num_states"] for d in new_demos for c in d), 1)
            us_old = sum(t_old) / states_old * 1e6
            us_new = sum(t_new) / states_new * 1e6
            lattice = new["lattice_s"] if label == "exact" else []
            share = f"{sum(lattice) / max(sum(t_new), 1e-12):.0%}" if lattice else "-"
            rows.append(
                [
                    name,
                    label,
                    f"{new['plans']:,}",
                    f"{states_new / n_demos:,.0f}",
                    f"{statistics.median(t_old):.4f}",
                    f"{statistics.median(t_new):.4f}",
                    f"{us_old:.2f}",
                    f"{us_new:.2f}",
                    f"{us_old / us_new:.2f}x" if us_new > 0 else "-",
                    share,
                    "yes" if identical else f"NO (max |dlog_z| {dz_max:.1e})",
                    f"{n_plans}/{n_calls}",
                ]
            )
            print(" ".join(rows[-1]), file=sys.stderr, flush=True)
    print(f"\n1. Plan posterior per merged state, before: {before.label}, after: this checkout")
    print(f"   ({n_demos} demos per task, the calls ground_exact makes, each timed {repeat}x,")
    print(f"   CPU median; {model} model)")
    header = ["task", "pass", "plans", "states/demo", "before s/demo", "after s/demo"]
    header += ["before us/state", "after us/state", "speed-up", "lattice share"]
    header += ["identical", "same plans"]
    print(table(rows, header))
    print(
        "   identical: calls, plan and state counts, log_z (1e-12) and top scores; same "
        "plans: calls whose top plans are also the same (the others differ only among "
        "equal scores)."
    )


def part2(
    before: Side, after: Side, tasks: list[str], n_demos: int, repeat: int, model: str
) -> None:
    rows = []
    for name in tasks:
        old, new = both(before, after, "whole", name, n_demos=n_demos, repeat=repeat, model=model)
        worst, alike, same_plan = 0.0, True, True
        for a, b in zip(old["rows"], new["rows"], strict=True):
            worst = max(worst, *(abs(a[k] - b[k]) for k in ("log_evidence", "map_log_prob")))
            p, q = a["map_class_probability"], b["map_class_probability"]
            if p is not None and q is not None:
                worst = max(worst, abs(p - q))
            alike &= all(close(a[k], b[k]) for k in ("log_evidence", "map_log_prob"))
            alike &= a["map_class_size"] == b["map_class_size"]
            same_plan &= a["map_plan"] == b["map_plan"]

        def med(side: dict[str, Any], key: str) -> float:
            return statistics.median(r[key] for r in side["rows"])

        rows.append(
            [
                name,
                f"{med(old, 'posterior_s'):.4f}",
                f"{med(new, 'posterior_s'):.4f}",
                f"{med(old, 'posterior_s') / med(new, 'posterior_s'):.2f}x",
                f"{med(old, 'cold_s'):.4f}",
                f"{med(new, 'cold_s'):.4f}",
                f"{med(old, 'cold_s') / med(new, 'cold_s'):.2f}x",
                f"{med(new, 'warm_s'):.4f}",
                f"{med(old, 'cold_s') / med(new, 'warm_s'):.2f}x",
                f"{worst:.1e}",
                "yes" if alike else "NO",
                "yes" if same_plan else "NO",
            ]
        )
        print(" ".join(rows[-1]), file=sys.stderr, flush=True)
    print(f"\n2. Whole demos, CPU s per demo (median over {n_demos} demos of the median of")
    print(f"   {repeat}; before: {before.label}, after: this checkout; {model} model;")
    print("   target: sort-9 <= 0.4 s)")
    header = ["task", "posterior before", "posterior after", "ratio"]
    header += ["ground_exact before", "ground_exact after", "ratio"]
    header += ["after, later demo", "ratio", "max diff", "identical", "same MAP plan"]
    print(table(rows, header))
    print(
        "   max diff: largest |difference| of log evidence, MAP plan probability and MAP class "
        "probability; identical: log evidence and MAP plan probability (1e-12) and MAP class "
        "size; a different MAP plan with identical figures is another of equally scored plans.\n"
        "   ground_exact: a first demo of the task (lattice laid out and counted); later "
        "demo: the same task again (lattice kept)."
    )


def child_cpu(cmd: list[str]) -> tuple[float, str]:
    """Whole-process CPU seconds (user + system) of a command, and its stderr."""
    start = os.times()
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env)
    end = os.times()
    used = (end.children_user - start.children_user) + (end.children_system - start.children_system)
    return used, proc.stderr.strip()


def gist(message: str) -> str:
    """The merged-state count a refusal names, else the message."""
    return message.split("states (")[-1].split(";")[0] if "--beam" in message else message


def part3(before: Side | None, after: Side, repeat: int, model: str) -> None:
    glide = str(Path(sys.executable).parent / "glide")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        help_times = [child_cpu([glide, "--help"])[0] for _ in range(repeat)]
        rows.append(["glide --help (floor)", f"{statistics.median(help_times):.2f}", "-", "-"])
        demos_10: list[dict] | None = None
        for n in (10, 11, 12):
            problem = str(ROOT / task_files(f"sort-{n}")[1])
            demo = Path(tmp) / f"sort-{n}"
            subprocess.run(
                [glide, "simulate", "-p", problem, "--out", str(demo)],
                check=True,
                capture_output=True,
                env={**os.environ, "PYTHONPATH": str(ROOT)},
            )
            cmd = [glide, "ground", "-p", problem, "--table-radius", str(TABLE_RADIUS_M)]
            cmd += ["--out", str(Path(tmp) / "out.json"), str(demo / "fixations.csv")]
            times, message = [], ""
            for _ in range(repeat):
                used, message = child_cpu(cmd)
                times.append(used)
            inproc = after.ask("refuse", f"sort-{n}", None, repeat=repeat, model=model)
            if n == 10:
                demos_10 = inproc["demos"]
            cells = [f"{statistics.median(times):.2f}", f"{inproc['cpu_s']:.2f}", gist(message)]
            rows.append([f"sort-{n}", *cells])
            count = [glide, "plans", "-p", problem, "--count"]
            floor = statistics.median(child_cpu(count)[0] for _ in range(repeat))
            rows.append([f"  glide plans sort-{n} --count (floor)", f"{floor:.2f}", "-", "-"])
        if before is not None:
            old = before.ask("refuse", "sort-10", demos_10, repeat=1, model=model)
            rows.append(
                [
                    f"sort-10, {before.label} (peer)",
                    "-",
                    f"{old['cpu_s']:.2f}",
                    gist(old["message"]),
                ]
            )
    print(f"\n3. Refusing without --beam: CPU s (median of {repeat}; target: <= 1 s whole process)")
    print(table(rows, ["task", "glide ground, whole process", "ground_exact", "message says"]))


def main() -> None:
    if "--worker" in sys.argv:
        worker()
        return
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--baseline", default=BASELINE, help="git revision of the before side")
    parser.add_argument(
        "--repo", type=Path, default=ROOT, help="git repository holding --baseline (default: here)"
    )
    parser.add_argument("--demos", type=int, default=3, help="demos per task")
    parser.add_argument("--repeat", type=int, default=5, help="timings per call (median)")
    parser.add_argument(
        "--tasks", default=None, help="comma list of tasks for parts 1 and 2 (default: all)"
    )
    parser.add_argument("--parts", default="1,2,3", help="comma list of 1, 2, 3")
    parser.add_argument(
        "--model",
        choices=("robust", "paper"),
        default="robust",
        help="robust: each tree's default model; paper: ModelParams() on both sides",
    )
    parser.add_argument(
        "--baseline-sort10", action="store_true", help="time the baseline refusing sort-10 too"
    )
    args = parser.parse_args()
    parts = args.parts.split(",")
    chosen = args.tasks.split(",") if args.tasks else None
    with_before = "1" in parts or "2" in parts or args.baseline_sort10
    with tempfile.TemporaryDirectory() as tmp:
        before = None
        if with_before:
            tree = extract_tree(args.baseline, Path(tmp) / "baseline", args.repo, PACKAGES)
            before = Side(args.baseline, tree)
        after = Side("this checkout", ROOT)
        try:
            if "1" in parts and before is not None:
                part1(before, after, chosen or TASKS, args.demos, args.repeat, args.model)
            if "2" in parts and before is not None:
                part2(before, after, chosen or WHOLE_TASKS, args.demos, args.repeat, args.model)
            if "3" in parts:
                peer = before if args.baseline_sort10 else None
                part3(peer, after, args.repeat, args.model)
        finally:
            for side in (before, after):
                if side is not None:
                    side.close()


if __name__ == "__main__":
    main()
