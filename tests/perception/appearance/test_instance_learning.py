"""Instance learning on a real rendered table top (pybullet's camera, its segmentation as truth)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from support.scene_render import Box, Lighting, oblique_camera, render_boxes

from perception.appearance.colour_classes import COLOUR_CLASSES, colour_classes
from perception.appearance.crops import AppearanceError
from perception.appearance.instance_appearance import View
from perception.appearance.instance_learning import InstanceLearner
from perception.appearance.static_camera import camera_file_text, read_camera_file, read_image
from perception.errors import InputFileError

BOXES = [
    Box("red-1", (0.20, -0.15), 0.065, (0.9, 0.1, 0.1), 0.3),
    Box("blue-1", (-0.20, 0.10), 0.06, (0.1, 0.2, 0.9)),
    Box("blue-2", (-0.11, 0.13), 0.05, (0.15, 0.3, 0.85), 0.5),  # a similar neighbour
    Box("green-1", (0.05, 0.25), 0.07, (0.1, 0.7, 0.2)),
]
EMPTY_XY = (0.25, 0.25)


def fixations_of(xy: tuple[float, float], rng: np.random.Generator) -> np.ndarray:
    offset = rng.normal(0, 0.012, 2)
    return np.asarray(xy) + offset + rng.normal(0, 0.005, (30, 2))


@pytest.fixture(scope="module")
def scene() -> tuple[View, dict[str, np.ndarray], np.ndarray]:
    cam = oblique_camera(1.3, 60, -70, 320, 240, 50)
    shot = render_boxes(BOXES, cam, Lighting(shadow=True))
    rng = np.random.default_rng(3)
    fx = {b.name: fixations_of(b.xy_m, rng) for b in BOXES[:2] + BOXES[3:]}
    fx["bin"] = fixations_of(EMPTY_XY, rng)
    return View(shot.image_bgr, cam, "scene.png"), fx, shot.body_of_px


def test_each_instance_is_learnt_with_its_colour_mask_and_size(
    scene: tuple[View, dict[str, np.ndarray], np.ndarray],
) -> None:
    view, fx, body = scene
    learner = InstanceLearner().fit(fx, [view])
    assert learner.background_.shape[1] == 4
    for i, box in enumerate(BOXES):
        if box.name not in fx:
            continue
        app = learner.appearances_[box.name]
        assert app.status == "learnt"
        assert app.colour == box.name.split("-")[0]
        truth = body == i
        iou = (app.masks[0] & truth).sum() / (app.masks[0] | truth).sum()
        assert iou > 0.9, box.name
        assert app.size_m == pytest.approx(box.size_m, abs=0.01)
        assert app.mean_crop_bgr.shape == (64, 64, 3)
        assert sum(app.colour_probs.values()) == pytest.approx(1.0)
    assert learner.appearances_["bin"].status == "no-object"


def test_a_learnt_instance_is_found_again_after_a_move(
    scene: tuple[View, dict[str, np.ndarray], np.ndarray],
) -> None:
    view, fx, _ = scene
    learner = InstanceLearner().fit(fx, [view])
    moved = [
        Box(b.name, (b.xy_m[0] + 0.03, b.xy_m[1] - 0.02), b.size_m, b.rgb, b.yaw_rad + 0.2)
        for b in BOXES
    ]
    view2 = View(render_boxes(moved, view.camera, Lighting(shadow=True)).image_bgr, view.camera)
    for i in (0, 1, 3):
        found = learner.detect(BOXES[i].name, view2, np.median(fx[BOXES[i].name], axis=0))
        assert found.status == "found"
        assert np.hypot(*(found.table_xy_m - moved[i].xy_m)) < 0.01
    # nothing of its colour near an empty spot
    assert learner.detect("red-1", view2, (-0.3, -0.3), radius_m=0.08).status == "not-found"
    with pytest.raises(AppearanceError, match="instance 'bin' showed no object"):
        learner.detect("bin", view2, EMPTY_XY)


def test_errors_are_one_line() -> None:
    cam = oblique_camera(1.3, 60, -70, 320, 240, 50)
    view = View(np.zeros((240, 320, 3), np.uint8), cam, "black.png")
    with pytest.raises(AppearanceError, match="not fitted yet"):
        InstanceLearner().detect("x", view, (0.0, 0.0))
    with pytest.raises(
        AppearanceError, match=r"instance 'far': all its 5 crops fall outside the image"
    ):
        InstanceLearner().fit({"far": np.full((5, 2), 5.0)}, [view])
    with pytest.raises(AppearanceError, match=r"bad.png: expected a BGR uint8 image"):
        InstanceLearner().fit({"a": np.zeros((3, 2))}, [View(np.zeros((240, 320)), cam, "bad.png")])
    with pytest.raises(AppearanceError, match="instance 'a' has no grounded fixations"):
        InstanceLearner().fit({"a": np.full((3, 2), np.nan)}, [view])


def test_colour_classes_name_pure_colours() -> None:
    bgr = np.array(
        [[[0, 0, 230], [0, 200, 230], [0, 200, 0], [230, 0, 0], [255, 255, 255], [10, 10, 10]]],
        np.uint8,
    )
    names = [COLOUR_CLASSES[c] for c in colour_classes(bgr)[0]]
    assert names == ["red", "yellow", "green", "blue", "white", "black"]


def test_camera_file_round_trip_and_forms(tmp_path: Path) -> None:
    cam = oblique_camera(1.3, 60, -70, 320, 240, 50)
    path = tmp_path / "camera.toml"
    path.write_text(camera_file_text(cam))
    read = read_camera_file(path).camera
    np.testing.assert_allclose(read.world_from_camera, cam.world_from_camera, atol=1e-8)
    pts = np.array([[0.1, 0.2, 0.0]])
    np.testing.assert_allclose(read.project(pts), cam.project(pts), atol=1e-5)
    # OpenCV's solvePnP form: the table in the camera frame
    import cv2

    camera_from_table = np.linalg.inv(cam.world_from_camera)
    rvec, _ = cv2.Rodrigues(camera_from_table[:3, :3])
    pnp = tmp_path / "pnp.json"
    intrinsics = {
        "width_px": 320,
        "height_px": 240,
        "fx_px": cam.fx_px,
        "fy_px": cam.fy_px,
        "cx_px": cam.cx_px,
        "cy_px": cam.cy_px,
    }
    pose = {"rvec": rvec.ravel().tolist(), "tvec": camera_from_table[:3, 3].tolist()}
    pnp.write_text(json.dumps({"intrinsics": intrinsics, "pose": pose}))
    np.testing.assert_allclose(
        read_camera_file(pnp).camera.world_from_camera, cam.world_from_camera, atol=1e-6
    )


def test_bad_camera_files_and_images(tmp_path: Path) -> None:
    cam = oblique_camera(1.3, 60, -70, 320, 240, 50)
    text = camera_file_text(cam)
    sheared = tmp_path / "sheared.toml"
    sheared.write_text(
        text.replace("table_from_camera = [[", "table_from_camera = [[1.5, 0, 0, 0], [")
    )
    with pytest.raises(
        InputFileError, match=r"sheared.toml: camera file: pose.table_from_camera must be 4x4"
    ):
        read_camera_file(sheared)
    scaled = cam.world_from_camera.copy()
    scaled[:3, :3] *= 1.1
    bad = tmp_path / "scaled.toml"
    bad.write_text(
        camera_file_text(type(cam)(320, 240, cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px, scaled))
    )
    with pytest.raises(
        InputFileError, match=r"scaled.toml: camera file: pose.table_from_camera is not rigid"
    ):
        read_camera_file(bad)
    missing = tmp_path / "nofx.toml"
    missing.write_text(
        "\n".join(line for line in text.splitlines() if not line.startswith("fx_px"))
    )
    with pytest.raises(InputFileError, match=r"nofx.toml: camera file has no intrinsics.fx_px"):
        read_camera_file(missing)
    junk = tmp_path / "scene.png"
    junk.write_bytes(b"not a png")
    with pytest.raises(InputFileError, match=r"scene.png: image cannot be read"):
        read_image(junk)
