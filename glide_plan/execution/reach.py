"""What the robot can do before it moves: reach every target, take every object.

Backend-neutral checks of a :class:`~glide_plan.execution.targets.TargetPlan`, run by
``dry-run`` and by every physics backend before anything moves, so all of them refuse
the same plans in the same words. The plan's world frame is the robot's base frame
(origin on the base axis, the table top at ``table_z_m``); the arm's reach is a
:class:`~perception.geometry.robot_base.Workspace`.
"""

from __future__ import annotations

import numpy as np

from glide_plan.errors import ExecutorError
from glide_plan.execution.targets import Target, TargetPlan
from grounding.demos.demo_folder import Scene
from perception.geometry.robot_base import PANDA_WORKSPACE, Workspace
from perception.geometry.shapes import ObjectShape

__all__ = ["PANDA_GRIPPER_OPENING_M", "check_gripper", "check_reach", "check_targets"]

#: The Panda hand's largest opening between its fingers (m).
PANDA_GRIPPER_OPENING_M = 0.08


def base_xyz(plan: TargetPlan, t: Target) -> np.ndarray:
    """A target's position in the robot's base frame, shape ``(3,)``, metres.

    The base frame's z is the height above the table top.
    """
    p = t.pose.pose.position
    return np.array([p.x, p.y, p.z - plan.table_z_m])


def check_reach(plan: TargetPlan, workspace: Workspace = PANDA_WORKSPACE) -> None:
    """Refuse a plan with a target the arm cannot reach, in one line.

    Raises:
        ExecutorError: ``step 3 (place b red): target for 'b' is 0.21 m from the arm's
            base axis, closer than 0.22 m`` (the first such target).
    """
    for t in plan.targets:
        problem = workspace.reach_problem(base_xyz(plan, t))
        if problem is not None:
            raise ExecutorError(
                f"step {t.step} {t.step_text}: the {t.kind} target of '{t.object}' is {problem}"
                f" ({workspace.name} at the world origin)"
            )


def shape_of(plan: TargetPlan, obj: str, scene: Scene | None = None) -> ObjectShape:
    """An object's shape: the scene's if it says, else the plan's, else a cube of its size."""
    if scene is not None and obj in scene.objects and scene.objects[obj].shape is not None:
        shape = scene.objects[obj].shape
        assert shape is not None
        return shape
    if obj in plan.object_shapes:
        return plan.object_shapes[obj]
    return ObjectShape.cube(plan.object_size_m.get(obj, plan.object_size_m.get("*", 0.065)))


def check_gripper(
    plan: TargetPlan, scene: Scene | None = None, opening_m: float = PANDA_GRIPPER_OPENING_M
) -> None:
    """Refuse a pick of an object wider than the gripper opens, in one line.

    The width is taken along the shape's grasp axis (a cube's side, a cylinder's
    diameter); with a scene, the wider of the plan's and the scene's.

    Raises:
        ExecutorError: ``step 0 (pick plate-1 shelf): 'plate-1' (plate 9.0 cm across,
            1.5 cm high) is 9.0 cm wide where the fingers close, wider than the
            gripper's 8 cm opening``.
    """
    for t in plan.targets:
        if t.kind != "pick":
            continue
        shapes = [shape_of(plan, t.object)]
        if scene is not None:
            shapes.append(shape_of(plan, t.object, scene))
            if t.object in scene.objects and scene.objects[t.object].shape is None:
                shapes.append(ObjectShape.cube(scene.objects[t.object].size_m))
        shape = max(shapes, key=lambda s: s.grasp_width_m())
        width = shape.grasp_width_m()
        if width > opening_m:
            raise ExecutorError(
                f"step {t.step} {t.step_text}: '{t.object}' ({shape.describe()}) is "
                f"{width * 100:.1f} cm wide where the fingers close, wider than the "
                f"gripper's {opening_m * 100:.0f} cm opening"
            )


def check_targets(
    plan: TargetPlan,
    scene: Scene | None = None,
    workspace: Workspace = PANDA_WORKSPACE,
    opening_m: float = PANDA_GRIPPER_OPENING_M,
) -> None:
    """Both checks, reach then gripper (what every backend runs before moving).

    Raises:
        ExecutorError: the first target out of reach, or object too wide.
    """
    check_reach(plan, workspace)
    check_gripper(plan, scene, opening_m)
