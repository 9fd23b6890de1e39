"""Checks of an execution against the world: held when picked, at rest where the plan needs it.

Backend-neutral: a backend reads its bodies' poses (:class:`BodyState`, world frame) and
these functions judge them, so every backend reports the same checks in the same words.

* a pick is verified when it happens (:func:`verify_pick`): the object rose with the
  hand and stays between the fingers;
* a place by where the object comes to rest (:func:`verify_place`): what it rests on
  (:func:`resting_on`: the table, a bin, another object), at the height that support
  puts it, upright; it must rest on the support or in the container the plan names;
* the run by the world at its end (:func:`verify_outcome`): every object rests where
  the plan's end needs it. Where on a plain location (a tower's base on the table) the
  robot put it does not matter: the grounding only guessed that point.

Each failed check names itself (:attr:`Check.check`) and says why (:attr:`Check.message`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from glide_plan.execution.targets import TargetPlan
from perception.geometry.shapes import ObjectShape

#: A resting object's centre is this close to the height its support puts it at (m).
REST_HEIGHT_TOL_M = 0.004
#: ... and tipped less than this from standing on its base (degrees): a cube perched on
#: an edge of its support (9 mm high, tilted) passed a 1 cm height check and fell off later.
REST_TILT_TOL_DEG = 5.0
#: A picked object rose with the hand when it climbed this share of the hand's lift.
LIFT_SHARE = 0.8
#: ... and a held object's centre stays this close to the tool point on the table plane,
#: as a share of its grasp width (farther: it hangs from one finger).
HELD_OFFSET_SHARE = 0.5


@dataclass(frozen=True)
class BodyState:
    """One body as a backend reads it.

    Attributes:
        xyz_m: its centre, shape ``(3,)``, metres, world frame.
        tilt_deg: how far it is tipped from standing on its base (degrees).
    """

    xyz_m: tuple[float, float, float]
    tilt_deg: float = 0.0


@dataclass(frozen=True)
class BinPlace:
    """A container location as a backend builds it.

    Attributes:
        xy_m: the centre of its inside, world frame (metres).
        yaw_rad: its heading in the world frame.
        shape: its shape (``size_m``: inside x, y and wall height).
        floor_m: height of its floor above the table top (metres).
    """

    xy_m: tuple[float, float]
    yaw_rad: float
    shape: ObjectShape
    floor_m: float = 0.0

    def holds(self, xy_m: np.ndarray, margin_m: float = 0.0) -> bool:
        """Whether a point on the table plane lies inside the bin (world frame, metres)."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        dx, dy = float(xy_m[0] - self.xy_m[0]), float(xy_m[1] - self.xy_m[1])
        u, v = c * dx + s * dy, -s * dx + c * dy
        half_x, half_y = (e / 2 - margin_m for e in self.shape.footprint_m)
        return abs(u) <= half_x and abs(v) <= half_y


@dataclass(frozen=True)
class Check:
    """The verdict of one check.

    Attributes:
        ok: it passed.
        check: ``""`` when passed; else which check failed: ``grasp`` (nothing
            between the fingers), ``other-object`` (another body is), ``lift`` (it did
            not rise with the hand), ``slipped`` (not held between the fingers),
            ``support`` (it rests on something else than the plan needs), ``container``
            (not inside the bin the plan names), ``height``, ``tilt``, ``released`` (a
            finger still holds it).
        message: what the world shows, in words.
    """

    ok: bool
    check: str
    message: str


def verify_pick(
    name: str,
    between_fingers: list[str],
    before: BodyState,
    after: BodyState,
    hand_lift_m: float,
    hand_xy_m: tuple[float, float],
    grasp_width_m: float,
) -> Check:
    """Judge a pick by the world once the hand has lifted.

    Args:
        name: the body that was to be picked.
        between_fingers: the bodies both fingers touch after the lift.
        before: the body before the grasp.
        after: the body after the lift.
        hand_lift_m: how far the tool point rose from the grasp (metres).
        hand_xy_m: the tool point on the table plane after the lift, world frame.
        grasp_width_m: the object's width between the fingers (metres).
    """
    rise = after.xyz_m[2] - before.xyz_m[2]
    off = math.hypot(after.xyz_m[0] - hand_xy_m[0], after.xyz_m[1] - hand_xy_m[1])
    if not between_fingers:
        return Check(
            False, "grasp", f"nothing between the fingers; {name} rose {rise * 100:.1f} cm"
        )
    if name not in between_fingers:
        return Check(
            False, "other-object", f"the fingers hold {'+'.join(between_fingers)}, not {name}"
        )
    if rise < LIFT_SHARE * hand_lift_m:
        return Check(
            False,
            "lift",
            f"{name} rose {rise * 100:.1f} cm as the hand rose {hand_lift_m * 100:.1f} cm",
        )
    if off > HELD_OFFSET_SHARE * grasp_width_m:
        return Check(False, "slipped", f"{name} hangs {off * 100:.1f} cm off the hand's centre")
    return Check(True, "", f"held, rose {rise * 100:.1f} cm with the hand")


def resting_on(
    name: str,
    states: dict[str, BodyState],
    shapes: dict[str, ObjectShape],
    table_z_m: float,
    bins: dict[str, BinPlace] | None = None,
) -> tuple[str | None, str]:
    """What ``name`` rests on: ``"table"``, a bin's name, another body's, or ``None``.

    An object rests on a support when it is upright (tipped less than
    :data:`REST_TILT_TOL_DEG`), its centre lies over the support (within the support's
    footprint; a bin: inside it), and its base is at the support's top (within
    :data:`REST_HEIGHT_TOL_M`).

    Args:
        name: the body.
        states: every body's state (world frame), by name.
        shapes: every body's shape, by name.
        table_z_m: the table top's height in the world frame.
        bins: the container locations, by name.

    Returns:
        The support (``None``: resting on nothing it should) and the clause that says
        so (``"on blue-1, 0.3 cm off its centre"``, ``"tilted 17 deg"``).
    """
    me = states[name]
    shape = shapes[name]
    xy = np.asarray(me.xyz_m[:2])
    base_z = me.xyz_m[2] - shape.height_m / 2
    if me.tilt_deg >= REST_TILT_TOL_DEG:
        return None, f"tilted {me.tilt_deg:.0f} deg"
    best: tuple[float, str, str] | None = None
    for other, st in states.items():
        if other == name:
            continue
        top = st.xyz_m[2] + shapes[other].height_m / 2
        off = float(np.hypot(*(xy - np.asarray(st.xyz_m[:2]))))
        if (
            off < max(shapes[other].radius_m, 0.5 * min(shapes[other].footprint_m))
            and (abs(base_z - top) < REST_HEIGHT_TOL_M)
            and (best is None or off < best[0])
        ):
            best = (off, other, f"on {other}, {off * 100:.1f} cm off its centre")
    if best is not None:
        return best[1], best[2]
    for bin_name, place in (bins or {}).items():
        if place.holds(xy) and abs(base_z - (table_z_m + place.floor_m)) < REST_HEIGHT_TOL_M:
            return bin_name, f"in {bin_name}"
    if abs(base_z - table_z_m) < REST_HEIGHT_TOL_M:
        return "table", "on the table"
    return None, f"its base {(base_z - table_z_m) * 100:.1f} cm above the table, on nothing"


def verify_place(
    name: str,
    states: dict[str, BodyState],
    shapes: dict[str, ObjectShape],
    table_z_m: float,
    *,
    support: str | None = None,
    container: str | None = None,
    bins: dict[str, BinPlace] | None = None,
    still_held: bool = False,
) -> Check:
    """Judge a place by where the object came to rest.

    Args:
        name: the body placed.
        states: every body's state after the hand let go (world frame).
        shapes: every body's shape.
        table_z_m: the table top's height in the world frame.
        support: the body the plan puts it on (``None``: a location).
        container: the bin the plan puts it in (``None``: not a bin).
        bins: the container locations, by name.
        still_held: a finger still holds it.
    """
    on, clause = resting_on(name, states, shapes, table_z_m, bins)
    if still_held:
        return Check(False, "released", f"a finger still holds it ({clause})")
    if on is None:
        return Check(False, "tilt" if clause.startswith("tilted") else "height", clause)
    need = support or container or "table"
    if on != need:
        what = "container" if container is not None else "support"
        where = f"on {need}" if container is None else f"in {need}"
        return Check(False, what, f"{clause}, not {where}")
    return Check(True, "", clause)


def planned_rest(plan: TargetPlan) -> dict[str, str]:
    """What each object the plan places rests on at its end: an object or a location.

    An object the plan places and later picks up again is expected where it was put
    last; an object it picks and never puts down is not expected anywhere.
    """
    rest: dict[str, str] = {}
    for t in plan.targets:
        if t.kind == "place":
            rest[t.object] = t.support if t.support is not None else t.location
        else:
            rest.pop(t.object, None)
    return rest


def verify_outcome(
    plan: TargetPlan,
    states: dict[str, BodyState],
    shapes: dict[str, ObjectShape],
    table_z_m: float,
    bins: dict[str, BinPlace] | None = None,
) -> list[Check]:
    """Whether the world at the end holds every object where the plan needs it.

    Args:
        plan: the targets.
        states: every body's final state, by plan symbol (the backend maps the bodies
            it acted on to the plan's names).
        shapes: every body's shape, by the same names.
        table_z_m: the table top's height in the world frame.
        bins: the container locations, by location symbol.

    Returns:
        One failed check per object not where the plan needs it (empty: all are).
    """
    bins = bins or {}
    failed: list[Check] = []
    for obj, need in planned_rest(plan).items():
        if obj not in states:
            failed.append(Check(False, "support", f"{obj} is not in the world"))
            continue
        on, clause = resting_on(obj, states, shapes, table_z_m, bins)
        want = need if need in states or need in bins else "table"
        if on != want:
            where = f"in {need}" if need in bins else f"on {need}"
            failed.append(Check(False, "support", f"{obj}: {clause}, not {where}"))
    return failed


def stacks_of(
    plan: TargetPlan,
    states: dict[str, BodyState],
    shapes: dict[str, ObjectShape],
    table_z_m: float,
    bins: dict[str, BinPlace] | None = None,
) -> dict[str, list[str]]:
    """What stands on each location the plan places onto, bottom to top, by the world.

    A plain location's column starts with the object the plan leaves there (when it
    rests on the table; a location the plan empties again: none); a bin's holds every
    object resting in it; each then grows by the objects resting on its members.
    """
    bins = bins or {}
    on = {n: resting_on(n, states, shapes, table_z_m, bins)[0] for n in states}
    rest = planned_rest(plan)
    first: dict[str, str | None] = {}
    for t in plan.targets:
        if t.kind == "place" and t.support is None:
            first.setdefault(t.location, None)
            if rest.get(t.object) == t.location:  # put there and left there
                first[t.location] = t.object
    stacks: dict[str, list[str]] = {}
    for loc, obj in first.items():
        if loc in bins:
            column = [n for n, s in on.items() if s == loc]
        else:
            column = [obj] if obj is not None and on.get(obj) == "table" else []
        grew = True
        while grew:
            grew = False
            for n, s in on.items():
                if s in column and n not in column:
                    column.append(n)
                    grew = True
        stacks[loc] = column
    return stacks
