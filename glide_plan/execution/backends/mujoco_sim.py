"""The ``mujoco`` backend: a Franka Panda executes the targets in MuJoCo, headless.

The same run as the ``pybullet`` backend (:mod:`.run_loop`), on the world of
:mod:`.mujoco_world` with the skills of :mod:`.mujoco_skills`, judged by the world in
the backend-neutral checks of :mod:`.verify` (a pick when the hand has lifted, a place
where the object comes to rest, the run by where every object ends). With ``refine``,
the overhead camera (rendered offscreen) first learns each picked object's appearance
at its grounded location and finds it again before the grasp.
"""

from __future__ import annotations

import logging
import time

from glide_plan.execution.backends import ExecutionReport
from glide_plan.execution.backends.mujoco_skills import pick, place
from glide_plan.execution.backends.mujoco_world import CAMERA_HEIGHT_M, COLOURS, World
from glide_plan.execution.backends.run_loop import Skills, check_scene, run
from glide_plan.execution.targets import TargetPlan
from grounding.demos.demo_folder import Scene

logger = logging.getLogger(__name__)

#: The mujoco skills, camera and settle times the shared run uses.
SKILLS = Skills(
    backend="mujoco",
    pick=pick,
    place=place,
    camera_height_m=CAMERA_HEIGHT_M,
    settle_after_place=0.25,
    settle_at_end=0.5,
)


def execute(
    plan: TargetPlan,
    scene: Scene | None,
    refine: bool = True,
    search_radius_m: float = 0.10,
) -> ExecutionReport:
    """Execute ``plan`` on a simulated Panda in MuJoCo with the objects of ``scene``.

    Args:
        plan: the targets.
        scene: the objects on the table (true positions, sizes, colours).
        refine: find each object in a camera image near its target before a pick
            (rendered offscreen: ``MUJOCO_GL``, EGL by default).
        search_radius_m: how far from the target the camera may find it (m), widened by
            three standard deviations of the instance's grounded position.

    Raises:
        ExecutorError: no scene, a scene without the plan's objects or with a colour
            the simulator cannot draw, a target out of reach, an object wider than
            the gripper opens, mujoco missing, or no offscreen rendering with ``refine``.
    """
    scene = check_scene(plan, scene, SKILLS.backend, COLOURS)
    start_wall = time.perf_counter()
    sim = World(plan, scene)
    try:
        return run(sim, plan, refine, search_radius_m, start_wall, SKILLS)
    finally:
        sim.close()
