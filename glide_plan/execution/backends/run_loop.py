"""The run of a physics backend: its skills on its world, judged by the world.

The ``pybullet`` and ``mujoco`` backends run the same loop over the targets: with
``refine``, the overhead camera first learns each picked object's appearance at its
grounded location (one blob per instance) and finds it again before the grasp; each
pick is verified as it happens and binds the plan symbol to the body found at the
grounded place (the robot acts on instances, not names); each place is judged by where
the object comes to rest (:mod:`.verify`), and the run by where every object ends.

A world offers: ``objects`` and ``bins`` (names), ``shapes``, ``position(name)``,
``state(name)``, ``states()``, ``hand()``, ``table_z``, ``sim_s``, ``camera()``,
``image_bgr(camera)``, ``upright()``, ``transit(xyz, quat)`` and ``settle(duration)`` (in
the world's own unit: steps for pybullet, seconds for MuJoCo).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from glide_plan.errors import ExecutorError
from glide_plan.execution.backends import ExecutionReport, StepOutcome
from glide_plan.execution.backends.pybullet_world import (
    grasp_above_centre_m,
    target_quat,
    target_xyz,
)
from glide_plan.execution.backends.verify import (
    BinPlace,
    BodyState,
    Check,
    stacks_of,
    verify_outcome,
    verify_pick,
    verify_place,
)
from glide_plan.execution.reach import check_targets, shape_of
from glide_plan.execution.targets import TargetPlan
from grounding.demos.demo_folder import Scene
from perception.appearance.crops import (
    Appearance,
    Blob,
    appearance_of,
    associate,
    detect,
    object_blobs,
)
from perception.geometry.shapes import ObjectShape

logger = logging.getLogger(__name__)

#: The camera looks for an instance within the search radius plus this many standard
#: deviations of its grounded position.
UNCERTAINTY_GATE = 3.0


@dataclass(frozen=True)
class Skills:
    """What a physics backend brings to the run.

    Attributes:
        backend: its name in the report (``"pybullet"``).
        pick: ``pick(sim, grasp_xyz, quat, above_xyz)`` -> a record with ``held``.
        place: ``place(sim, body, release_xyz, quat, above_xyz, centre_xy)`` -> a record
            with ``still_held`` and ``describe()``.
        camera_height_m: the overhead camera's height above the table (m).
        settle_after_place: how long the world settles after each place (its unit).
        settle_at_end: how long it settles before the final check (its unit).
    """

    backend: str
    pick: Callable[..., Any]
    place: Callable[..., Any]
    camera_height_m: float
    settle_after_place: float
    settle_at_end: float


def check_scene(
    plan: TargetPlan, scene: Scene | None, backend: str, colours: Collection[str]
) -> Scene:
    """The scene, checked before anything moves.

    It must hold the plan's objects in colours the simulator draws, and every target
    must be within reach and grasp.

    Raises:
        ExecutorError: no scene, an object of the plan missing from it, a colour the
            simulator cannot draw, a target out of reach or too wide to grasp.
    """
    if scene is None:
        raise ExecutorError(f"the {backend} backend needs --scene (the objects on the table)")
    missing = sorted({t.object for t in plan.targets} - set(scene.objects))
    if missing:
        raise ExecutorError(
            f"scene does not match the plan: no object '{missing[0]}' "
            f"(scene has: {', '.join(sorted(scene.objects)) or 'nothing'})"
        )
    unknown = {n: o.colour for n, o in scene.objects.items() if o.colour not in (None, *colours)}
    if unknown:
        name, colour = sorted(unknown.items())[0]
        raise ExecutorError(
            f"scene object '{name}' has colour '{colour}', which the simulator cannot draw "
            f"(it knows {', '.join(colours)}; leave it out for grey)"
        )
    check_targets(plan, scene)
    return scene


def associate_within(
    guesses_uv: Sequence[tuple[float, float]], blobs: Sequence[Blob], radii_px: Sequence[float]
) -> list[int | None]:
    """One distinct blob per guess, each within its own radius (pixels).

    The blobs are assigned as :func:`~perception.appearance.crops.associate` does
    (least total distance); a guess whose blob lies beyond its own radius gets none.

    Args:
        guesses_uv: where each instance is thought to be, ``(u, v)`` pixels.
        blobs: the candidates.
        radii_px: how far from its guess each instance may be found, pixels.

    Returns:
        The blob index of each guess, or ``None``.
    """
    matched = associate(guesses_uv, blobs, max(radii_px, default=0.0))
    return [
        None if k is None or np.hypot(*np.subtract(blobs[k].centroid_uv, guess)) > radius else k
        for k, guess, radius in zip(matched, guesses_uv, radii_px, strict=True)
    ]


def _body_near(sim: Any, xyz: np.ndarray, exclude: set[str]) -> str | None:
    """The body whose centre is nearest ``xyz`` on the table plane, within its size."""
    best, best_d = None, float("inf")
    for name in sim.objects:
        if name in exclude:
            continue
        d = float(np.hypot(*(sim.position(name)[:2] - xyz[:2])))
        if d < best_d and d < max(sim.shapes[name].radius_m, 0.03):
            best, best_d = name, d
    return best


def _by_symbol(
    sim: Any, bound: dict[str, str], bound_bins: dict[str, str]
) -> tuple[dict[str, BodyState], dict[str, ObjectShape], dict[str, BinPlace]]:
    """The world by plan symbol: each symbol the robot acted on is the body (bin) it found.

    A body no symbol is bound to keeps its scene name, primed if a symbol took it.
    """

    def rename(names: list[str], symbol_of: dict[str, str]) -> dict[str, str]:
        taken = set(symbol_of.values())
        return {n: symbol_of.get(n, n + "'" if n in taken else n) for n in names}

    objects = rename(list(sim.objects), {b: s for s, b in bound.items()})
    holders = rename(list(sim.bins), {b: s for s, b in bound_bins.items()})
    return (
        {objects[n]: st for n, st in sim.states().items()},
        {objects[n]: sh for n, sh in sim.shapes.items()},
        {holders[n]: place for n, place in sim.bins.items()},
    )


def _key(symbol: str, bound: dict[str, str], states: dict[str, BodyState]) -> str:
    """A symbol's key in :func:`_by_symbol`'s states (unbound and its name taken: primed)."""
    return symbol if symbol in bound or symbol + "'" not in states else symbol + "'"


def _bin_near(sim: Any, xyz: np.ndarray) -> str | None:
    """The bin holding ``xyz`` on the table plane (or within 3 cm of its wall), nearest first."""
    near = [
        (float(np.hypot(xyz[0] - b.xy_m[0], xyz[1] - b.xy_m[1])), name)
        for name, b in sim.bins.items()
        if b.holds(xyz[:2], margin_m=-0.03)
    ]
    return min(near)[1] if near else None


def _height(sim: Any, name: str | None) -> float:
    """An object's height (m; a 6.5 cm cube's for one the world does not hold)."""
    return sim.shapes[name].height_m if name in sim.shapes else 0.065


def _alias(symbol: str, body: str) -> str:
    return "" if body == symbol else f" (the scene's {body}: the instance at the grounded place)"


def run(
    sim: Any,
    plan: TargetPlan,
    refine: bool,
    search_radius_m: float,
    start_wall: float,
    skills: Skills,
) -> ExecutionReport:
    """Execute ``plan`` in ``sim`` with ``skills``, judged by the world (see the module).

    Args:
        sim: the backend's world (see the module for what it offers).
        plan: the targets.
        refine: find each object in a camera image near its target before a pick.
        search_radius_m: how far from the target the camera may find it (m), widened by
            :data:`UNCERTAINTY_GATE` standard deviations of the instance's grounded position.
        start_wall: ``time.perf_counter()`` when the run began (s).
        skills: the backend's pick and place, camera height and settle times.

    Returns:
        The report: each step's outcome and the world at the end.
    """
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
        side = min((min(sh.footprint_m) for sh in sim.shapes.values()), default=0.065)
        side_px = side * cam.fx_px / skills.camera_height_m
        blobs = object_blobs(first, side_px**2, ignore=robot_px)
        guesses = [tuple(cam.project(target_xyz(t)[None, :])[0]) for t in picks]
        # each instance is looked for within the search radius widened by its grounded
        # uncertainty (three standard deviations of its position)
        px_per_m = cam.fx_px / skills.camera_height_m
        radii_px = [(search_radius_m + UNCERTAINTY_GATE * t.sigma_m) * px_per_m for t in picks]
        for t, k in zip(picks, associate_within(guesses, blobs, radii_px), strict=True):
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
    bound_bins: dict[str, str] = {}  # ... and each bin symbol to the bin there
    transit = max(0.30, sim.table_z + 0.12 + sum(sh.height_m for sh in sim.shapes.values()))
    for t in plan.targets:
        goal = target_xyz(t)
        note = ""
        if t.kind == "pick" and t.object in appearances:
            sim.upright()
            image, robot_px = sim.image_bgr(cam)
            # look again where the object was seen: it may have been bumped since
            near = seen_at[t.object]
            found = detect(
                image,
                appearances[t.object],
                near,
                0.05 * cam.fx_px / skills.camera_height_m,
                ignore=robot_px,
            )
            if found is not None:
                # the blob is the object's top and the sides the camera sees: its
                # centroid is the projection of the object's centre, not of its top
                hit = cam.ray_to_plane(np.array([found]), float(goal[2]))[0]
                moved_cm = np.linalg.norm(hit[:2] - goal[:2]) * 100
                note = f" (camera moved the target by {moved_cm:.1f} cm)"
                goal = np.array([hit[0], hit[1], goal[2]])
        if t.kind == "place" and t.support in released_at:
            # stack on the support where the robot itself put it down
            base = released_at[t.support]
            # ... and at the height it rests at, not the height the plan assumed
            height = base[2] + (_height(sim, t.support) + _height(sim, t.object)) / 2
            goal = np.array([base[0], base[1], height])
        quat = target_quat(t)
        above = np.array([goal[0], goal[1], transit])
        if t.kind == "place":
            sim.transit(above, quat)  # carrying: keep to the transit height
        # a pick: the hand is empty, the skill moves there in joint space
        if t.kind == "pick":
            # the instance: the body at the grounded place, whatever its name
            expected = bound.get(t.object) or _body_near(sim, goal, exclude=set(bound.values()))
            # the fingers close at the height the plan's shape of the object needs
            grasp = goal + np.array([0, 0, grasp_above_centre_m(shape_of(plan, t.object))])
            before = sim.states()
            record = skills.pick(sim, grasp, quat, above)
            held = record.held
            body = expected or (held[0] if len(held) == 1 else t.object)
            if body not in sim.objects:
                check = Check(False, "grasp", f"no object at the grounded place of {t.object}")
            else:
                hand = sim.hand()
                check = verify_pick(
                    body,
                    held,
                    before[body],
                    sim.state(body),
                    float(hand[2] - grasp[2]),
                    (float(hand[0]), float(hand[1])),
                    sim.shapes[body].grasp_width_m(),
                )
            ok = check.ok
            if ok:
                bound[t.object] = body
                msg = "grasped" + _alias(t.object, body) + note
            else:
                msg = f"{check.check}: {check.message}{note}"
        elif t.object not in bound:  # its pick failed: nothing of it to put down
            ok, msg = False, "not held: its pick failed"
        else:
            body = bound[t.object]
            support = None if t.support is None else bound.get(t.support, t.support)
            # the tool point when the object rests as planned (held as it was picked)
            release = goal + np.array([0, 0, grasp_above_centre_m(shape_of(plan, t.object))])
            centre = sim.position(support)[:2] if support in sim.objects else goal[:2]
            record_place = skills.place(sim, body, release, quat, above, centre)
            released_at[t.object] = sim.position(body)
            sim.settle(skills.settle_after_place)
            container = None
            if t.support is None and t.location in plan.containers:
                # the bin at the grounded place, whatever its name (as for objects)
                container = bound_bins.get(t.location) or _bin_near(sim, goal)
            if container is not None:
                bound_bins[t.location] = container
            states, shapes, bins = _by_symbol(sim, bound, bound_bins)

            check = verify_place(
                _key(t.object, bound, states),
                states,
                shapes,
                sim.table_z,
                support=_key(t.support, bound, states)
                if t.support is not None and support in sim.objects
                else None,
                container=None if container is None else t.location,
                bins=bins,
                still_held=record_place.still_held,
            )
            ok = check.ok
            if ok:
                msg = check.message
                if container is not None and container != t.location:
                    msg += f" (the scene's {container}: the bin at the grounded place)"
                elif support is not None and support != t.support:
                    msg += f" (the scene's {support})"
            else:
                msg = f"{check.check}: {check.message} ({record_place.describe()})"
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
    sim.settle(skills.settle_at_end)
    final = {n: st.xyz_m for n, st in sim.states().items()}
    by_symbol, shapes, bins = _by_symbol(sim, bound, bound_bins)
    stacks = stacks_of(plan, by_symbol, shapes, sim.table_z, bins)
    ok_steps = all(o.success for o in outcomes)
    wrong = verify_outcome(plan, by_symbol, shapes, sim.table_z, bins)
    success = bool(ok_steps and not wrong)
    if success:
        message = "every object rests where the plan needs it"
    elif not ok_steps:
        failed = [o for o in outcomes if not o.success]
        message = f"{len(failed)} step(s) failed, first step {failed[0].step}"
        if wrong:
            message += f"; {wrong[0].message}"
    else:
        message = f"not as planned: {wrong[0].message}"
    return ExecutionReport(
        skills.backend,
        success,
        outcomes,
        final,
        stacks,
        message,
        time.perf_counter() - start_wall,
        sim.sim_s,
    )
