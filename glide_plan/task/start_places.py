"""Where a problem's initial state puts things, for the simulator and its known places.

The roles file says which parameter of each action is its object and which its
location. A fact that links the two in an action's precondition or effects, such as
``(at ?d ?p)`` of ``pick`` with object ``d`` and location ``p``, says where an object
is: its predicate, with the same argument positions, is an *object-at-location*
predicate. Each initial fact of such a predicate puts its object at, on or in its
location: a coaster, a slot, a bin, or another object (a cup on a plate).

Two or more objects starting directly at the same symbol lie side by side on it (the
bundled tasks' cubes ``(on-table c table)``): that symbol is a surface, not a point,
and those objects start at their own drawn positions, as without an initial fact.

A *fixed location* is a location some step of the plan set looks at (puts something
there) that no step moves: the simulator places it once, and its known place
(:mod:`grounding.priors.known_places`) can be written for ``glide evaluate --places``.
"""

from __future__ import annotations

from collections.abc import Iterator

from glide_plan.pddl.operators import StripsTask
from grounding.demos.simulator import StartPlace
from grounding.model.plan_protocol import PlanSet, edge_steps


def _bits(mask: int) -> Iterator[int]:
    """The indices of the set bits of ``mask``."""
    while mask:
        low = mask & -mask
        yield low.bit_length() - 1
        mask ^= low


def _atom(fact: str) -> tuple[str, ...]:
    """``(at cup-1 tray)`` -> ``("at", "cup-1", "tray")``."""
    return tuple(fact.strip("()").split())


def at_predicates(strips: StripsTask) -> set[tuple[str, int, int]]:
    """The object-at-location predicates of a grounded task.

    Returns:
        ``(predicate, object argument, location argument)`` (0-based argument
        positions) for every fact that an operator's precondition or effects test or
        change and whose arguments hold the operator's object and location once each.
    """
    found: set[tuple[str, int, int]] = set()
    for op in strips.operators:
        obj, loc = op.step.object, op.step.location
        if not obj or not loc or obj == loc:
            continue
        mask = op.pre | op.neg | op.add | op.delete
        for effect in op.effects:
            mask |= effect.pre | effect.neg | effect.add | effect.delete
        for i in _bits(mask):
            name, *args = _atom(strips.facts[i])
            if args.count(obj) == 1 and args.count(loc) == 1:
                found.add((name, args.index(obj), args.index(loc)))
    return found


def start_places(strips: StripsTask) -> dict[str, StartPlace]:
    """Where the initial state puts each object: at, on or in its support, at a level.

    Objects that share a support with another object (a surface) are left out; an
    object's level is its support's plus one when the support is itself an object
    (some step handles it), else 0.

    Args:
        strips: the grounded task.

    Returns:
        Object symbol -> its :class:`~grounding.demos.simulator.StartPlace`, in the
        order of the initial facts.
    """
    preds = at_predicates(strips)
    if not preds:
        return {}
    by_name: dict[str, list[tuple[int, int]]] = {}
    for name, i, j in preds:
        by_name.setdefault(name, []).append((i, j))
    support: dict[str, str] = {}
    for k in _bits(strips.initial):
        name, *args = _atom(strips.facts[k])
        for i, j in sorted(by_name.get(name, ())):
            if i < len(args) and j < len(args) and args[i] != args[j]:
                support.setdefault(args[i], args[j])
    occupants: dict[str, int] = {}
    for s in support.values():
        occupants[s] = occupants.get(s, 0) + 1
    support = {o: s for o, s in support.items() if occupants[s] == 1}
    objects = {op.step.object for op in strips.operators}

    def level(symbol: str, depth: int = 0) -> int:
        s = support.get(symbol)
        if s is None or s not in objects or depth > len(support):
            return 0
        return level(s, depth + 1) + 1

    return {o: StartPlace(s, level(o)) for o, s in support.items()}


def fixed_locations(plan_set: PlanSet) -> list[str]:
    """Locations steps put things at or take them from, that no step moves, sorted.

    A one-action move's source (``tray`` in ``(move cup-1 tray seat-1)``) counts.
    """
    looked: set[str] = set()
    moved: set[str] = set()
    for step in edge_steps(plan_set):
        if step.looks_at == "location" and step.location:
            looked.add(step.location)
        if step.source:
            looked.add(step.source)
        if step.moves:
            moved.add(step.object)
    return sorted(looked - moved)
