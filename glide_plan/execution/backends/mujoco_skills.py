"""Pick and place skills of the MuJoCo Panda: grip force, contact and friction, sensed.

The skills are those of the pybullet backend (:mod:`.pybullet_skills`), done with what a
Panda with a wrist force reading and a force-controlled gripper senses:

* a pick descends along the approach from a posture whose descent clears the other
  objects, closes the fingers at :data:`CLOSE_SPEED_M_S` with the grip force
  :data:`GRIP_FORCE_N` (held by friction between the rubber pads and the object, no
  attachment), and lifts back along the same path;
* a place descends to a little above the expected resting height, creeps down until
  the support takes the object's weight (the contact force between the held object and
  what is under it), seats it until the support carries the weight and
  :data:`SEAT_FORCE_N` more, eases the grip force off, opens the fingers slowly, frees
  a finger still touching, and retreats watching that the object stays.

The records (:class:`~.pybullet_skills.PlaceRecord`, :class:`~.pybullet_skills.PickRecord`)
are the pybullet backend's, so a failed step reads the same on both.
"""

from __future__ import annotations

import logging

import numpy as np

from glide_plan.execution.backends.mujoco_world import World
from glide_plan.execution.backends.pybullet_skills import PickRecord, PlaceRecord

logger = logging.getLogger(__name__)

#: The creep starts this far above the expected resting height of the tool point (m).
CREEP_FROM_M = 0.015
#: ... and gives up this far below it (nothing took the weight: report no support).
CREEP_TO_M = 0.02
#: Once contact is felt, the hand goes on down (at most this far, m) until the support
#: carries the object's weight and this much more (N).
SEAT_M = 0.002
SEAT_FORCE_N = 1.0
#: While the fingers let go, the arm is held this far below where the hand is (m).
PRESS_M = 0.0005
#: Creep speed of the tool point (m/s).
CREEP_SPEED_M_S = 0.02
#: Contact is felt when the support carries this share of the object's weight.
CONTACT_SHARE = 0.5
#: Finger speed while opening (m/s per finger; the Panda's own limit is 0.1 m/s).
OPEN_SPEED_M_S = 0.02
#: Time over which the grip force is eased off before the fingers open (s).
EASE_S = 0.25
#: The grip force left when eased off (N).
EASED_FORCE_N = 1.0
#: Finger speed while closing on an object (m/s per finger).
CLOSE_SPEED_M_S = 0.05
#: The squeeze of each finger on a held object (N; the Panda hand's continuous force
#: is 70 N for both fingers).
GRIP_FORCE_N = 20.0
#: Force the fingers may use when opening or moving empty (N).
FREE_FORCE_N = 40.0
#: The Panda hand's largest opening between its fingers (m).
OPENING_M = 0.08
#: Largest sideways move of the hand to free a finger still touching the object (m).
FREE_MAX_M = 0.008
#: The object rose with the hand on retreat when it climbed this much (m).
LIFTED_M = 0.003
#: Retreat watched this far up before the fast part (m).
WATCH_M = 0.03


def creep_until_contact(
    sim: World, body: str, start: np.ndarray, quat: tuple[float, ...], floor_z_m: float
) -> float | None:
    """Lower the hand from ``start`` until the support takes ``body``'s weight.

    Moves the tool point down in 1 mm IK steps at :data:`CREEP_SPEED_M_S`, reading the
    contact force every physics step, and seats the object once it is felt.

    Returns:
        The tool point's height when contact was felt (m, world frame), or None
        when nothing took the weight above ``floor_z_m``.
    """
    weight_n = sim.mass_kg(body) * 9.81
    steps_per_mm = max(1, round(0.001 / CREEP_SPEED_M_S / sim.dt))
    q = sim.joints()
    z = float(start[2])
    while z > floor_z_m:
        z -= 0.001
        q = sim.ik(np.array([start[0], start[1], z]), quat, q.tolist(), True)
        sim.command_arm(q)
        for _ in range(steps_per_mm):
            sim.step()
            if sim.support_force_n(body) > CONTACT_SHARE * weight_n:
                felt_z = float(sim.hand()[2])
                _seat(sim, body, quat, weight_n + SEAT_FORCE_N)
                return felt_z
    return None


def _seat(sim: World, body: str, quat: tuple[float, ...], force_n: float) -> None:
    """Press ``body`` down until its support pushes back with ``force_n`` (at most SEAT_M)."""
    start = sim.hand()
    q = sim.joints()
    for k in range(1, round(SEAT_M / 0.00025) + 1):
        if sim.support_force_n(body) >= force_n:
            break
        target = np.array([start[0], start[1], start[2] - 0.00025 * k])
        q = sim.ik(target, quat, q.tolist(), True)
        sim.command_arm(q)
        sim.settle(0.012)
    # keep pressing down gently while the fingers let go
    hand = sim.hand()
    q = sim.ik(np.array([hand[0], hand[1], hand[2] - PRESS_M]), quat, sim.joints().tolist(), True)
    sim.command_arm(q)
    sim.settle(0.05)


def _finger_ramp(
    sim: World, width_m: float, t_s: float, hold_s: float, force_n: float, body: str | None = None
) -> float:
    """Move the gripper's target opening linearly to ``width_m`` over ``t_s``, then hold.

    Returns:
        ``body``'s largest speed over the motion (m/s; 0 without a body).
    """
    start = sum(sim.finger_positions())
    steps = max(4, round(t_s / sim.dt))
    fastest = 0.0
    for i in range(1, steps + round(hold_s / sim.dt) + 1):
        u = min(1.0, i / steps)
        sim.set_gripper(start + (width_m - start) * u, force_n)
        sim.step()
        if body is not None:
            fastest = max(fastest, sim.speed_m_s(body))
    return fastest


def move_fingers(sim: World, width_m: float, speed_m_s: float, hold_s: float = 0.1) -> None:
    """Drive the fingers to an opening of ``width_m`` (m) at ``speed_m_s`` per finger."""
    travel = max(abs(width_m / 2 - s0) for s0 in sim.finger_positions())
    force = GRIP_FORCE_N if width_m < sum(sim.finger_positions()) else FREE_FORCE_N
    _finger_ramp(sim, width_m, travel / speed_m_s, hold_s, force)


def open_slowly(sim: World, body: str, width_m: float = OPENING_M) -> float:
    """Let go of ``body``: ease the grip force off, then open at :data:`OPEN_SPEED_M_S`.

    The gripper keeps closing with a force limit that falls from the grip force to
    :data:`EASED_FORCE_N` over :data:`EASE_S`, then its target opens at the limited
    speed. The arm is held still throughout.

    Returns:
        The object's largest speed while the fingers opened and just after (m/s).
    """
    fastest = 0.0
    ease_steps = max(1, round(EASE_S / sim.dt))
    for i in range(1, ease_steps + 1):
        force = GRIP_FORCE_N + (EASED_FORCE_N - GRIP_FORCE_N) * i / ease_steps
        sim.set_gripper(0.0, force)
        sim.step()
        fastest = max(fastest, sim.speed_m_s(body))
    travel = max(width_m / 2 - min(sim.finger_positions()), 0.0)
    return max(
        fastest, _finger_ramp(sim, width_m, travel / OPEN_SPEED_M_S, 0.05, FREE_FORCE_N, body)
    )


def pick(sim: World, grasp: np.ndarray, quat: tuple[float, ...], above: np.ndarray) -> PickRecord:
    """Grasp what lies at ``grasp`` (the tool point's grasp position) and lift it to ``above``.

    The arm takes a posture above the object from which the straight descent hits no
    other object (:meth:`World.plan_descent`), the hand opens fully, descends along the
    approach, closes at :data:`CLOSE_SPEED_M_S` with :data:`GRIP_FORCE_N`, and lifts back
    along the same path.
    """
    target = min(sim.objects, key=lambda n: float(np.linalg.norm(sim.position(n) - grasp)))
    seed, descent = sim.plan_descent(above, grasp, quat, ignore={target})
    sim.move(above, quat, seed)
    move_fingers(sim, OPENING_M, 0.1)
    sim.follow(descent[1:], 0.5)
    move_fingers(sim, 0.0, CLOSE_SPEED_M_S, hold_s=0.25)
    sim.follow(descent[-2::-1], 0.5)
    width = sum(sim.finger_positions())
    return PickRecord([n for n in sim.objects if sim.holding(n)], float(width))


def free_fingers(sim: World, body: str, quat: tuple[float, ...]) -> float:
    """Move the hand along the finger axis off a finger that still touches ``body``.

    Returns:
        How far the hand moved (m; 0 when no finger touched).
    """
    if not sim.touching(body):
        return 0.0
    axis = sim.hand_rotation()[:, 1]
    hand = sim.hand()
    push = np.zeros(3)
    for point in sim.finger_contact_points(body):
        push += point - hand
    direction = axis if float(push @ axis) >= 0 else -axis
    direction = np.array([direction[0], direction[1], 0.0])
    direction /= max(float(np.linalg.norm(direction)), 1e-9)
    moved = 0.0
    while sim.touching(body) and moved < FREE_MAX_M:
        moved += 0.001
        sim.line(sim.hand(), hand + direction * moved, quat, n=1)
    return moved


def retreat_watching(sim: World, body: str, quat: tuple[float, ...], above: np.ndarray) -> bool:
    """Retreat straight up to ``above``; stop early if ``body`` rises with the hand.

    Returns:
        Whether the object rose (the hand stopped :data:`WATCH_M` up or sooner).
    """
    start = sim.hand()
    rest_z = float(sim.position(body)[2])
    for k in range(1, int(WATCH_M / 0.005) + 1):
        sim.line(sim.hand(), start + np.array([0.0, 0.0, 0.005 * k]), quat, n=1)
        if sim.position(body)[2] - rest_z > LIFTED_M:
            return True
    sim.line(sim.hand(), np.array([start[0], start[1], above[2]]), quat)
    sim.line(sim.hand(), above, quat)
    return False


def place(
    sim: World,
    body: str,
    release: np.ndarray,
    quat: tuple[float, ...],
    above: np.ndarray,
    centre_xy: np.ndarray,
) -> PlaceRecord:
    """Put the held ``body`` down where the tool point rests at ``release``.

    Args:
        sim: the world, the hand at ``above`` holding ``body``.
        body: the object held.
        release: where the tool point is when the object rests as planned, shape
            ``(3,)``, metres, world frame.
        quat: the hand's orientation ``(x, y, z, w)``.
        above: where to retreat to afterwards (straight above ``release``).
        centre_xy: the centre of what the object goes onto (its support, or the
            target on the table), shape ``(2,)``, for the record's offset.

    Returns:
        What the hand sensed (the caller checks where the object came to rest).
    """
    pre = release + np.array([0.0, 0.0, CREEP_FROM_M])
    sim.line(above, pre, quat)
    force = sim.finger_force_n(body)
    felt_z = creep_until_contact(sim, body, pre, quat, float(release[2]) - CREEP_TO_M)
    contact = felt_z is not None
    contact_below = float(release[2] - (sim.hand()[2] if felt_z is None else felt_z))
    at_contact = sim.position(body)[:2]
    offset = float(np.hypot(*(at_contact - centre_xy)))
    fastest = open_slowly(sim, body)
    freed = free_fingers(sim, body, quat)
    lifted = retreat_watching(sim, body, quat, above)
    if lifted:
        logger.info("%s rose with the hand: putting it down again", body)
        here = sim.hand()
        again = creep_until_contact(sim, body, here, quat, float(release[2]) - CREEP_TO_M)
        contact = contact or again is not None
        fastest = max(fastest, open_slowly(sim, body))
        freed += free_fingers(sim, body, quat)
        retreat_watching(sim, body, quat, above)
    sim.settle(0.1)
    fastest = max(fastest, sim.speed_m_s(body))
    return PlaceRecord(
        contact=contact,
        contact_below_m=contact_below,
        offset_m=offset,
        finger_force_n=force,
        max_speed_m_s=fastest,
        slid_m=float(np.hypot(*(sim.position(body)[:2] - at_contact))),
        freed_m=freed,
        lifted=lifted,
        still_held=sim.holding(body),
    )
