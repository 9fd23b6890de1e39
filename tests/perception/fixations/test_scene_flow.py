"""Head rotation from the scene video's optic flow, and ``--fixations vendor-like-flow``.

The videos are a few frames written with ``cv2.VideoWriter``: a textured far scene seen
by a camera that turns at a known rate (each frame the scene image warped by the
rotation's homography ``K R K^-1``; Neon's lens shape without its distortion).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from glide_plan.cli.app import app
from perception.errors import OptionError
from perception.fixations.agreement import agreement
from perception.fixations.head_motion import NEON_IVAT, detect_ivat
from perception.fixations.scene_flow import (
    OPTIC_FLOW_SENSOR,
    FlowOptions,
    fit_rotation,
    robust_rotation,
    scene_flow,
)
from perception.geometry.camera import CameraModel
from perception.recordings.import_demo import detect_fixations
from perception.recordings.neon import read_cloud_timeseries

REC = Path(__file__).resolve().parents[2] / "data" / "recordings"
#: Neon's scene camera size with a round focal length and no distortion.
CAMERA = CameraModel(
    1600, 1200, np.array([[888.0, 0, 800.0], [0, 888.0, 600.0], [0, 0, 1]]), np.zeros(5)
)
FPS = 30.0
TURN_DEG_S = 90.0
TURN_S = 0.3
START_NS = 1_700_000_000_000_000_000


def _scene(size: tuple[int, int]) -> np.ndarray:
    """A grey far scene with blobs and edges at several scales, ``(H, W)`` uint8."""
    rng = np.random.default_rng(3)
    w, h = size
    coarse = cv2.resize(rng.normal(0, 1, (h // 16, w // 16)), (w, h), interpolation=cv2.INTER_CUBIC)
    fine = cv2.GaussianBlur(rng.normal(0, 1, (h, w)), (0, 0), 1.5)
    img = 128 + 40 * coarse + 60 * fine
    for _ in range(60):
        c = rng.uniform([0, 0], [w, h]).astype(int)
        cv2.circle(
            img, (int(c[0]), int(c[1])), int(rng.integers(3, 12)), float(rng.uniform(0, 255)), -1
        )
    return np.clip(img, 0, 255).astype(np.uint8)


def _world_from_camera(t_s: np.ndarray) -> np.ndarray:
    """The camera yaws (about its y axis) at TURN_DEG_S for TURN_S, then holds."""
    yaw = np.radians(TURN_DEG_S) * np.minimum(t_s, TURN_S)
    return np.asarray(Rotation.from_rotvec(np.outer(yaw, [0.0, 1.0, 0.0])).as_matrix())


def _frames(camera: CameraModel, frame_t_s: np.ndarray) -> list[np.ndarray]:
    """Frames of the turning camera: the scene (a wider camera at rest) warped by rotation."""
    wide = (2 * camera.width_px, 2 * camera.height_px)
    k0 = camera.camera_matrix.copy()
    k0[0, 2] += camera.width_px / 2
    k0[1, 2] += camera.height_px / 2
    scene = _scene(wide)
    k_inv = np.linalg.inv(camera.camera_matrix)
    noise = np.random.default_rng(4)
    out = []
    for rot in _world_from_camera(frame_t_s):
        m = k0 @ rot @ k_inv  # this frame's pixel -> the scene's pixel
        sensor = noise.normal(0.0, 2.0, (camera.height_px, camera.width_px))  # no two alike
        seen = cv2.warpPerspective(
            scene, m, (camera.width_px, camera.height_px),
            flags=cv2.WARP_INVERSE_MAP | cv2.INTER_LINEAR,
        )  # fmt: skip
        out.append(np.clip(seen + sensor, 0, 255).astype(np.uint8))
    return out


def _frame_times(duration_s: float) -> np.ndarray:
    jitter = np.random.default_rng(5).uniform(-0.002, 0.002, int(duration_s * FPS))
    t = np.arange(int(duration_s * FPS)) / FPS + jitter
    t[0] = 0.0
    return t


def test_fit_rotation_recovers_a_rotation_and_ransac_ignores_outliers() -> None:
    rng = np.random.default_rng(0)
    rot = Rotation.from_rotvec([0.02, -0.05, 0.01]).as_matrix()
    b = rng.normal(0, 1, (60, 3)) + np.array([0.0, 0.0, 3.0])
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    a = b @ rot.T
    np.testing.assert_allclose(fit_rotation(a, b), rot, atol=1e-12)
    a[:15] = np.roll(a[:15], 1, axis=0)  # a quarter of the tracks wrong (a moving hand)
    got, inliers = robust_rotation(a, b, 0.6, 40, np.random.default_rng(1))
    assert inliers[15:].all() and not inliers[:15].any()
    np.testing.assert_allclose(got, rot, atol=1e-9)


def test_flow_measures_the_cameras_rotation_rate_between_frames() -> None:
    camera = CAMERA.scaled(0.2)  # a 320x240 video
    t = _frame_times(0.5)
    flow = scene_flow(_frames(camera, t), t, camera)
    assert flow.measured.all() and flow.n_inliers.min() >= FlowOptions().min_inliers
    mid = flow.t_s
    turning = mid < TURN_S - 1 / FPS
    still = mid > TURN_S + 1 / FPS
    # the y rate of a yaw to the camera's right, the rest near zero, within 1.5 deg/s
    np.testing.assert_allclose(flow.rate_deg_s[turning, 1], TURN_DEG_S, atol=1.5)
    np.testing.assert_allclose(flow.rate_deg_s[still], 0.0, atol=1.5)
    np.testing.assert_allclose(flow.rate_deg_s[:, [0, 2]], 0.0, atol=1.5)
    imu = flow.head_rotation()
    assert imu.sensor == OPTIC_FLOW_SENSOR and len(imu) == mid.shape[0]
    np.testing.assert_array_equal(imu.camera_from_imu, np.eye(3))


def _gaze_on_a_world_target(t_s: np.ndarray, camera: CameraModel = CAMERA) -> np.ndarray:
    """The eye holds a world direction while the head turns, then a saccade to another."""
    rot = _world_from_camera(t_s)
    a = Rotation.from_rotvec([0.0, math.radians(14.0), 0.0]).apply([0.0, 0.0, 1.0])
    b = Rotation.from_rotvec([0.0, math.radians(36.0), 0.0]).apply([0.0, 0.0, 1.0])
    w = np.clip((t_s - TURN_S - 0.02) / 0.04, 0.0, 1.0)[:, None]
    world = (1 - w) * a + w * b
    cam = np.einsum("kji,kj->ki", rot, world)  # world -> camera: R.T @ d
    px = camera.rays_to_pixels(cam / np.linalg.norm(cam, axis=1, keepdims=True))
    noise_px = 0.5 * camera.width_px / CAMERA.width_px
    return np.asarray(px + np.random.default_rng(2).normal(0.0, noise_px, px.shape))


def test_flow_compensation_keeps_a_fixation_whole_through_a_head_turn() -> None:
    camera = CAMERA.scaled(0.2)
    frame_t = _frame_times(0.6)
    flow = scene_flow(_frames(camera, frame_t), frame_t, camera)
    t = np.arange(0.0, frame_t[-1], 1 / 200.0)
    px = _gaze_on_a_world_target(t)
    truth = (np.array([0.0, TURN_S + 0.06]), np.array([TURN_S + 0.02, t[-1]]))
    found = detect_ivat(t, px, CAMERA, flow.head_rotation(), NEON_IVAT)
    assert len(found) == 2
    np.testing.assert_allclose(found.start_t_s, truth[0], atol=0.025)
    np.testing.assert_allclose(found.end_t_s, truth[1], atol=0.025)
    # without compensation the 90 deg/s sweep (1400 px/s) is no fixation
    bare = detect_ivat(t, px, CAMERA, None, NEON_IVAT)
    assert agreement(t, bare.start_t_s, bare.end_t_s, *truth).n_matched == 1


#: The exports' video: small, so that the tests are fast (gaze in its pixels).
SMALL = CAMERA.scaled(0.2)


def _write_export(folder: Path, duration_s: float = 0.6, blank: bool = False) -> Path:
    """A Pupil Cloud export of the turning camera: video, timestamps, gaze, camera, info."""
    folder.mkdir(parents=True)
    frame_t = _frame_times(duration_s)
    frames = _frames(SMALL, frame_t)
    video = folder / "scene.mp4"
    size = (SMALL.width_px, SMALL.height_px)
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter.fourcc(*"mp4v"), FPS, size)
    for f in frames:
        writer.write(cv2.cvtColor(np.full_like(f, 128) if blank else f, cv2.COLOR_GRAY2BGR))
    writer.release()
    rows = ["section id,recording id,timestamp [ns]"]
    rows += [f"s,r,{START_NS + round(x * 1e9)}" for x in frame_t]
    (folder / "world_timestamps.csv").write_text("\n".join(rows) + "\n")
    t = np.arange(0.0, frame_t[-1], 1 / 200.0)
    px = _gaze_on_a_world_target(t, SMALL)
    rays = SMALL.pixels_to_rays(px)
    az = np.degrees(np.arctan2(rays[:, 0], rays[:, 2]))
    el = np.degrees(np.arctan2(-rays[:, 1], np.hypot(rays[:, 0], rays[:, 2])))
    rows = ["section id,recording id,timestamp [ns],gaze x [px],gaze y [px],worn,fixation id,"
            "blink id,azimuth [deg],elevation [deg]"]  # fmt: skip
    rows += [
        f"s,r,{START_NS + round(ti * 1e9)},{x:.3f},{y:.3f},1.0,,,{p:.6f},{q:.6f}"
        for ti, (x, y), p, q in zip(t, px, az, el, strict=True)
    ]
    (folder / "gaze.csv").write_text("\n".join(rows) + "\n")
    (folder / "scene_camera.json").write_text(
        json.dumps(
            {
                "camera_matrix": SMALL.camera_matrix.tolist(),
                "distortion_coefficients": [SMALL.dist_coefs.tolist()],
                "serial_number": "1",
            }
        )
    )
    info = {"android_device_name": "Neon Companion", "start_time": START_NS,
            "duration": int(duration_s * 1e9), "recording_id": "r", "gaze_frequency": 200,
            "frame_name": "rendered", "module_serial_number": "1"}  # fmt: skip
    (folder / "info.json").write_text(json.dumps(info))
    (folder / "events.csv").write_text(
        f"recording id,timestamp [ns],name,type\nr,{START_NS},recording.begin,recording\n"
    )
    return video


@pytest.fixture(scope="module")
def export(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("flow") / "export"
    _write_export(folder)
    return folder


def _import(src: Path, out: Path, *options: str) -> tuple[int, str]:
    result = CliRunner().invoke(
        app, ["import", "neon", str(src), "--out", str(out), "--fixations", *options]
    )
    return result.exit_code, result.output


def test_import_neon_with_vendor_like_flow(export: Path, tmp_path: Path) -> None:
    out = tmp_path / "demo"
    code, output = _import(export, out, "vendor-like-flow")
    assert code == 0, output
    info = json.loads((out / "recording.json").read_text())
    detector = info["fixation_detector"]
    assert detector["name"] == "vendor-like-flow" and detector["n_fixations"] == 2
    assert detector["parameters"]["head_motion"].startswith("scene video optic flow")
    assert detector["parameters"]["flow_source"].endswith("scene.mp4")
    with (out / "fixations_camera.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    t_start = [float(r["t_start"]) for r in rows]
    t_end = [float(r["t_end"]) for r in rows]
    np.testing.assert_allclose(t_start, [0.0, TURN_S + 0.06], atol=0.025)
    np.testing.assert_allclose(t_end, [TURN_S + 0.02, 0.56], atol=0.025)


def _one_line_error(src: Path, out: Path) -> str:
    code, output = _import(src, out, "vendor-like-flow")
    assert code == 1 and not out.exists()
    lines = output.strip().splitlines()
    assert len(lines) == 1, output
    return lines[0]


def test_vendor_like_flow_refuses_a_video_it_cannot_read(export: Path, tmp_path: Path) -> None:
    broken = tmp_path / "broken"
    broken.mkdir()
    for p in export.iterdir():
        (broken / p.name).write_bytes(p.read_bytes())
    (broken / "scene.mp4").write_bytes(b"not a video")
    line = _one_line_error(broken, tmp_path / "demo")
    assert line == (
        f"glide: {broken / 'scene.mp4'}: cannot open the scene video (not a video OpenCV "
        "reads) (--fixations vendor-like-flow needs the scene video)"
    )
    (broken / "scene.mp4").unlink()
    line = _one_line_error(broken, tmp_path / "demo")
    assert line == (
        f"glide: {broken}: no scene video (.mp4) in the folder; --fixations "
        "vendor-like-flow needs it"
    )


def test_vendor_like_flow_refuses_frames_that_disagree_with_the_timestamps(
    export: Path, tmp_path: Path
) -> None:
    short = tmp_path / "short"
    short.mkdir()
    for p in export.iterdir():
        (short / p.name).write_bytes(p.read_bytes())
    lines = (short / "world_timestamps.csv").read_text().splitlines()
    (short / "world_timestamps.csv").write_text("\n".join(lines[:-2]) + "\n")
    line = _one_line_error(short, tmp_path / "demo")
    assert line.startswith(f"glide: {short / 'scene.mp4'}: the video has 18 frames but ")
    assert line.endswith("lists 16 timestamps (--fixations vendor-like-flow needs the scene video)")


def test_vendor_like_flow_refuses_a_video_without_texture(tmp_path: Path) -> None:
    src = tmp_path / "blank"
    video = _write_export(src, duration_s=0.2, blank=True)
    line = _one_line_error(src, tmp_path / "demo")
    assert line == (
        f"glide: {video}: no pair of the 6 frames shows texture to track; --fixations "
        "vendor-like-flow cannot measure the head's rotation (use vendor-like, idt or ivt)"
    )


def test_vendor_like_flow_is_for_cloud_exports_of_pupil_labs_glasses(tmp_path: Path) -> None:
    result = CliRunner().invoke(
        app, ["import", "neon-native", str(REC / "neon-native"), "--out", str(tmp_path / "d"),
              "--fixations", "vendor-like-flow"],
    )  # fmt: skip
    assert result.exit_code == 1 and not (tmp_path / "d").exists()
    assert result.output.strip() == (
        "glide: --fixations vendor-like-flow reads the scene video of Pupil Cloud exports "
        "(glide import neon), not of neon-native recordings (a native Neon recording has an "
        "IMU: use vendor-like)"
    )
    with pytest.raises(OptionError, match="runs Pupil Labs' detector on Neon"):
        from perception.gaze3d.video_head_motion import recording_scene_flow
        from perception.recordings.tobii import read_tobii

        recording_scene_flow(read_tobii(REC / "tobii-glasses2"), REC / "tobii-glasses2")


def test_detect_fixations_needs_the_videos_rotation_for_vendor_like_flow() -> None:
    rec = read_cloud_timeseries(REC / "invisible-cloud")  # its IMU is a gyroscope
    with pytest.raises(OptionError, match="vendor-like-flow needs the head's rotation"):
        detect_fixations(rec, "vendor-like-flow")


REAL = REC / "neon-cloud-video"


def test_flow_agrees_with_the_gyroscope_on_a_real_neon_video() -> None:
    """The first second of a real Neon scene video (head turning at up to 40 deg/s)."""
    rec = read_cloud_timeseries(REAL)
    assert rec.imu is not None and rec.imu.sensor == "gyroscope" and rec.camera is not None
    frame_ns = np.array(
        [int(line.rsplit(",", 1)[1]) for line in
         (REAL / "world_timestamps.csv").read_text().splitlines()[1:31]]
    )  # fmt: skip
    assert rec.start_unix_ns is not None
    frame_t = (frame_ns - rec.start_unix_ns) / 1e9
    cap = cv2.VideoCapture(str(REAL / "scene.mp4"))
    frames = [cap.read()[1] for _ in range(frame_t.shape[0])]
    cap.release()
    camera = rec.camera.scaled(frames[0].shape[1] / rec.camera.width_px)
    flow = scene_flow(frames, frame_t, camera)
    ok = flow.measured & rec.imu.covered(flow.t_s)
    gyro = np.degrees(rec.imu.camera_rate_rad_s(flow.t_s))
    err = np.linalg.norm(flow.rate_deg_s[ok] - gyro[ok], axis=1)
    assert ok.sum() >= 25 and np.percentile(np.linalg.norm(gyro[ok], axis=1), 90) > 15.0
    assert np.median(err) < 3.0 and np.percentile(err, 90) < 6.0


@pytest.mark.slow
def test_import_a_real_neon_recording_with_vendor_like_flow(tmp_path: Path) -> None:
    code, output = _import(REAL, tmp_path / "flow", "vendor-like-flow")
    assert code == 0, output
    code, output = _import(REAL, tmp_path / "imu", "vendor-like")
    assert code == 0, output
    flow = json.loads((tmp_path / "flow" / "recording.json").read_text())["fixation_detector"]
    imu = json.loads((tmp_path / "imu" / "recording.json").read_text())["fixation_detector"]
    assert flow["parameters"]["head_motion"].startswith("scene video optic flow")
    assert imu["parameters"]["head_motion"].startswith("IMU gyroscope")
    # a slow head (median 7 deg/s): both find the same 7 fixations
    assert flow["n_fixations"] == imu["n_fixations"] == 7
