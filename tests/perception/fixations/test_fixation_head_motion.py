from __future__ import annotations

import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from perception.errors import InputFileError
from perception.fixations.agreement import agreement
from perception.fixations.head_motion import (
    INVISIBLE_IVT,
    NEON_COMPANION_IVAT,
    NEON_IVAT,
    IvatParameters,
    detect_ivat,
    parameters_for,
)
from perception.fixations.imu import NEON_CAMERA_FROM_IMU, ImuSamples, rotations_between
from perception.geometry.camera import CameraModel
from perception.recordings.import_demo import detect_fixations
from perception.recordings.neon import read_cloud_timeseries, read_neon_native
from perception.recordings.recording import Recording

REC = Path(__file__).resolve().parents[2] / "data" / "recordings"
CAMERA = CameraModel(
    1600, 1200, np.array([[888.0, 0, 800.0], [0, 888.0, 600.0], [0, 0, 1]]), np.zeros(5)
)
RATE_HZ = 200.0
TURN_DEG_S = 120.0  # 1860 px/s in the image: above both Pupil Labs thresholds


def _ry(angle_rad: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    out = np.zeros((angle_rad.size, 3, 3))
    out[:, 0, 0], out[:, 0, 2], out[:, 1, 1] = c, s, 1.0
    out[:, 2, 0], out[:, 2, 2] = -s, c
    return out


def _direction(azimuth_deg: float) -> np.ndarray:
    a = np.radians(azimuth_deg)
    return np.array([np.sin(a), 0.0, np.cos(a)])


def _head_turn() -> tuple[np.ndarray, np.ndarray, ImuSamples]:
    """The head turns for 0.3 s while the eye holds a world target, then still: a second one.

    Returns sample times, gaze pixels and the gyroscope (Neon's IMU axes, 110 Hz).
    """
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 0.8, 1 / RATE_HZ)
    yaw = np.radians(TURN_DEG_S) * np.minimum(t, 0.3)  # camera yaw in the world
    world_from_camera = _ry(yaw)
    target_a, target_b = _direction(18.0), _direction(40.0)  # in the image: 18 -> -18, then 4
    # world-fixed target A seen from the turning camera, then a 40 ms saccade to B
    gaze_a = np.einsum("kji,j->ki", world_from_camera, target_a)
    gaze_b = np.einsum("kji,j->ki", world_from_camera, target_b)
    w = np.clip((t - 0.3) / 0.04, 0.0, 1.0)[:, None]
    rays = (1 - w) * gaze_a + w * gaze_b
    px = CAMERA.rays_to_pixels(rays / np.linalg.norm(rays, axis=1, keepdims=True))
    px += rng.normal(0.0, 0.5, px.shape)
    assert np.isfinite(px).all() and (px[:, 0] > 0).all() and (px[:, 0] < 1600).all()
    t_imu = np.arange(-0.1, 0.9, 1 / 110.0)
    w_cam = np.zeros((t_imu.size, 3))
    w_cam[t_imu < 0.3, 1] = TURN_DEG_S
    gyro_imu = w_cam @ NEON_CAMERA_FROM_IMU  # camera axes -> IMU axes (transpose)
    return t, px, ImuSamples(t_imu, gyro_imu, NEON_CAMERA_FROM_IMU, "synthetic")


@pytest.mark.parametrize("params", [NEON_IVAT, INVISIBLE_IVT], ids=["neon", "invisible"])
def test_gaze_still_in_the_world_while_the_head_turns_is_one_fixation(
    params: IvatParameters,
) -> None:
    t, px, imu = _head_turn()
    ev = detect_ivat(t, px, CAMERA, imu, params)
    assert len(ev) == 2
    np.testing.assert_allclose(ev.start_t_s, [0.0, 0.34], atol=0.025)
    np.testing.assert_allclose(ev.end_t_s, [0.30, 0.795], atol=0.025)
    # without the gyroscope the turning gaze is too fast for a fixation: only B is found
    alone = detect_ivat(t, px, CAMERA, None, params)
    assert len(alone) == 1 and alone.start_t_s[0] == pytest.approx(0.34, abs=0.025)


def test_missing_gaze_is_a_hole_that_ends_a_fixation() -> None:
    t, px, imu = _head_turn()
    px[(t > 0.5) & (t < 0.56)] = np.nan  # 60 ms without gaze inside fixation B
    ev = detect_ivat(t, px, CAMERA, imu, NEON_IVAT)
    assert len(ev) == 3
    assert np.isfinite(px[ev.start_index]).all() and np.isfinite(px[ev.end_index]).all()
    np.testing.assert_allclose(ev.start_t_s[1:], [0.34, 0.56], atol=0.025)


def test_head_rotation_applied_the_wrong_way_breaks_the_fixation() -> None:
    t, px, imu = _head_turn()
    reversed_imu = ImuSamples(imu.t_s, -imu.gyro_deg_s, imu.camera_from_imu, "reversed")
    ev = detect_ivat(t, px, CAMERA, reversed_imu, INVISIBLE_IVT)
    assert len(ev) == 1 and ev.start_t_s[0] == pytest.approx(0.34, abs=0.025)


def test_small_short_gap_is_a_microsaccade_inside_one_fixation() -> None:
    t = np.arange(0.0, 0.6, 1 / RATE_HZ)

    def gaze(step_deg: float) -> np.ndarray:
        az = np.interp(t, [0.0, 0.3, 0.305, 0.6], [0.0, 0.0, step_deg, step_deg])
        return CAMERA.rays_to_pixels(np.stack([_direction(a) for a in az]))

    # 1.9 deg in 5 ms: a gap of a few samples, bridged (at most 2 deg and 20 ms)
    assert len(detect_ivat(t, gaze(1.9), CAMERA, None, NEON_IVAT)) == 1
    no_bridge = replace(NEON_IVAT, microsaccade_max_duration_s=0.0)
    assert len(detect_ivat(t, gaze(1.9), CAMERA, None, no_bridge)) == 2
    # 3 deg is a saccade
    assert len(detect_ivat(t, gaze(3.0), CAMERA, None, NEON_IVAT)) == 2


def test_companion_keeps_a_fifteen_millisecond_saccade_the_cloud_bridges() -> None:
    t = np.arange(0.0, 0.6, 1 / RATE_HZ)
    az = np.interp(t, [0.0, 0.3, 0.315, 0.6], [0.0, 0.0, 2.5, 2.5])
    px = CAMERA.rays_to_pixels(np.stack([_direction(a) for a in az]))
    # a 15 ms gap above the threshold, under 2 deg between its ends
    no_bridge = replace(NEON_IVAT, microsaccade_max_duration_s=0.0)
    ev = detect_ivat(t, px, CAMERA, None, no_bridge)
    assert len(ev) == 2 and ev.start_t_s[1] - ev.end_t_s[0] == pytest.approx(0.015, abs=1e-6)
    assert len(detect_ivat(t, px, CAMERA, None, NEON_IVAT)) == 1  # Cloud: <= 20 ms bridged
    assert len(detect_ivat(t, px, CAMERA, None, NEON_COMPANION_IVAT)) == 2  # <= 10 ms only


def test_parameters_follow_the_software_that_detected_the_fixations() -> None:
    assert parameters_for("Neon", "neon-native") is NEON_COMPANION_IVAT
    assert parameters_for("Neon", "neon") is NEON_IVAT
    assert parameters_for("Neon") is NEON_IVAT
    assert parameters_for("Pupil Invisible", "neon") is INVISIBLE_IVT


def test_rotations_between_integrate_the_gyroscope() -> None:
    t = np.arange(0.0, 1.0 + 1e-9, 0.005)
    t_imu = np.arange(-1.0, 2.0, 0.01)
    gyro = np.tile([90.0, 0.0, 0.0], (t_imu.size, 1))
    imu = ImuSamples(t_imu, gyro, np.eye(3), "constant")
    rot, known = rotations_between(t, imu)
    total = np.eye(3)
    for r in rot:
        total = total @ r
    # 90 deg/s about x for one second
    np.testing.assert_allclose(total, [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-9)
    assert known.all()
    # outside the IMU's span: no rotation known
    rot2, known2 = rotations_between(t + 5.0, imu)
    assert not known2.any() and np.allclose(rot2, np.eye(3))


def test_neon_imu_axes_turn_the_camera_forward_twelve_degrees_down() -> None:
    forward_in_imu = NEON_CAMERA_FROM_IMU.T @ np.array([0.0, 0.0, 1.0])
    # IMU: y forward, z up; the scene camera looks 12 deg below the IMU's forward axis
    assert np.degrees(np.arctan2(-forward_in_imu[2], forward_in_imu[1])) == pytest.approx(12.0)


def test_readers_bring_the_imu() -> None:
    native = read_neon_native(REC / "neon-native")
    assert native.imu is not None and len(native.imu) == 969
    assert native.imu.rate_hz == pytest.approx(94.0, abs=1.0)
    assert native.imu.t_s[0] == pytest.approx((1760676790103992534 - 1760676788219000000) / 1e9)
    np.testing.assert_allclose(native.imu.camera_from_imu, NEON_CAMERA_FROM_IMU)
    cloud = read_cloud_timeseries(REC / "invisible-cloud")
    assert cloud.imu is not None and len(cloud.imu) == 1669
    np.testing.assert_allclose(cloud.imu.camera_from_imu, np.eye(3))
    parts = read_neon_native(REC / "neon-native-multipart").imu
    assert parts is not None and len(parts) == 3844  # three parts, one time line


def _agreement(rec: Recording, with_imu: bool = True) -> tuple[float, float]:
    assert rec.gaze_px is not None and rec.camera is not None and rec.vendor_fixations
    imu = rec.imu if with_imu else None
    ev = detect_ivat(
        rec.t_s, rec.gaze_px, rec.camera, imu, parameters_for(rec.device, rec.source_format)
    )
    v = rec.vendor_fixations
    a = agreement(rec.t_s, ev.start_t_s, ev.end_t_s, v.start_t_s, v.end_t_s)
    return a.f1, a.kappa


def test_agreement_with_neon_companion_fixations() -> None:
    # measured: F1 0.933, kappa 0.817 (0.851 / 0.736 without the IMU); the targets: F1 >= 0.9, kappa >= 0.8
    rec = read_neon_native(REC / "neon-native")
    f1, kappa = _agreement(rec)
    assert f1 >= 0.9 and kappa >= 0.8
    assert kappa > _agreement(rec, with_imu=False)[1]


def test_agreement_with_pupil_cloud_invisible_fixations() -> None:
    # measured: F1 0.900, kappa 0.847
    f1, kappa = _agreement(read_cloud_timeseries(REC / "invisible-cloud"))
    assert f1 >= 0.88 and kappa >= 0.82


def test_vendor_like_records_how_head_motion_was_handled() -> None:
    events, model = detect_fixations(read_neon_native(REC / "neon-native"), "vendor-like")
    assert model.name == "vendor-like" and events is not None and len(events) == 22
    assert model.parameters["velocity_threshold_px_s"] == 1200.0
    assert str(model.parameters["head_motion"]).startswith("IMU gyroscope")
    # the fixations of a native recording are the Companion app's: its parameters
    assert model.parameters["algorithm"] == "Pupil Labs I-VT (Neon Companion parameters)"
    assert model.parameters["microsaccade_max_duration_s"] == 0.01
    rec = read_neon_native(REC / "neon-native")
    _, no_imu = detect_fixations(replace(rec, imu=None), "vendor-like")
    assert no_imu.parameters["head_motion"] == "not compensated: the recording has no IMU"
    # other devices: their own software's algorithm
    from perception.recordings.tobii import read_tobii

    _, tobii = detect_fixations(read_tobii(REC / "tobii-glasses2"), "vendor-like")
    assert tobii.name == "ivt"


def test_bad_imu_files_are_one_line(tmp_path: Path) -> None:
    cloud = tmp_path / "cloud"
    shutil.copytree(REC / "invisible-cloud", cloud)
    lines = (cloud / "imu.csv").read_text(encoding="utf-8").splitlines()
    (cloud / "imu.csv").write_text(
        "\n".join([lines[0].replace("gyro x [deg/s]", "gyro x [rad/s]"), *lines[1:]]) + "\n",
        encoding="utf-8",
    )
    with pytest.raises(InputFileError, match=r"imu.csv: .*gyro x \[deg/s\]"):
        read_cloud_timeseries(cloud)
    native = tmp_path / "native"
    shutil.copytree(REC / "neon-native", native)
    raw = (native / "imu ps1.raw").read_bytes()
    (native / "imu ps1.raw").write_bytes(raw[:-5])
    with pytest.raises(
        InputFileError, match=r"imu ps1.raw: 46507 bytes is not a whole number of 48-byte records"
    ):
        read_neon_native(native)
