"""Ground tasks as bitmasks: operators, conditional effects, the grounded task.

States are Python integers: bit ``i`` set means fact ``facts[i]`` holds. A STRIPS
operator has a precondition, adds and deletes; the operators of other PDDL also require
facts to be false (``neg``) and carry conditional effects evaluated in the state they
apply to. A ground action whose precondition is a disjunction is one operator per
disjunct, all of its name, next to each other: the planner takes at most one operator
of a name in a state (the first that applies), so each ground action is one edge.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass

from grounding.model.plan_protocol import Step


@dataclass(frozen=True)
class CondEffect:
    """A conditional effect: ``(when (and pre (not neg)) (and add (not delete)))``.

    Attributes:
        pre: facts that must hold (in the state the action applies to).
        neg: facts that must not hold.
        add: facts it makes true when the condition holds.
        delete: facts it makes false when the condition holds.
    """

    pre: int
    neg: int
    add: int
    delete: int

    def holds(self, state: int) -> bool:
        """Whether the effect's condition holds in ``state``."""
        return state & self.pre == self.pre and not state & self.neg


@dataclass(frozen=True)
class Operator:
    """A ground action as bitmasks over the task's facts.

    Attributes:
        name: the grounded PDDL action, e.g. ``(pick blue-1 table)``.
        pre: facts that must hold.
        add: facts it makes true.
        delete: facts it makes false.
        step: how it shows as a plan step.
        neg: facts that must not hold (negative preconditions; 0 in STRIPS).
        effects: conditional effects, evaluated in the state the operator applies to;
            an add wins over a delete of the same fact, as in the unconditional effects.
        cost: the action's cost from ``:action-costs`` (``None``: the domain has none).

    """

    name: str
    pre: int
    add: int
    delete: int
    step: Step
    neg: int = 0
    effects: tuple[CondEffect, ...] = ()
    cost: float | None = None

    def applicable(self, state: int) -> bool:
        """Whether the operator can be applied in ``state``."""
        return state & self.pre == self.pre and not state & self.neg

    def apply(self, state: int) -> int:
        """The state after applying the operator (a new integer)."""
        if not self.effects:
            return (state & ~self.delete) | self.add
        add, delete = self.add, self.delete
        for effect in self.effects:
            if state & effect.pre == effect.pre and not state & effect.neg:
                add |= effect.add
                delete |= effect.delete
        return (state & ~delete) | add

    @property
    def max_add(self) -> int:
        """Every fact the operator may add (its conditional effects' too)."""
        out = self.add
        for effect in self.effects:
            out |= effect.add
        return out

    @property
    def plain(self) -> bool:
        """Whether the operator is STRIPS: no negative precondition, no conditional effect."""
        return not self.neg and not self.effects


@dataclass(frozen=True)
class StripsTask:
    """A grounded task.

    Attributes:
        facts: fact names; bit ``i`` of a state is ``facts[i]``.
        initial: the initial state.
        goal: the facts the goal requires (with ``goal_any``: the facts every one of
            its alternatives requires).
        operators: ground operators, sorted by name (the disjuncts of one ground
            action next to each other, in order).
        goal_any: a goal beyond a conjunction of facts, as its alternatives
            ``(facts that must hold, facts that must not)``; the goal holds when one
            does. Empty: the goal is ``goal``.

    """

    facts: tuple[str, ...]
    initial: int
    goal: int
    operators: tuple[Operator, ...]
    goal_any: tuple[tuple[int, int], ...] = ()

    def is_goal(self, state: int) -> bool:
        """Whether ``state`` satisfies the goal."""
        if not self.goal_any:
            return state & self.goal == self.goal
        return any(state & pos == pos and not state & neg for pos, neg in self.goal_any)

    @property
    def plain(self) -> bool:
        """Whether the task is STRIPS: plain operators of distinct names, a conjunctive goal."""
        if self.goal_any or not all(op.plain for op in self.operators):
            return False
        names = [op.name for op in self.operators]
        return all(a != b for a, b in itertools.pairwise(names))

    @property
    def has_costs(self) -> bool:
        """Whether the operators carry action costs."""
        return any(op.cost is not None for op in self.operators)

    def relevant_mask(self) -> int:
        """Facts that some precondition, effect condition or the goal tests."""
        mask = self.goal
        for pos, neg in self.goal_any:
            mask |= pos | neg
        for op in self.operators:
            mask |= op.pre | op.neg
            for effect in op.effects:
                mask |= effect.pre | effect.neg
        return mask

    def projected(self) -> StripsTask:
        """The task with facts that nothing tests removed from states.

        Such a fact cannot change which operators apply, which conditional effects
        fire or whether the goal holds, so every operator sequence keeps its validity;
        states that differ only in those facts become one. An operator that only
        changes them can be in no shortest plan (dropping it gives a shorter one), so
        the shortest plans are the same.
        """
        keep = self.relevant_mask()
        if keep == (1 << len(self.facts)) - 1:
            return self
        ops = tuple(
            dataclasses.replace(
                op,
                add=op.add & keep,
                delete=op.delete & keep,
                effects=tuple(
                    CondEffect(e.pre, e.neg, e.add & keep, e.delete & keep) for e in op.effects
                ),
            )
            for op in self.operators
        )
        return StripsTask(self.facts, self.initial & keep, self.goal, ops, self.goal_any)
