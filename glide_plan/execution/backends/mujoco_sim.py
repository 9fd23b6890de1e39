"""The ``mujoco`` backend: a Franka Panda executes the targets in MuJoCo, headless.

The same run as the ``pybullet`` backend (:mod:`.pybullet_sim`), on the world of
:mod:`.mujoco_world` with the skills of :mod:`.mujoco_skills`: each pick is verified by
what the fingers hold after the lift, each place by where the object comes to rest
(on its support or at its target, height and tilt), and the final columns by
:mod:`.verify`. With ``refine``, the overhead camera (rendered offscreen) first learns
each picked object's appearance at its grounded location and finds it again before
the grasp.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from glide_plan.errors import ExecutorError
from glide_plan.execution.backends import ExecutionReport, StepOutcome
from glide_plan.execution.backends.mujoco_skills import pick, place
from glide_plan.execution.backends.mujoco_world import CAMERA_HEIGHT_M, COLOURS, World
from glide_plan.execution.backends.pybullet_sim import (
    REST_HEIGHT_TOL_M,
    REST_TILT_TOL_DEG,
    check_gripper,
)
from glide_plan.execution.backends.pybullet_world import (
    GRASP_ABOVE_CENTRE_M,
    check_reach,
    target_quat,
    target_xyz,
)
from glide_plan.execution.backends.verify import stacks_as_planned, stacks_of
from glide_plan.execution.targets import TargetPlan
from grounding.demos.demo_folder import Scene
from perception.appearance.crops import Appearance, appearance_of, associate, detect, object_blobs

logger = logging.getLogger(__name__)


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
            (renders offscreen: ``MUJOCO_GL``, EGL by default).
        search_radius_m: how far from the target the camera may find it.

    Raises:
        ExecutorError: no scene, a scene without the plan's objects or with a colour
            the simulator cannot draw, a target out of reach, an object wider than
            the gripper opens, mujoco missing, or no offscreen rendering with ``refine``.
    """
    if scene is None:
        raise ExecutorError("the mujoco backend needs --scene (the objects on the table)")
    missing = sorted({t.object for t in plan.targets} - set(scene.objects))
    if missing:
        raise ExecutorError(
            f"scene does not match the plan: no object '{missing[0]}' "
            f"(scene has: {', '.join(sorted(scene.objects)) or 'nothing'})"
        )
    unknown = {n: o.colour for n, o in scene.objects.items() if o.colour not in (None, *COLOURS)}
    if unknown:
        name, colour = sorted(unknown.items())[0]
        raise ExecutorError(
            f"scene object '{name}' has colour '{colour}', which the simulator cannot draw "
            f"(it knows {', '.join(COLOURS)}; leave it out for grey)"
        )
    check_reach(plan)
    check_gripper(plan, scene)
    start_wall = time.perf_counter()
    sim = World(plan, scene)
    try:
        return _run(sim, plan, refine, search_radius_m, start_wall)
    finally:
        sim.close()


def _body_near(sim: World, xyz: np.ndarray, exclude: set[str]) -> str | None:
    """The body whose centre is nearest ``xyz`` on the table plane, within its size."""
    best, best_d = None, float("inf")
    for name in sim.objects:
        if name in exclude:
            continue
        d = float(np.hypot(*(sim.position(name)[:2] - xyz[:2])))
        if d < best_d and d < sim.sizes[name]:
            best, best_d = name, d
    return best


def _alias(symbol: str, body: str) -> str:
    return "" if body == symbol else f" (the scene's {body}: the instance at the grounded place)"


def _learn_appearances(
    sim: World, plan: TargetPlan, search_radius_m: float
) -> tuple[dict[str, Appearance], dict[str, tuple[float, float]]]:
    """Instance learning: each object to pick is matched to one blob near its grounded place.

    Returns:
        Each object's appearance, and where (pixels) the camera first saw it.
    """
    cam = sim.camera()
    appearances: dict[str, Appearance] = {}
    seen_at: dict[str, tuple[float, float]] = {}
    sim.upright()
    first, robot_px = sim.image_bgr(cam)
    picks = [t for t in plan.targets if t.kind == "pick" and t.level == 0]
    picks = list({t.object: t for t in reversed(picks)}.values())[::-1]
    size = max(sim.sizes.values(), default=0.065)
    side_px = size * cam.fx_px / CAMERA_HEIGHT_M
    blobs = object_blobs(first, side_px**2, ignore=robot_px)
    guesses = [
        tuple(cam.project(target_xyz(t)[None, :] + np.array([[0, 0, size / 2]]))[0]) for t in picks
    ]
    max_px = search_radius_m * cam.fx_px / CAMERA_HEIGHT_M
    for t, k in zip(picks, associate(guesses, blobs, max_px), strict=True):
        if k is None:
            logger.info("no object seen near the grounded %s", t.object)
            continue
        appearances[t.object] = appearance_of(blobs[k], first)
        seen_at[t.object] = blobs[k].centroid_uv
    return appearances, seen_at


def _run(
    sim: World, plan: TargetPlan, refine: bool, search_radius_m: float, start_wall: float
) -> ExecutionReport:
    cam = sim.camera()
    appearances: dict[str, Appearance] = {}
    seen_at: dict[str, tuple[float, float]] = {}
    if refine:
        appearances, seen_at = _learn_appearances(sim, plan, search_radius_m)
    outcomes: list[StepOutcome] = []
    released_at: dict[str, np.ndarray] = {}  # where the hand let go of each object
    # plan symbol -> the simulated body grasped for it at its grounded place
    bound: dict[str, str] = {}
    transit = max(0.30, sim.table_z + 0.12 + sum(sim.sizes.values()))
    for t in plan.targets:
        goal = target_xyz(t)
        note = ""
        if t.kind == "pick" and t.object in appearances:
            size = sim.sizes.get(t.object, 0.065)
            top = goal + np.array([0, 0, size / 2])
            sim.upright()
            image, robot_px = sim.image_bgr(cam)
            found = detect(
                image,
                appearances[t.object],
                seen_at[t.object],
                0.05 * cam.fx_px / CAMERA_HEIGHT_M,
                ignore=robot_px,
            )
            if found is not None:
                hit = cam.ray_to_plane(np.array([found]), float(top[2]))[0]
                moved_cm = np.linalg.norm(hit[:2] - goal[:2]) * 100
                note = f" (camera moved the target by {moved_cm:.1f} cm)"
                goal = np.array([hit[0], hit[1], goal[2]])
        if t.kind == "place" and t.support in released_at:
            # stack on the support where the robot itself put it down, at the height
            # it rests at
            base = released_at[t.support]
            height = (
                base[2] + (sim.sizes.get(t.support, 0.065) + sim.sizes.get(t.object, 0.065)) / 2
            )
            goal = np.array([base[0], base[1], height])
        quat = target_quat(t)
        above = np.array([goal[0], goal[1], transit])
        if t.kind == "place":
            sim.transit(above, quat)  # carrying: keep to the transit height
        if t.kind == "pick":
            expected = bound.get(t.object) or _body_near(sim, goal, exclude=set(bound.values()))
            grasp = goal + np.array([0, 0, GRASP_ABOVE_CENTRE_M])
            held = pick(sim, grasp, quat, above).held
            ok = len(held) == 1 and (expected is None or held[0] == expected)
            if ok:
                bound[t.object] = held[0]
            if not held:
                msg = "grasp failed" + note
            elif not ok:
                msg = f"grasped {'+'.join(held)}, not the body at the grounded place" + note
            else:
                msg = "grasped" + _alias(t.object, held[0]) + note
        else:
            body = bound.get(t.object, t.object)
            support = None if t.support is None else bound.get(t.support, t.support)
            release = goal + np.array([0, 0, GRASP_ABOVE_CENTRE_M])
            centre = sim.position(support)[:2] if support in sim.objects else goal[:2]
            record = place(sim, body, release, quat, above, centre)
            released_at[t.object] = sim.position(body)
            sim.settle(0.25)
            pos = sim.position(body)
            size = sim.sizes.get(body, 0.065)
            tilt = sim.tilt_deg(body)
            tilted = f", tilted {tilt:.0f} deg" if tilt >= 1.0 else ""
            if support is not None and support in sim.objects:
                under = sim.position(support)
                off = float(np.hypot(*(pos[:2] - under[:2])))
                rise = float(pos[2] - under[2])
                ok = (
                    off < 0.45 * size
                    and abs(rise - sim.sizes[support] / 2 - size / 2) < REST_HEIGHT_TOL_M
                    and tilt < REST_TILT_TOL_DEG
                )
                msg = (
                    f"on {t.support}, {off * 100:.1f} cm off its centre, "
                    f"{rise * 100:.1f} cm above it{tilted}"
                )
            else:
                off = float(np.hypot(*(pos[:2] - goal[:2])))
                ok = (
                    off < 0.75 * size
                    and abs(pos[2] - goal[2]) < REST_HEIGHT_TOL_M
                    and tilt < REST_TILT_TOL_DEG
                )
                msg = f"placed {off * 100:.1f} cm from its target{tilted}"
            if not ok:
                msg = f"missed: {msg} ({record.describe()})"
            elif record.still_held:
                ok = False
                msg = f"not released: {msg} ({record.describe()})"
        pos = sim.position(bound.get(t.object, t.object))
        outcomes.append(
            StepOutcome(
                t.step,
                t.kind,
                t.object,
                bool(ok),
                msg,
                (float(pos[0]), float(pos[1]), float(pos[2])),
            )
        )
    sim.settle(0.5)
    final: dict[str, tuple[float, float, float]] = {}
    for n in sim.objects:
        x, y, z = (float(v) for v in sim.position(n))
        final[n] = (x, y, z)
    symbol_of = {body: symbol for symbol, body in bound.items()}
    stacks = {
        loc: [symbol_of.get(b, b) for b in column]
        for loc, column in stacks_of(plan, final, sim.sizes).items()
    }
    ok_steps = all(o.success for o in outcomes)
    built = stacks_as_planned(plan, stacks)
    success = bool(ok_steps and built)
    message = (
        "built as planned"
        if success
        else ("steps failed" if not ok_steps else "stack order differs from the plan")
    )
    return ExecutionReport(
        "mujoco",
        success,
        outcomes,
        final,
        stacks,
        message,
        time.perf_counter() - start_wall,
        sim.sim_s,
    )
