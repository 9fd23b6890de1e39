"""Pick and place skills of the simulated Panda: sensed, slow where it matters, checked.

A place is the fragile part of stacking. Dropping a cube from a fixed height above
where it should rest, with the fingers snapping open, pushed a stack that stood a few
millimetres higher than planned; dropping the 40 N squeeze at once kicked the cube
6 mm along the finger axis; a cube held only at the first touch of its support hung
on a fingertip's chamfer and followed that finger out as it opened, and was dragged
or carried off. So a place here is done the way a robot arm with a wrist force
sensor does it:

1. descend along the approach to a little above the expected resting height;
2. creep down until the support takes the object's weight (the contact force between
   the held object and what is under it: in the simulation the wrist's force reading),
   go on down until the support carries all of the weight and 1 N more (at most
   2 mm), then hold the arm still;
3. ease the grip off over a quarter of a second, then open the fingers at 2 cm/s;
4. retreat straight up, watching that the object stays behind; if it rises with the
   hand, put it down again, open, move the hand along the finger axis off a finger
   that still touches it, and retry once.

The hand does not move sideways on the first try, even when a finger still touches
the object after opening. Measured from the same simulated state on fifteen places
of three tower layouts: a finger that stays in contact as the fingers open carries
the cube with it for the rest of its travel (up to 6 mm, whether the fingers open at
0.5, 2 or 10 cm/s, with the hand still to 0.03 mm and the cube square in the hand to
1 degree), and moving the hand along the finger axis to free that finger then dragged
the cube on to 15-35 mm and tipped it off the tower; retreating straight up instead
left every cube within 8 mm of where it was set down, none tipped.

A pick takes an arm posture whose straight descent clears the other objects, and
closes the fingers slowly.

The :class:`PlaceRecord` keeps what was sensed (contact, offset, speeds), so a failed
step says what happened.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from glide_plan.execution.backends.pybullet_world import EE_LINK, FINGERS, World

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
#: Finger speed while opening (m/s per finger; the Panda's own limit is 0.2 m/s).
OPEN_SPEED_M_S = 0.02
#: Time over which the grip is eased off before the fingers open (s).
EASE_S = 0.25
#: The grip force left when eased off (N).
EASED_FORCE_N = 1.0
#: Finger force while opening (N).
OPEN_FORCE_N = 40.0
#: Finger speed while closing on an object (m/s per finger).
CLOSE_SPEED_M_S = 0.05
#: Finger force gripping (N).
FINGER_FORCE_N = 40.0
#: Largest sideways move of the hand to free a finger still touching the object (m).
FREE_MAX_M = 0.008
#: The object rose with the hand on retreat when it climbed this much (m).
LIFTED_M = 0.003
#: Retreat watched this far up before the fast part (m).
WATCH_M = 0.03


@dataclass(frozen=True)
class PlaceRecord:
    """What the hand sensed during one place.

    Attributes:
        contact: the support took the object's weight during the creep.
        contact_below_m: how far below the expected resting height contact came (m;
            negative: above it).
        offset_m: the held object's centre from the support's (or the target's)
            centre on the table plane when contact came (m).
        finger_force_n: the larger of the two fingers' grip forces before opening (N).
        max_speed_m_s: the object's largest speed from opening until it rests (m/s).
        slid_m: how far the object moved on the table plane from contact until the
            hand was back above it (m): pushed, dragged or thrown if more than a mm.
        freed_m: how far the hand moved sideways to free a finger on the second try (m;
            0: not needed).
        lifted: the object rose with the hand on the retreat (then put down again).
        still_held: after all tries, a finger still holds the object.
    """

    contact: bool
    contact_below_m: float
    offset_m: float
    finger_force_n: float
    max_speed_m_s: float
    slid_m: float
    freed_m: float
    lifted: bool
    still_held: bool

    def describe(self) -> str:
        """One clause for a step's message: what the hand sensed."""
        parts = [
            (
                f"contact {self.contact_below_m * 1000:+.0f} mm from the expected height"
                if self.contact
                else "no support felt"
            ),
            f"held {self.offset_m * 1000:.0f} mm off centre",
            f"object at up to {self.max_speed_m_s:.2f} m/s after opening",
            f"it slid {self.slid_m * 1000:.0f} mm",
        ]
        if self.freed_m > 0:
            parts.append(f"hand moved {self.freed_m * 1000:.0f} mm to free a finger")
        if self.lifted:
            parts.append("it rose with the hand and was put down again")
        if self.still_held:
            parts.append("a finger still holds it")
        return "; ".join(parts)


def _contact_force_n(sim: World, body: str) -> float:
    """Normal force between ``body`` and everything but the robot (N)."""
    p = sim.p
    total = 0.0
    for c in p.getContactPoints(bodyA=sim.objects[body], physicsClientId=sim.client):
        if c[2] != sim.robot:
            total += float(c[9])
    return total


def _finger_force_n(sim: World, body: str) -> float:
    p = sim.p
    forces = [
        sum(
            float(c[9])
            for c in p.getContactPoints(
                sim.robot, sim.objects[body], f, -1, physicsClientId=sim.client
            )
        )
        for f in FINGERS
    ]
    return max(forces)


def _speed(sim: World, body: str) -> float:
    v, _ = sim.p.getBaseVelocity(sim.objects[body], physicsClientId=sim.client)
    return float(np.linalg.norm(v))


def _finger_axis(sim: World) -> np.ndarray:
    """The direction the first finger opens in, world frame, shape ``(3,)``."""
    quat = sim.p.getLinkState(sim.robot, EE_LINK, physicsClientId=sim.client)[5]
    rot = np.array(sim.p.getMatrixFromQuaternion(quat)).reshape(3, 3)
    return np.asarray(rot[:, 1])


def creep_until_contact(
    sim: World, body: str, start: np.ndarray, quat: tuple[float, ...], floor_z_m: float
) -> float | None:
    """Lower the hand from ``start`` until the support takes ``body``'s weight.

    Moves the tool point down in 1 mm IK steps at :data:`CREEP_SPEED_M_S`, reading the
    contact force every physics step, and holds the arm still once it is felt.

    Returns:
        The tool point's height when contact was felt (m, world frame), or None
        when nothing took the weight above ``floor_z_m``.
    """
    p = sim.p
    weight_n = sim.mass_kg(body) * 9.81
    steps_per_mm = max(1, round(0.001 / CREEP_SPEED_M_S / sim.dt))
    q = sim.joints()
    z = float(start[2])
    while z > floor_z_m:
        z -= 0.001
        q = sim.ik(np.array([start[0], start[1], z]), quat, q.tolist(), True)
        p.setJointMotorControlArray(
            sim.robot,
            list(range(7)),
            p.POSITION_CONTROL,
            targetPositions=q.tolist(),
            forces=[200.0] * 7,
            physicsClientId=sim.client,
        )
        for _ in range(steps_per_mm):
            p.stepSimulation(physicsClientId=sim.client)
            sim.sim_s += sim.dt
            if _contact_force_n(sim, body) > CONTACT_SHARE * weight_n:
                # seat it: on down in 0.25 mm steps until the support carries all of
                # the weight and a little more (held at the first touch, a cube hung on
                # a fingertip's chamfer and followed that finger out as it opened;
                # pushed 2 mm further by the stiff arm, the stack slid 2 mm)
                felt_z = float(sim.hand()[2])
                _seat(sim, body, quat, weight_n + SEAT_FORCE_N)
                return felt_z
    return None


def _seat(sim: World, body: str, quat: tuple[float, ...], force_n: float) -> None:
    """Press ``body`` down until its support pushes back with ``force_n`` (at most SEAT_M)."""
    p = sim.p
    start = sim.hand()
    q = sim.joints()
    for k in range(1, round(SEAT_M / 0.00025) + 1):
        if _contact_force_n(sim, body) >= force_n:
            break
        target = np.array([start[0], start[1], start[2] - 0.00025 * k])
        q = sim.ik(target, quat, q.tolist(), True)
        p.setJointMotorControlArray(
            sim.robot,
            list(range(7)),
            p.POSITION_CONTROL,
            targetPositions=q.tolist(),
            forces=[200.0] * 7,
            physicsClientId=sim.client,
        )
        for _ in range(3):
            p.stepSimulation(physicsClientId=sim.client)
            sim.sim_s += sim.dt
    # keep pressing down gently while the fingers let go: held at the measured joints
    # the arm sprang back up as the grip eased and lifted the cube off its support
    hand = sim.hand()
    q = sim.ik(np.array([hand[0], hand[1], hand[2] - PRESS_M]), quat, sim.joints().tolist(), True)
    p.setJointMotorControlArray(
        sim.robot,
        list(range(7)),
        p.POSITION_CONTROL,
        targetPositions=q.tolist(),
        forces=[200.0] * 7,
        physicsClientId=sim.client,
    )
    sim.settle(12)


def _finger_step(sim: World, targets_m: Sequence[float], force_n: float) -> None:
    """Set both fingers' position targets (m) with ``force_n`` (N), then step once."""
    p = sim.p
    for f, target in zip(FINGERS, targets_m, strict=True):
        p.setJointMotorControl2(
            sim.robot,
            f,
            p.POSITION_CONTROL,
            targetPosition=target,
            force=force_n,
            physicsClientId=sim.client,
        )
    p.stepSimulation(physicsClientId=sim.client)
    sim.sim_s += sim.dt


def _finger_ramp(
    sim: World, width_m: float, steps: int, total: int, force_n: float, body: str | None = None
) -> float:
    """Move the finger targets linearly to ``width_m`` over ``steps`` of ``total`` steps.

    Returns:
        ``body``'s largest speed over the steps (m/s; 0 without a body).
    """
    start = _finger_positions(sim)
    target = width_m / 2
    fastest = 0.0
    for i in range(1, total + 1):
        u = min(1.0, i / steps)
        _finger_step(sim, [s0 + (target - s0) * u for s0 in start], force_n)
        if body is not None:
            fastest = max(fastest, _speed(sim, body))
    return fastest


def _finger_positions(sim: World) -> list[float]:
    """Both fingers' joint positions (m from closed)."""
    return [sim.p.getJointState(sim.robot, f, physicsClientId=sim.client)[0] for f in FINGERS]


def open_slowly(sim: World, body: str, width_m: float = 0.08) -> float:
    """Let go of ``body``: ease the grip off, then open at :data:`OPEN_SPEED_M_S`.

    The fingers first keep closing with a force that falls from the grip's to
    :data:`EASED_FORCE_N` over :data:`EASE_S` (the squeeze is let out gently: dropping
    it at once kicked the cube sideways by up to 6 mm), then their targets open at the
    limited speed. The arm is held still throughout.

    Returns:
        The object's largest speed while the fingers opened and just after (m/s).
    """
    fastest = 0.0
    ease_steps = max(1, int(EASE_S / sim.dt))
    for i in range(1, ease_steps + 1):
        force = FINGER_FORCE_N + (EASED_FORCE_N - FINGER_FORCE_N) * i / ease_steps
        _finger_step(sim, [0.0] * len(FINGERS), force)
        fastest = max(fastest, _speed(sim, body))
    travel = max(width_m / 2 - min(_finger_positions(sim)), 0.0)
    steps = max(4, int(travel / OPEN_SPEED_M_S / sim.dt))
    return max(fastest, _finger_ramp(sim, width_m, steps, steps + 12, OPEN_FORCE_N, body))


def move_fingers(sim: World, width_m: float, speed_m_s: float, hold_steps: int = 24) -> None:
    """Drive the fingers to an opening of ``width_m`` (m) at ``speed_m_s`` per finger."""
    travel = max(abs(width_m / 2 - s0) for s0 in _finger_positions(sim))
    steps = max(4, int(travel / speed_m_s / sim.dt))
    _finger_ramp(sim, width_m, steps, steps + hold_steps, FINGER_FORCE_N)


@dataclass(frozen=True)
class PickRecord:
    """What the hand sensed at one pick.

    Attributes:
        held: the bodies both fingers touch after the lift.
        width_m: the opening between the fingers on the object (m).
    """

    held: list[str]
    width_m: float


def pick(sim: World, grasp: np.ndarray, quat: tuple[float, ...], above: np.ndarray) -> PickRecord:
    """Grasp what lies at ``grasp`` (the tool point's grasp position) and lift it to ``above``.

    The arm takes a posture above the object from which the straight descent hits no
    other object (:meth:`World.plan_descent`), the hand opens fully, descends along the
    approach, closes at :data:`CLOSE_SPEED_M_S` (fingers slamming shut pushed a cube
    off centre), and lifts back along the same path.
    """
    target = min(sim.objects, key=lambda n: float(np.linalg.norm(sim.position(n) - grasp)))
    seed, descent = sim.plan_descent(above, grasp, quat, ignore={target})
    sim.move(above, quat, seed)
    move_fingers(sim, 0.08, 0.2)
    sim.follow(descent[1:], 0.5)
    move_fingers(sim, 0.0, CLOSE_SPEED_M_S, hold_steps=60)
    sim.follow(descent[-2::-1], 0.5)
    width = sum(_finger_positions(sim))
    return PickRecord([n for n in sim.objects if sim.holding(n)], float(width))


def free_fingers(sim: World, body: str, quat: tuple[float, ...]) -> float:
    """Move the hand along the finger axis off a finger that still touches ``body``.

    Returns:
        How far the hand moved (m; 0 when no finger touched).
    """
    if not sim.touching(body):
        return 0.0
    p = sim.p
    axis = _finger_axis(sim)
    hand = sim.hand()
    push = np.zeros(3)
    for c in (
        c
        for f in FINGERS
        for c in p.getContactPoints(sim.robot, sim.objects[body], f, -1, physicsClientId=sim.client)
    ):
        push += np.asarray(c[5]) - hand
    # move towards the touching finger's side: it leaves the face, the other has room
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
        body: the simulated body held.
        release: where the tool point is when the object rests as planned, shape
            ``(3,)``, metres, world frame.
        quat: the hand's orientation.
        above: where to retreat to afterwards (straight above ``release``).
        centre_xy: the centre of what the object goes onto (its support, or the
            target on the table), shape ``(2,)``, for the record's offset.

    Returns:
        What the hand sensed (the caller checks where the object came to rest).
    """
    pre = release + np.array([0.0, 0.0, CREEP_FROM_M])
    sim.line(above, pre, quat)
    force = _finger_force_n(sim, body)
    felt_z = creep_until_contact(sim, body, pre, quat, float(release[2]) - CREEP_TO_M)
    contact = felt_z is not None
    contact_below = float(release[2] - (sim.hand()[2] if felt_z is None else felt_z))
    at_contact = sim.position(body)[:2]
    offset = float(np.hypot(*(at_contact - centre_xy)))
    fastest = open_slowly(sim, body)
    # straight up, not sideways: a finger still touching the cube carries it along
    # whichever way the hand moves across it, and up is the way its weight resists
    freed = 0.0
    lifted = retreat_watching(sim, body, quat, above)
    if lifted:
        # put it down again, let go, free it, and leave slowly
        logger.info("%s rose with the hand: putting it down again", body)
        here = sim.hand()
        again = creep_until_contact(sim, body, here, quat, float(release[2]) - CREEP_TO_M)
        contact = contact or again is not None
        fastest = max(fastest, open_slowly(sim, body))
        freed += free_fingers(sim, body, quat)
        retreat_watching(sim, body, quat, above)
    sim.settle(24)
    fastest = max(fastest, _speed(sim, body))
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
