"""Online grounding of tasks too large to list: ``glide live --beam`` on sort-12 and tower-free-10.

Run: ``python benchmarks/bench_live_beam.py [--demos 5] [--beam 10] [--rate 200]``.

Hard simulated demos (searching glances before half of the picks, three distractors,
as ``bench_live.py``) of sort-12 (479 million plans) and tower-free-10 are fed one
sample at a time through ``OnlineGrounder`` with a beam over plan-graph nodes
(:class:`~grounding.posterior.online_beam.OnlineBeamPlanFilter`), and grounded offline
with the same beam on the same program (``glide ground --beam``). Per task: how often
the final plan is the offline beam plan (the same steps) and the executed one up to
renaming interchangeable objects (and the offline pass's own figure), the share of
updates whose step is right (as ``bench_live.py`` scores it), each update's thread
CPU (median, 99th percentile) against the offline pass's, and the peak traced memory
of one online run per task (``tracemalloc``, in a run of its own: tracing slows it).
"""

from __future__ import annotations

import argparse
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
from common import table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench_live import (  # noqa: E402
    HARD,
    _same_up_to_renaming,
    graph_of,
    program_of,
    replay,
    step_scores,
)

from grounding.demos.simulator import simulate  # noqa: E402
from grounding.methods.exact import ground_exact  # noqa: E402
from grounding.methods.exact_options import ExactOptions  # noqa: E402
from grounding.model.params import ROBUST  # noqa: E402

TASKS = ("sort-12", "tower-free-10")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", type=int, default=5, help="demos per task")
    parser.add_argument("--beam", type=int, default=10, help="states kept per plan-graph node")
    parser.add_argument("--rate", type=float, default=200.0, help="tracker rate (Hz)")
    parser.add_argument("--seed", type=int, default=6000, help="first demo's seed")
    args = parser.parse_args()
    rows = []
    for name in TASKS:
        graph = graph_of(name)
        config = HARD.model_copy(update={"rate_hz": args.rate})
        same_offline = online_truth = offline_truth = 0
        rights: list[bool] = []
        cpu: list[float] = []
        offline_cpu: list[float] = []
        for k in range(args.demos):
            rng = np.random.default_rng(args.seed + k)
            demo = simulate(graph.sample(rng), config, rng)
            c0 = time.process_time()
            offline = ground_exact(program_of(demo), graph, ROBUST, beam=args.beam)
            offline_cpu.append((time.process_time() - c0) * 1e3)
            online, updates, cpu_ms, _ = replay(graph, demo, 0.0, ExactOptions(beam=args.beam))
            final = online.finish()
            same_offline += [str(s) for s in final.plan] == [str(s) for s in offline.plan]
            online_truth += _same_up_to_renaming(tuple(final.plan), tuple(demo.plan))
            offline_truth += _same_up_to_renaming(tuple(offline.plan), tuple(demo.plan))
            rights += step_scores(demo, updates)[0]
            cpu += cpu_ms
            print(f"  {name} seed {args.seed + k}: {len(updates):,} updates", file=sys.stderr)
        rng = np.random.default_rng(args.seed)
        demo = simulate(graph.sample(rng), config, rng)
        tracemalloc.start()
        replay(graph, demo, 0.0, ExactOptions(beam=args.beam))[0].finish()
        peak_mb = tracemalloc.get_traced_memory()[1] / 1e6
        tracemalloc.stop()
        n = args.demos
        rows.append(
            [
                name,
                f"{graph.count():,}",
                f"{same_offline}/{n}",
                f"{online_truth}/{n}",
                f"{offline_truth}/{n}",
                f"{np.mean(rights):.2f}",
                f"{np.median(cpu):.2f}",
                f"{np.percentile(cpu, 99):.1f}",
                f"{np.median(offline_cpu):.0f}",
                f"{np.median(cpu) / np.median(offline_cpu):.4f}",
                f"{peak_mb:.0f}",
            ]
        )
    print(
        f"\nglide live --beam {args.beam}, hard demos at {args.rate:g} Hz "
        f"(seeds {args.seed}-{args.seed + args.demos - 1})"
    )
    header = [
        "task",
        "plans",
        "final = offline beam",
        "final = executed",
        "offline = executed",
        "step right",
        "CPU ms median",
        "CPU ms p99",
        "offline CPU ms",
        "median / offline",
        "peak MB",
    ]
    print(table(rows, header))


if __name__ == "__main__":
    main()
