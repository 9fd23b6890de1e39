"""A grounded plan and its robot targets as ROS 2 messages: plain dicts, one per bag record.

Each message is a dict keyed by the ROS 2 field names of its type (a nested message a
dict, a sequence a list). Fields a type has that a dict leaves out are zero, empty or
false; :mod:`glide_plan.export.ros2_types` fills them for the distro's definition, so the
messages here are the same for every distro.

The clock is the demo clock: seconds since the demonstration's start (the fixation
program's ``t``, the grounded plan's ``t_start_s``, the targets' ``header.stamp``). The
frames are the targets': the world frame (``TargetPlan.frame_id``) and the table frame
(``TargetPlan.table_frame_id``, placed in the world by ``world_from_table``), in which
the grounded plan's positions are. Lengths are metres.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from glide_plan.errors import ExportError
from glide_plan.execution.palette import PALETTE, assign_colours
from glide_plan.execution.poses import Time, quaternion_xyzw
from glide_plan.execution.targets import Target, TargetPlan
from grounding.report.grounded_plan import GroundedPlan

#: Every topic of the bag and its message type, in the order the bag lists them.
TOPICS: dict[str, str] = {
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/glide/plan": "std_msgs/msg/String",
    "/glide/markers": "visualization_msgs/msg/MarkerArray",
    "/glide/targets": "geometry_msgs/msg/PoseStamped",
    "/glide/grasps": "moveit_msgs/msg/Grasp",
    "/glide/place_locations": "moveit_msgs/msg/PlaceLocation",
}

#: ``visualization_msgs/Marker`` types used.
MARKER_CUBE = 1
MARKER_CYLINDER = 3
MARKER_TEXT_VIEW_FACING = 9

#: A location (a symbol no step moves) is drawn as a flat box this thick (m).
LOCATION_THICKNESS_M = 0.004
#: The 1-sigma ellipse is a cylinder this thick (m), just above the table top.
ELLIPSE_THICKNESS_M = 0.002
#: Height of the text of labels (m).
LABEL_HEIGHT_M = 0.025


@dataclass(frozen=True)
class Gripper:
    """A parallel gripper's finger joints and their postures.

    Attributes:
        joint_names: the finger joints (prismatic), each set to the same position.
        open_m: each finger's position when open (metres from the centre).
        squeeze_m: how much closer than the object's half size each finger is told to
            go when closed (metres), so that it presses on the object.
        move_s: time the fingers take to open or close (``time_from_start``, seconds).
    """

    joint_names: tuple[str, ...] = ("panda_finger_joint1", "panda_finger_joint2")
    open_m: float = 0.04
    squeeze_m: float = 0.002
    move_s: float = 0.5


#: The Franka Panda's hand (its two finger joints open 4 cm each), as pybullet drives it.
PANDA_GRIPPER = Gripper()


@dataclass(frozen=True)
class BagRecord:
    """One message of the bag.

    Attributes:
        topic: the topic (a key of :data:`TOPICS`).
        t_ns: the record's time on the demo clock (nanoseconds since the start).
        message: the message as a dict of ROS 2 field names.
    """

    topic: str
    t_ns: int
    message: dict[str, Any]

    @property
    def msgtype(self) -> str:
        """The message type, ``package/msg/Name``."""
        return TOPICS[self.topic]


def stamp(t_s: float) -> dict[str, int]:
    """A ``builtin_interfaces/Time`` of ``t_s`` seconds on the demo clock."""
    return Time.from_s(t_s).model_dump()


def _header(frame_id: str, t_s: float) -> dict[str, Any]:
    return {"stamp": stamp(t_s), "frame_id": frame_id}


def _xyz(v: Iterable[float]) -> dict[str, float]:
    x, y, z = (float(c) for c in v)
    return {"x": x, "y": y, "z": z}


def _yaw_quaternion(yaw_rad: float) -> dict[str, float]:
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw_rad / 2), "w": math.cos(yaw_rad / 2)}


def _rgba(rgba: tuple[float, float, float, float], alpha: float | None = None) -> dict[str, float]:
    r, g, b, a = rgba
    return {"r": r, "g": g, "b": b, "a": a if alpha is None else alpha}


def tf_static(targets: TargetPlan) -> dict[str, Any]:
    """The ``tf2_msgs/TFMessage`` placing the table frame in the world frame.

    One transform, ``frame_id`` -> ``table_frame_id``, from ``world_from_table``
    (translation in metres), stamped at the demo's start.
    """
    world_from_table = np.asarray(targets.world_from_table)
    x, y, z, w = quaternion_xyzw(world_from_table[:3, :3])
    return {
        "transforms": [
            {
                "header": _header(targets.frame_id, 0.0),
                "child_frame_id": targets.table_frame_id,
                "transform": {
                    "translation": _xyz(world_from_table[:3, 3]),
                    "rotation": {"x": x, "y": y, "z": z, "w": w},
                },
            }
        ]
    }


def _posture(gripper: Gripper, frame_id: str, t_s: float, finger_m: float) -> dict[str, Any]:
    """A ``trajectory_msgs/JointTrajectory`` of one point: every finger at ``finger_m``."""
    return {
        "header": _header(frame_id, t_s),
        "joint_names": list(gripper.joint_names),
        "points": [
            {
                "positions": [finger_m] * len(gripper.joint_names),
                "time_from_start": stamp(gripper.move_s),
            }
        ],
    }


def _closed_m(gripper: Gripper, size_m: float) -> float:
    return max(0.0, min(gripper.open_m, size_m / 2 - gripper.squeeze_m))


def _size(targets: TargetPlan, obj: str) -> float:
    return targets.object_size_m.get(obj, targets.object_size_m["*"])


def grasp(target: Target, targets: TargetPlan, gripper: Gripper = PANDA_GRIPPER) -> dict[str, Any]:
    """The ``moveit_msgs/Grasp`` of a pick target.

    ``grasp_pose`` is the target's pose (the object's centre, where the tool centre
    point goes: :attr:`TargetPlan.pose_point`), ``pre_grasp_approach`` and
    ``post_grasp_retreat`` its approach and retreat, ``post_place_retreat`` the retreat
    of the place that follows. The postures: the fingers open (``open_m``), then closed
    on the object (half its size less ``squeeze_m``). ``grasp_quality`` is 1, or 0 for a
    step flagged uncertain (its instance's 1-sigma above ``max_sigma_m``).
    """
    frame = target.pose.header.frame_id
    after = targets.targets[targets.targets.index(target) + 1 :]  # a move's place: same step
    later = [t for t in after if t.kind == "place"]
    place_retreat = later[0].retreat if later else target.retreat
    return {
        "id": f"step-{target.step}-{target.object}",
        "pre_grasp_posture": _posture(gripper, frame, target.t_s, gripper.open_m),
        "grasp_posture": _posture(
            gripper, frame, target.t_s, _closed_m(gripper, _size(targets, target.object))
        ),
        "grasp_pose": target.pose.model_dump(),
        "grasp_quality": 0.0 if target.uncertain else 1.0,
        "pre_grasp_approach": target.approach.model_dump(),
        "post_grasp_retreat": target.retreat.model_dump(),
        "post_place_retreat": place_retreat.model_dump(),
        "max_contact_force": 0.0,
        "allowed_touch_objects": [],
    }


def place_location(target: Target, gripper: Gripper = PANDA_GRIPPER) -> dict[str, Any]:
    """The ``moveit_msgs/PlaceLocation`` of a place target.

    ``place_pose`` is the target's pose (the object's centre where it is released),
    ``pre_place_approach`` and ``post_place_retreat`` its approach and retreat,
    ``post_place_posture`` the fingers open; ``quality`` as for :func:`grasp`.
    """
    frame = target.pose.header.frame_id
    return {
        "id": f"step-{target.step}-{target.object}",
        "post_place_posture": _posture(gripper, frame, target.t_s, gripper.open_m),
        "place_pose": target.pose.model_dump(),
        "quality": 0.0 if target.uncertain else 1.0,
        "pre_place_approach": target.approach.model_dump(),
        "post_place_retreat": target.retreat.model_dump(),
        "allowed_touch_objects": [],
    }


def instance_colours(grounded: GroundedPlan) -> dict[str, tuple[float, float, float, float]]:
    """Each instance's RGBA (0-1): its object's palette colour, grey for a location.

    The colours are the simulator's (:func:`glide_plan.execution.palette.assign_colours`:
    the colour a name starts with, else the palette's in turn).
    """
    moved = {step.object for step in grounded.plan.steps}
    symbols = list(dict.fromkeys(inst.symbol for inst in grounded.instances.values()))
    colours = assign_colours([s for s in symbols if s in moved])
    grey = (0.6, 0.6, 0.6, 1.0)
    return {
        key: PALETTE[colours[inst.symbol]] if inst.symbol in colours else grey
        for key, inst in grounded.instances.items()
    }


def ellipse_m(cov: Any) -> tuple[float, float, float]:
    """The 1-sigma ellipse of a 2x2 covariance (m²): major and minor diameters (m), yaw (rad).

    The yaw is the major axis's heading in the covariance's frame.
    """
    values, vectors = np.linalg.eigh(np.asarray(cov, dtype=float))
    values = np.clip(values, 0.0, None)
    major = vectors[:, 1]
    return (
        2 * math.sqrt(values[1]),
        2 * math.sqrt(values[0]),
        math.atan2(float(major[1]), float(major[0])),
    )


def markers(grounded: GroundedPlan, targets: TargetPlan) -> dict[str, Any]:
    """The ``visualization_msgs/MarkerArray`` of the scene, stamped at the demo's start.

    Namespaces (each marker's ``ns``):

    * ``table``: the table top, a flat cylinder (round) or box (rectangle), table frame;
    * ``instances``: one ``CUBE`` per instance at its mean in the table frame: an object
      standing on the table (a box of its size, in its colour), a location a flat grey
      box of the default size;
    * ``sigma``: each instance's 1-sigma ellipse, a flat ``CYLINDER`` whose diameters
      are twice the standard deviations along the covariance's axes;
    * ``names``: each instance's key (``blue-1``, ``blue-1@2``) above it;
    * ``steps``: one ``TEXT_VIEW_FACING`` label per step (``3: (place red-1 blue-1)``)
      above its target, in the world frame.
    """
    table = targets.table_frame_id
    colours = instance_colours(grounded)
    moved = {step.object for step in grounded.plan.steps}
    out: list[dict[str, Any]] = []

    def marker(ns: str, i: int, kind: int, frame: str, **fields: Any) -> None:
        out.append(
            {
                "header": _header(frame, 0.0),
                "ns": ns,
                "id": i,
                "type": kind,
                "action": 0,
                "frame_locked": True,
                **fields,
            }
        )

    identity = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
    radius = grounded.table.get("radius_m")
    rect = grounded.table.get("rect_m")
    top = {"r": 0.85, "g": 0.8, "b": 0.7, "a": 0.6}
    if radius is not None:
        pose = {"position": _xyz((0.0, 0.0, -0.005)), "orientation": identity}
        scale = _xyz((2 * radius, 2 * radius, 0.01))
        marker("table", 0, MARKER_CYLINDER, table, pose=pose, scale=scale, color=top)
    elif rect is not None:
        x0, y0, x1, y1 = (float(v) for v in rect)
        pose = {"position": _xyz(((x0 + x1) / 2, (y0 + y1) / 2, -0.005)), "orientation": identity}
        scale = _xyz((x1 - x0, y1 - y0, 0.01))
        marker("table", 0, MARKER_CUBE, table, pose=pose, scale=scale, color=top)
    for i, (key, inst) in enumerate(grounded.instances.items()):
        size = _size(targets, inst.symbol)
        height = size if inst.symbol in moved else LOCATION_THICKNESS_M
        x, y = inst.mean
        pose = {"position": _xyz((x, y, height / 2)), "orientation": identity}
        rgba = colours[key]
        box_alpha = 1.0 if inst.version == 0 and inst.symbol in moved else 0.5
        marker(
            "instances",
            i,
            MARKER_CUBE,
            table,
            pose=pose,
            scale=_xyz((size, size, height)),
            color=_rgba(rgba, box_alpha),
        )
        major, minor, yaw = ellipse_m(inst.cov)
        marker(
            "sigma",
            i,
            MARKER_CYLINDER,
            table,
            pose={
                "position": _xyz((x, y, ELLIPSE_THICKNESS_M / 2)),
                "orientation": _yaw_quaternion(yaw),
            },
            scale=_xyz((max(major, 1e-4), max(minor, 1e-4), ELLIPSE_THICKNESS_M)),
            color=_rgba(rgba, 0.35),
        )
        marker(
            "names",
            i,
            MARKER_TEXT_VIEW_FACING,
            table,
            pose={"position": _xyz((x, y, height + 0.03)), "orientation": identity},
            scale=_xyz((0.0, 0.0, LABEL_HEIGHT_M)),
            color={"r": 1.0, "g": 1.0, "b": 1.0, "a": 1.0},
            text=key,
        )
    for t in targets.targets:
        p = t.pose.pose.position
        size = _size(targets, t.object)
        marker(
            "steps",
            t.step,
            MARKER_TEXT_VIEW_FACING,
            targets.frame_id,
            pose={"position": _xyz((p.x, p.y, p.z + size / 2 + 0.06)), "orientation": identity},
            scale=_xyz((0.0, 0.0, LABEL_HEIGHT_M)),
            color={"r": 1.0, "g": 1.0, "b": 0.6, "a": 1.0},
            text=f"{t.step}: {t.step_text}",
        )
    return {"markers": out}


def ros2_records(
    grounded: GroundedPlan, targets: TargetPlan, gripper: Gripper = PANDA_GRIPPER
) -> list[BagRecord]:
    """Every message of the bag, in time order on the demo clock.

    At the demo's start (0 s): ``/tf_static`` (:func:`tf_static`), ``/glide/plan`` (the
    grounded plan's JSON, its task paths absolute), ``/glide/markers``
    (:func:`markers`). Then, at each step's start (``Target.t_s``), in plan order: its
    ``/glide/targets`` pose, and a ``/glide/grasps`` (:func:`grasp`) for a pick or a
    ``/glide/place_locations`` (:func:`place_location`) for a place. A record's time is
    its message's stamp; steps starting together are kept in plan order (a later one
    recorded 1 ns after).

    Args:
        grounded: the grounded plan.
        targets: its targets (:func:`glide_plan.execution.targets.make_targets`).
        gripper: the gripper whose postures the grasps and places carry.

    Raises:
        ExportError: a step starting before 0 s (a bag's times cannot be negative).
    """
    first = min(t.t_s for t in targets.targets)
    if first < 0:
        raise ExportError(
            f"the demonstration's clock starts at {first:g} s: a bag's times cannot be "
            "negative (shift the fixations' t to start at 0 or later)"
        )
    records = [
        BagRecord("/tf_static", 0, tf_static(targets)),
        BagRecord("/glide/plan", 0, {"data": grounded.model_dump_json()}),
        BagRecord("/glide/markers", 0, markers(grounded, targets)),
    ]
    last_ns = 0
    for t in targets.targets:
        t_ns = max(t.pose.header.stamp.to_ns(), last_ns + 1 if t.step else 0)
        last_ns = t_ns
        records.append(BagRecord("/glide/targets", t_ns, t.pose.model_dump()))
        if t.kind == "pick":
            records.append(BagRecord("/glide/grasps", t_ns, grasp(t, targets, gripper)))
        else:
            records.append(BagRecord("/glide/place_locations", t_ns, place_location(t, gripper)))
    return records
