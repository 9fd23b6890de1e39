"""Names from appearance: does seeing the colours shrink sort-6's MAP class?

Run: ``python benchmarks/bench_names.py [--demos 20]`` (needs ``pip install -e '.[sim]'``).

For each seed: ``glide simulate`` a sort-6 demonstration (2 glances per pick, 2
distractors), render the scene it writes with pybullet's camera (a static camera
65 degrees above the table), and ground it with ``exact`` twice: on gaze alone,
and with the colours the problem declares (``cube-colour``, ``bin-colour``) matched
to what instance learning sees at each step's segment
(:mod:`glide_plan.names_from_appearance`). The MAP class is every plan tied with
the MAP plan (same grouping of steps into instances and the same score, to 1e-9).

Figures: the class size on gaze alone (16 in sort-6: two pairs of bins and two pairs
of same-colour cubes swap names); with colours, raw, and counted as distinct
executions (plans that differ only by swapping two symbols of the same declared
colour, blue-1 and blue-2, are one); and how often every pick of the MAP plan names
a cube of the colour that stood where the person looked.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import cv2

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from glide_plan.backends.scene_render import Box, oblique_camera, render_boxes  # noqa: E402
from glide_plan.demos import simulate_demo  # noqa: E402
from glide_plan.grounder import load_fixations  # noqa: E402
from glide_plan.names_from_appearance import appearance_evidence, declared_colours_of  # noqa: E402
from glide_plan.palette import PALETTE  # noqa: E402
from glide_plan.task import load_task  # noqa: E402
from grounding.demo import read_scene, read_truth  # noqa: E402
from grounding.exact import ground_exact  # noqa: E402
from grounding.instances import SegmentSummary  # noqa: E402
from grounding.plan_posterior import InstanceEvidence, plan_posterior  # noqa: E402
from grounding.simulate import SimConfig  # noqa: E402
from perception.instance_learning import View  # noqa: E402
from perception.table import CircleTable  # noqa: E402

DOMAIN = ROOT / "domains" / "sort" / "domain.pddl"
PROBLEM = ROOT / "domains" / "sort" / "problems" / "sort-6.pddl"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--demos", type=int, default=20)
    parser.add_argument("--seed", type=int, default=100)
    args = parser.parse_args()
    task = load_task(DOMAIN, PROBLEM)
    declared = declared_colours_of(task)
    print(
        f"declared colours: {len(declared)} symbols ({', '.join(sorted(set(declared.values())))})"
    )
    cam = oblique_camera(1.6, 65, -90, 640, 480, 50)
    gaze, raw, distinct, right = [], [], [], 0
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
            boxes = [
                Box(n, o.xy_m, o.size_m, PALETTE[o.colour or "blue"][:3])
                for n, o in scene.objects.items()
            ]
            view = View(render_boxes(boxes, cam).image_bgr, cam, f"demo {k}")
            program = load_fixations(folder / "fixations.csv", CircleTable(0.6))
            base = ground_exact(program, task.plan_set)
            gaze.append(int(base.details["map_class_size"]))
            captured: list[InstanceEvidence] = []
            hook = appearance_evidence(declared, [view])

            def keep(
                ev: InstanceEvidence,
                summary: SegmentSummary,
                hook: Callable[[InstanceEvidence, SegmentSummary], InstanceEvidence] = hook,
                captured: list[InstanceEvidence] = captured,
            ) -> InstanceEvidence:
                out = hook(ev, summary)
                captured.append(out)
                return out

            t0 = time.perf_counter()
            seen = ground_exact(program, task.plan_set, evidence_with=keep)
            times.append(time.perf_counter() - t0)
            plan = seen.plan
            post = plan_posterior(
                task.plan_set, len(plan), captured[-1], top_k=64, same_groups_as=plan
            )
            best = post.top[0].score
            tied = [p for p in post.top if p.score >= best - 1e-9]
            raw.append(len(tied))
            canon = {
                tuple(
                    (
                        s.action,
                        declared.get(s.object, s.object),
                        declared.get(s.location, s.location),
                    )
                    for s in p.steps
                )
                for p in tied
            }
            distinct.append(len(canon))
            truth = read_truth(folder / "truth.json")
            true_colour = {n: o.colour for n, o in scene.objects.items()}
            # every pick of the MAP plan names a cube of the colour standing where it looked
            ok = True
            for j, s in enumerate(plan):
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
            right += ok
            cv2.imwrite(str(Path(tmp) / f"view-{k}.png"), view.image_bgr)
    n = len(raw)
    print(f"demos: {n}")
    print(
        f"MAP class on gaze alone: median {statistics.median(gaze)} plans (sizes {sorted(set(gaze))})"
    )
    print(
        f"MAP class with colours: median {statistics.median(raw)} plans (sizes {sorted(set(raw))})"
    )
    print(
        f"  shrunk to 1 plan: {sum(r == 1 for r in raw)}/{n} = {sum(r == 1 for r in raw) / n:.0%}"
    )
    print(
        f"  as distinct executions (same-colour symbols swapped = one): 1 in {sum(d == 1 for d in distinct)}/{n} = {sum(d == 1 for d in distinct) / n:.0%}   (target >= 95%)"
    )
    print(f"MAP plan names every picked cube by its true colour: {right}/{n} = {right / n:.0%}")
    print(f"grounding with colours: median {statistics.median(times):.2f} s per demo")


if __name__ == "__main__":
    main()
