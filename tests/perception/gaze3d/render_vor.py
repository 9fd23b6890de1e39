"""Rendered Neon recordings whose eye holds table points while the head turns (VOR).

A head-mounted tracker's hardest fixations: the head turns at 20-100 deg/s while the eye
counter-rotates to hold its target (the vestibulo-ocular reflex), so the gaze sweeps
across the scene image at the head's speed although the eye is fixating. The scenario:

- fixations on table points, 0.25-0.7 s each, separated by saccades whose duration
  follows the main sequence (21 ms + 2.2 ms/deg, a smooth velocity profile, at least
  4 deg, so that no saccade is short enough to be bridged as a microsaccade);
- with each saccade a head turn begins and lasts the fixation after it: a raised-cosine
  speed profile with its peak drawn from ``head_peak_deg_s`` (default 20-100 deg/s),
  mostly a yaw, with some pitch, turning back toward the table's centre;
- the head turns about the neck: the scene camera sits 9 cm in front of and 10 cm above
  the pivot, so it also translates (parallax of the near table), and the pivot sways;
- each fixation's target is a table point near where the camera looks in the middle of
  its head turn, so that it stays in the image throughout.

The true fixations are the eye's holds, from the end of one saccade to the start of the
next. :func:`write_cloud_imu` writes the gyroscope a Neon would record of the same head
motion (``imu.csv``, the Cloud layout, through Neon's documented IMU-to-camera rotation),
for the IMU-compensated detector on the same render.

Used by ``benchmarks/bench_fixation_flow.py`` and the scene-flow tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from render_neon import TABLE_H_M, TABLE_W_M, Scenario, look_at
from scipy.spatial.transform import Rotation

from perception.fixations.imu import NEON_CAMERA_FROM_IMU

#: The neck pivot of the seated wearer (table frame, metres).
NECK_XYZ_M = (0.60, -0.36, 0.33)
#: The scene camera in the head: forward of and above the pivot, metres.
CAMERA_FORWARD_M, CAMERA_UP_M = 0.09, 0.10


@dataclass(frozen=True)
class VorScenario:
    """A VOR scenario and its true fixations.

    Attributes:
        scenario: the head and gaze trajectory for the renderer.
        fixation_start_s: each true fixation's start (its saccade's end), shape ``(K,)``.
        fixation_end_s: its end (the next saccade's start), shape ``(K,)``.
        head_peak_deg_s: each fixation's peak head speed, shape ``(K,)``, deg/s.
    """

    scenario: Scenario
    fixation_start_s: np.ndarray
    fixation_end_s: np.ndarray
    head_peak_deg_s: np.ndarray


def _direction(yaw_rad: np.ndarray, pitch_rad: np.ndarray) -> np.ndarray:
    c = np.cos(pitch_rad)
    return np.stack([c * np.cos(yaw_rad), c * np.sin(yaw_rad), np.sin(pitch_rad)], axis=-1)


def _bump(t_s: np.ndarray, start_s: float, end_s: float) -> np.ndarray:
    """Raised-cosine speed profile on ``[start, end]`` with unit peak, zero elsewhere."""
    u = (t_s - start_s) / max(end_s - start_s, 1e-9)
    inside = (u >= 0) & (u <= 1)
    return np.where(inside, 0.5 * (1 - np.cos(2 * math.pi * np.clip(u, 0, 1))), 0.0)


def vor_scenario(
    duration_s: float,
    rng: np.random.Generator,
    rate_hz: float = 200.0,
    head_peak_deg_s: tuple[float, float] = (20.0, 100.0),
) -> VorScenario:
    """Fixations held through head turns (see the module docstring).

    Args:
        duration_s: length, seconds.
        rng: the random source.
        rate_hz: gaze rate, Hz.
        head_peak_deg_s: the range the turns' peak speeds are drawn from, deg/s.

    Returns:
        The :class:`VorScenario`.
    """
    fine_hz = 1000.0
    tf = np.arange(0.0, duration_s + 0.05, 1.0 / fine_hz)
    neck = np.array(NECK_XYZ_M)
    centre = np.array([TABLE_W_M / 2, TABLE_H_M / 2 + 0.05, 0.0])
    to_c = centre - (neck + np.array([0.0, CAMERA_FORWARD_M, CAMERA_UP_M]))
    yaw0 = math.atan2(to_c[1], to_c[0])
    pitch0 = math.atan2(to_c[2], math.hypot(to_c[0], to_c[1]))
    yaw_rate = np.zeros_like(tf)
    pitch_rate = np.zeros_like(tf)
    # one head turn per fixation, from its saccade's start to its end, back toward the
    # resting aim once the head is more than 5 deg (yaw) / 3 deg (pitch) from it
    events: list[tuple[float, float]] = []  # (saccade start, fixation end)
    peaks: list[float] = []
    t = 0.0
    offset = np.zeros(2)  # head yaw / pitch from the resting aim, radians
    while True:
        turn_s = 0.03 + float(rng.uniform(0.25, 0.7))
        if t + turn_s > duration_s - 0.05:
            break
        peak = float(rng.uniform(*head_peak_deg_s))
        sign = [
            -np.sign(o) if abs(o) > math.radians(lim) else float(rng.choice([-1.0, 1.0]))
            for o, lim in zip(offset, (5.0, 3.0), strict=True)
        ]
        share_pitch = float(rng.uniform(0.0, 0.35))
        axis = np.array([sign[0] * math.sqrt(1 - share_pitch**2), sign[1] * share_pitch])
        b = _bump(tf, t, t + turn_s) * math.radians(peak)
        yaw_rate += axis[0] * b
        pitch_rate += axis[1] * b
        offset = offset + axis * math.radians(peak) * turn_s / 2  # a raised cosine's mean
        events.append((t, t + turn_s))
        peaks.append(peak)
        t += turn_s
    dt = 1.0 / fine_hz
    yaw = yaw0 + np.concatenate([[0.0], np.cumsum(0.5 * (yaw_rate[1:] + yaw_rate[:-1]) * dt)])
    pitch = pitch0 + np.concatenate(
        [[0.0], np.cumsum(0.5 * (pitch_rate[1:] + pitch_rate[:-1]) * dt)]
    )
    phase = rng.uniform(0, 2 * math.pi, 4)

    def pose_fn(ts: np.ndarray) -> np.ndarray:
        ts = np.atleast_1d(np.asarray(ts, dtype=float))
        yw = np.interp(ts, tf, yaw)
        pt = np.interp(ts, tf, pitch)
        fwd = _direction(yw, pt)
        out = np.empty((ts.shape[0], 4, 4))
        for i in range(ts.shape[0]):
            sway = [0.02 * math.sin(0.7 * ts[i] + phase[0]),
                    0.015 * math.sin(0.5 * ts[i] + phase[1]),
                    0.01 * math.sin(0.9 * ts[i] + phase[2])]  # fmt: skip
            pivot = neck + np.array(sway)
            roll = 0.04 * math.sin(1.1 * ts[i] + phase[3])
            rot = look_at(np.zeros(3), fwd[i], roll)[:3, :3]
            cam = pivot + CAMERA_FORWARD_M * rot[:, 2] - CAMERA_UP_M * rot[:, 1]
            out[i, :3, :3] = rot
            out[i, :3, 3] = cam
            out[i, 3] = [0.0, 0.0, 0.0, 1.0]
        return out

    # targets: near where the camera's axis meets the table in the middle of each turn
    def axis_point(t_s: float) -> np.ndarray:
        pose = pose_fn(np.array([t_s]))[0]
        o, d = pose[:3, 3], pose[:3, 2]
        s = -o[2] / d[2] if d[2] < -1e-6 else 1.0
        return np.asarray((o + s * d)[:2])

    gt = np.arange(0.0, duration_s, 1.0 / rate_hz)
    targets: list[np.ndarray] = []
    starts_s, ends_s, sacc_s = [], [], []
    prev: np.ndarray | None = None
    for s0, f1 in events:
        mid = axis_point(0.5 * (s0 + f1))
        for _ in range(50):
            cand = np.clip(mid + rng.normal(0, 0.05, 2), [0.08, 0.08], [1.12, 0.72])
            if prev is None:
                break
            cam_o = pose_fn(np.array([s0]))[0][:3, 3]
            a = np.append(prev, 0.0) - cam_o
            b = np.append(cand, 0.0) - cam_o
            amp = math.degrees(math.atan2(np.linalg.norm(np.cross(a, b)), float(np.dot(a, b))))
            if amp >= 4.0:
                break
        else:
            amp = 4.0
        if prev is None:
            amp = 0.0
        dur = 0.021 + 0.0022 * amp if prev is not None else 0.0
        targets.append(cand)
        sacc_s.append((s0, s0 + dur))
        starts_s.append(s0 + dur)
        ends_s.append(f1)
        prev = cand
    gaze = np.full((gt.shape[0], 2), np.nan)
    for k, (target, (a, b), f1) in enumerate(zip(targets, sacc_s, ends_s, strict=True)):
        hold = (gt >= b) & (gt < f1) if k + 1 < len(targets) else (gt >= b)
        gaze[hold] = target
        if k > 0 and b > a:
            m = (gt >= a) & (gt < b)
            u = (gt[m] - a) / (b - a)
            w = (u - np.sin(2 * math.pi * u) / (2 * math.pi))[:, None]  # smooth, peak mid-way
            gaze[m] = targets[k - 1] * (1 - w) + target * w
    # before the first fixation's start: its target; between a fixation's end and the next
    # saccade's start there is no gap (the next saccade starts at the fixation's end)
    first = np.isnan(gaze[:, 0])
    gaze[first & (gt < starts_s[0] + 1e-9)] = targets[0]
    still = np.isnan(gaze[:, 0])
    if still.any():  # the last frame's samples after the last event: hold the last target
        gaze[still] = targets[-1]
    gaze3 = np.column_stack([gaze, np.zeros(gt.shape[0])])
    on_table = np.all((gaze >= 0) & (gaze <= [TABLE_W_M, TABLE_H_M]), axis=1)
    # the first hold starts with the recording, the last one lasts to its end
    starts = np.array(starts_s)
    ends = np.array([*ends_s[:-1], gt[-1]])
    return VorScenario(Scenario(gt, gaze3, on_table, pose_fn), starts, ends, np.array(peaks))


def camera_rate_rad_s(scenario: Scenario, t_s: np.ndarray, step_s: float = 1e-3) -> np.ndarray:
    """The scene camera's true angular velocity in its own axes, shape ``(K, 3)``, rad/s."""
    a = scenario.pose_fn(t_s - step_s / 2)[:, :3, :3]
    b = scenario.pose_fn(t_s + step_s / 2)[:, :3, :3]
    rel = np.einsum("kji,kjl->kil", a, b)  # camera_a_from_camera_b
    return np.asarray(Rotation.from_matrix(rel).as_rotvec() / step_s)


def write_cloud_imu(
    folder: Path,
    scenario: Scenario,
    start_ns: int,
    duration_s: float,
    rng: np.random.Generator,
    rate_hz: float = 110.0,
    noise_deg_s: float = 0.2,
    bias_deg_s: float = 0.3,
) -> Path:
    """Write the gyroscope a Neon records of the scenario's head motion (``imu.csv``).

    Args:
        folder: the Cloud export folder.
        scenario: the head motion.
        start_ns: the recording's start, UTC ns.
        duration_s: length, seconds.
        rng: noise source.
        rate_hz: IMU rate (Neon: about 110 Hz).
        noise_deg_s: white noise per axis, standard deviation, deg/s.
        bias_deg_s: a constant bias per axis, drawn once (standard deviation), deg/s.

    Returns:
        The file written.
    """
    t = np.arange(0.0, duration_s, 1.0 / rate_hz) + rng.uniform(0, 0.5 / rate_hz)
    w_cam = camera_rate_rad_s(scenario, t)
    gyro = np.degrees(w_cam @ NEON_CAMERA_FROM_IMU)  # IMU axes: camera_from_imu.T @ w
    gyro += rng.normal(0, bias_deg_s, 3) + rng.normal(0, noise_deg_s, gyro.shape)
    head = "section id,recording id,timestamp [ns],gyro x [deg/s],gyro y [deg/s],gyro z [deg/s]"
    rows = [head]
    rows += [
        f"s,r,{start_ns + round(ti * 1e9)},{g[0]:.6f},{g[1]:.6f},{g[2]:.6f}"
        for ti, g in zip(t, gyro, strict=True)
    ]
    path = folder / "imu.csv"
    path.write_text("\n".join(rows) + "\n")
    return path
