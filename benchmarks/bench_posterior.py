"""Plan posterior benchmark: the current pass against the one before issue 14, same run.

Run: ``python benchmarks/bench_posterior.py`` (``--demos N`` per task, default 3;
``--old-sort10``: also time the former pass refusing sort-10, about a minute).

For simulated demonstrations (``glide simulate``'s demonstrator, seeded) of sort-6,
sort-8, sort-9 and tower-free-6, the plan posteriors that ``ground_exact`` asks for
(each plan length, then the MAP plan's class) are recomputed by both passes, exact
and with ``beam=10``: CPU time (median over the demos), microseconds per merged
state, the ratio, and whether the results are identical (the same top plans with the
same scores, ``log_z`` within 1e-9, the same plan and state counts). Then the
time sort-10's exact pass takes to refuse (it needs more than 300,000 states).
The former pass is kept verbatim in ``benchmarks/plan_posterior_before.py``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from common import table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import plan_posterior_before as before  # noqa: E402

import grounding.exact as exact  # noqa: E402
from glide_plan.task import load_task  # noqa: E402
from grounding import plan_posterior as now  # noqa: E402
from grounding.simulate import SimConfig, simulate  # noqa: E402
from perception.fixations import FixationProgram  # noqa: E402
from perception.table import CircleTable  # noqa: E402

TABLE = CircleTable(0.6)


def graph_of(name: str) -> Any:
    folder = "sort" if name.startswith("sort") else "tower"
    return load_task(None, ROOT / "domains" / folder / "problems" / f"{name}.pddl").graph


def program_of(graph: Any, seed: int) -> FixationProgram:
    rng = np.random.default_rng(seed)
    demo = simulate(graph.sample(rng), SimConfig(), rng)
    ok = np.isfinite(demo.table_xy_m).all(axis=1) & TABLE.contains(demo.table_xy_m)
    return FixationProgram(demo.t_s[ok], demo.table_xy_m[ok], TABLE, "sim", len(ok), 0, 0)


def posterior_calls(graph: Any, program: FixationProgram) -> list[tuple[tuple, dict]]:
    """The plan_posterior calls ground_exact makes on this demo (arguments recorded)."""
    calls: list[tuple[tuple, dict]] = []
    real = exact.plan_posterior

    def record(*args: Any, **kwargs: Any) -> Any:
        calls.append((args, kwargs))
        return real(*args, **kwargs)

    exact.plan_posterior = record
    try:
        exact.ground_exact(program, graph)
    finally:
        exact.plan_posterior = real
    return calls


def cpu(func: Any) -> tuple[Any, float]:
    start = time.process_time()
    out = func()
    return out, time.process_time() - start


def same(a: Any, b: Any) -> bool:
    return (
        a.num_plans == b.num_plans
        and a.num_states == b.num_states
        and a.pruned == b.pruned
        and abs(a.log_z - b.log_z) <= 1e-9
        and [(p.steps, p.score) for p in a.top] == [(p.steps, p.score) for p in b.top]
    )


def part1(tasks: list[str], n_demos: int) -> None:
    rows = []
    for name in tasks:
        graph = graph_of(name)
        for beam in (None, 10):
            t_old, t_new, states, identical = [], [], [], True
            for seed in range(n_demos):
                for args, kwargs in posterior_calls(graph, program_of(graph, seed)):
                    if kwargs.get("same_groups_as") is None:
                        kwargs = {**kwargs, "beam": beam}
                    elif beam is not None:
                        continue
                    a, ta = cpu(lambda a=args, k=kwargs: before.plan_posterior(*a, **k))
                    b, tb = cpu(lambda a=args, k=kwargs: now.plan_posterior(*a, **k))
                    identical &= same(a, b)
                    t_old.append(ta)
                    t_new.append(tb)
                    states.append(b.num_states)
            mo, mn = statistics.median(t_old), statistics.median(t_new)
            per_state_old = sum(t_old) / max(sum(states), 1) * 1e6
            per_state_new = sum(t_new) / max(sum(states), 1) * 1e6
            rows.append(
                [
                    name,
                    "exact" if beam is None else f"beam {beam}",
                    f"{len(t_new)}",
                    f"{statistics.median(states):,.0f}",
                    f"{mo:.3f}",
                    f"{mn:.3f}",
                    f"{per_state_old:.1f}",
                    f"{per_state_new:.1f}",
                    f"{per_state_old / per_state_new:.2f}x",
                    "yes" if identical else "NO",
                ]
            )
            print(" ".join(rows[-1]), file=sys.stderr, flush=True)
    print(f"\n1. Plan posterior, former pass vs current ({n_demos} demos per task)")
    header = ["task", "pass", "calls", "states (median)", "before s", "now s"]
    header += ["before us/state", "now us/state", "speed-up", "identical"]
    print(table(rows, header))


def part2(old_too: bool) -> None:
    graph = graph_of("sort-10")
    program = program_of(graph, 0)
    rows = []
    passes = [("now", now.plan_posterior)] + (
        [("before", before.plan_posterior)] if old_too else []
    )
    for label, func in passes:
        real = exact.plan_posterior
        exact.plan_posterior = func  # type: ignore[assignment]
        start = time.process_time()
        try:
            exact.ground_exact(program, graph)
            outcome = "grounded (unexpected)"
        except Exception as err:
            outcome = str(err).split(":")[1][:60].strip()
        finally:
            exact.plan_posterior = real
        rows.append([label, f"{time.process_time() - start:.2f}", outcome])
    print("\n2. sort-10 exact: CPU seconds until it refuses (target: within 1 s)")
    print(table(rows, ["pass", "CPU s", "message"]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--demos", type=int, default=3)
    parser.add_argument("--old-sort10", action="store_true", help="time the former pass too")
    args = parser.parse_args()
    part1(["sort-6", "sort-8", "sort-9", "tower-free-6"], args.demos)
    part2(args.old_sort10)


if __name__ == "__main__":
    main()
