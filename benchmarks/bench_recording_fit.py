"""Recording fit: false warnings on fitting demos, hits on demos of another task.

Run: ``python benchmarks/bench_recording_fit.py`` (``--seeds N``, default 5).

Simulates demos (``glide simulate``, with up to 2 glances per pick, at 60 and 200 Hz)
of tower-3, tower-5 and sort-6, grounds every demo against every one of those tasks
(:func:`glide_plan.jobs.ground_demo.ground`, the exact method) and prints, per pair,
the dwells, steps, explained share, largest revisit, closest steps and whether
:func:`grounding.report.recording_fit.recording_fit` warned. Summary: the false warning rate (demo of the task it is grounded against) and
the hit rate (demo of another task).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

from glide_plan.jobs.ground_demo import ground
from glide_plan.task.loading import load_task
from grounding.report.recording_fit import recording_fit
from perception.geometry.table import CircleTable

ROOT = Path(__file__).resolve().parents[1]
TASKS = {
    "tower-3": ROOT / "domains/tower/problems/tower-3.pddl",
    "tower-5": ROOT / "domains/tower/problems/tower-5.pddl",
    "sort-6": ROOT / "domains/sort/problems/sort-6.pddl",
}
RATES_HZ = (60, 200)


def main() -> None:
    """Simulate, ground every demo against every task, print the rates."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    tasks = {name: load_task(None, p) for name, p in TASKS.items()}
    table = CircleTable(radius_m=0.6)
    fits, misfits = [0, 0], [0, 0]  # [warned, total]
    with tempfile.TemporaryDirectory() as tmp:
        for name, problem in TASKS.items():
            for rate in RATES_HZ:
                out = Path(tmp) / f"{name}-{rate}"
                subprocess.run(
                    [sys.executable, "-m", "glide_plan", "simulate", "-p", str(problem),
                     "--out", str(out), "--count", str(args.seeds), "--rate", str(rate),
                     "--glances", "2", "--table-radius", "0.6"],
                    check=True, capture_output=True,
                )  # fmt: skip
                for demo in sorted(out.glob("demo-*")):
                    for against, task in tasks.items():
                        fit = recording_fit(ground(task, demo / "fixations.csv", table).grounding)
                        tally = fits if against == name else misfits
                        tally[0] += bool(fit.warning)
                        tally[1] += 1
                        print(
                            f"{name:8} {rate:3d} Hz {demo.name} against {against:8} "
                            f"dwells {fit.dwells:3d} steps {fit.steps:3d} "
                            f"explained {fit.explained_share:.2f} revisit {fit.revisit_m * 100:4.1f} cm "
                            f"closest {fit.split_m * 100:4.1f} cm "
                            f"{'WARN' if fit.warning else 'ok'}"
                        )
    print(f"false warnings on fitting demos: {fits[0]}/{fits[1]}")
    print(f"warnings on mismatched demos (hits): {misfits[0]}/{misfits[1]}")


if __name__ == "__main__":
    main()
