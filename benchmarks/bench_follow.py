"""How early ``glide execute --follow`` acts on ``glide live``'s updates, by threshold.

Run: ``python benchmarks/bench_follow.py`` (``--demos N`` seeded tower-3 demos, default 8).

Each demo is simulated (``glide simulate --seed k --table-radius 0.6``), replayed by
``glide live`` at full speed (its updates end in its end record), and followed by
:func:`~glide_plan.execution.follow.follow_updates` at each threshold. Printed per
threshold: the steps committed while the person works (before the end record) out of
all steps, the median delay from a step's first report to its commitment (s, demo
clock; steps committed at the end record count to its time, the last sample), and the demos
whose committed steps are the final grounded plan's. The baseline is the same run
committing everything at ``end`` (threshold above 1): delay ratio to it printed.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from glide_plan.execution.follow import follow_updates, task_steps
from glide_plan.task.loading import load_task

ROOT = Path(__file__).resolve().parent.parent
TOWER3 = ROOT / "domains" / "tower" / "problems" / "tower-3.pddl"
THRESHOLDS = (0.9, 0.8, 0.7, 0.6)


def main() -> None:
    """Simulate, replay and follow the demos; print one line per threshold."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", type=int, default=8)
    args = parser.parse_args()
    task = load_task(None, TOWER3)
    steps, plan_set = task_steps(task), task.plan_set
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(1, args.demos + 1):
            demo = Path(tmp) / f"demo-{seed}"
            updates, grounded = Path(tmp) / f"u{seed}.jsonl", Path(tmp) / f"g{seed}.json"
            glide = [sys.executable, "-m", "glide_plan"]
            subprocess.run(
                [*glide, "simulate", "-p", str(TOWER3), "--out", str(demo), "--seed", str(seed),
                 "--table-radius", "0.6"],
                check=True, capture_output=True,
            )  # fmt: skip
            subprocess.run(
                [*glide, "live", "-p", str(TOWER3), "--replay", str(demo), "--out", str(updates),
                 "--grounded", str(grounded)],
                check=True, capture_output=True,
            )  # fmt: skip
            lines = [json.loads(line) for line in updates.read_text().splitlines()]
            raw = [u for u in lines if "end" not in u]  # the updates, without the end record
            first_s: dict[int, float] = {}
            for u in raw:
                first_s.setdefault(u["step"], u["t_s"])
            plan = json.loads(grounded.read_text())["plan"]["steps"]
            final = [f"({s['action']} {s['object']} {s['location']})" for s in plan]
            results = {}
            for threshold in (*THRESHOLDS, 1.01):
                follower = follow_updates(
                    updates, steps, threshold=threshold, sizes={"*": 0.065}, plan_set=plan_set
                )
                results[threshold] = follower.commits
            runs.append((final, first_s, lines[-1]["t_s"], results))
    baseline = None
    for threshold in (1.01, *THRESHOLDS):
        early = total = same = 0
        delays = []
        for final, first_s, last_s, results in runs:
            commits = results[threshold]
            early += sum(not c.at_end for c in commits)
            total += len(final)
            same += [c.text for c in commits] == final
            delays += [c.t_s - first_s.get(c.step, last_s) for c in commits]
        median = float(np.median(delays))
        if baseline is None:
            baseline = median
        name = "at end only" if threshold > 1 else f"threshold {threshold}"
        print(
            f"{name:14s}: {early}/{total} steps committed before the end; median delay "
            f"{median:.2f} s (x{median / baseline:.2f} of at-end); commits == final plan "
            f"in {same}/{len(runs)} demos"
        )


if __name__ == "__main__":
    main()
