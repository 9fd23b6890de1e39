"""Online grounding (``glide live``) on hard simulated demos at 60 and 200 Hz.

Run: ``python benchmarks/bench_live.py`` (``--demos N`` per task and rate, default 10;
``--tasks tower-5,sort-6``; ``--seed-offset N``: fresh demos; ``--lag 0.0``: the
smoother's lag; ``--figure out/live_step_probability.png``).

Every figure is measured in this run on the same seeded demos (``glide simulate``'s
hard demonstrator: before half of the picks one or two searching glances at cubes
still on the table and at three distractors; a 0.6 m round table; GLIDE's robust
model), each replayed as fast as possible through
:class:`~grounding.methods.online.OnlineGrounder`, one sample at a time, and grounded
offline by :func:`~grounding.methods.exact.ground_exact` on the same program:

1. Cost: each update's ``compute_ms`` (wall clock, what ``glide live`` reports: the
   sample's preparation, the filters and the estimates), its median and 99th
   percentile, the same as CPU time of the thread (the machine is shared: wall spikes
   are often other processes), and per fed sample (at 200 Hz most samples only enter
   the 60 Hz binning and cost no update). The baseline: the offline pass on the whole
   demo (CPU), and the ratio of a re-run of it per update to the median update.
2. The step under way: the share of updates whose reported step is the true one (the
   step whose look began last), or the previous one within 0.5 s of the true step's
   look beginning (target >= 0.90); how soon each step is recognised (the first update
   reporting it, after its look began: median and 90th percentile).
3. The next target: at updates reporting the true step, the share whose predicted next
   step has the true next step's action (pick or place), and of those predictions that
   say where (an item looked at before: the tower, a bin), the share within 10 cm of
   the true next target.
4. The end: the final plan equals the offline MAP plan, the instances within 1 cm
   (largest distance), the plan equals the executed one (up to renaming
   interchangeable cubes: the offline figure too), and how often the end had to be
   segmented offline (the sample rate's per-second weight changed after the first
   samples).

A figure of the step under way and its probability over time for the first tower-5
demo at 200 Hz is written to ``--figure``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from common import table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from glide_plan.task.loading import load_task  # noqa: E402
from grounding.demos.simulator import SimConfig, SimulatedDemo, simulate  # noqa: E402
from grounding.methods.exact import ground_exact  # noqa: E402
from grounding.methods.exact_options import ExactOptions  # noqa: E402
from grounding.methods.online import OnlineGrounder, Update  # noqa: E402
from grounding.model.params import ROBUST  # noqa: E402
from grounding.model.plan_protocol import PlanSet  # noqa: E402
from grounding.report.figures import plot_step_probability  # noqa: E402
from perception.fixations.program import FixationProgram  # noqa: E402
from perception.geometry.table import CircleTable  # noqa: E402

TABLE = CircleTable(0.6)
HARD = SimConfig(glances=2, distractors=3)
GRACE_S = 0.5


def graph_of(name: str) -> PlanSet:
    domain = name.split("-")[0]
    root = ROOT / "domains" / domain
    return load_task(root / "domain.pddl", root / "problems" / f"{name}.pddl").graph


def truth_step(demo: SimulatedDemo, t_s: float) -> tuple[int, float]:
    """The step whose look began last at ``t_s`` (-1: none), and when it began."""
    begun = [(start, j) for j, start, _ in demo.segments if start <= t_s]
    if not begun:
        return -1, -np.inf
    start, j = max(begun)
    return j, start


def program_of(demo: SimulatedDemo) -> FixationProgram:
    """The demo's samples as ``glide ground`` reads them (finite, on the table)."""
    ok = np.isfinite(demo.table_xy_m).all(axis=1) & TABLE.contains(demo.table_xy_m)
    return FixationProgram(
        demo.t_s[ok], demo.table_xy_m[ok], TABLE, "sim", len(ok), 0, 0,
        start_s=float(demo.t_s[0]),
    )  # fmt: skip


def replay(
    graph: PlanSet, demo: SimulatedDemo, lag_s: float, options: ExactOptions | None = None
) -> tuple[OnlineGrounder, list[Update], list[float], list[float]]:
    """Feed every row; the updates, each update's thread CPU ms, every feed's wall ms."""
    online = OnlineGrounder(graph, TABLE, ROBUST, options, lag_s=lag_s)
    updates: list[Update] = []
    cpu_ms: list[float] = []
    feed_ms: list[float] = []
    for t, (x, y) in zip(demo.t_s.tolist(), demo.table_xy_m.tolist(), strict=True):
        c0, w0 = time.thread_time(), time.perf_counter()
        u = online.feed(t, x, y)
        c1, w1 = time.thread_time(), time.perf_counter()
        feed_ms.append((w1 - w0) * 1e3)
        if u is not None:
            updates.append(u)
            cpu_ms.append((c1 - c0) * 1e3)
    return online, updates, cpu_ms, feed_ms


def step_scores(
    demo: SimulatedDemo, updates: list[Update], at: bool = False
) -> tuple[list[bool], list[float]]:
    """Per update: right (or the previous step within the grace); per step: its lag (s).

    ``at``: against the truth at the time the estimate is about (``at_s``), not when
    it was made (``t_s``): without the wait for the despike rounds.
    """
    right = []
    for u in updates:
        t = u.at_s if at else u.t_s
        j, start = truth_step(demo, t)
        right.append(u.step == j or (u.step == j - 1 and t - start < GRACE_S))
    lags = []
    for j, start, _ in demo.segments:
        first = next((u.t_s for u in updates if u.t_s >= start and u.step == j), None)
        lags.append(np.inf if first is None else first - start)
    return right, lags


def next_scores(demo: SimulatedDemo, updates: list[Update]) -> tuple[list[bool], list[bool]]:
    """At updates on the true step: the next action right; where it says, within 10 cm."""
    action, where = [], []
    for u in updates:
        j, _ = truth_step(demo, u.t_s)
        if u.step != j or j < 0 or j + 1 >= len(demo.plan) or u.next_target is None:
            continue
        nxt = demo.plan[j + 1]
        action.append(u.next_target.text.startswith(f"({nxt.action} "))
        if u.next_target.xy_m is not None:
            where.append(float(np.linalg.norm(u.next_target.xy_m - demo.targets_m[j + 1])) < 0.10)
    return action, where


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", type=int, default=10)
    parser.add_argument("--tasks", default="tower-5,sort-6")
    parser.add_argument("--rates", default="60,200")
    parser.add_argument("--seed-offset", type=int, default=0)
    parser.add_argument("--lag", type=float, default=0.0)
    parser.add_argument("--figure", type=Path, default=ROOT / "out" / "live_step_probability.png")
    args = parser.parse_args()
    rows = []
    end_rows = []
    all_wall: list[float] = []
    all_cpu: list[float] = []
    for name in args.tasks.split(","):
        graph = graph_of(name)
        for rate in (float(r) for r in args.rates.split(",")):
            config = HARD.model_copy(update={"rate_hz": rate})
            wall: list[float] = []
            cpu: list[float] = []
            feeds: list[float] = []
            offline_cpu: list[float] = []
            right: list[bool] = []
            right_at: list[bool] = []
            lags: list[float] = []
            action: list[bool] = []
            where: list[bool] = []
            same = truth = recomputed = 0
            worst_m = 0.0
            for seed in range(1000 + args.seed_offset, 1000 + args.seed_offset + args.demos):
                rng = np.random.default_rng(seed)
                demo = simulate(graph.sample(rng), config, rng)
                program = program_of(demo)
                c0 = time.process_time()
                offline = ground_exact(program, graph, ROBUST)
                offline_cpu.append((time.process_time() - c0) * 1e3)
                online, updates, cpu_ms, feed_ms = replay(graph, demo, args.lag)
                final = online.finish()
                recomputed += online.recomputed
                wall += [u.compute_ms for u in updates]
                cpu += cpu_ms
                feeds += feed_ms
                r, lag = step_scores(demo, updates)
                right += r
                right_at += step_scores(demo, updates, at=True)[0]
                lags += lag
                a, w = next_scores(demo, updates)
                action += a
                where += w
                if final.plan == offline.plan:
                    same += 1
                    worst_m = max(
                        worst_m,
                        max(
                            float(np.linalg.norm(final.instances[k].mean_m - b.mean_m))
                            for k, b in offline.instances.items()
                        ),
                    )
                truth += _same_up_to_renaming(final.plan, demo.plan)
                if seed == 1000 + args.seed_offset and name == "tower-5" and rate == 200.0:
                    plot_step_probability(
                        [u.t_s for u in updates],
                        [u.step for u in updates],
                        [u.step_p for u in updates],
                        demo.segments,
                        args.figure,
                        f"tower-5, hard demo at 200 Hz (seed {seed}): the step under way",
                    )
            all_wall += wall
            all_cpu += cpu
            med = float(np.median(wall))
            finite = [v for v in lags if np.isfinite(v)]
            rows.append(
                [
                    name,
                    f"{rate:g}",
                    f"{len(wall):,}",
                    f"{med:.2f}",
                    f"{np.percentile(wall, 99):.2f}",
                    f"{np.median(cpu):.2f}",
                    f"{np.percentile(cpu, 99):.2f}",
                    f"{np.median(feeds):.3f}",
                    f"{np.median(offline_cpu):.0f}",
                    f"{np.median(offline_cpu) / med:.0f}x",
                    f"{np.mean(right):.3f}",
                    f"{np.mean(right_at):.3f}",
                    f"{np.median(finite):.2f}" if finite else "-",
                    f"{np.percentile(finite, 90):.2f}" if finite else "-",
                    f"{len(lags) - len(finite)}",
                    f"{np.mean(action):.2f}" if action else "-",
                    f"{np.mean(where):.2f} ({len(where):,})" if where else "-",
                ]
            )
            end_rows.append(
                [
                    name,
                    f"{rate:g}",
                    f"{same}/{args.demos}",
                    f"{worst_m * 100:.2f}",
                    f"{truth}/{args.demos}",
                    f"{recomputed}/{args.demos}",
                ]
            )
    print(
        f"online grounding, hard simulated demos ({args.demos} per task and rate, seeds from "
        f"{1000 + args.seed_offset}; lag {args.lag:g} s)\n"
    )
    print(
        table(
            rows,
            [
                "task",
                "Hz",
                "updates",
                "med ms",
                "p99 ms",
                "cpu med",
                "cpu p99",
                "feed med",
                "offline ms",
                "offline/upd",
                "step ok",
                "at at_s",
                "lag med s",
                "lag p90 s",
                "never",
                "next act",
                "next where",
            ],
        )
    )
    print(
        f"\nall updates: median {np.median(all_wall):.2f} ms, p99 "
        f"{np.percentile(all_wall, 99):.2f} ms wall; CPU median {np.median(all_cpu):.2f} ms, "
        f"p99 {np.percentile(all_cpu, 99):.2f} ms"
    )
    print("\nthe end of the stream against the offline exact pass\n")
    print(
        table(
            end_rows,
            ["task", "Hz", "plan = offline", "max inst. diff cm", "= executed", "recomputed"],
        )
    )
    print(f"\nfigure: {args.figure}")


def _same_up_to_renaming(plan: tuple, executed: tuple) -> bool:
    """The same actions, places looked at and sequence of which step moves what, up to names.

    Two plans of a tower task that stack different but interchangeable cubes in the same
    order of looks are the same to gaze: compared as the steps' actions and the pattern
    of which steps share an instance.
    """
    from grounding.model.instances import instance_keys

    if len(plan) != len(executed):
        return False
    if [s.action for s in plan] != [s.action for s in executed]:
        return False

    def pattern(steps: tuple) -> list[int]:
        seen: dict[object, int] = {}
        return [seen.setdefault(k, len(seen)) for k in instance_keys(steps)]

    return pattern(plan) == pattern(executed)


if __name__ == "__main__":
    main()
