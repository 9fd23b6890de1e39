"""Executor benchmark: towers built by the simulated Panda from grounded positions.

Run: ``python benchmarks/bench_executor.py [--layouts 20]`` (needs ``pip install -e '.[sim]'``).

For each seeded layout: ``glide simulate`` a tower-5 demonstration (objects kept
0.25 m from the robot's base at the table centre), ground it with ``exact``, turn the
grounded plan into targets, and execute them in pybullet: with the camera refinement
(instance learning at the grounded location, re-detection before each pick) and on
the grounded positions alone. A tower counts when every step succeeded and the
column on the building area holds the cubes in the plan's order.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

from common import table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from glide_plan.backends import get_backend  # noqa: E402
from glide_plan.demos import simulate_demo  # noqa: E402
from glide_plan.grounder import ground  # noqa: E402
from glide_plan.targets import make_targets, parse_table_pose  # noqa: E402
from glide_plan.task import load_task  # noqa: E402
from grounding.demo import read_scene  # noqa: E402
from grounding.simulate import SimConfig  # noqa: E402
from perception.table import CircleTable  # noqa: E402

DOMAIN = ROOT / "domains" / "tower" / "domain.pddl"
PROBLEM = ROOT / "domains" / "tower" / "problems" / "tower-5.pddl"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--layouts", type=int, default=20)
    args = parser.parse_args()
    loaded = load_task(DOMAIN, PROBLEM)
    pybullet = get_backend("pybullet")
    results: dict[str, list[tuple[bool, float, str]]] = {"refined": [], "grounded only": []}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.layouts):
            folder = Path(tmp) / f"demo-{seed}"
            simulate_demo(loaded, folder, SimConfig(keep_out_m=0.25), seed)
            job = ground(loaded, folder / "fixations.csv", CircleTable(0.6))
            targets = make_targets(job.model, parse_table_pose(None))
            scene = read_scene(folder / "scene.json")
            for name, refine in (("refined", True), ("grounded only", False)):
                report = pybullet(targets, scene, {"refine": refine})
                results[name].append((report.success, report.wall_s, report.message))
                failed = next(
                    (
                        f"step {o.step} {o.kind} {o.object}: {o.message}"
                        for o in report.steps
                        if not o.success
                    ),
                    "",
                )
                print(
                    seed,
                    name,
                    report.success,
                    report.message,
                    failed,
                    f"{report.wall_s:.1f} s",
                    file=sys.stderr,
                )
    rows = []
    for name, runs in results.items():
        built = sum(ok for ok, _, _ in runs)
        rows.append(
            [
                name,
                f"{built}/{len(runs)}",
                f"{built / len(runs):.0%}",
                f"{statistics.median(t for _, t, _ in runs):.2f}",
            ]
        )
    print(f"tower-5 built by a simulated Panda from grounded plans, {args.layouts} seeded layouts")
    print(table(rows, ["picks from", "towers built", "rate", "median s per tower (wall)"]))


if __name__ == "__main__":
    main()
