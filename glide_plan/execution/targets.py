"""From a grounded plan to ordered robot pick/place targets in the world frame.

A tracked world state follows the plan: where each object is after each step and
what stands on each location, so a place goes on top of what lies there (stack
heights from the objects' sizes) and an object moved earlier is picked where the
robot put it. Poses are top-down grasps with a yaw on the cube's faces, chosen to
keep the fingers away from the nearest neighbour, and MoveIt-style approach and
retreat motions. Each pose is stamped with its step's start on the demo clock (seconds
since the demonstration's start, the grounded plan's ``t_start_s``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from glide_plan.errors import ExecutorError
from glide_plan.execution.poses import (
    GripperTranslation,
    Header,
    Point,
    Pose,
    PoseStamped,
    Quaternion,
    Time,
    Vector3,
    Vector3Stamped,
    quaternion_xyzw,
    top_down_rotation,
    transform,
)
from grounding.demos.demo_folder import Scene
from grounding.report.grounded_plan import (
    GeometryRecord,
    GroundedPlan,
    GroundedStep,
    Instance,
)
from perception.errors import OptionError
from perception.geometry.robot_base import RobotPose
from perception.geometry.shapes import BIN_FLOOR_M, ObjectShape, slots_in
from perception.io.validation import MAX_COORD_M


class Target(BaseModel):
    """One robot target: a pick or a place, with its approach and retreat."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    step: int
    step_text: str = Field(description="(action object location)")
    t_s: float = Field(
        description="when the step begins, on the demo clock (seconds since the "
        "demonstration's start: the grounded plan's t_start_s); the poses' header.stamp"
    )
    kind: Literal["pick", "place"]
    object: str
    location: str
    instance: str = Field(description="the grounded instance the target comes from")
    pose: PoseStamped = Field(
        description="grasp (pick) or release (place) pose of the object's centre (see "
        "TargetPlan.pose_point): position in frame_id, orientation the gripper's (z down)"
    )
    approach: GripperTranslation
    retreat: GripperTranslation
    yaw_rad: float
    level: int = Field(description="stack level of the object at the target (0: on the table)")
    support: str | None = Field(description="the object it is placed on, if any")
    sigma_m: float = Field(description="1-sigma of the instance's position (largest axis, m)")
    uncertain: bool = Field(description="sigma_m above the grasp threshold")


class TargetPlan(BaseModel):
    """The ordered targets of a grounded plan."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    frame_id: str = Field(description="the world frame the poses are in (--frame-id)")
    table_frame_id: str = Field(
        "table",
        description="the table frame's name (world_from_table places it in frame_id); the "
        "grounded plan's positions are in it",
    )
    pose_point: Literal["object-centre"] = Field(
        "object-centre",
        description="the point each pose positions: the object's geometric centre (for a "
        "cube standing on the table, half its size above the table top); a robot brings its "
        "tool centre point (between the finger pads) there, offset by tool_point_offset_m",
    )
    tool_point_offset_m: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0),
        description="where the tool centre point goes relative to the pose, in the pose's own "
        "axes (metres; zero: at the object's centre). A backend may grip elsewhere and says so "
        "(the pybullet Panda closes 1 cm above the centre)",
    )
    world_from_table: list[list[float]] = Field(description="4x4 transform, table frame to world")
    table_z_m: float = Field(description="height of the table top in the world frame")
    object_size_m: dict[str, float]
    object_shapes: dict[str, ObjectShape] = Field(
        default_factory=dict,
        description="shapes of named objects (an object not here is a cube of its size)",
    )
    containers: dict[str, ObjectShape] = Field(
        default_factory=dict, description="locations that are bins, with their shape"
    )
    robot: RobotPose | None = Field(
        None,
        description="the robot base's pose in the table frame, when world_from_table came "
        "from it (the world frame is then the base frame)",
    )
    max_sigma_m: float
    targets: list[Target]
    uncertain_steps: list[int]


@dataclass(frozen=True)
class WorldState:
    """Where things are, in the table frame (metres); never mutated, only replaced.

    Attributes:
        xy_m: current position of each object.
        level: stack level of each object (0 on the table).
        on_top: the object lying on each location or object, by name.
        held: the object in the hand.
    """

    xy_m: dict[str, tuple[float, float]] = field(default_factory=dict)
    level: dict[str, int] = field(default_factory=dict)
    on_top: dict[str, str] = field(default_factory=dict)
    held: str | None = None

    def picked(self, obj: str) -> WorldState:
        """The state after picking ``obj``."""
        on_top = {k: v for k, v in self.on_top.items() if v != obj}
        return replace(self, on_top=on_top, held=obj)

    def placed(self, obj: str, base: str, xy: tuple[float, float], level: int) -> WorldState:
        """The state after placing ``obj`` on ``base`` at ``xy``, ``level``."""
        return WorldState(
            {**self.xy_m, obj: xy}, {**self.level, obj: level}, {**self.on_top, base: obj}, None
        )

    def top_of(self, location: str) -> str | None:
        """What lies highest on ``location``."""
        top = None
        cur = location
        while cur in self.on_top:
            top = self.on_top[cur]
            cur = top
        return top


def sizes_of(grounded: GroundedPlan, object_size_m: float | None = None) -> dict[str, float]:
    """The object sizes a grounded plan records (metres; ``"*"``: the default).

    Args:
        grounded: the grounded plan (its ``geometry``, from the task's ``geometry.toml``).
        object_size_m: every object of this size instead (``--object-size``).

    Raises:
        OptionError: ``object_size_m`` not a positive number.
    """
    return sizes_from(grounded.geometry, object_size_m)


def sizes_from(geometry: GeometryRecord, object_size_m: float | None = None) -> dict[str, float]:
    """The object sizes a geometry record gives (metres; ``"*"``: the default).

    Args:
        geometry: the sizes (a grounded plan's ``geometry``, or a task's).
        object_size_m: every object of this size instead (``--object-size``).

    Raises:
        OptionError: ``object_size_m`` not a positive number.
    """
    if object_size_m is not None:
        if not (math.isfinite(object_size_m) and 1e-4 <= object_size_m <= 10.0):
            raise OptionError(
                f"{{param}} must be a size in metres (0.0001 to 10), got {object_size_m}",
                parameter="object_size_m",
            )
        return {"*": object_size_m}
    return {"*": geometry.default_size_m, **geometry.sizes_m}


def _grasp_yaw(
    xy: np.ndarray,
    others: list[np.ndarray],
    world_from_table: np.ndarray,
    shape: ObjectShape | None = None,
) -> float:
    """A yaw on the object's faces (table axes) whose fingers stay away from neighbours.

    The fingers close along the shape's grasp axis (``any``: the narrower side of a
    box, any side of a cube or a round object).
    """
    table_yaw = math.atan2(world_from_table[1, 0], world_from_table[0, 0])
    world_xy = world_from_table[:2, :2] @ xy + world_from_table[:2, 3]
    radial = math.atan2(world_xy[1], world_xy[0])
    turns = [0, 1, 2, 3]  # the fingers close along the table's y (0, 2) or x (1, 3)
    if shape is not None and not shape.is_round:
        x, y = shape.footprint_m
        axis = shape.grasp_axis
        if axis == "any" and not math.isclose(x, y, rel_tol=1e-6):
            axis = "x" if x < y else "y"
        if axis != "any":
            turns = [1, 3] if axis == "x" else [0, 2]
    candidates = [table_yaw + k * math.pi / 2 for k in turns]
    near = [o for o in others if 1e-6 < np.linalg.norm(o - xy) < 0.2]

    def cost(yaw: float) -> tuple[float, float]:
        rel = yaw - table_yaw
        fingers = np.array([math.sin(rel), -math.cos(rel)])  # finger axis in the table frame
        clash = max(
            (abs(float(fingers @ ((o - xy) / np.linalg.norm(o - xy)))) for o in near), default=0.0
        )
        turn = abs(math.atan2(math.sin(yaw - radial), math.cos(yaw - radial)))
        return (round(clash, 3), turn)

    return min(candidates, key=cost)


def make_targets(
    grounded: GroundedPlan,
    world_from_table: np.ndarray | None = None,
    sizes: dict[str, float] | None = None,
    frame_id: str = "world",
    max_sigma_m: float | None = None,
    strict: bool = False,
    robot: RobotPose | None = None,
    shapes: dict[str, ObjectShape] | None = None,
    containers: dict[str, ObjectShape] | None = None,
) -> TargetPlan:
    """Turn a grounded plan into ordered pick/place targets.

    Args:
        grounded: the grounded plan.
        world_from_table: 4x4 transform from the table frame to the robot's world
            (default: the same frame).
        sizes: object sizes (m), ``"*"`` the default (default: the grounded plan's,
            :func:`sizes_of`).
        frame_id: the world frame's name in the poses.
        max_sigma_m: an instance whose 1-sigma exceeds this is flagged (default:
            half the object's size).
        strict: refuse to make targets if any step is flagged.
        robot: the robot pose ``world_from_table`` came from (recorded in the plan;
            :func:`robot_frame`).
        shapes: shapes of named objects (default: the grounded plan's; an object not
            named is a cube of its size).
        containers: locations that are bins, with their shapes (default: the grounded
            plan's).

    Raises:
        ExecutorError: a step whose instance is missing, or (strict) too uncertain.
    """
    if sizes is None:
        sizes = sizes_of(grounded)
    if shapes is None:
        shapes = {k: v for k, v in grounded.geometry.shapes.items() if v.kind != "bin"}
    if containers is None:
        containers = {k: v for k, v in grounded.geometry.shapes.items() if v.kind == "bin"}
    return targets_of_steps(
        grounded.plan.steps,
        grounded.instances,
        world_from_table,
        sizes,
        frame_id=frame_id,
        max_sigma_m=max_sigma_m,
        strict=strict,
        robot=robot,
        shapes=shapes,
        containers=containers,
        known_places=grounded.parameters.get("known_places") or {},
    )


def targets_of_steps(
    steps: Sequence[GroundedStep],
    instances: Mapping[str, Instance],
    world_from_table: np.ndarray | None,
    sizes: dict[str, float],
    frame_id: str = "world",
    max_sigma_m: float | None = None,
    strict: bool = False,
    robot: RobotPose | None = None,
    shapes: dict[str, ObjectShape] | None = None,
    containers: dict[str, ObjectShape] | None = None,
    known_places: Mapping[str, Any] | None = None,
) -> TargetPlan:
    """Ordered pick/place targets of plan steps whose symbols are bound to instances.

    What :func:`make_targets` does for a grounded plan, on its parts: the steps (in
    order, ``index`` 0, 1, ...) and the instances they name, so a plan known only in
    part (the steps of ``glide live`` updates so far) gets its targets too.

    Args:
        steps: the plan steps, in order.
        instances: the instance beliefs by key (table frame, metres and m²).
        world_from_table: 4x4 transform, table frame to world (default: the same).
        sizes: object sizes (m), ``"*"`` the default.
        frame_id: the world frame's name in the poses.
        max_sigma_m: the uncertainty threshold (m; default: half the object's size).
        strict: refuse to make targets if any step is flagged.
        robot: the robot pose ``world_from_table`` came from.
        shapes: shapes of named objects (an object not named: a cube of its size).
        containers: locations that are bins, with their shapes.
        known_places: fixed places by symbol, ``{"xy_m": [x, y]}`` (table frame, m).

    Raises:
        ExecutorError: a step whose instance is missing, or (strict) too uncertain.
    """
    if world_from_table is None:
        world_from_table = transform((0.0, 0.0, 0.0), 0.0)
    rot = world_from_table[:3, :3]
    table_z = float(world_from_table[2, 3])
    shapes = shapes or {}
    containers = containers or {}
    places = known_places or {}

    def size_of(obj: str) -> float:
        """The object's height (its size, for a cube)."""
        return shapes[obj].height_m if obj in shapes else sizes.get(obj, sizes["*"])

    def footprint_of(obj: str) -> tuple[float, float]:
        return shapes[obj].footprint_m if obj in shapes else (size_of(obj),) * 2

    # the height of each object's base above the table top, once the plan has put it
    base_z: dict[str, float] = {}

    def level_z(obj: str) -> float:
        """An object the plan has not moved: its level times its height."""
        return state.level.get(obj, 0) * size_of(obj)

    movable = {s.object for s in steps}  # objects, not locations
    state = WorldState()
    for name, start in instances.items():
        if start.version == 0:
            state = WorldState(
                {**state.xy_m, name: start.mean}, {**state.level, name: 0}, state.on_top
            )
    targets: list[Target] = []
    flagged: list[int] = []
    held: str | None = None
    for step in steps:
        text = f"({step.action} {step.object} {step.location})"
        header = Header(frame_id=frame_id, stamp=Time.from_s(step.t_start_s))
        down = Vector3Stamped(header=header, vector=Vector3(x=0.0, y=0.0, z=-1.0))
        up = Vector3Stamped(header=header, vector=Vector3(x=0.0, y=0.0, z=1.0))
        inst = instances.get(step.instance)
        if inst is None:
            raise ExecutorError(
                f"step {step.index} {text}: the grounded plan has no instance '{step.instance}'"
            )
        sigma = float(math.sqrt(max(inst.cov[0][0], inst.cov[1][1])))
        obj_size = size_of(step.object)
        limit = max_sigma_m if max_sigma_m is not None else 0.5 * min(footprint_of(step.object))
        uncertain = sigma > limit
        if uncertain:
            flagged.append(step.index)
            if strict:
                raise ExecutorError(
                    f"step {step.index} {text}: instance '{step.instance}' is too uncertain "
                    f"to act on (1-sigma {sigma * 100:.1f} cm > {limit * 100:.1f} cm; {{param}})",
                    parameter="max_sigma_m",
                )
        # A place step whose object is not in the hand and that moves it from a known
        # source, (move cup-1 tray seat-1), is a pick at the source, then the place.
        kinds: list[Literal["pick", "place"]] = [step.kind]
        if step.kind == "place" and held is None and step.moves and step.source:
            kinds = ["pick", "place"]
        for kind in kinds:
            if kind == "pick":
                if held is not None:
                    raise ExecutorError(
                        f"step {step.index} {text}: picks '{step.object}' while '{held}' is held"
                    )
                if step.object in state.xy_m:  # grounded, or where the robot put it
                    xy = np.asarray(state.xy_m[step.object])
                elif step.kind == "pick":
                    xy = np.asarray(inst.mean)
                else:
                    xy = _source_xy(instances, places, state, step, text)
                level = state.level.get(step.object, 0)
                support = None
                others = [np.asarray(v) for k, v in state.xy_m.items() if k != step.object]
                state = state.picked(step.object)
                held = step.object
            else:  # a place: on top of what lies at the location
                if held != step.object:
                    raise ExecutorError(
                        f"step {step.index} {text}: places '{step.object}', which is not held"
                    )
                spot, offset = step.location, np.zeros(2)
                if step.location in containers:
                    # side by side in a bin while it has room, then stacked
                    spot, offset = _bin_spot(
                        state, step.location, containers[step.location], footprint_of(step.object)
                    )
                top = state.top_of(spot)
                if top is None and spot in movable and spot != step.object:
                    top = spot  # the location is an object: onto it (a cup onto a saucer)
                if top is not None:
                    xy = np.asarray(state.xy_m[top])
                    level = state.level[top] + 1
                else:
                    xy = np.asarray(inst.mean) + offset
                    level = 0
                support = top
                others = [
                    np.asarray(v) for k, v in state.xy_m.items() if k not in (step.object, top)
                ]
                state = state.placed(step.object, top or spot, (float(xy[0]), float(xy[1])), level)
                held = None
            if kind == "place":
                if support is not None:  # on what it rests on, where the robot put that
                    below = base_z.get(support, level_z(support)) + size_of(support)
                else:
                    below = BIN_FLOOR_M if step.location in containers else 0.0
                base_z[step.object] = below
            else:
                below = base_z.get(step.object, level * obj_size)
            z_table = below + obj_size / 2
            world = rot @ np.array([xy[0], xy[1], z_table]) + world_from_table[:3, 3]
            yaw = _grasp_yaw(xy, others, world_from_table, shapes.get(step.object))
            q = quaternion_xyzw(top_down_rotation(yaw))
            targets.append(
                Target(
                    step=step.index,
                    step_text=text,
                    t_s=step.t_start_s,
                    kind=kind,
                    object=step.object,
                    location=step.source
                    if kind == "pick" and step.kind == "place"
                    else step.location,
                    instance=step.instance,
                    pose=PoseStamped(
                        header=header,
                        pose=Pose(
                            position=Point(x=float(world[0]), y=float(world[1]), z=float(world[2])),
                            orientation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]),
                        ),
                    ),
                    approach=GripperTranslation(
                        direction=down, desired_distance=0.12, min_distance=0.06
                    ),
                    retreat=GripperTranslation(
                        direction=up, desired_distance=0.15, min_distance=0.08
                    ),
                    yaw_rad=yaw,
                    level=level,
                    support=support,
                    sigma_m=sigma,
                    uncertain=uncertain,
                )
            )
    return TargetPlan(
        frame_id=frame_id,
        world_from_table=world_from_table.tolist(),
        table_z_m=table_z,
        object_size_m=sizes,
        object_shapes=shapes or {},
        containers=containers or {},
        robot=robot,
        max_sigma_m=max_sigma_m if max_sigma_m is not None else 0.5 * sizes["*"],
        targets=targets,
        uncertain_steps=flagged,
    )


def _source_xy(
    instances: Mapping[str, Instance],
    known_places: Mapping[str, Any],
    state: WorldState,
    step: GroundedStep,
    text: str,
) -> np.ndarray:
    """Where a moving step's object lies before it: on top of its source, in the table frame.

    The source's grounded instance, else its known place (the grounded plan's
    ``parameters.known_places``).

    Raises:
        ExecutorError: neither the object nor its source was grounded or known.
    """
    source = step.source
    if source in state.xy_m:  # the source is an object, or holds one the robot put there
        return np.asarray(state.xy_m[source])
    start = instances.get(source)
    if start is not None:
        return np.asarray(start.mean)
    known = known_places.get(source)
    if known is not None:  # a fixed source the grounding knew the place of (--places)
        return np.asarray(known["xy_m"], dtype=float)
    raise ExecutorError(
        f"step {step.index} {text}: where '{step.object}' lies before the step is "
        f"unknown: the person looked at neither it nor its source '{source}', and no "
        f"known place gives '{source}' (glide ground --places)"
    )


def _bin_spot(
    state: WorldState, location: str, bin_shape: ObjectShape, footprint_m: tuple[float, float]
) -> tuple[str, np.ndarray]:
    """Where in a bin the next object goes: a free slot, else on the lowest column.

    Returns:
        The slot's key in the world state (``blue-bin#0``) and its offset from the
        bin's centre, table frame (metres).
    """
    slots = slots_in(bin_shape, footprint_m, 64) or [(0.0, 0.0)]
    keys = [f"{location}#{k}" for k in range(len(slots))]
    for key, slot in zip(keys, slots, strict=True):
        if state.top_of(key) is None:
            return key, np.asarray(slot)
    k = min(range(len(keys)), key=lambda i: (len(_stack_below(state, keys[i], 10**6)), i))
    return keys[k], np.asarray(slots[k])


def _stack_below(state: WorldState, location: str, level: int) -> list[str]:
    out: list[str] = []
    cur = location
    while cur in state.on_top and len(out) < level:
        cur = state.on_top[cur]
        out.append(cur)
    return out


def parse_table_pose(table_pose: str | None) -> np.ndarray:
    """``X,Y,Z,YAW_DEG`` (the table frame's origin and heading in the world) -> 4x4.

    Raises:
        OptionError: not four finite numbers in range.
    """
    if table_pose is None:
        return transform((0.0, 0.0, 0.0), 0.0)
    try:
        x, y, z, yaw = (float(v) for v in table_pose.split(","))
    except ValueError:
        raise OptionError(
            f"{{param}} must be X,Y,Z,YAW_DEG (metres, degrees), got '{table_pose}'",
            parameter="table_pose",
        ) from None
    if not all(math.isfinite(v) and abs(v) <= MAX_COORD_M for v in (x, y, z)) or not (
        math.isfinite(yaw) and abs(yaw) <= 3600
    ):
        raise OptionError(
            f"{{param}} needs finite X,Y,Z within {MAX_COORD_M:g} m and a yaw within "
            f"3600 degrees, got '{table_pose}'",
            parameter="table_pose",
        )
    return transform((x, y, z), math.radians(yaw))


def parse_robot_pose(text: str) -> RobotPose:
    """``X,Y,YAW_DEG`` (the robot base's position and heading in the table frame).

    Raises:
        OptionError: not three finite numbers in range.
    """
    try:
        x, y, yaw = (float(v) for v in text.split(","))
    except ValueError:
        raise OptionError(
            f"{{param}} must be X,Y,YAW_DEG (metres, degrees), got '{text}'",
            parameter="robot_pose",
        ) from None
    if not all(math.isfinite(v) and abs(v) <= MAX_COORD_M for v in (x, y)) or not (
        math.isfinite(yaw) and abs(yaw) <= 3600
    ):
        raise OptionError(
            f"{{param}} needs finite X,Y within {MAX_COORD_M:g} m and a yaw within "
            f"3600 degrees, got '{text}'",
            parameter="robot_pose",
        )
    return RobotPose(base_xy_m=(x, y), yaw_deg=yaw)


def robot_frame(
    scene: Scene | None, table_pose: str | None = None
) -> tuple[np.ndarray, RobotPose | None]:
    """The targets' ``world_from_table``: the world frame is the robot's base frame.

    With ``--table-pose`` the table stands there in the robot's world; otherwise the
    scene's robot pose places the robot on the table (a scene without one: the robot at
    the table's centre); without either, the world is the table frame.

    Args:
        scene: the scene (its ``robot``), if any.
        table_pose: ``X,Y,Z,YAW_DEG`` of the table in the robot's world (``--table-pose``).

    Returns:
        The 4x4 ``world_from_table`` and the robot pose it came from (``None``: from
        ``table_pose`` or the identity).

    Raises:
        OptionError: both a table pose and a scene with a robot pose, or a bad table pose.
    """
    if table_pose is not None:
        if scene is not None and scene.robot is not None:
            raise OptionError(
                '{param} and the scene\'s "robot" both place the robot: give one of them',
                parameter="table_pose",
            )
        return parse_table_pose(table_pose), None
    if scene is not None:
        pose = scene.robot_pose()
        return pose.base_from_table(), pose
    return transform((0.0, 0.0, 0.0), 0.0), None
