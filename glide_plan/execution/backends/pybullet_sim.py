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
:mod:`~glide_plan.execution.backends.pybullet_world`; the final check of the stacks is
:mod:`~glide_plan.execution.backends.verify`.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from glide_plan.errors import ExecutorError
from glide_plan.execution.backends import ExecutionReport, StepOutcome
from glide_plan.execution.backends.pybullet_skills import pick, place
from glide_plan.execution.backends.pybullet_world import (
    CAMERA_HEIGHT_M,
    COLOURS,
    GRASP_ABOVE_CENTRE_M,
    World,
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
    gui: bool = False,
) -> ExecutionReport:
    """Execute ``plan`` on a simulated Panda with the objects of ``scene``.

    Args:
        plan: the targets.
        scene: the objects on the table (true positions, sizes, colours).
        refine: find each object in a camera image near its target before a pick.
        search_radius_m: how far from the target the camera may find it.
        gui: open the pybullet window instead of running headless.

    Raises:
        ExecutorError: no scene, a scene without the plan's objects or with a colour
            the simulator cannot draw, a target out of reach, an object wider than
            the gripper opens, or pybullet missing.
    """
    if scene is None:
        raise ExecutorError("the pybullet backend needs --scene (the objects on the table)")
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
    sim = World(plan, scene, gui=gui)
    try:
        return _run(sim, plan, refine, search_radius_m, start_wall)
    finally:
        sim.close()


#: A placed object rests as planned when its height is this close to the planned one (m)
#: ... and it is tilted less than this (degrees): a cube perched on an edge of its
#: support (9 mm high, tilted) passed a 1 cm height check and fell off later.
REST_HEIGHT_TOL_M = 0.004
REST_TILT_TOL_DEG = 5.0

#: The Panda hand's largest opening between its fingers (m).
GRIPPER_OPENING_M = 0.08


def check_gripper(plan: TargetPlan, scene: Scene) -> None:
    """Refuse a pick of an object wider than the gripper opens (naming the step).

    The width is the larger of the plan's size for the object and the scene's.
    """
    for t in plan.targets:
        if t.kind != "pick":
            continue
        width = max(
            plan.object_size_m.get(t.object, plan.object_size_m.get("*", 0.0)),
            scene.objects[t.object].size_m if t.object in scene.objects else 0.0,
        )
        if width > GRIPPER_OPENING_M:
            raise ExecutorError(
                f"step {t.step} {t.step_text}: '{t.object}' is {width * 100:.1f} cm wide, wider "
                f"than the gripper's {GRIPPER_OPENING_M * 100:.0f} cm opening"
            )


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


def _run(
    sim: World, plan: TargetPlan, refine: bool, search_radius_m: float, start_wall: float
) -> ExecutionReport:
    cam = sim.camera()
    appearances: dict[str, Appearance] = {}
    seen_at: dict[str, tuple[float, float]] = {}  # where the camera first saw each object
    if refine:
        # Instance learning: each object to pick is matched to one distinct blob of
        # an object's size near its grounded location (one blob per instance), whose
        # colour becomes its appearance.
        sim.upright()
        first, robot_px = sim.image_bgr(cam)
        picks = [t for t in plan.targets if t.kind == "pick" and t.level == 0]
        picks = list({t.object: t for t in reversed(picks)}.values())[::-1]
        size = max(sim.sizes.values(), default=0.065)
        side_px = size * cam.fx_px / CAMERA_HEIGHT_M
        blobs = object_blobs(first, side_px**2, ignore=robot_px)
        guesses = [
            tuple(cam.project(target_xyz(t)[None, :] + np.array([[0, 0, size / 2]]))[0])
            for t in picks
        ]
        max_px = search_radius_m * cam.fx_px / CAMERA_HEIGHT_M
        for t, k in zip(picks, associate(guesses, blobs, max_px), strict=True):
            if k is None:
                logger.info("no object seen near the grounded %s", t.object)
                continue
            appearances[t.object] = appearance_of(blobs[k], first)
            seen_at[t.object] = blobs[k].centroid_uv
    outcomes: list[StepOutcome] = []
    released_at: dict[str, np.ndarray] = {}  # where the hand let go of each object
    # plan symbol -> the simulated body grasped for it at its grounded place: the
    # robot acts on instances, not on names (gaze may not tell same-looking
    # objects, or the bins they go to, apart)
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
            # look again where the object was seen: it may have been bumped since
            near = seen_at[t.object]
            found = detect(
                image,
                appearances[t.object],
                near,
                0.05 * cam.fx_px / CAMERA_HEIGHT_M,
                ignore=robot_px,
            )
            if found is not None:
                hit = cam.ray_to_plane(np.array([found]), float(top[2]))[0]
                moved_cm = np.linalg.norm(hit[:2] - goal[:2]) * 100
                note = f" (camera moved the target by {moved_cm:.1f} cm)"
                goal = np.array([hit[0], hit[1], goal[2]])
        if t.kind == "place" and t.support in released_at:
            # stack on the support where the robot itself put it down
            base = released_at[t.support]
            # ... and at the height it rests at, not the height the plan assumed
            height = (
                base[2] + (sim.sizes.get(t.support, 0.065) + sim.sizes.get(t.object, 0.065)) / 2
            )
            goal = np.array([base[0], base[1], height])
        quat = target_quat(t)
        above = np.array([goal[0], goal[1], transit])
        if t.kind == "place":
            sim.transit(above, quat)  # carrying: keep to the transit height
        # a pick: the hand is empty, the skill moves there in joint space
        if t.kind == "pick":
            # the instance: the body at the grounded place, whatever its name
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
            # the tool point when the object rests as planned (the fingers grip 1 cm
            # above its centre)
            release = goal + np.array([0, 0, GRASP_ABOVE_CENTRE_M])
            centre = sim.position(support)[:2] if support in sim.objects else goal[:2]
            record = place(sim, body, release, quat, above, centre)
            released_at[t.object] = sim.position(body)
            sim.settle(60)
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
                    and abs(pos[2] - (goal[2])) < REST_HEIGHT_TOL_M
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
    sim.settle(120)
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
        "pybullet",
        success,
        outcomes,
        final,
        stacks,
        message,
        time.perf_counter() - start_wall,
        sim.sim_s,
    )
