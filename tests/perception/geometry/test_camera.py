from __future__ import annotations

import json
from pathlib import Path

import msgpack
import numpy as np
import pytest

from perception.errors import InputFileError
from perception.geometry.camera import (
    CameraModel,
    read_neon_scene_camera,
    read_pupil_intrinsics,
    read_tobii_g3_calibration,
)

DATA = Path(__file__).resolve().parents[2] / "data"
NEON_JSON = DATA / "neon" / "scene_camera.json"

FISHEYE = CameraModel(
    1280,
    720,
    np.array([[520.0, 0.0, 641.5], [0.0, 521.0, 358.2], [0.0, 0.0, 1.0]]),
    np.array([0.05, -0.01, 0.003, -0.0005]),
    "fisheye",
)


def _grid(cam: CameraModel, step: int = 8) -> np.ndarray:
    g = np.mgrid[0 : cam.width_px : step, 0 : cam.height_px : step]
    return g.reshape(2, -1).T.astype(float)


def test_neon_round_trip_pixels_rays_pixels() -> None:
    cam = read_neon_scene_camera(NEON_JSON)
    px = _grid(cam)
    rays = cam.pixels_to_rays(px)
    ok = np.all(np.isfinite(rays), axis=1)
    # all but the far corners (past the radius where Neon's polynomial folds back)
    assert ok.mean() > 0.99
    radius = np.linalg.norm(px - cam.camera_matrix[:2, 2], axis=1)
    assert np.all(ok[radius < 950])
    np.testing.assert_allclose(np.linalg.norm(rays[ok], axis=1), 1.0, atol=1e-12)
    back = cam.rays_to_pixels(rays[ok])
    assert np.max(np.abs(back - px[ok])) < 1e-4


def test_neon_distortion_is_strong_and_undistort_matches_rays() -> None:
    cam = read_neon_scene_camera(NEON_JSON)
    px = np.array([[50.0, 60.0], [805.1, 618.6], [1500.0, 1100.0]])
    und = cam.undistort_px(px)
    # the centre barely moves, a corner by tens of pixels
    assert np.linalg.norm(und[1] - px[1]) < 0.5
    assert np.linalg.norm(und[0] - px[0]) > 30
    rays = cam.pixels_to_rays(px)
    k = cam.camera_matrix
    expected = (rays[:, :2] / rays[:, 2:]) @ k[:2, :2].T + k[:2, 2]
    np.testing.assert_allclose(und, expected, atol=1e-9)


def test_fisheye_round_trip() -> None:
    px = _grid(FISHEYE)
    rays = FISHEYE.pixels_to_rays(px)
    assert np.all(np.isfinite(rays))
    np.testing.assert_allclose(FISHEYE.rays_to_pixels(rays), px, atol=1e-6)


def test_rays_behind_camera_and_nan_pixels_are_nan() -> None:
    cam = read_neon_scene_camera(NEON_JSON)
    out = cam.rays_to_pixels(np.array([[0.0, 0.0, -1.0], [0.1, 0.0, 1.0]]))
    assert np.all(np.isnan(out[0])) and np.all(np.isfinite(out[1]))
    rays = cam.pixels_to_rays(np.array([[np.nan, 3.0], [800.0, 600.0]]))
    assert np.all(np.isnan(rays[0])) and np.all(np.isfinite(rays[1]))


def test_scaled_camera_sees_the_same_rays() -> None:
    cam = read_neon_scene_camera(NEON_JSON)
    small = cam.scaled(0.4)
    assert (small.width_px, small.height_px) == (640, 480)
    rays = cam.pixels_to_rays(np.array([[300.0, 200.0], [1200.0, 900.0]]))
    px_small = small.rays_to_pixels(rays)
    px_full = cam.rays_to_pixels(rays)
    np.testing.assert_allclose(px_small, (px_full + 0.5) * 0.4 - 0.5, atol=1e-9)


def test_neon_both_key_spellings(tmp_path: Path) -> None:
    data = json.loads(NEON_JSON.read_text())
    docs = {
        "camera_matrix": data["camera_matrix"],
        "dist_coefs": data["distortion_coefficients"][0],
    }
    path = tmp_path / "scene_camera.json"
    path.write_text(json.dumps(docs))
    a = read_neon_scene_camera(path, size_px=(1088, 1080))
    b = read_neon_scene_camera(NEON_JSON)
    np.testing.assert_array_equal(a.dist_coefs, b.dist_coefs)
    assert (a.width_px, a.height_px, b.width_px, b.height_px) == (1088, 1080, 1600, 1200)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (
            '{"camera_matrix": [[1, 0], [0, 1]], "dist_coefs": [0, 0, 0, 0, 0]}',
            "camera matrix must be 3x3",
        ),
        (
            '{"camera_matrix": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "dist_coefs": [0, 0, 0]}',
            "radial dist_coefs need 4, 5, 8",
        ),
        ('{"camera_matrix": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}', "no 'distortion_coefficients'"),
        ('{"dist_coefs": [0, 0, 0, 0]}', "no 'camera_matrix'"),
        (
            '{"camera_matrix": [[1, 0, 0], [0, 1, 0], [0, 0, "a"]], "dist_coefs": [0, 0, 0, 0]}',
            "not numbers",
        ),
        ("[1, 2]", "expected a JSON object"),
        ("{", "not valid JSON"),
    ],
)
def test_neon_bad_files(tmp_path: Path, content: str, message: str) -> None:
    path = tmp_path / "scene_camera.json"
    path.write_text(content)
    with pytest.raises(InputFileError, match=message) as info:
        read_neon_scene_camera(path)
    assert "scene_camera.json" in str(info.value) and "\n" not in str(info.value)


def _pupil_file(
    path: Path, cam_type: str, dist: list[list[float]], k: list[list[float]] | None = None
) -> Path:
    entry = {
        "camera_matrix": k or [[520.0, 0.0, 641.5], [0.0, 521.0, 358.2], [0.0, 0.0, 1.0]],
        "dist_coefs": dist,
        "resolution": [1280, 720],
        "cam_type": cam_type,
    }
    path.write_bytes(msgpack.packb({"version": 1, "(1280, 720)": entry}))
    return path


def test_pupil_intrinsics_radial_and_fisheye(tmp_path: Path) -> None:
    radial = read_pupil_intrinsics(
        _pupil_file(tmp_path / "a.intrinsics", "radial", [[-0.12, 0.03, 0.001, -0.002, -0.004]])
    )
    assert radial.model == "radial" and radial.dist_coefs.shape == (5,)
    assert (radial.width_px, radial.height_px) == (1280, 720)
    fisheye = read_pupil_intrinsics(
        _pupil_file(tmp_path / "b.intrinsics", "fisheye", [[0.05], [-0.01], [0.003], [-0.0005]])
    )
    assert fisheye.model == "fisheye"
    px = np.array([[10.0, 20.0], [640.0, 360.0], [1200.0, 700.0]])
    for cam in (radial, fisheye):
        np.testing.assert_allclose(cam.rays_to_pixels(cam.pixels_to_rays(px)), px, atol=1e-6)


def test_pupil_intrinsics_bad_files(tmp_path: Path) -> None:
    bad = _pupil_file(tmp_path / "c.intrinsics", "fisheye", [[0.05, -0.01, 0.003]])
    with pytest.raises(InputFileError, match=r"c\.intrinsics: fisheye dist_coefs need 4 values"):
        read_pupil_intrinsics(bad)
    odd = _pupil_file(tmp_path / "d.intrinsics", "omni", [[0.0, 0.0, 0.0, 0.0]])
    with pytest.raises(InputFileError, match="cam_type 'omni' is neither"):
        read_pupil_intrinsics(odd)
    junk = tmp_path / "e.intrinsics"
    junk.write_bytes(b"\xc1\xc1\xc1")
    with pytest.raises(InputFileError, match=r"e\.intrinsics: not a msgpack intrinsics file"):
        read_pupil_intrinsics(junk)
    empty = tmp_path / "f.intrinsics"
    empty.write_bytes(msgpack.packb({"version": 1}))
    with pytest.raises(InputFileError, match="no intrinsics entry"):
        read_pupil_intrinsics(empty)


def _g3(tmp_path: Path, **over: object) -> Path:
    calib: dict[str, object] = {
        "position": [-0.4, -21.5, -18.9],
        "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
        "focal-length": [912.3, 911.8],
        "skew": 0.0,
        "principal-point": [959.1, 540.6],
        "radial-distortion": [0.08, -0.15, 0.09],
        "tangential-distortion": [0.0003, -0.0002],
        "resolution": [1920, 1080],
    }
    calib.update(over)
    path = tmp_path / "recording.g3"
    path.write_text(
        json.dumps(
            {"name": "rec", "scenecamera": {"file": "scenevideo.mp4", "camera-calibration": calib}}
        )
    )
    return path


def test_tobii_g3_calibration(tmp_path: Path) -> None:
    cam = read_tobii_g3_calibration(_g3(tmp_path))
    assert (cam.width_px, cam.height_px) == (1920, 1080)
    np.testing.assert_allclose(cam.camera_matrix[0], [912.3, 0.0, 959.1])
    np.testing.assert_allclose(cam.dist_coefs, [0.08, -0.15, 0.0003, -0.0002, 0.09])
    px = _grid(cam, 40)
    np.testing.assert_allclose(cam.rays_to_pixels(cam.pixels_to_rays(px)), px, atol=1e-5)


def test_tobii_g3_bad_shapes(tmp_path: Path) -> None:
    with pytest.raises(
        InputFileError, match=r"recording\.g3: 'radial-distortion' needs 3 values, got 2"
    ):
        read_tobii_g3_calibration(_g3(tmp_path, **{"radial-distortion": [0.1, 0.2]}))
    path = tmp_path / "recording.g3"
    path.write_text('{"scenecamera": {}}')
    with pytest.raises(InputFileError, match=r"no 'scenecamera\.camera-calibration' object"):
        read_tobii_g3_calibration(path)
