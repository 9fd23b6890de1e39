"""sort-6 with its declared colours and a rendered image: names told apart by appearance."""

from __future__ import annotations

from support.paths import DOMAINS, ROOT
from support.scene_render import Box, oblique_camera, render_boxes

from glide_plan.execution.palette import PALETTE
from glide_plan.jobs.ground_demo import load_fixations
from glide_plan.learning.names_from_appearance import appearance_evidence, declared_colours_of
from glide_plan.task.loading import load_task
from grounding.demos.demo_folder import read_scene
from grounding.methods.exact import ground_exact
from grounding.model.instances import SegmentSummary
from grounding.posterior.plan_posterior import InstanceEvidence, plan_posterior
from perception.appearance.instance_appearance import View
from perception.geometry.table import CircleTable

EXAMPLE = ROOT / "examples" / "sort-6"


def test_colours_shrink_the_map_class_of_sort6() -> None:
    task = load_task(
        DOMAINS / "sort" / "domain.pddl", DOMAINS / "sort" / "problems" / "sort-6.pddl"
    )
    declared = declared_colours_of(task)
    assert declared["blue-1"] == "blue" and declared["red-bin"] == "red" and len(declared) == 10
    scene = read_scene(EXAMPLE / "scene.json")
    cam = oblique_camera(1.6, 65, -90, 480, 360, 50)
    boxes = [
        Box(n, o.xy_m, o.size_m, PALETTE[o.colour or "blue"][:3]) for n, o in scene.objects.items()
    ]
    view = View(render_boxes(boxes, cam).image_bgr, cam)
    program = load_fixations(EXAMPLE / "fixations.csv", CircleTable(0.6))
    gaze = ground_exact(program, task.plan_set)
    assert gaze.details["map_class_size"] == 16
    hook = appearance_evidence(declared, [view])
    built: list[InstanceEvidence] = []

    def keep(ev: InstanceEvidence, summary: SegmentSummary) -> InstanceEvidence:
        built.append(hook(ev, summary))
        return built[-1]

    seen = ground_exact(program, task.plan_set, evidence_with=keep)
    post = plan_posterior(
        task.plan_set, len(seen.plan), built[-1], top_k=32, same_groups_as=seen.plan
    )
    best = post.top[0].score
    tied = [p for p in post.top if p.score >= best - 1e-9]
    # only the two same-colour pairs (blue-1/blue-2, red-1/red-2) can still swap names
    assert len(tied) == 4
    assert {tuple(declared.get(s.object, s.object) for s in p.steps) for p in tied} == {
        tuple(declared.get(s.object, s.object) for s in seen.plan)
    }
    # every pick names a cube of the colour standing where the person looked
    for j, step in enumerate(seen.plan):
        if step.looks_at == "object":
            here = seen.summary.mean_m[j]
            obj = min(
                scene.objects,
                key=lambda n: sum(
                    (a - b) ** 2 for a, b in zip(scene.objects[n].xy_m, here, strict=True)
                ),
            )
            assert declared[step.object] == scene.objects[obj].colour, j
