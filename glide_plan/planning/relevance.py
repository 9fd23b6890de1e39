"""Operators that can be on no shortest plan, found before the search (``slack = 0``).

Two exact tests; neither changes the set of shortest plans, so counts, samples and
listings stay the same while the search visits fewer states (states that differ
only in facts that the operators left no longer test merge, see
:meth:`~glide_plan.pddl.operators.StripsTask.projected`).

**STRIPS** (:attr:`~glide_plan.pddl.operators.StripsTask.plain` tasks). In a shortest
plan every step adds a fact that a later step requires, or that the goal requires at
the end, and that stays true until then: a step that supports nothing can be left
out, and the steps after it still apply (they lose none of the facts they need, and
facts it deleted only help), which would give a shorter plan. Following these links
from a step at position ``k`` of a plan of ``L`` steps reaches the goal through at
least :func:`steps_to_goal` more steps; and a step needs at least ``h^max`` of its
precondition steps before it (the relaxed reachability layer of its last
precondition fact, which no plan can beat). So an operator ``o`` is in no plan of
``L`` steps when ``hmax(pre o) + 1 + steps_to_goal(o) > L``; an operator that
supports no fact leading to the goal (``steps_to_goal`` infinite) is in none.

**Beyond STRIPS** (negative preconditions, conditional effects, disjunctive goals),
where deleting a fact may be what a later step needs: an operator that changes no
fact the goal, or a kept operator's precondition or effect condition, tests is left
out. Leaving all of those out of a plan changes no tested fact in any state, so the
rest is still a plan, and a shorter one.
"""

from __future__ import annotations

import dataclasses
import heapq
import math

from glide_plan.pddl.operators import StripsTask


def _bits(mask: int) -> list[int]:
    out = []
    while mask:
        low = mask & -mask
        out.append(low.bit_length() - 1)
        mask ^= low
    return out


def hmax_layers(task: StripsTask) -> tuple[list[float], list[float]]:
    """Relaxed reachability from the initial state: each fact's and operator's layer.

    A fact's layer is the fewest steps after which it can hold (``h^max`` with unit
    costs, delete effects and negative literals ignored); an operator's is the
    largest layer of its precondition facts, so it applies at step ``layer + 1`` at
    the earliest.

    Returns:
        ``(fact layers, operator layers)``, ``math.inf`` for the unreachable.
    """
    n = len(task.facts)
    fact_layer = [math.inf] * n
    ops = task.operators
    pre = [_bits(op.pre) for op in ops]
    need = [len(p) for p in pre]
    users: list[list[int]] = [[] for _ in range(n)]
    for i, bits in enumerate(pre):
        for b in bits:
            users[b].append(i)
    op_layer = [math.inf] * len(ops)
    layer = _bits(task.initial)
    for b in layer:
        fact_layer[b] = 0
    ready = [i for i in range(len(ops)) if need[i] == 0]
    depth = 0
    while layer or ready:
        for b in layer:
            for i in users[b]:
                need[i] -= 1
                if need[i] == 0:
                    ready.append(i)
        nxt = []
        for i in ready:
            op_layer[i] = depth
            for b in _bits(ops[i].max_add):
                if fact_layer[b] == math.inf:
                    fact_layer[b] = depth + 1
                    nxt.append(b)
        ready = []
        layer = nxt
        depth += 1
    return fact_layer, op_layer


def steps_to_goal(task: StripsTask) -> list[float]:
    """For each operator, the fewest steps after it on any plan it supports.

    A goal fact needs no more step; another fact needs one more step that requires
    it, plus that step's own count; an operator counts its cheapest added fact
    (Dijkstra's algorithm backwards from the goal, unit steps).

    Returns:
        Steps per operator (``math.inf``: it supports no fact that leads to the goal).
    """
    n = len(task.facts)
    ops = task.operators
    fact_dist = [math.inf] * n
    op_dist = [math.inf] * len(ops)
    adders: list[list[int]] = [[] for _ in range(n)]
    for i, op in enumerate(ops):
        for b in _bits(op.add):
            adders[b].append(i)
    heap = [(0.0, b) for b in _bits(task.goal)]
    for _, b in heap:
        fact_dist[b] = 0
    heapq.heapify(heap)
    while heap:
        d, b = heapq.heappop(heap)
        if d > fact_dist[b]:
            continue
        for i in adders[b]:
            if d < op_dist[i]:
                op_dist[i] = d
                for p in _bits(ops[i].pre):
                    if d + 1 < fact_dist[p]:
                        fact_dist[p] = d + 1
                        heapq.heappush(heap, (d + 1, p))
    return op_dist


@dataclasses.dataclass(frozen=True)
class ShortestBounds:
    """Per operator, the fewest steps of a plan it can be in (``math.inf``: none).

    Attributes:
        length: ``hmax(pre) + 1 + steps_to_goal`` per operator of a STRIPS task;
            ``0`` (keep) or ``math.inf`` (drop) per operator of any other task.
        lower: a lower bound on the length of any plan (``h^max`` of the goal, steps).
    """

    length: list[float]
    lower: int

    def kept(self, length: float) -> list[int]:
        """The operators that can be on a plan of ``length`` steps (their indices)."""
        return [i for i, b in enumerate(self.length) if b <= length]

    def finite_max(self) -> int:
        """The largest finite bound (0 when none): past it, no more operators return."""
        finite = [b for b in self.length if b != math.inf]
        return int(max(finite, default=0))


def shortest_bounds(task: StripsTask) -> ShortestBounds:
    """The bounds of :class:`ShortestBounds` for ``task`` (see the module).

    Args:
        task: the grounded task.

    Returns:
        Its :class:`ShortestBounds`.
    """
    if not task.plain:
        keep = relevant_operators(task)
        length = [0.0 if i in keep else math.inf for i in range(len(task.operators))]
        return ShortestBounds(length, 0)
    fact_layer, op_layer = hmax_layers(task)
    after = steps_to_goal(task)
    length = [a + 1 + b for a, b in zip(op_layer, after, strict=True)]
    goal_layer = max((fact_layer[b] for b in _bits(task.goal)), default=0)
    lower = int(goal_layer) if goal_layer != math.inf else 0
    return ShortestBounds(length, lower)


def relevant_operators(task: StripsTask) -> set[int]:
    """Operators that change a fact that the goal or a relevant operator tests (a fixpoint).

    Sound for every task (see the module): the others are in no shortest plan.
    """
    tested = task.goal
    for pos, neg in task.goal_any:
        tested |= pos | neg
    ops = task.operators
    changes = []
    for op in ops:
        mask = op.add | op.delete
        for effect in op.effects:
            mask |= effect.add | effect.delete
        changes.append(mask)
    keep: set[int] = set()
    grew = True
    while grew:
        grew = False
        for i, op in enumerate(ops):
            if i in keep or not changes[i] & tested:
                continue
            keep.add(i)
            grew = True
            tested |= op.pre | op.neg
            for effect in op.effects:
                tested |= effect.pre | effect.neg
    return keep


def restricted(task: StripsTask, keep: list[int]) -> StripsTask:
    """``task`` with only the operators ``keep`` (indices, in their order)."""
    if len(keep) == len(task.operators):
        return task
    ops = tuple(task.operators[i] for i in keep)
    return dataclasses.replace(task, operators=ops)
