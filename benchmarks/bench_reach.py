"""Towers on fresh layouts, robot at the table's centre: how many the pybullet Panda completes.

Run: ``python benchmarks/bench_reach.py [--layouts 20] [--seed0 3000]`` (needs
``pip install -e '.[sim]'``).

For each seeded layout: a tower-5 demonstration simulated with the robot at the table's
centre (every object 0.25 m or more from it, inside the 0.6 m table), grounded from its
gaze with ``exact``, its targets made in the robot's base frame from the scene
(:func:`~glide_plan.execution.targets.robot_frame`) and executed on pybullet with the
camera refinement. A layout completes when every step's check passed and the world at
the end holds every object where the plan needs it. Prints completed layouts, steps
failed by check, the objects' distances from the centre, how far the grounding put the
objects (a layout whose grounding is wrong by decimetres fails for that, not for the
robot), and CPU seconds per layout (median).
"""

from __future__ import annotations

import argparse
import collections
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main() -> None:
    """Run the benchmark and print its table."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--layouts", type=int, default=20)
    parser.add_argument("--seed0", type=int, default=3000)
    args = parser.parse_args()

    import numpy as np

    from glide_plan.errors import ExecutorError
    from glide_plan.execution.backends import execute
    from glide_plan.execution.targets import make_targets, robot_frame, sizes_of
    from glide_plan.jobs.demo_jobs import simulate_demo
    from glide_plan.jobs.ground_demo import ground
    from glide_plan.task.loading import load_task
    from grounding.demos.demo_folder import read_scene
    from grounding.demos.simulator import SimConfig
    from perception.geometry.robot_base import RobotPose
    from perception.geometry.table import CircleTable

    task = load_task(
        ROOT / "domains" / "tower" / "domain.pddl",
        ROOT / "domains" / "tower" / "problems" / "tower-5.pddl",
    )
    config = SimConfig(robot=RobotPose.at_centre(), keep_out_m=0.25)
    done = 0
    failed: collections.Counter[str] = collections.Counter()
    cpu: list[float] = []
    radii: list[float] = []
    worst_cm: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.seed0, args.seed0 + args.layouts):
            folder = Path(tmp) / f"layout-{seed}"
            simulate_demo(task, folder, config, seed)
            scene = read_scene(folder / "scene.json")
            radii += [float(np.hypot(*o.xy_m)) for o in scene.objects.values()]
            model = ground(task, folder / "fixations.csv", CircleTable(0.6)).model
            # how far the grounding put each object's start from where it truly was
            off_cm = max(
                100 * float(np.hypot(*np.subtract(model.instances[n].mean, o.xy_m)))
                for n, o in scene.objects.items()
                if n in model.instances
            )
            world_from_table, robot = robot_frame(scene)
            plan = make_targets(model, world_from_table, sizes_of(model), robot=robot)
            start = time.process_time()
            try:
                report = execute(plan, "pybullet", scene)
            except ExecutorError as err:
                failed[f"refused: {err.message.split(':')[-1].strip()[:40]}"] += 1
                print(f"layout {seed}: refused: {err.message}")
                continue
            cpu.append(time.process_time() - start)
            for o in report.steps:
                if not o.success:
                    failed[o.message.split(":")[0]] += 1
            done += report.success
            outcome = "completed" if report.success else report.message
            print(f"layout {seed}: {outcome} (grounding off by up to {off_cm:.1f} cm)")
            worst_cm.append(off_cm)
    print(f"\ncompleted {done} of {args.layouts} tower-5 layouts (robot at the table's centre)")
    print(f"objects {min(radii):.2f}-{max(radii):.2f} m from the table's centre")
    grounded = sum(w < 10 for w in worst_cm)
    print(f"layouts grounded within 10 cm of every object's start: {grounded}")
    print("steps failed by check:", dict(failed) or "none")
    if cpu:
        print(f"CPU per layout: median {statistics.median(cpu):.1f} s")


if __name__ == "__main__":
    main()
