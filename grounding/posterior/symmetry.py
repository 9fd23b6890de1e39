"""Task symmetry: objects the task cannot tell apart, and plans counted up to renaming them.

Two objects are *interchangeable* when they have the same type and the same declared
attributes (colour, size, known place) and swapping their names everywhere maps the
problem's initial state onto itself and its goal onto itself: the swap is an
automorphism of the problem. In ``sort-6`` with its colours, ``blue-1`` and ``blue-2``
are interchangeable (both blue cubes on the table, both wanted in the blue bin), and so
are ``red-1`` and ``red-2``; ``blue-1`` and ``red-1`` are not (their colour facts
differ).

If swapping ``a, b`` and swapping ``b, c`` are automorphisms, so is swapping ``a, c``
(it is the composition ``(a b)(b c)(a b)``), so interchangeability is an equivalence
relation: the objects fall into groups, and any renaming within a group is an
automorphism. Such a renaming maps every plan onto a plan (the task is the same) and,
because the evidence depends on a symbol only through its declared attributes, onto a
plan with the same score. Plans that differ only by such a renaming are therefore
interchangeable *by construction*: no observation can tell them apart, and no executor
needs to (it acts on the instances, not on the names).

:meth:`ObjectSymmetry.canonical` names a plan's orbit (the plans it is renamed into):
inside each group, objects are renamed in the order in which the plan first uses
them. :func:`map_ties` counts the plans tied with the MAP plan, and their orbits.

Pure functions on names and facts; :mod:`glide_plan.task.interchangeable` reads them from a task.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from grounding.model.plan_protocol import Step
from grounding.posterior.plan_posterior import PlanPosterior

logger = logging.getLogger(__name__)

#: A ground fact: ``(predicate, arguments)``, e.g. ``("on-table", ("blue-1", "table"))``.
Fact = tuple[str, tuple[str, ...]]

#: Plans of the MAP class listed at most to count their ties and orbits (sort-8 gaze
#: alone: all 384 of its class, 24 orbits, +10 ms on a 35 ms grounding).
DEFAULT_TIE_CAP = 1024

#: Two plan scores (log) closer than this are tied.
TIE_TOL = 1e-6


def _swapped(facts: frozenset[Fact], a: str, b: str) -> frozenset[Fact]:
    swap = {a: b, b: a}
    return frozenset((p, tuple(swap.get(x, x) for x in args)) for p, args in facts)


@dataclass(frozen=True)
class ObjectSymmetry:
    """Groups of interchangeable objects (each of two or more names, sorted).

    Attributes:
        groups: the groups, sorted; objects in no group are told apart by the task.
    """

    groups: tuple[tuple[str, ...], ...] = ()

    def __post_init__(self) -> None:
        seen: set[str] = set()
        for g in self.groups:
            if len(g) < 2 or list(g) != sorted(set(g)) or seen & set(g):
                raise ValueError(f"symmetry groups must be disjoint sorted names: {self.groups}")
            seen |= set(g)

    def canonical(self, plan: Sequence[Step]) -> tuple[str, ...]:
        """The plan's orbit as a key: each group renamed in order of first use.

        Two plans have the same key exactly when a renaming within the groups maps
        one onto the other.

        Args:
            plan: the plan's steps (their grounded PDDL actions are renamed).
        """
        group_of = {name: g for g in self.groups for name in g}
        rename: dict[str, str] = {}
        used: dict[tuple[str, ...], int] = {}
        out = []
        for step in plan:
            action, *args = step.pddl.strip("()").split()
            names = []
            for x in args:
                g = group_of.get(x)
                if g is not None and x not in rename:
                    rename[x] = g[used.get(g, 0)]
                    used[g] = used.get(g, 0) + 1
                names.append(rename.get(x, x))
            out.append(f"({' '.join([action, *names])})")
        return tuple(out)

    def orbits(self, plans: Iterable[Sequence[Step]]) -> int:
        """How many orbits (classes up to renaming within the groups) ``plans`` meet."""
        return len({self.canonical(p) for p in plans})

    def describe(self) -> str:
        """The groups as text: ``blue-1 = blue-2, red-1 = red-2`` (``none``)."""
        return ", ".join(" = ".join(g) for g in self.groups) or "none"


def interchangeable_groups(
    objects: Mapping[str, str],
    init: Iterable[Fact],
    goal: Iterable[Fact],
    attributes: Mapping[str, Mapping[str, object]] | None = None,
    fixed: Iterable[str] = (),
) -> ObjectSymmetry:
    """Group the objects whose pairwise swaps are automorphisms of the problem.

    Args:
        objects: object name -> its type.
        init: the facts of the initial state.
        goal: the goal's facts (a conjunction).
        attributes: object -> declared attributes (``{"colour": "blue"}``, sizes,
            known places); objects with different attributes are never swapped.
        fixed: names that are never swapped (the domain's constants).

    Returns:
        The :class:`ObjectSymmetry`.
    """
    init_set, goal_set = frozenset(init), frozenset(goal)
    attrs = attributes or {}
    never = set(fixed)
    names = sorted(n for n in objects if n not in never)
    parent = {n: n for n in names}

    def root(n: str) -> str:
        while parent[n] != n:
            parent[n] = parent[parent[n]]
            n = parent[n]
        return n

    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            if root(a) == root(b):
                continue  # already known interchangeable (transitivity)
            if objects[a] != objects[b] or dict(attrs.get(a, {})) != dict(attrs.get(b, {})):
                continue
            if _swapped(init_set, a, b) == init_set and _swapped(goal_set, a, b) == goal_set:
                parent[root(b)] = root(a)
    members: dict[str, list[str]] = {}
    for n in names:
        members.setdefault(root(n), []).append(n)
    groups = tuple(sorted(tuple(sorted(m)) for m in members.values() if len(m) > 1))
    return ObjectSymmetry(groups)


@dataclass(frozen=True)
class MapTies:
    """The plans tied with the MAP plan, and their classes up to task symmetry.

    Attributes:
        plans: the number of plans whose score equals the MAP plan's (itself included):
            nothing observed tells them apart.
        orbits: how many classes they fall into up to renaming interchangeable objects.
        complete: ``False`` when more plans group as the MAP plan does than were
            listed (:data:`DEFAULT_TIE_CAP`) and all listed ones tie: both figures
            are then lower bounds.
    """

    plans: int
    orbits: int
    complete: bool = True


def map_ties(post: PlanPosterior, symmetry: ObjectSymmetry, cap: int = DEFAULT_TIE_CAP) -> MapTies:
    """The plans tied with the MAP plan in its class's posterior, and their orbits.

    Args:
        post: the posterior of the plans that group steps as the MAP plan does
            (``plan_posterior(..., same_groups_as=plan, top_k=cap)``), scored with the
            evidence the MAP plan was chosen with (gaze, plus any appearance or known
            places); a plan set of one plan needs no listing.
        symmetry: the task's interchangeable objects.
        cap: the ``top_k`` it was listed with.
    """
    if post.num_plans <= 1 or not post.top:
        return MapTies(1, 1)
    best = post.top[0].score
    tied = [p.steps for p in post.top if p.score >= best - TIE_TOL]
    complete = len(tied) < cap or post.num_plans <= cap
    return MapTies(len(tied), symmetry.orbits(tied), complete)
