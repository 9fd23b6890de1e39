"""Plan-set benchmark: GLIDE's plan graph against the top-quality planners on PyPI.

Run: ``python benchmarks/bench_planner.py`` (peers need ``pip install -e '.[bench]'``).

Part 1: plan-graph construction plus exact count for ``sort-N`` (N = 4..12) and the
free-order tower (N = 4..10), from the grounded task: median time of 5 runs and peak
traced memory (tracemalloc).

Part 2: the same plan sets produced side by side by kstar (``plan_topq``, quality bound
1.0) and SymK (unified-planning ``AnytimePlanner("symk-opt")``, loopless, unbounded
number of plans, deduplicated). GLIDE's time here is end to end from the PDDL files
(read, ground, build, list every plan). The plan sets are compared as sets of grounded
actions. A peer gets 60 s per task; after its first time-out, larger N are skipped.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from functools import partial
from pathlib import Path

from common import peak_mb, table, timed

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from glide_plan.planning.search import build_plan_graph  # noqa: E402
from glide_plan.task.loading import load_task  # noqa: E402

TOWER = ROOT / "domains" / "tower"
SORT = ROOT / "domains" / "sort"


def problem_path(family: str, n: int) -> tuple[Path, Path]:
    if family == "sort":
        return SORT / "domain.pddl", SORT / "problems" / f"sort-{n}.pddl"
    return TOWER / "domain.pddl", TOWER / "problems" / f"tower-free-{n}.pddl"


def part1(sizes: dict[str, list[int]]) -> None:
    rows = []
    for family, ns in sizes.items():
        for n in ns:
            domain, problem = problem_path(family, n)
            strips = load_task(domain, problem).strips

            def build(strips=strips):  # type: ignore[no-untyped-def]
                graph = build_plan_graph(strips).graph
                assert graph is not None
                return graph, graph.count()

            (graph, count), seconds = timed(build, repeat=5)
            _, mb = peak_mb(build)
            assert count == math.factorial(n), (family, n, count)
            rows.append(
                [
                    f"{family}-{n}",
                    f"{count:,}",
                    graph.num_nodes,
                    f"{seconds * 1e3:.1f}",
                    f"{mb:.1f}",
                ]
            )
    print("Plan graph + exact count (from the grounded task; median of 5)")
    print(table(rows, ["task", "plans", "nodes", "ms", "peak MB"]))


def norm(action: str) -> str:
    """'pick blue-1 table' / 'pick(blue-1, table)' / '(pick ...)' -> '(pick blue-1 table)'."""
    text = action.strip().strip("()").replace("(", " ").replace(",", " ").replace(")", " ")
    return "(" + " ".join(text.lower().split()) + ")"


def glide_plans(domain: Path, problem: Path) -> set[tuple[str, ...]]:
    graph = load_task(domain, problem).graph
    return {tuple(s.pddl for s in plan) for plan in graph.iter_plans()}


def kstar_plans(domain: Path, problem: Path, timeout: int) -> set[tuple[str, ...]] | None:
    from kstar_planner import planners

    out = planners.plan_topq(
        domain, problem, quality_bound=1.0, number_of_plans_bound=None, timeout=timeout
    )
    if out.get("timeout_triggered"):
        return None
    return {tuple(norm(a) for a in p["actions"]) for p in out["plans"]}


def symk_plans(domain: Path, problem: Path, timeout: int) -> set[tuple[str, ...]] | None:
    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import AnytimePlanner, get_environment

    get_environment().credits_stream = None
    up_problem = PDDLReader().parse_problem(str(domain), str(problem))
    plans: set[tuple[str, ...]] = set()
    start = time.perf_counter()
    params = {"number_of_plans": None, "loopless": True}
    with AnytimePlanner(name="symk-opt", params=params) as planner:
        for result in planner.get_solutions(up_problem, timeout=timeout):
            if result.plan is not None:
                plans.add(tuple(norm(str(a)) for a in result.plan.actions))
    if time.perf_counter() - start >= timeout - 0.5:
        return None
    return plans


def part2(sizes: dict[str, list[int]], timeout: int) -> None:
    peers = {"kstar": kstar_plans, "symk": symk_plans}
    rows = []
    glide_plans(*problem_path("sort", 3))  # warm-up: imports and unified-planning set-up
    for family, ns in sizes.items():
        dead: set[str] = set()
        for n in ns:
            domain, problem = problem_path(family, n)
            mine, t_mine = timed(partial(glide_plans, domain, problem), repeat=3)
            row = [f"{family}-{n}", f"{len(mine):,}", f"{t_mine:.2f}"]
            for name, peer in peers.items():
                if name in dead:
                    row += ["skipped", "", ""]
                    continue
                runs = []
                try:
                    for _ in range(3):  # median of 3 while a run takes under 5 s
                        start = time.perf_counter()
                        theirs = peer(domain, problem, timeout)
                        runs.append(time.perf_counter() - start)
                        if theirs is None or runs[-1] > 5:
                            break
                except ImportError:
                    theirs, dead = None, dead | {name}
                    row += ["not installed", "", ""]
                    continue
                seconds = sorted(runs)[len(runs) // 2]
                if theirs is None:
                    dead.add(name)
                    row += [f">{timeout}", "", ""]
                    continue
                same = "same" if theirs == mine else f"DIFFERENT ({len(theirs):,})"
                row += [f"{seconds:.2f}", f"{seconds / t_mine:.1f}x", same]
            rows.append(row)
            print(" ".join(row), flush=True, file=sys.stderr)
    header = ["task", "plans", "glide s", "kstar s", "kstar/glide", "kstar set"]
    header += ["symk s", "symk/glide", "symk set"]
    print(
        f"\nSame plan sets, end to end from PDDL (medians of 3; a peer run over 5 s once; {timeout} s cap)"
    )
    print(table(rows, header))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--timeout", type=int, default=60, help="seconds per peer run")
    parser.add_argument("--quick", action="store_true", help="small sizes only")
    args = parser.parse_args()
    if args.quick:
        part1({"sort": [4, 6, 8], "tower-free": [4, 6]})
        part2({"tower-free": [3, 4, 5]}, args.timeout)
        return
    part1({"sort": list(range(4, 13)), "tower-free": list(range(4, 11))})
    part2({"tower-free": list(range(3, 11)), "sort": list(range(3, 10))}, args.timeout)


if __name__ == "__main__":
    main()
