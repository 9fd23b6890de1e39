"""``glide learn --frames``: eye-tracker scene frames from a camera moving like a head.

The bundled tower-5 example is rendered by pybullet's camera from a head that stands
where the simulated person stands (0.75 m in front of the table's centre, eyes 0.8 m
above it), turns towards each gaze point with a lag and a wobble, and records at
5 Hz. The scene is rendered as it was at the start (the cubes stay put in the frames;
the crops come from the looks before each cube is picked, so this is what they show).
Each fixation is projected into the frame nearest its time, as with a real tracker.
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import cv2
import numpy as np
import pytest
from support.cli import CliRun, run_glide
from support.paths import ROOT
from support.scene_render import Box, render_boxes

import glide_plan as glide
from glide_plan.execution.backends.pybullet_world import COLOURS
from glide_plan.learning.learnt_file import LearntAppearances
from grounding.demos.demo_folder import read_scene
from perception.appearance.scene_frames import frames_csv_text
from perception.geometry.camera import PinholeCamera


def cli(*args: object) -> CliRun:
    """``glide ARGS`` in this process, paths and numbers given as they are."""
    return run_glide(*(str(a) for a in args))


EXAMPLE = ROOT / "examples" / "tower-5"
W, H, FOV_DEG = 480, 360, 60.0


def head_camera(eye: np.ndarray, target: np.ndarray) -> PinholeCamera:
    """A camera at ``eye`` looking at ``target`` (OpenCV axes, y down), table frame."""
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, y, z])
    pose[:3, 3] = eye
    f = (H / 2) / np.tan(np.radians(FOV_DEG) / 2)
    return PinholeCamera(W, H, f, f, (W - 1) / 2, (H - 1) / 2, pose)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("frames")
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
    with (EXAMPLE / "fixations.csv").open() as fh:
        rows = [(float(r["t"]), float(r["x"]), float(r["y"])) for r in csv.DictReader(fh)]
    t = np.array([r[0] for r in rows])
    xy = np.array([r[1:] for r in rows])
    frames_dir = folder / "frames"
    frames_dir.mkdir()
    rng = np.random.default_rng(3)
    look = np.array([0.0, 0.0])
    listed = []
    for k, t_s in enumerate(np.arange(t[0], t[-1], 0.2)):
        i = int(np.searchsorted(t, t_s - 0.15))  # the head lags the eyes by 150 ms
        if np.isfinite(xy[min(i, len(xy) - 1)]).all():
            look = 0.5 * look + 0.5 * xy[min(i, len(xy) - 1)]  # and turns smoothly
        eye = np.array([0.0, -0.75, 0.8]) + rng.normal(0.0, 0.02, 3)  # body sway
        target = np.array([*(look + rng.normal(0.0, 0.05, 2)), 0.0])  # head != gaze
        cam = head_camera(eye, target)
        name = f"frame-{k:04d}.png"
        cv2.imwrite(str(frames_dir / name), render_boxes(boxes, cam).image_bgr)
        listed.append((name, float(t_s), cam.world_from_camera))
    (frames_dir / "frames.csv").write_text(frames_csv_text(listed))
    cam0 = head_camera(np.array([0.0, -0.75, 0.8]), np.zeros(3))
    (frames_dir / "camera.toml").write_text(
        "[intrinsics]\n"
        f"width_px = {W}\nheight_px = {H}\nfx_px = {cam0.fx_px}\nfy_px = {cam0.fy_px}\n"
        f"cx_px = {cam0.cx_px}\ncy_px = {cam0.cy_px}\n"
    )
    return {"grounded": folder / "grounded.json", "frames": frames_dir, "folder": folder}


def learn_frames(inputs: dict[str, Path], frames: Path, out: Path) -> tuple[int, str]:
    r = cli(
        "learn",
        inputs["grounded"],
        "--frames",
        frames,
        "--fixations",
        EXAMPLE / "fixations.csv",
        "--out",
        out,
    )
    return r.returncode, r.stderr


def test_learns_every_cube_from_head_frames(inputs: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "learnt"
    code, err = learn_frames(inputs, inputs["frames"], out)
    assert code == 0, err
    model = LearntAppearances.model_validate_json((out / "appearances.json").read_text())
    scene = read_scene(EXAMPLE / "scene.json")
    for name, obj in scene.objects.items():
        inst = model.instances[name]
        assert inst.status == "learnt", name
        assert inst.colour == obj.colour, name
        assert inst.size_m == pytest.approx(obj.size_m, abs=0.015), name
        # crops from several frames, each at its own head pose
        assert inst.n_crops_used >= 3, name
    assert model.instances["building-area"].status == "no-object"
    # only frames near grounded fixations were read, each with its own pose
    assert 5 < len(model.images) < 80
    assert len({i.image for i in model.images}) == len(model.images)


def _broken(inputs: dict[str, Path], tmp_path: Path, edit: str) -> Path:
    bad = tmp_path / "frames"
    bad.mkdir()
    for f in inputs["frames"].iterdir():
        (bad / f.name).symlink_to(f)
    text = (inputs["frames"] / "frames.csv").read_text()
    (bad / "frames.csv").unlink()
    if edit == "non-rigid":
        lines = text.splitlines()
        cells = lines[1].split(",")
        cells[-1] = str(2 * float(cells[-1]) + 1.0)  # a quaternion of length != 1
        lines[1] = ",".join(cells)
        text = "\n".join(lines) + "\n"
    elif edit == "column":
        text = text.replace(",qw", ",q4", 1)
    elif edit == "clock":
        lines = text.splitlines()
        out_lines = [lines[0]]
        for line in lines[1:]:
            cells = line.split(",")
            cells[1] = str(float(cells[1]) + 1000.0)  # frames on another clock
            out_lines.append(",".join(cells))
        text = "\n".join(out_lines) + "\n"
    (bad / "frames.csv").write_text(text)
    if edit == "intrinsics":
        (bad / "camera.toml").unlink()
        (bad / "camera.toml").write_text("[intrinsics]\nwidth_px = 480\nheight_px = 360\n")
    return bad


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ("non-rigid", r"frames.csv: frames.csv line 2: the camera pose is not rigid"),
        ("column", r"frames.csv: frames.csv lacks the column\(s\) qw"),
        ("intrinsics", r"camera.toml: camera file has no intrinsics.fx_px"),
        ("clock", r"no scene frame within 0.1 s of the grounded fixations"),
    ],
)
def test_bad_frames_are_one_line(
    inputs: dict[str, Path], tmp_path: Path, edit: str, message: str
) -> None:
    out = tmp_path / "learnt"
    code, err = learn_frames(inputs, _broken(inputs, tmp_path, edit), out)
    assert code == 1
    line = err.strip()
    assert line.startswith("glide: ") and len(line.splitlines()) == 1, err
    assert re.search(message, line), line
    assert not out.exists()
