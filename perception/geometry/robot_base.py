"""Where the robot stands on the table, and what its arm reaches from there.

The robot's base pose is given in the table frame (:class:`RobotPose`: the base axis's
point on the table top and the heading the arm faces); by default the robot stands at
the table's edge on the person's side, facing the centre (:func:`default_robot_pose`:
it works from where the demonstration was done). Its reachable workspace
(:class:`Workspace`) is a radial band about the base axis, up to a height: a Franka
Panda grasping top-down reaches from :data:`PANDA_WORKSPACE`'s ``min_radius_m`` to its
``max_radius_m`` from the base axis on the table top, and no further than ``reach_m``
from its shoulder at any height. Backends and the demonstrator share these, so a
simulated layout, a dry run and a physics run agree on what is reachable.

Frames: the *table* frame (the grounded plan's, origin at the table's centre, z up from
the table top) and the robot's *base* frame (origin on the base axis at the table top,
x the heading the arm faces, z up). All lengths are metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, Field

from perception.io.validation import FILE_MODEL, CoordM

__all__ = [
    "PANDA_WORKSPACE",
    "RobotPose",
    "Workspace",
    "default_robot_pose",
]


class RobotPose(BaseModel):
    """The robot base's pose in the table frame (``scene.json``'s ``"robot"``).

    Attributes:
        base_xy_m: where the base axis meets the table top, table frame (metres).
        yaw_deg: the heading the arm faces (its base x axis), degrees counter-clockwise
            from the table's x axis.
    """

    model_config = FILE_MODEL

    base_xy_m: tuple[CoordM, CoordM]
    yaw_deg: float = Field(0.0, ge=-3600.0, le=3600.0, allow_inf_nan=False)

    @classmethod
    def at_centre(cls) -> RobotPose:
        """The robot standing at the table's centre, facing the table's x axis."""
        return cls(base_xy_m=(0.0, 0.0), yaw_deg=0.0)

    def table_from_base(self) -> np.ndarray:
        """The 4x4 rigid transform from the base frame to the table frame."""
        a = math.radians(self.yaw_deg)
        out = np.eye(4)
        out[:2, :2] = [[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]
        out[:2, 3] = self.base_xy_m
        return out

    def base_from_table(self) -> np.ndarray:
        """The 4x4 rigid transform from the table frame to the base frame.

        This is the ``world_from_table`` of targets whose world is the robot's base
        frame (:func:`glide_plan.execution.targets.make_targets`).
        """
        return np.linalg.inv(self.table_from_base())

    def radius_of(self, table_xy_m: np.ndarray) -> np.ndarray:
        """Distance of table points from the base axis: ``(N, 2)`` -> ``(N,)`` metres."""
        xy = np.atleast_2d(np.asarray(table_xy_m, dtype=float))
        return np.asarray(np.hypot(xy[:, 0] - self.base_xy_m[0], xy[:, 1] - self.base_xy_m[1]))

    def describe(self) -> str:
        """The pose in words, for messages."""
        x, y = self.base_xy_m
        return f"robot base at ({x:.2f}, {y:.2f}) m facing {self.yaw_deg:g} deg"


def default_robot_pose(
    table_radius_m: float, person_xy_m: tuple[float, float] = (0.0, -0.75)
) -> RobotPose:
    """The default base pose: on a round table's edge on the person's side, facing the centre.

    Args:
        table_radius_m: the table's radius (metres).
        person_xy_m: where the demonstrating person stood, table frame (metres); the
            robot stands on the table's edge in that direction (straight towards -y if
            the person stood at the centre).
    """
    px, py = person_xy_m
    norm = math.hypot(px, py)
    ux, uy = (px / norm, py / norm) if norm > 1e-9 else (0.0, -1.0)
    yaw = math.degrees(math.atan2(-uy, -ux))
    return RobotPose(base_xy_m=(table_radius_m * ux, table_radius_m * uy), yaw_deg=round(yaw, 9))


@dataclass(frozen=True)
class Workspace:
    """Where an arm reaches a top-down grasp, about its base axis (metres).

    Attributes:
        min_radius_m: closest to the base axis a target may be (the arm cannot fold
            its hand onto its own base).
        max_radius_m: furthest from the base axis a target on the table top may be.
        shoulder_height_m: the shoulder's height above the table top.
        reach_m: furthest the tool point gets from the shoulder, at any height.
        max_height_m: highest above the table top a target may be.
        name: the arm's name, for messages.
    """

    min_radius_m: float
    max_radius_m: float
    shoulder_height_m: float
    reach_m: float
    max_height_m: float
    name: str = "arm"

    def reach_problem(self, base_xyz_m: np.ndarray) -> str | None:
        """Why the arm cannot reach a point, or ``None`` when it can.

        Args:
            base_xyz_m: the point in the base frame, shape ``(3,)`` (z above the table top).

        Returns:
            A clause such as ``"0.21 m from the arm's base axis, closer than 0.22 m"``.
        """
        x, y, z = (float(v) for v in base_xyz_m)
        r = math.hypot(x, y)
        d = math.hypot(r, z - self.shoulder_height_m)
        if r < self.min_radius_m:
            return f"{r:.2f} m from the arm's base axis, closer than {self.min_radius_m:.2f} m"
        if r > self.max_radius_m:
            return f"{r:.2f} m from the arm's base axis, beyond its {self.max_radius_m:.2f} m"
        if d > self.reach_m:
            return f"{d:.2f} m from the arm's shoulder, beyond its reach of {self.reach_m:.2f} m"
        if z > self.max_height_m:
            return f"{z:.2f} m above the table, higher than {self.max_height_m:.2f} m"
        return None

    def contains(
        self, table_xy_m: np.ndarray, pose: RobotPose, margin_m: float = 0.0
    ) -> np.ndarray:
        """Which table points lie in the band on the table top: ``(N, 2)`` -> ``(N,)`` bool.

        Args:
            table_xy_m: points in the table frame, shape ``(N, 2)``.
            pose: the robot's base pose.
            margin_m: keep this far inside both edges of the band (room for gaze bias).
        """
        r = pose.radius_of(table_xy_m)
        return np.asarray((r >= self.min_radius_m + margin_m) & (r <= self.max_radius_m - margin_m))


#: A Franka Emika Panda grasping top-down (its shoulder 0.333 m above its base; the
#: band measured with the simulated Panda's joint limits, and a few centimetres inside).
PANDA_WORKSPACE = Workspace(
    min_radius_m=0.20,
    max_radius_m=0.72,
    shoulder_height_m=0.333,
    reach_m=0.80,
    max_height_m=0.60,
    name="Franka Panda",
)
