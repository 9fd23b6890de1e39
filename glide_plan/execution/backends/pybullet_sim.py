"""The ``pybullet`` backend: a Franka Panda executes the targets in a physics simulation.

Each pick moves above the target at a safe transit height, descends along the
approach, closes the fingers slowly (friction only, no attachment), and lifts along
the retreat; each place creeps down until what lies there takes the object's weight,
eases the grip off, opens slowly and retreats watching that the object stays
(:mod:`~glide_plan.execution.backends.pybullet_skills`), and is checked: the object must rest on
its support (or at its target) within tolerance, or the step fails saying what the
hand sensed. With ``refine``, a
camera above the table first learns each picked object's appearance at its grounded
location and then finds it again in the image before the grasp (the paper's instance
learning, used to correct the few centimetres of a gaze estimate). The world is
:mod:`~glide_plan.execution.backends.pybullet_world`; the run over the targets, shared
with MuJoCo, is :mod:`~glide_plan.execution.backends.run_loop`; the checks are
:mod:`~glide_plan.execution.backends.verify`.
"""

from __future__ import annotations

import logging
import time

from glide_plan.execution.backends import ExecutionReport
from glide_plan.execution.backends.pybullet_skills import pick, place
from glide_plan.execution.backends.pybullet_world import (
    CAMERA_HEIGHT_M,
    COLOURS,
    World,
)
from glide_plan.execution.backends.run_loop import Skills, check_scene, run
from glide_plan.execution.targets import TargetPlan
from grounding.demos.demo_folder import Scene

logger = logging.getLogger(__name__)

#: The pybullet skills, camera and settle times the shared run uses.
SKILLS = Skills(
    backend="pybullet",
    pick=pick,
    place=place,
    camera_height_m=CAMERA_HEIGHT_M,
    settle_after_place=60,
    settle_at_end=120,
)


def execute(
    plan: TargetPlan,
    scene: Scene | None,
    refine: bool = True,
    search_radius_m: float = 0.10,
    gui: bool = False,
) -> ExecutionReport:
    """Execute ``plan`` on a simulated Panda with the objects of ``scene``.

    Args:
        plan: the targets.
        scene: the objects on the table (true positions, sizes, colours).
        refine: find each object in a camera image near its target before a pick.
        search_radius_m: how far from the target the camera may find it (m), widened by
            three standard deviations of the instance's grounded position.
        gui: open the pybullet window instead of running headless.

    Raises:
        ExecutorError: no scene, a scene without the plan's objects or with a colour
            the simulator cannot draw, a target out of reach, an object wider than
            the gripper opens, or pybullet missing.
    """
    scene = check_scene(plan, scene, SKILLS.backend, COLOURS)
    start_wall = time.perf_counter()
    sim = World(plan, scene, gui=gui)
    try:
        return run(sim, plan, refine, search_radius_m, start_wall, SKILLS)
    finally:
        sim.close()
