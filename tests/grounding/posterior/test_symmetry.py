"""Interchangeable objects and plans counted up to renaming them."""

from __future__ import annotations

import pytest

from grounding.model.plan_protocol import Step
from grounding.posterior.plan_posterior import PlanPosterior, PlanScore
from grounding.posterior.symmetry import MapTies, ObjectSymmetry, interchangeable_groups, map_ties

OBJECTS = {"a": "cube", "b": "cube", "c": "cube", "bin1": "bin", "bin2": "bin", "t": "surface"}
INIT = [("on", (c, "t")) for c in ("a", "b", "c")] + [("hand-empty", ())]


def test_cubes_wanted_in_the_same_bin_are_interchangeable() -> None:
    goal = [("in", ("a", "bin1")), ("in", ("b", "bin1")), ("in", ("c", "bin2"))]
    sym = interchangeable_groups(OBJECTS, INIT, goal)
    # c goes elsewhere; the bins hold different numbers of cubes
    assert sym.groups == (("a", "b"),)


def test_a_whole_group_when_every_swap_is_an_automorphism() -> None:
    goal = [("in", (c, "bin1")) for c in ("a", "b", "c")]
    sym = interchangeable_groups(OBJECTS, INIT, goal)
    # bin2 is unused, but it is a bin and bin1 is not swappable with it (the goal names bin1)
    assert sym.groups == (("a", "b", "c"),)


def test_declared_attributes_types_and_constants_break_symmetry() -> None:
    goal = [("in", (c, "bin1")) for c in ("a", "b", "c")]
    colours = {"a": {"colour": "red"}, "b": {"colour": "red"}, "c": {"colour": "blue"}}
    assert interchangeable_groups(OBJECTS, INIT, goal, colours).groups == (("a", "b"),)
    assert interchangeable_groups(OBJECTS, INIT, goal, fixed=["a"]).groups == (("b", "c"),)
    # same facts but different types: never swapped
    typed = {**OBJECTS, "c": "ball"}
    assert interchangeable_groups(typed, INIT, goal).groups == (("a", "b"),)


def test_a_fact_only_one_object_has_tells_it_apart() -> None:
    goal = [("in", (c, "bin1")) for c in ("a", "b", "c")]
    init = [*INIT, ("heavy", ("a",))]
    assert interchangeable_groups(OBJECTS, init, goal).groups == (("b", "c"),)


def _step(action: str, *args: str) -> Step:
    return Step(action, args[0], args[1], "object", True, f"({action} {' '.join(args)})")


def test_canonical_names_an_orbit() -> None:
    sym = ObjectSymmetry((("a", "b"),))
    p1 = [_step("pick", "a", "t"), _step("drop", "a", "bin1"), _step("pick", "b", "t")]
    p2 = [_step("pick", "b", "t"), _step("drop", "b", "bin1"), _step("pick", "a", "t")]
    p3 = [_step("pick", "a", "t"), _step("drop", "a", "bin2"), _step("pick", "b", "t")]
    assert sym.canonical(p1) == sym.canonical(p2) != sym.canonical(p3)
    assert sym.orbits([p1, p2, p3]) == 2
    assert ObjectSymmetry().orbits([p1, p2, p3]) == 3
    assert sym.describe() == "a = b" and ObjectSymmetry().describe() == "none"


def test_groups_must_be_disjoint_and_sorted() -> None:
    with pytest.raises(ValueError, match="disjoint sorted"):
        ObjectSymmetry((("b", "a"),))
    with pytest.raises(ValueError, match="disjoint sorted"):
        ObjectSymmetry((("a", "b"), ("b", "c")))


def _posterior(scores: list[float], num_plans: int) -> PlanPosterior:
    plans = [
        PlanScore((_step("pick", n, "t"), _step("drop", n, "bin1")), s, 0.0)
        for n, s in zip(["a", "b", "c", "d"], scores, strict=False)
    ]
    return PlanPosterior(2, num_plans, 0.0, plans, 1)


def test_map_ties_counts_plans_and_orbits_and_says_when_it_is_a_bound() -> None:
    sym = ObjectSymmetry((("a", "b"),))
    ties = map_ties(_posterior([-1.0, -1.0, -1.0, -5.0], 4), sym, cap=8)
    # a and b tie and are one orbit; c ties too but is told apart by the task; d is worse
    assert (ties.plans, ties.orbits, ties.complete) == (3, 2, True)
    # all listed plans tie and the class holds more than were listed: lower bounds
    bound = map_ties(_posterior([-1.0, -1.0], 10), sym, cap=2)
    assert (bound.plans, bound.orbits, bound.complete) == (2, 1, False)
    assert map_ties(_posterior([-1.0], 1), sym) == MapTies(1, 1)
