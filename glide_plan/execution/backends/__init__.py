"""Robot backends, by name: each turns a target plan into motion.

A backend is a callable ``(plan, scene, options) -> ExecutionReport``. ``dry-run``
checks that the arm reaches every target and the gripper takes every object
(:mod:`~glide_plan.execution.reach`, as every backend does before moving) and writes
the targets; ``pybullet`` and ``mujoco`` (extra ``sim``) execute them on a simulated
Franka Panda. A backend whose library is missing raises, naming the extra to install.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from glide_plan.errors import ExecutorError
from glide_plan.execution.targets import TargetPlan
from grounding.demos.demo_folder import Scene


@dataclass(frozen=True)
class StepOutcome:
    """What happened at one target."""

    step: int
    kind: str
    object: str
    success: bool
    message: str
    object_world_xyz_m: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class ExecutionReport:
    """The outcome of executing a target plan."""

    backend: str
    success: bool
    steps: list[StepOutcome]
    final_world_xyz_m: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    stacks: dict[str, list[str]] = field(default_factory=dict)
    message: str = ""
    wall_s: float = 0.0
    sim_s: float = 0.0


Backend = Callable[[TargetPlan, Scene | None, dict[str, Any]], ExecutionReport]


def _dry_run(plan: TargetPlan, scene: Scene | None, options: dict[str, Any]) -> ExecutionReport:
    from glide_plan.execution.reach import check_gripper, check_reach

    # the reach and grasps every backend checks before moving (the reach where the
    # robot's place is known)
    if options.get("check_reach", True):
        check_reach(plan)
    check_gripper(plan, scene)
    steps = [
        StepOutcome(t.step, t.kind, t.object, True, "not executed (dry run)") for t in plan.targets
    ]
    return ExecutionReport("dry-run", True, steps, message=f"{len(steps)} targets, not executed")


def _pybullet(plan: TargetPlan, scene: Scene | None, options: dict[str, Any]) -> ExecutionReport:
    from glide_plan.execution.backends.pybullet_sim import execute

    return execute(plan, scene, **options)


def _mujoco(plan: TargetPlan, scene: Scene | None, options: dict[str, Any]) -> ExecutionReport:
    from glide_plan.execution.backends.mujoco_sim import execute

    return execute(plan, scene, **options)


BACKENDS: dict[str, Backend] = {"dry-run": _dry_run, "pybullet": _pybullet, "mujoco": _mujoco}


def get_backend(name: str) -> Backend:
    """The backend registered as ``name``.

    Raises:
        ExecutorError: unknown name.
    """
    try:
        return BACKENDS[name]
    except KeyError:
        raise ExecutorError(
            f"unknown backend '{name}' (choose from {', '.join(BACKENDS)})"
        ) from None


def execute(
    plan: TargetPlan,
    backend: str = "dry-run",
    scene: Scene | None = None,
    *,
    refine: bool = True,
    check_reach: bool = True,
) -> ExecutionReport:
    """Execute a target plan on a robot backend.

    Args:
        plan: the targets (:func:`~glide_plan.execution.targets.make_targets`).
        backend: ``"dry-run"`` (writes nothing, moves nothing), ``"pybullet"`` or
            ``"mujoco"`` (a simulated Franka Panda; extra ``sim``).
        scene: the objects on the table (``scene.json``), needed by the simulators.
        refine: simulators: find each object in the camera image before a pick.
        check_reach: ``dry-run``: check the arm's reach from the world origin (off:
            the robot's place is not known; a physics backend always checks).

    Raises:
        ExecutorError: an unknown backend, a missing scene, or a plan it cannot run.
    """
    options: dict[str, Any] = {"refine": refine} if backend in ("pybullet", "mujoco") else {}
    if backend == "dry-run":
        options["check_reach"] = check_reach
    return get_backend(backend)(plan, scene, options)
