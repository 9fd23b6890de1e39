"""The executor's camera finds an instance within its grounded uncertainty before a pick."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest
from support.cli import run_glide
from support.paths import DOMAINS, ROOT

from glide_plan.execution.backends.run_loop import UNCERTAINTY_GATE, associate_within
from glide_plan.execution.targets import TargetPlan, make_targets, parse_table_pose, sizes_of
from grounding.demos.demo_folder import read_scene
from grounding.report.grounded_plan import read_grounded
from perception.appearance.crops import Blob

os.environ.setdefault("MUJOCO_GL", "egl")


def _blob(u: float, v: float) -> Blob:
    return Blob((u, v), 400.0, np.array([200.0, 40.0, 40.0]))


def test_each_guess_is_matched_within_its_own_radius() -> None:
    """A guess 90 px off its blob is matched with a 100 px radius and not with 60 px."""
    blobs = [_blob(100.0, 100.0), _blob(400.0, 100.0)]
    guesses = [(190.0, 100.0), (400.0, 190.0)]
    assert associate_within(guesses, blobs, [100.0, 60.0]) == [0, None]
    assert associate_within(guesses, blobs, [60.0, 100.0]) == [None, 1]
    # one blob per instance: two guesses near one blob, the nearer takes it
    assert associate_within([(100.0, 110.0), (100.0, 130.0)], blobs[:1], [50.0, 50.0]) == [
        0,
        None,
    ]
    assert associate_within([], blobs, []) == []


def _tower_plan(tmp_path: Path) -> TargetPlan:
    out = tmp_path / "tower-5.json"
    done = run_glide(
        "ground",
        ROOT / "examples" / "tower-5" / "fixations.csv",
        "--domain",
        DOMAINS / "tower" / "domain.pddl",
        "--problem",
        DOMAINS / "tower" / "problems" / "tower-5.pddl",
        "--table-radius",
        "0.6",
        "--out",
        out,
    )
    assert done.returncode == 0, done.stderr
    grounded = read_grounded(out)
    return make_targets(grounded, parse_table_pose(None), sizes_of(grounded))


def _last_pick_moved(
    plan: TargetPlan, scene_path: Path, off_m: float, sigma_m: float
) -> TargetPlan:
    """The plan with its last pick target moved ``off_m`` away from every other object."""
    scene = read_scene(scene_path)
    world_from_table = np.asarray(plan.world_from_table)
    k = max(i for i, t in enumerate(plan.targets) if t.kind == "pick")
    last = plan.targets[k]
    p = last.pose.pose.position
    others = [
        (world_from_table @ [o.xy_m[0], o.xy_m[1], 0.0, 1.0])[:2]
        for n, o in scene.objects.items()
        if n != last.object
    ]

    def clearance(a: float) -> float:
        xy = np.array([p.x + off_m * math.cos(a), p.y + off_m * math.sin(a)])
        return min(float(np.linalg.norm(xy - o)) for o in others)

    angle = max(np.linspace(0, 2 * math.pi, 16, endpoint=False), key=clearance)
    pose = last.pose.pose.model_copy(
        update={
            "position": p.model_copy(
                update={"x": p.x + off_m * math.cos(angle), "y": p.y + off_m * math.sin(angle)}
            )
        }
    )
    moved = last.model_copy(
        update={"pose": last.pose.model_copy(update={"pose": pose}), "sigma_m": sigma_m}
    )
    return plan.model_copy(update={"targets": [*plan.targets[:k], moved, *plan.targets[k + 1 :]]})


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["mujoco", "pybullet"])
def test_a_last_cube_grounded_12_cm_off_is_found_within_its_uncertainty(
    backend: str, tmp_path: Path
) -> None:
    """The last cube's pick target 12 cm off: found with a 2 cm sigma, missed with none."""
    pytest.importorskip(backend)
    from glide_plan.execution.backends import get_backend

    scene_path = ROOT / "examples" / "tower-5" / "scene.json"
    plan = _tower_plan(tmp_path)
    run = get_backend(backend)
    # 10 cm search radius + 3 sigma: 16 cm with a 2 cm sigma, 10 cm with none
    assert UNCERTAINTY_GATE == 3.0
    found = run(_last_pick_moved(plan, scene_path, 0.12, 0.02), read_scene(scene_path), {})
    assert found.success, [o.message for o in found.steps]
    assert "camera moved the target by 1" in found.steps[-2].message
    missed = run(_last_pick_moved(plan, scene_path, 0.12, 0.0), read_scene(scene_path), {})
    assert not missed.success
    assert missed.steps[-2].message.startswith(("grasp:", "lift:")), missed.steps[-2].message
