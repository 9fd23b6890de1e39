"""Head rotation from a head-mounted tracker's IMU gyroscope, in the scene camera's frame.

A gyroscope measures the angular velocity of the glasses in its own axes. Turned into
the scene camera's frame (x right, y down, z forward) with the vendor's documented
IMU-to-camera rotation, it says how the camera turned between two gaze samples, hence
where a world-fixed direction moved in the image: the optic flow of a pure head
rotation. :mod:`perception.fixations.head_motion` subtracts it from the gaze's motion,
as Pupil Labs' fixation detector subtracts the optic flow it measures in the scene
video.

The documented rotations (Pupil Labs' docs, "Movement (IMU data)" and "IMU
transformations"):

- **Neon**: IMU x right, y forward, z up; "the IMU's coordinate system is rotated by
  102 deg around the x-axis in relation to the scene camera's": a scene-camera vector
  ``v`` is ``Rx(-102 deg) @ v`` in IMU axes, so ``camera_from_imu = Rx(+102 deg)``.
- **Pupil Invisible**: "the x-axis points to the right, the y-axis points downwards and
  the z-axis points to the front", the scene camera's own axes: the identity.

Head translation (parallax of near objects) is not measured by a gyroscope and is left
out; at arm's length a head moving 10 cm/s shifts a point 0.5 m away by about 11 deg/s
at most, small beside the detectors' 60-80 deg/s thresholds.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

logger = logging.getLogger(__name__)


def _rx(angle_deg: float) -> np.ndarray:
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


#: Neon: scene camera axes from IMU axes (a 102 deg rotation about the IMU's x axis).
NEON_CAMERA_FROM_IMU = _rx(102.0)
#: Pupil Invisible: the IMU's axes are the scene camera's.
INVISIBLE_CAMERA_FROM_IMU = np.eye(3)


@dataclass(frozen=True)
class ImuSamples:
    """Gyroscope samples of a recording.

    Attributes:
        t_s: sample times, shape ``(M,)``, seconds from the recording's start (the gaze
            samples' clock), strictly increasing.
        gyro_deg_s: angular velocity in the IMU's axes, shape ``(M, 3)``, degrees per
            second (right-handed about each axis).
        camera_from_imu: rotation taking IMU-axis vectors to scene-camera axes, ``(3, 3)``.
        source: the file read.
        sensor: what measured the rates: ``"gyroscope"`` (the glasses' IMU) or
            :data:`perception.fixations.scene_flow.OPTIC_FLOW_SENSOR` (the scene video).
    """

    t_s: np.ndarray
    gyro_deg_s: np.ndarray
    camera_from_imu: np.ndarray
    source: str
    sensor: str = "gyroscope"

    def __post_init__(self) -> None:
        if self.gyro_deg_s.shape != (self.t_s.shape[0], 3):
            raise ValueError(
                f"ImuSamples.gyro_deg_s has shape {self.gyro_deg_s.shape} for "
                f"{self.t_s.shape[0]} samples"
            )
        if self.camera_from_imu.shape != (3, 3):
            raise ValueError("ImuSamples.camera_from_imu must be 3x3")

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def rate_hz(self) -> float:
        """1 / median step (Hz; NaN below two samples)."""
        if len(self) < 2:
            return math.nan
        return float(1.0 / np.median(np.diff(self.t_s)))

    def covered(self, t_s: np.ndarray, max_gap_s: float = 0.1) -> np.ndarray:
        """Which times lie inside the IMU's span, between samples at most ``max_gap_s`` apart.

        Args:
            t_s: query times, shape ``(K,)``, seconds.
            max_gap_s: longest gap between IMU samples interpolated across, seconds.

        Returns:
            Boolean mask, shape ``(K,)``.
        """
        q = np.asarray(t_s, dtype=np.float64)
        if len(self) < 2:
            return np.zeros(q.shape[0], dtype=bool)
        j = np.searchsorted(self.t_s, q, side="right")
        jj = np.clip(j, 1, len(self) - 1)
        gap = self.t_s[jj] - self.t_s[jj - 1]
        inside = ((j > 0) & (j < len(self))) | (q == self.t_s[-1])
        return np.asarray(inside & (gap <= max_gap_s))

    def camera_rate_rad_s(self, t_s: np.ndarray, max_gap_s: float = 0.1) -> np.ndarray:
        """The scene camera's angular velocity at given times, in the camera's axes.

        Linear interpolation between gyroscope samples; zero (no rotation known) where
        :meth:`covered` is False.

        Args:
            t_s: query times, shape ``(K,)``, seconds.
            max_gap_s: longest gap between IMU samples interpolated across, seconds.

        Returns:
            shape ``(K, 3)``, radians per second, scene camera axes.
        """
        q = np.asarray(t_s, dtype=np.float64)
        out = np.zeros((q.shape[0], 3))
        if len(self) < 2:
            return out
        w = np.radians(self.gyro_deg_s) @ self.camera_from_imu.T
        for k in range(3):
            out[:, k] = np.interp(q, self.t_s, w[:, k])
        out[~self.covered(q, max_gap_s)] = 0.0
        return out


def rotations_between(t_s: np.ndarray, imu: ImuSamples | None) -> tuple[np.ndarray, np.ndarray]:
    """How the scene camera turned from each sample time to the next.

    Args:
        t_s: sample times, shape ``(N,)``, seconds, increasing.
        imu: the gyroscope (None: no rotation known, identities).

    Returns:
        ``(camera_i_from_camera_next, known)``: rotations of shape ``(N - 1, 3, 3)``
        taking a direction in the camera frame at ``t_s[i + 1]`` to the frame at
        ``t_s[i]`` (a world-fixed direction ``d`` at ``t_s[i]`` is ``R.T @ d`` at
        ``t_s[i + 1]``), from the angular velocity at the step's midpoint; and a mask,
        shape ``(N - 1,)``, of the steps the IMU covered.
    """
    n = max(t_s.shape[0] - 1, 0)
    if imu is None or n == 0:
        return np.broadcast_to(np.eye(3), (n, 3, 3)).copy(), np.zeros(n, dtype=bool)
    mid = 0.5 * (t_s[:-1] + t_s[1:])
    w = imu.camera_rate_rad_s(mid)
    known = imu.covered(mid)
    rotvec = w * np.diff(t_s)[:, None]
    return _exp_so3(rotvec), known


def _exp_so3(rotvec: np.ndarray) -> np.ndarray:
    """Rotation matrices of rotation vectors (Rodrigues), shape ``(K, 3)`` -> ``(K, 3, 3)``."""
    theta = np.linalg.norm(rotvec, axis=1)
    k = np.zeros_like(rotvec)
    nz = theta > 1e-15
    k[nz] = rotvec[nz] / theta[nz, None]
    kx = np.zeros((rotvec.shape[0], 3, 3))
    kx[:, 0, 1], kx[:, 0, 2] = -k[:, 2], k[:, 1]
    kx[:, 1, 0], kx[:, 1, 2] = k[:, 2], -k[:, 0]
    kx[:, 2, 0], kx[:, 2, 1] = -k[:, 1], k[:, 0]
    s = np.sin(theta)[:, None, None]
    c = (1 - np.cos(theta))[:, None, None]
    return np.asarray(np.eye(3) + s * kx + c * (kx @ kx))
