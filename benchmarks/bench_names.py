"""Names from appearance: does seeing the colours shrink sort-6's MAP class?

Run: ``python benchmarks/bench_names.py [--demos 40] [--seed 300]`` (needs
``pip install -e '.[sim]'``).

For each seed: ``glide simulate`` a sort-6 demonstration (2 glances per pick, 2
distractors), render the scene it writes with pybullet's camera (a static camera
65 degrees above the table), and ground it with ``exact`` twice: on gaze alone, and
with the colours the problem declares (``cube-colour``, ``bin-colour``) matched to
what instance learning sees at each step's segment
(:mod:`glide_plan.learning.names_from_appearance`).

Figures, per grounding:

* the MAP class as raw plans: the plans tied with the MAP plan (same score to 1e-6;
  on gaze alone, the 16 plans that group steps as it does);
* the same class counted up to task symmetry: its orbits under renaming the task's
  interchangeable objects (:mod:`grounding.posterior.symmetry`; in sort-6 blue-1 = blue-2 and
  red-1 = red-2). One orbit means the plan is unique up to names that the task itself
  cannot tell apart: the issue's "16 -> 1";
* the same through the CLI's two-pass flow (``two-pass``): ground on gaze, ``glide
  learn`` from the image, ground again with ``--appearance`` (the colours of the learnt
  instance nearest each step's segment);
* how often every pick of the MAP plan names a cube of the colour that stood where
  the person looked (the true plan's colours, from the simulator).

The seeds 100-119 were used while developing; the default seeds 300+ were not.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import cv2

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))  # the tests' scene renderer (support.scene_render)

from support.scene_render import Box, oblique_camera, render_boxes  # noqa: E402

from glide_plan.errors import LearnError  # noqa: E402
from glide_plan.execution.palette import PALETTE  # noqa: E402
from glide_plan.jobs.demo_jobs import simulate_demo  # noqa: E402
from glide_plan.jobs.ground_demo import ground, load_fixations, write_grounded  # noqa: E402
from glide_plan.learning.appearance_job import learn_appearances, write_learnt  # noqa: E402
from glide_plan.learning.names_from_appearance import appearance_evidence, declared_colours_of  # noqa: E402
from glide_plan.task.interchangeable import task_symmetry  # noqa: E402
from glide_plan.task.loading import Task, load_task  # noqa: E402
from grounding.demos.demo_folder import read_scene, read_truth  # noqa: E402
from grounding.demos.simulator import SimConfig  # noqa: E402
from grounding.methods.exact import ground_exact  # noqa: E402
from grounding.posterior.grounding_result import Grounding  # noqa: E402
from perception.appearance.instance_appearance import View  # noqa: E402
from perception.appearance.static_camera import camera_file_text  # noqa: E402
from perception.geometry.table import CircleTable  # noqa: E402

DOMAIN = ROOT / "domains" / "sort" / "domain.pddl"
PROBLEM = ROOT / "domains" / "sort" / "problems" / "sort-6.pddl"


def two_pass(task: Task, folder: Path, view: View) -> Grounding:
    """The CLI's flow: ground on gaze, ``glide learn`` from the image, ground with it."""
    first = ground(task, folder / "fixations.csv", CircleTable(0.6))
    write_grounded(folder / "gaze.json", first)
    cv2.imwrite(str(folder / "table.png"), view.image_bgr)
    (folder / "camera.toml").write_text(camera_file_text(view.camera))
    job = learn_appearances(folder / "gaze.json", [(folder / "table.png", folder / "camera.toml")])
    write_learnt(folder / "learnt", job)
    return ground(
        task, folder / "fixations.csv", CircleTable(0.6), appearance=folder / "learnt"
    ).grounding


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--demos", type=int, default=40)
    parser.add_argument("--seed", type=int, default=300)
    args = parser.parse_args()
    task = load_task(DOMAIN, PROBLEM)
    declared = declared_colours_of(task)
    symmetry = task_symmetry(task)
    print(
        f"declared colours: {len(declared)} symbols ({', '.join(sorted(set(declared.values())))})"
        f"; interchangeable objects: {symmetry.describe()}"
    )
    cam = oblique_camera(1.6, 65, -90, 640, 480, 50)
    kinds = ("gaze", "colours", "two-pass")
    rows: dict[str, list[tuple[int, int]]] = {k: [] for k in kinds}
    right: dict[str, int] = dict.fromkeys(kinds, 0)
    refused: list[str] = []
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.demos):
            folder = Path(tmp) / f"demo-{k}"
            simulate_demo(
                task,
                folder,
                SimConfig(glances=2, distractors=2, keep_out_m=0.25),
                seed=args.seed + k,
            )
            scene = read_scene(folder / "scene.json")
            truth = read_truth(folder / "truth.json")
            boxes = [
                Box(n, o.xy_m, o.size_m, PALETTE[o.colour or "blue"][:3])
                for n, o in scene.objects.items()
            ]
            view = View(render_boxes(boxes, cam).image_bgr, cam, f"demo {k}")
            program = load_fixations(folder / "fixations.csv", CircleTable(0.6))
            true_colour = {n: o.colour for n, o in scene.objects.items()}
            for kind in kinds:
                t0 = time.process_time()
                if kind == "two-pass":
                    try:
                        g = two_pass(task, folder, view)
                    except LearnError as err:  # a declared colour no learnt instance shows
                        refused.append(f"seed {args.seed + k}: {err}")
                        rows[kind].append((0, 0))
                        continue
                else:
                    g = ground_exact(
                        program,
                        task.plan_set,
                        symmetry=symmetry,
                        evidence_with=appearance_evidence(declared, [view])
                        if kind == "colours"
                        else None,
                    )
                if kind == "colours":
                    times.append(time.process_time() - t0)
                rows[kind].append((int(g.details["map_ties"]), int(g.details["map_orbits"])))
                ok = True
                for j, s in enumerate(g.plan):
                    if s.looks_at == "object":
                        tx, ty = truth.targets_m[j]
                        obj = min(
                            scene.objects,
                            key=lambda n: (
                                (scene.objects[n].xy_m[0] - tx) ** 2
                                + (scene.objects[n].xy_m[1] - ty) ** 2
                            ),
                        )
                        ok &= declared.get(s.object) == true_colour[obj]
                right[kind] += ok
    n = args.demos
    print(f"demos: {n} (seeds {args.seed}-{args.seed + n - 1})")
    print("| evidence | MAP class, raw plans (median; sizes) | one orbit | names right |")
    print("|---|---|---|---|")
    for kind in kinds:
        ties = [t for t, _ in rows[kind]]
        one = sum(o == 1 for _, o in rows[kind])
        orbits = sorted({o for _, o in rows[kind]})
        print(
            f"| {kind} | {statistics.median(ties):g}; {sorted(set(ties))} | "
            f"{one}/{n} = {one / n:.1%} (orbits {orbits}) | {right[kind]}/{n} = {right[kind] / n:.1%} |"
        )
    print("target: one orbit with colours in >= 95% of demos")
    print(f"two-pass refused (counted as misses): {len(refused)}")
    for line in refused:
        print(f"  {line}")
    print(f"grounding with colours: median {statistics.median(times):.2f} s CPU per demo")


if __name__ == "__main__":
    main()
