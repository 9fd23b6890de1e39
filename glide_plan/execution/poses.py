"""Robot-facing pose messages, in the shape ROS and MoveIt expect, and rigid transforms.

The models mirror ``geometry_msgs/PoseStamped``, ``geometry_msgs/Vector3Stamped`` and
``moveit_msgs/GripperTranslation`` field by field, so a ROS node can fill its messages
from the JSON without renaming. Quaternions are ``x, y, z, w``.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict


class _Msg(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Time(_Msg):
    """``builtin_interfaces/Time``: seconds and nanoseconds on the demo clock."""

    sec: int = 0
    nanosec: int = 0

    @classmethod
    def from_s(cls, t_s: float) -> Time:
        """The stamp of ``t_s`` seconds (to the nanosecond; ``nanosec`` in ``[0, 1e9)``)."""
        ns = round(t_s * 1e9)
        return cls(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def to_ns(self) -> int:
        """The stamp in nanoseconds."""
        return self.sec * 1_000_000_000 + self.nanosec


class Header(_Msg):
    """``std_msgs/Header``."""

    frame_id: str
    stamp: Time = Time()


class Point(_Msg):
    """``geometry_msgs/Point`` (metres)."""

    x: float
    y: float
    z: float


class Quaternion(_Msg):
    """``geometry_msgs/Quaternion`` (x, y, z, w)."""

    x: float
    y: float
    z: float
    w: float


class Pose(_Msg):
    """``geometry_msgs/Pose``."""

    position: Point
    orientation: Quaternion


class PoseStamped(_Msg):
    """``geometry_msgs/PoseStamped``."""

    header: Header
    pose: Pose


class Vector3(_Msg):
    """``geometry_msgs/Vector3``."""

    x: float
    y: float
    z: float


class Vector3Stamped(_Msg):
    """``geometry_msgs/Vector3Stamped``."""

    header: Header
    vector: Vector3


class GripperTranslation(_Msg):
    """``moveit_msgs/GripperTranslation``: an approach or retreat motion (metres)."""

    direction: Vector3Stamped
    desired_distance: float
    min_distance: float


def yaw_rotation(yaw_rad: float) -> np.ndarray:
    """Rotation about +z, shape ``(3, 3)``."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def transform(xyz_m: tuple[float, float, float], yaw_rad: float) -> np.ndarray:
    """A 4x4 rigid transform from a translation and a yaw."""
    out = np.eye(4)
    out[:3, :3] = yaw_rotation(yaw_rad)
    out[:3, 3] = xyz_m
    return out


def quaternion_xyzw(rotation: np.ndarray) -> tuple[float, float, float, float]:
    """The unit quaternion ``(x, y, z, w)`` of a rotation matrix, shape ``(3, 3)``."""
    m = rotation
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x, y, z = (
            0.25 * s,
            (m[2, 1] - m[1, 2]) / s,
            (m[0, 2] - m[2, 0]) / s,
            (m[1, 0] - m[0, 1]) / s,
        )
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        w, x, y, z = (
            (m[2, 1] - m[1, 2]) / s,
            0.25 * s,
            (m[0, 1] + m[1, 0]) / s,
            (m[0, 2] + m[2, 0]) / s,
        )
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        w, x, y, z = (
            (m[0, 2] - m[2, 0]) / s,
            (m[0, 1] + m[1, 0]) / s,
            0.25 * s,
            (m[1, 2] + m[2, 1]) / s,
        )
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        w, x, y, z = (
            (m[1, 0] - m[0, 1]) / s,
            (m[0, 2] + m[2, 0]) / s,
            (m[1, 2] + m[2, 1]) / s,
            0.25 * s,
        )
    q = np.array([x, y, z, w])
    q /= np.linalg.norm(q)
    if q[3] < 0:
        q = -q
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def top_down_rotation(yaw_rad: float) -> np.ndarray:
    """A gripper pointing straight down (tool z = -world z), turned by ``yaw_rad``."""
    flip = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    return yaw_rotation(yaw_rad) @ flip
