"""Plan posterior benchmark: the current pass against the one before issue 14, same run.

Run: ``python benchmarks/bench_posterior.py`` (``--demos N`` per task, default 3;
``--repeat R`` timings per call, default 5; ``--old-sort10``: also time the former
pass refusing sort-10, about a minute; ``--tasks a,b``: a subset).

1. For simulated demonstrations (``glide simulate``'s demonstrator, seeded) of each
   task, the plan posteriors that ``ground_exact`` asks for (each plan length, then
   the MAP plan's class) are recomputed by both passes, exact and with ``beam=10``,
   each call timed ``--repeat`` times, former and current pass in turn (CPU time,
   median per call). Printed: merged states, CPU seconds per demo, microseconds per
   merged state of each pass and their ratio (the peer: the former pass, kept
   verbatim in ``benchmarks/plan_posterior_before.py``), the share of the current
   pass spent laying out the merged states from the plan graph (``lattice``), and
   whether the results agree: plan and state counts, ``log_z`` within 1e-12,
   bit-identical top scores, and in how many calls the top plans are the same
   plans (the rest differ only among plans of equal score: the current pass
   ranks the first-listed of them first, the former one its heap's arrival order).
   The current pass builds its lattice in every call here (as a lone call does).
2. Whole demos of small and large tasks: the plan posterior work of one
   ``ground_exact`` (both calls) and the whole ``ground_exact`` (segmentation too),
   with the former and the current pass (target: sort-9 <= 0.4 s CPU).
3. sort-10, sort-11, sort-12 without ``--beam``: CPU seconds until ``glide ground``
   refuses, whole process (a subprocess, its CPU time from the OS, median of the
   repeats; target <= 1 s), and in-process ``ground_exact`` time; the peer is the
   former pass on sort-10 (``--old-sort10``); the floors are ``glide --help`` and
   ``glide plans sort-N --count`` (start-up and building the plan graph, which any
   refusal from the plan graph comes after).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from common import table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import plan_posterior_before as before  # noqa: E402

import grounding.methods.exact as exact  # noqa: E402
import grounding.methods.exact_pass as exact_pass  # noqa: E402
from glide_plan.task.loading import load_task  # noqa: E402
from grounding.demos.scoring import partition  # noqa: E402
from grounding.demos.simulator import SimConfig, simulate  # noqa: E402
from grounding.posterior import plan_posterior as now  # noqa: E402
from grounding.posterior.state_lattice import StateLattice, forget_lattices  # noqa: E402
from perception.fixations.program import FixationProgram  # noqa: E402
from perception.geometry.table import CircleTable  # noqa: E402

TABLE = CircleTable(0.6)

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


def problem_of(name: str) -> Path:
    if ":" in name:
        folder, name = name.split(":")
    else:
        folder = "sort" if name.startswith("sort") else "tower"
    return ROOT / "domains" / folder / "problems" / f"{name}.pddl"


def graph_of(name: str) -> Any:
    return load_task(None, problem_of(name)).graph


def program_of(graph: Any, seed: int) -> FixationProgram:
    rng = np.random.default_rng(seed)
    demo = simulate(graph.sample(rng), SimConfig(), rng)
    ok = np.isfinite(demo.table_xy_m).all(axis=1) & TABLE.contains(demo.table_xy_m)
    return FixationProgram(demo.t_s[ok], demo.table_xy_m[ok], TABLE, "sim", len(ok), 0, 0)


def posterior_calls(graph: Any, program: FixationProgram) -> list[tuple[tuple, dict]]:
    """The plan_posterior calls ground_exact makes on this demo (arguments recorded).

    The lattice ground_exact hands in is left out: each pass here starts cold.
    """
    calls: list[tuple[tuple, dict]] = []
    real = exact_pass.plan_posterior

    def record(*args: Any, **kwargs: Any) -> Any:
        kept = {k: v for k, v in kwargs.items() if k not in ("lattice", "progress")}
        calls.append((args, kept))
        return real(*args, **kwargs)

    exact_pass.plan_posterior = record
    try:
        exact.ground_exact(program, graph)
    finally:
        exact_pass.plan_posterior = real
    return calls


def cpu(func: Any, repeat: int = 1) -> tuple[Any, float]:
    """The result and the median CPU seconds of ``repeat`` runs."""
    times = []
    for _ in range(repeat):
        start = time.process_time()
        out = func()
        times.append(time.process_time() - start)
    return out, statistics.median(times)


def agree(a: Any, b: Any) -> tuple[bool, bool, float]:
    """(counts, log_z to 1e-12 and scores agree; the same top plans; |delta log_z|)."""
    dz = abs(a.log_z - b.log_z) if a.num_plans else 0.0
    same = (
        a.num_plans == b.num_plans
        and a.num_states == b.num_states
        and a.pruned == b.pruned
        and dz <= 1e-12 * max(1.0, abs(a.log_z))
        and [p.score for p in a.top] == [p.score for p in b.top]
    )
    return same, [p.steps for p in a.top] == [p.steps for p in b.top], dz


def part1(tasks: list[str], n_demos: int, repeat: int) -> None:
    rows = []
    for name in tasks:
        graph = graph_of(name)
        programs = [program_of(graph, seed) for seed in range(n_demos)]
        demo_calls = [posterior_calls(graph, p) for p in programs]
        for beam in (None, 10):
            t_old, t_new, t_lat, states = [], [], [], []
            n_calls, n_plans, dz_max = 0, 0, 0.0
            identical = True
            for calls in demo_calls:
                per_demo_old, per_demo_new = 0.0, 0.0
                for args, kwargs in calls:
                    if kwargs.get("same_groups_as") is None:
                        kwargs = {**kwargs, "beam": beam}
                    elif beam is not None:
                        continue
                    a, ta = cpu(lambda a=args, k=kwargs: before.plan_posterior(*a, **k), repeat)
                    b, tb = cpu(lambda a=args, k=kwargs: now.plan_posterior(*a, **k), repeat)
                    ok, plans, dz = agree(a, b)
                    identical &= ok
                    n_calls += 1
                    n_plans += plans
                    dz_max = max(dz_max, dz)
                    per_demo_old += ta
                    per_demo_new += tb
                    states.append(b.num_states)
                    first_call = beam is None and kwargs.get("same_groups_as") is None
                    if first_call and graph.count() > 1:  # (one plan: no lattice)
                        length = args[1]
                        _, tl = cpu(lambda g=args[0], n=length: lattice_only(g, n), repeat)
                        t_lat.append(tl)
                t_old.append(per_demo_old)
                t_new.append(per_demo_new)
            total = max(sum(states), 1)
            us_old = sum(t_old) / total * 1e6
            us_new = sum(t_new) / total * 1e6
            share = f"{sum(t_lat) / max(sum(t_new), 1e-12):.0%}" if t_lat else "-"
            rows.append(
                [
                    name,
                    "exact" if beam is None else f"beam {beam}",
                    f"{graph.count():,}",
                    f"{sum(states) / n_demos:,.0f}",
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
    print(f"\n1. Plan posterior per merged state, former pass (peer) vs current ({n_demos} demos")
    print(f"   per task, the calls ground_exact makes, each timed {repeat}x, CPU median)")
    header = ["task", "pass", "plans", "states/demo", "before s/demo", "now s/demo"]
    header += ["before us/state", "now us/state", "speed-up", "lattice share"]
    header += ["identical", "same plans"]
    print(table(rows, header))
    print(
        "   identical: counts, states, log_z (1e-12) and top scores; same plans: calls whose "
        "top plans are also the same (the others differ only among equal scores)."
    )


def former(*args: Any, lattice: Any = None, **kwargs: Any) -> Any:
    """The former pass, called as ground_exact calls the current one."""
    return before.plan_posterior(*args, **kwargs)


def lattice_only(graph: Any, length: int) -> int:
    """The structure part of the current exact pass: the lattice and its state count."""
    return StateLattice(graph, length).count_states(now.DEFAULT_MAX_STATES).states


def part2(tasks: list[str], n_demos: int, repeat: int) -> None:
    rows = []
    for name in tasks:
        graph = graph_of(name)
        cells: dict[str, list[float]] = {
            "before": [],
            "now": [],
            "before all": [],
            "now all": [],
            "now warm": [],
        }
        groundings: list[Any] = []
        worst, alike = 0.0, True
        for seed in range(n_demos):
            program = program_of(graph, seed)
            calls = posterior_calls(graph, program)
            real, real_check = exact_pass.plan_posterior, exact_pass.state_lattice
            for label, func in (("before", former), ("now", real)):

                def passes(f: Any = func, c: Any = calls) -> None:
                    for args, kwargs in c:
                        f(*args, **kwargs)

                _, t_pass = cpu(passes, repeat)
                exact_pass.plan_posterior = func
                if label == "before":
                    exact_pass.state_lattice = lambda *a, **k: None
                try:
                    out, t_whole = cpu(lambda p=program, g=graph: cold(p, g), repeat)
                    if label == "now":  # a later demo of the task: the lattice is kept
                        exact.ground_exact(program, graph)
                        _, t_warm = cpu(lambda p=program, g=graph: exact.ground_exact(p, g), repeat)
                        cells["now warm"].append(t_warm)
                finally:
                    exact_pass.plan_posterior, exact_pass.state_lattice = real, real_check
                cells[label].append(t_pass)
                cells[f"{label} all"].append(t_whole)
                groundings.append(out)
            a, b = groundings[-2:]
            worst = max(
                worst,
                abs(a.log_evidence - b.log_evidence),
                abs(a.top[0].log_prob - b.top[0].log_prob),
                abs(a.details["map_class_probability"] - b.details["map_class_probability"]),
            )
            alike &= a.details["map_class_size"] == b.details["map_class_size"]
            alike &= partition(a.plan) == partition(b.plan)
        med = {k: statistics.median(v) for k, v in cells.items()}
        rows.append(
            [
                name,
                f"{med['before']:.4f}",
                f"{med['now']:.4f}",
                f"{med['before'] / med['now']:.2f}x",
                f"{med['before all']:.4f}",
                f"{med['now all']:.4f}",
                f"{med['before all'] / med['now all']:.2f}x",
                f"{med['now warm']:.4f}",
                f"{med['before all'] / med['now warm']:.2f}x",
                f"{worst:.1e}",
                "yes" if alike else "NO",
            ]
        )
        print(" ".join(rows[-1]), file=sys.stderr, flush=True)
    print(f"\n2. Whole demos, CPU s per demo (median over {n_demos} demos of the median of")
    print(f"   {repeat}; peer: the former pass; target: sort-9 <= 0.4 s)")
    header = ["task", "posterior before", "posterior now", "ratio"]
    header += ["ground_exact before", "ground_exact now", "ratio"]
    header += ["now, later demo", "ratio", "max diff", "same class"]
    print(table(rows, header))
    print(
        "   max diff: largest |difference| of log evidence, MAP plan probability and MAP class "
        "probability; same class: MAP class size and the MAP plan's grouping of steps.\n"
        "   ground_exact now: a first demo of the task (lattice laid out and counted); later "
        "demo: the same task again (lattice kept)."
    )


def child_cpu(cmd: list[str]) -> tuple[float, str]:
    """Whole-process CPU seconds (user + system) of a command, and its stderr."""
    start = os.times()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    end = os.times()
    used = (end.children_user - start.children_user) + (end.children_system - start.children_system)
    return used, proc.stderr.strip()


def part3(repeat: int, old_too: bool) -> None:
    glide = str(Path(sys.executable).parent / "glide")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        help_times = [child_cpu([glide, "--help"])[0] for _ in range(repeat)]
        rows.append(["glide --help (floor)", f"{statistics.median(help_times):.2f}", "-", "-"])
        for n in (10, 11, 12):
            problem = problem_of(f"sort-{n}")
            demo = Path(tmp) / f"sort-{n}"
            subprocess.run(
                [glide, "simulate", "-p", str(problem), "--out", str(demo)],
                check=True,
                capture_output=True,
            )
            cmd = [glide, "ground", "-p", str(problem), "--table-radius", "0.6"]
            cmd += ["--out", str(Path(tmp) / "out.json"), str(demo / "fixations.csv")]
            times, message = [], ""
            for _ in range(repeat):
                used, message = child_cpu(cmd)
                times.append(used)
            graph = graph_of(f"sort-{n}")
            program = program_of(graph, 0)
            _, inproc = cpu(lambda g=graph, p=program: cold_refuse(g, p), repeat)
            said = message.split("states (")[-1].split(";")[0] if "--beam" in message else message
            rows.append([f"sort-{n}", f"{statistics.median(times):.2f}", f"{inproc:.2f}", said])
            count = [glide, "plans", "-p", str(problem), "--count"]
            floor = statistics.median(child_cpu(count)[0] for _ in range(repeat))
            rows.append([f"  glide plans sort-{n} --count (floor)", f"{floor:.2f}", "-", "-"])
        if old_too:
            graph = graph_of("sort-10")
            program = program_of(graph, 0)
            real, real_check = exact_pass.plan_posterior, exact_pass.state_lattice
            exact_pass.plan_posterior = former
            exact_pass.state_lattice = lambda *a, **k: None
            try:
                _, t_old = cpu(lambda: refuse(graph, program))
            finally:
                exact_pass.plan_posterior, exact_pass.state_lattice = real, real_check
            rows.append(["sort-10, former pass (peer)", "-", f"{t_old:.2f}", "after its pass"])
    print(f"\n3. Refusing without --beam: CPU s (median of {repeat}; target: <= 1 s whole process)")
    print(table(rows, ["task", "glide ground, whole process", "ground_exact", "message says"]))


def cold(program: FixationProgram, graph: Any) -> Any:
    """ground_exact on a task's first demo: no lattice kept from an earlier one."""
    forget_lattices()
    return exact.ground_exact(program, graph)


def cold_refuse(graph: Any, program: FixationProgram) -> str:
    """:func:`refuse` with no lattice kept from an earlier run."""
    forget_lattices()
    return refuse(graph, program)


def refuse(graph: Any, program: FixationProgram) -> str:
    try:
        exact.ground_exact(program, graph)
    except exact.GroundingError as err:
        return err.message
    return "grounded (unexpected)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--demos", type=int, default=3)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--tasks", default=",".join(TASKS))
    parser.add_argument("--parts", default="1,2,3")
    parser.add_argument("--old-sort10", action="store_true", help="time the former pass too")
    args = parser.parse_args()
    parts = args.parts.split(",")
    if "1" in parts:
        part1(args.tasks.split(","), args.demos, args.repeat)
    if "2" in parts:
        part2(
            ["duplo:tb", "sort-6", "duplo:car", "tower-free-7", "sort-8", "sort-9"],
            args.demos,
            args.repeat,
        )
    if "3" in parts:
        part3(args.repeat, args.old_sort10)


if __name__ == "__main__":
    main()
