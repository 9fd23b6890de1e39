"""``glide learn`` on a real rendered scene of the bundled tower-5 example."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import pytest
from support.cli import CliRun, run_glide
from support.paths import ROOT
from support.scene_render import Box, oblique_camera, render_boxes

import glide_plan as glide
from glide_plan.execution.backends.pybullet_world import COLOURS
from glide_plan.learning.learnt_file import LearntAppearances
from grounding.demos.demo_folder import read_scene
from perception.appearance.static_camera import camera_file_text

EXAMPLE = ROOT / "examples" / "tower-5"


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("learn")
    task = glide.load_task(
        ROOT / "domains" / "tower" / "domain.pddl",
        ROOT / "domains" / "tower" / "problems" / "tower-5.pddl",
    )
    result = glide.ground(task, EXAMPLE / "fixations.csv", glide.CircleTable(0.6))
    glide.write_grounded(folder / "grounded.json", result)
    scene = read_scene(EXAMPLE / "scene.json")
    boxes = [
        Box(n, o.xy_m, o.size_m, COLOURS[o.colour or "blue"][:3]) for n, o in scene.objects.items()
    ]
    cam = oblique_camera(1.6, 65, -90, 480, 360, 50)
    cv2.imwrite(str(folder / "scene.png"), render_boxes(boxes, cam).image_bgr)
    (folder / "camera.toml").write_text(camera_file_text(cam))
    far = cam.world_from_camera.copy()
    far[:3, 3] += (5.0, 0.0, 0.0)  # looks at the floor beside the table
    (folder / "elsewhere.toml").write_text(
        camera_file_text(type(cam)(480, 360, cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px, far))
    )
    return {
        "grounded": folder / "grounded.json",
        "image": folder / "scene.png",
        "camera": folder / "camera.toml",
        "elsewhere": folder / "elsewhere.toml",
        "fixations": EXAMPLE / "fixations.csv",
        "folder": folder,
    }


def learn(
    inputs: dict[str, Path],
    out: Path,
    *extra: str,
    camera: str = "camera",
    image: Path | None = None,
) -> CliRun:
    return run_glide(
        "learn",
        str(inputs["grounded"]),
        "--image",
        str(image or inputs["image"]),
        "--camera",
        str(inputs[camera]),
        "--fixations",
        str(inputs["fixations"]),
        "--out",
        str(out),
        *extra,
    )


def test_learn_writes_appearances_crops_and_the_figure(
    inputs: dict[str, Path], tmp_path: Path
) -> None:
    out = tmp_path / "learnt"
    result = learn(inputs, out)
    assert result.returncode == 0, result.stderr
    model = LearntAppearances.model_validate_json((out / "appearances.json").read_text())
    scene = read_scene(EXAMPLE / "scene.json")
    for name, obj in scene.objects.items():
        inst = model.instances[name]
        assert inst.status == "learnt"
        assert inst.colour == obj.colour
        assert inst.size_m == pytest.approx(obj.size_m, abs=0.01)
        assert (out / str(inst.mean_crop)).exists()
        assert inst.crops and all((out / c).exists() for c in inst.crops)
    assert model.instances["building-area"].status == "no-object"
    # the goal: all five cubes stacked on the building area, levels 0..4
    assert sorted(g.level for g in model.goal) == [0, 1, 2, 3, 4]
    image = cv2.imread(str(out / "learnt.png"))
    assert image is not None and image.shape[1] > 800
    schema = json.loads((out / "appearances.schema.json").read_text())
    assert "instances" in schema["properties"]
    assert "learnt 5 of 6 instances from 1 image" in result.stderr


def test_declared_colours_must_be_seen(inputs: dict[str, Path], tmp_path: Path) -> None:
    attrs = tmp_path / "attributes.toml"
    attrs.write_text('[colour]\nblue-1 = "blue"\nred-1 = "purple"\n')
    out = tmp_path / "learnt"
    result = learn(inputs, out, "--attributes", str(attrs))
    assert result.returncode == 1
    assert "'red-1' is declared 'purple' but no instance looks purple" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize(
    ("case", "message"),
    [
        ("unreadable image", r"scene-bad.png: image cannot be read"),
        ("crops outside", r"instance 'blue-1': all its \d+ crops fall outside the image"),
        ("non-rigid camera", r"camera file: pose.table_from_camera is not rigid"),
        ("missing intrinsics", r"camera file has no intrinsics.cy_px"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(
    inputs: dict[str, Path], tmp_path: Path, case: str, message: str
) -> None:
    import re

    out = tmp_path / "learnt"
    image = None
    camera = "camera"
    if case == "unreadable image":
        image = tmp_path / "scene-bad.png"
        image.write_bytes(b"\x89PNG but truncated")
    elif case == "crops outside":
        camera = "elsewhere"
    else:
        text = inputs["camera"].read_text()
        if case == "non-rigid camera":
            text = text.replace(
                "table_from_camera = [[",
                "table_from_camera = [[2.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\nunused = [[",
            )
        else:
            text = "\n".join(line for line in text.splitlines() if not line.startswith("cy_px"))
        bad = tmp_path / "bad.toml"
        bad.write_text(text)
        inputs = {**inputs, "bad": bad}
        camera = "bad"
    result = learn(inputs, out, camera=camera, image=image)
    assert result.returncode == 1, result.stderr
    line = result.stderr.strip()
    assert line.startswith("glide: ") and len(line.splitlines()) == 1
    assert re.search(message, line), line
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".learnt")]


def test_the_plans_fixations_are_found_or_asked_for(
    inputs: dict[str, Path], tmp_path: Path
) -> None:
    data = json.loads(inputs["grounded"].read_text())
    data["fixations"]["source"] = "nowhere/fixations.csv"
    moved = tmp_path / "grounded.json"
    moved.write_text(json.dumps(data))
    out = tmp_path / "learnt"
    r = run_glide(
        "learn",
        str(moved),
        "--image",
        str(inputs["image"]),
        "--camera",
        str(inputs["camera"]),
        "--out",
        str(out),
    )
    assert r.returncode == 1
    assert r.stderr.strip() == (
        f"glide: {moved}: the fixation program the plan was grounded from "
        "(nowhere/fixations.csv) is not found from here nor beside the plan: give --fixations"
    )
    assert not out.exists()
