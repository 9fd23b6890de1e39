"""The enumerating planner: a search that builds P_T as a plan graph.

P_T is every plan that reaches the goal in at most ``d* + slack`` steps, where ``d*``
is the length of a shortest plan, with no state repeated within a plan and ending at
its first goal state. The search explores the reachable states breadth-first from
the initial state, keeps the layers that lie on a plan of admissible length, and
prunes (optionally) the states from which relaxed reachability says the goal cannot
be reached.
"""

from __future__ import annotations

import enum
import logging
import math
import random
import time
from collections.abc import Callable, Collection
from dataclasses import dataclass
from typing import Literal

from glide_plan.pddl.strips import StripsTask
from glide_plan.planning.budget import SearchBudget, plan_length_bound
from glide_plan.planning.plan_set import PlanGraph
from glide_plan.planning.relevance import restricted, shortest_bounds

logger = logging.getLogger(__name__)

DEFAULT_MAX_STATES = 2_000_000
#: Dead-end pruning: always, never, or once the search grows large.
Prune = Literal["auto", "on", "off"]
#: With ``prune="auto"``, searches that pass this many states restart with pruning,
AUTO_PRUNE_STATES = 100_000
#: and so do those predicted to take longer than this part of the time limit.
AUTO_PRUNE_TIME_SHARE = 0.2
#: Before pruning, seeded random walks look for a dead end (none: pruning would only
#: cost time): this many walks, this many dead-end tests at most.
PROBE_WALKS = 20
PROBE_TESTS = 400
PROBE_CPU_S = 1.0


class PlanningStatus(enum.Enum):
    """How building the plan set ended."""

    SOLVED = "solved"
    UNSOLVABLE = "unsolvable"
    STATE_LIMIT = "state-limit"


@dataclass(frozen=True)
class PlanningResult:
    """The outcome of building P_T.

    Attributes:
        status: ``SOLVED``, ``UNSOLVABLE`` (no state reachable from the initial one
            satisfies the goal) or ``STATE_LIMIT`` (the search stopped at the bound).
        graph: the plan graph when solved.
        message: a sentence for the user.
        states_explored: number of distinct states visited.

    """

    status: PlanningStatus
    graph: PlanGraph | None
    message: str
    states_explored: int


def _solved(graph: PlanGraph, explored: int) -> PlanningResult:
    logger.info(
        "plan graph: %d states explored, %d nodes, %d edges, shortest plan %d steps",
        explored,
        graph.num_nodes,
        graph.num_edges,
        graph.shortest_length,
    )
    return PlanningResult(
        PlanningStatus.SOLVED, graph, f"shortest plan has {graph.shortest_length} steps", explored
    )


def _unsolvable(explored: int) -> PlanningResult:
    return PlanningResult(
        PlanningStatus.UNSOLVABLE,
        None,
        f"goal unreachable: none of the {explored:,} states reachable from the initial state "
        "satisfies the goal",
        explored,
    )


class _Stop(Exception):
    """A bound of the search was passed or predicted to be (its message and state count)."""

    def __init__(self, message: str, explored: int) -> None:
        super().__init__(message)
        self.message, self.explored = message, explored


def _check(budget: SearchBudget, states: int, expanded_in_layer: int | None = None) -> None:
    stop = budget.check(states, expanded_in_layer)
    if stop:
        raise _Stop(stop, states)


def _bits(mask: int) -> list[int]:
    out = []
    while mask:
        low = mask & -mask
        out.append(low.bit_length() - 1)
        mask ^= low
    return out


def _relaxed_alive(task: StripsTask) -> Callable[[int], bool]:
    """A dead-end test: whether the goal is still reachable if deletes are ignored.

    A state that fails it has no plan (the delete relaxation is optimistic), so
    pruning it loses no plan. Each call propagates the state's facts through the
    operators once, counting each operator's preconditions down (the usual
    relaxed-reachability fixpoint), and stops as soon as every goal fact is reached:
    its cost is the number of precondition facts of the operators reached, not the
    operators times the fixpoint's rounds.
    """
    num_ops = len(task.operators)
    need = [op.pre.bit_count() for op in task.operators]
    # negative literals and effect conditions are ignored: still optimistic
    adds = [_bits(op.max_add) for op in task.operators]
    users: dict[int, list[int]] = {}
    for i, op in enumerate(task.operators):
        for b in _bits(op.pre):
            users.setdefault(b, []).append(i)
    free = [i for i in range(num_ops) if need[i] == 0]
    goal = task.goal
    goal_bits = _bits(goal)
    num_facts = len(task.facts)
    is_goal = bytearray(num_facts)
    for b in goal_bits:
        is_goal[b] = 1

    def alive(state: int) -> bool:
        if state & goal == goal:
            return True
        reached = bytearray(num_facts)
        stack = _bits(state)
        for b in stack:
            reached[b] = 1
        missing = sum(1 for b in goal_bits if not reached[b])
        left = list(need)
        for i in free:
            for b in adds[i]:
                if not reached[b]:
                    reached[b] = 1
                    stack.append(b)
                    missing -= is_goal[b]
        if missing == 0:
            return True
        while stack:
            fact = stack.pop()
            for i in users.get(fact, ()):
                left[i] -= 1
                if left[i] == 0:
                    for b in adds[i]:
                        if not reached[b]:
                            reached[b] = 1
                            stack.append(b)
                            if is_goal[b]:
                                missing -= 1
                                if missing == 0:
                                    return True
        return False

    return alive


def _has_dead_ends(task: StripsTask, alive: Callable[[int], bool], length: int) -> bool:
    """Whether random walks from the initial state meet a dead end (pruning would help).

    :data:`PROBE_WALKS` seeded walks of ``2 * length + 2`` steps test each state they
    visit, at most :data:`PROBE_TESTS` tests in all, within :data:`PROBE_CPU_S` (past
    it, pruning is assumed to help: the tests are slow, so the states are large).
    """
    expand = _expander(task)
    rng = random.Random(0)
    tests = 0
    until = time.process_time() + PROBE_CPU_S
    for _ in range(PROBE_WALKS):
        state = task.initial
        for _ in range(2 * length + 2):
            out = expand(state)
            if not out or task.is_goal(state):
                break
            state = rng.choice(out)[1]
            tests += 1
            if not alive(state):
                return True
            if tests >= PROBE_TESTS:
                return False
            if time.process_time() > until:
                return True
    return False


def build_plan_graph(
    task: StripsTask,
    slack: int = 0,
    max_states: int = DEFAULT_MAX_STATES,
    prune: Prune = "auto",
    time_limit_s: float | None = None,
    options: Collection[str] = (),
    started_s: float | None = None,
) -> PlanningResult:
    """Build the plan set P_T of ``task`` as a :class:`PlanGraph`.

    Args:
        task: the grounded task.
        slack: admit plans up to ``slack`` steps longer than the shortest.
        max_states: stop with ``STATE_LIMIT`` after this many distinct states.
        prune: dead-end pruning by relaxed reachability: ``"on"``, ``"off"``, or
            ``"auto"`` (off first; on if the search passes ``AUTO_PRUNE_STATES``
            states). Pruning never removes a plan; it spares the search the
            states from which the goal cannot be reached (a tower stacked in the
            wrong order), at a cost per state.
        time_limit_s: seconds the search may take (default
            :func:`glide_plan.planning.budget.default_time_limit_s`); a search predicted to
            take longer is stopped early (:class:`~glide_plan.planning.budget.SearchBudget`).
        options: the command-line options its messages may advise (``--max-states``,
            ``--slack``: those the running command has; default none).
        started_s: when the work began on this process's CPU clock (seconds; default
            now), so that grounding and the search share ``time_limit_s``.

    Returns:
        A :class:`PlanningResult`; its graph is set only when ``SOLVED``.
        ``STATE_LIMIT`` also stands for the memory budget, the time limit, or a
        prediction that the search would pass the time limit or ``max_states``;
        its message names which.

    """
    if slack < 0:
        raise ValueError("slack must be >= 0")
    if prune not in ("auto", "on", "off"):
        raise ValueError("prune must be 'auto', 'on' or 'off'")
    if slack == 0:
        # States that differ only in facts nothing tests are merged (see
        # StripsTask.projected); with slack, the full states are kept because "no
        # state repeated" is judged on them.
        task = task.projected()
    bound = plan_length_bound(task.initial, task.goal, [op.max_add for op in task.operators])
    budget = SearchBudget(
        max_states, time_limit_s, min_layers=bound + slack, options=options, started_s=started_s
    )
    if prune == "auto":
        # the first pass stops at its own state bound or time share, or when predicted
        # to pass them; the pruned pass then goes on within the same time limit
        first_budget = budget.for_pass(min(max_states, AUTO_PRUNE_STATES), AUTO_PRUNE_TIME_SHARE)
        first = _build(task, slack, first_budget, None)
        if first.status is not PlanningStatus.STATE_LIMIT:
            return first
        alive = _relaxed_alive(task)
        if not _has_dead_ends(task, alive, bound + slack):
            logger.info("%s: no dead end found, searching again without pruning", first.message)
            return _build(task, slack, budget, None)
        logger.info("%s: searching again with dead-end pruning", first.message)
        return _build(task, slack, budget, alive)
    return _build(task, slack, budget, _relaxed_alive(task) if prune == "on" else None)


def _expander(task: StripsTask) -> Callable[[int], list[tuple[int, int]]]:
    """A state's successors as ``(operator index, state)`` pairs, by an index of preconditions."""
    ops = task.operators
    # Operators indexed by one precondition fact, so a state only tries those whose
    # indexed fact holds (operators without preconditions are always tried).
    # The indexed fact is the operator's most selective precondition.
    uses: dict[int, int] = {}
    for op in ops:
        for b in _bits(op.pre):
            uses[b] = uses.get(b, 0) + 1
    by_fact: dict[int, list[int]] = {}
    always: list[int] = []
    for i, op in enumerate(ops):
        if op.pre:
            key = min(_bits(op.pre), key=lambda b: (uses[b], b))
            by_fact.setdefault(key, []).append(i)
        else:
            always.append(i)

    if not task.plain:
        return _general_expander(task, by_fact, always)

    def expand(state: int) -> list[tuple[int, int]]:
        cand = list(always)
        rest = state
        while rest:
            low = rest & -rest
            found = by_fact.get(low.bit_length() - 1)
            if found:
                cand.extend(found)
            rest ^= low
        cand.sort()
        out = []
        for i in cand:
            op = ops[i]
            if state & op.pre == op.pre:
                nxt = (state & ~op.delete) | op.add
                if nxt != state:
                    out.append((i, nxt))
        return out

    return expand


def _general_expander(
    task: StripsTask, by_fact: dict[int, list[int]], always: list[int]
) -> Callable[[int], list[tuple[int, int]]]:
    """The expander of a task beyond STRIPS.

    Negative literals and conditional effects are tested in the state, and the
    disjuncts of one ground action (operators of one name) are taken once per state.
    """
    ops = task.operators
    names = [op.name for op in ops]

    def expand(state: int) -> list[tuple[int, int]]:
        cand = list(always)
        rest = state
        while rest:
            low = rest & -rest
            found = by_fact.get(low.bit_length() - 1)
            if found:
                cand.extend(found)
            rest ^= low
        cand.sort()
        out = []
        taken = ""
        for i in cand:
            op = ops[i]
            if names[i] == taken or not op.applicable(state):
                continue
            taken = names[i]  # the first disjunct that holds stands for the action
            nxt = op.apply(state)
            if nxt != state:
                out.append((i, nxt))
        return out

    return expand


def _build(
    task: StripsTask, slack: int, budget: SearchBudget, alive: Callable[[int], bool] | None
) -> PlanningResult:
    try:
        return _search(task, slack, budget, alive)
    except _Stop as stop:
        return PlanningResult(PlanningStatus.STATE_LIMIT, None, stop.message, stop.explored)


def _search(
    task: StripsTask, slack: int, budget: SearchBudget, alive: Callable[[int], bool] | None
) -> PlanningResult:
    if alive is not None and not alive(task.initial):
        return PlanningResult(
            PlanningStatus.UNSOLVABLE,
            None,
            "goal unreachable: not even reachable when delete effects are ignored",
            1,
        )
    if slack == 0:
        return _build_shortest_pruned(task, budget, alive)
    expand = _expander(task)

    def live(t: int) -> bool:  # the dead-end test, within the budget (a test can take 10 ms)
        assert alive is not None
        ok = alive(t)
        _check(budget, len(g))
        return ok

    # 1. Forward breadth-first search until the first goal layer, then `slack` more.
    g = {task.initial: 0}
    succ: dict[int, list[tuple[int, int]]] = {}
    layer = [task.initial]
    shortest: int | None = 0 if task.is_goal(task.initial) else None
    depth = 0
    while layer and (shortest is None or depth < shortest + slack):
        nxt_layer = []
        budget.start_layer(depth, len(layer))
        for expanded, s in enumerate(layer, 1):
            if task.is_goal(s):
                succ[s] = []  # plans end at their first goal state
                continue
            out = expand(s)
            succ[s] = out
            if alive is not None:
                out = [(op, t) for op, t in out if t in g or live(t)]
                succ[s] = out
            for _, t in out:
                if t not in g:
                    g[t] = depth + 1
                    nxt_layer.append(t)
                    if shortest is None and task.is_goal(t):
                        shortest = depth + 1
            _check(budget, len(g), expanded if shortest is None else None)
        layer = nxt_layer
        depth += 1
    if shortest is None:
        return _unsolvable(len(g))
    bound = shortest + slack
    for s in layer:
        if s not in succ:
            out = [] if task.is_goal(s) else expand(s)
            if alive is not None:
                out = [(op, t) for op, t in out if t in g or live(t)]
            succ[s] = out

    # 2. Distance to the goal within the explored states (backward BFS).
    pred: dict[int, list[int]] = {}
    for s, out in succ.items():
        for _, t in out:
            pred.setdefault(t, []).append(s)
    h = {s: 0 for s in g if task.is_goal(s)}
    frontier = list(h)
    while frontier:
        nxt_frontier = []
        for t in frontier:
            for s in pred.get(t, ()):
                if s not in h:
                    h[s] = h[t] + 1
                    nxt_frontier.append(s)
        frontier = nxt_frontier

    # 3. The layered DAG over (state, depth) nodes within the bound.
    node_of: dict[tuple[int, int], int] = {(task.initial, 0): 0}
    node_state, node_depth = [task.initial], [0]
    edges: list[list[tuple[int, int]]] = [[]]
    n = -1
    while n + 1 < len(node_state):
        n += 1
        s, d = node_state[n], node_depth[n]
        if task.is_goal(s):
            continue
        for op_index, t in succ.get(s, ()):
            ht = h.get(t)
            if ht is None or d + 1 + ht > bound:
                continue
            node_key = (t, d + 1)
            child = node_of.get(node_key)
            if child is None:
                child = len(node_state)
                node_of[node_key] = child
                node_state.append(t)
                node_depth.append(d + 1)
                edges.append([])
            edges[n].append((op_index, child))
        _check(budget, len(g) + len(node_state))
    final = [task.is_goal(s) for s in node_state]
    count_from = [0] * len(node_state)
    for n in range(len(node_state) - 1, -1, -1):
        count_from[n] = 1 if final[n] else sum(count_from[c] for _, c in edges[n])
    graph = PlanGraph(task, slack, shortest, node_state, node_depth, edges, final, count_from)
    return _solved(graph, len(g))


def _build_shortest_pruned(
    task: StripsTask, budget: SearchBudget, alive: Callable[[int], bool] | None
) -> PlanningResult:
    """The ``slack = 0`` case, without the operators that can be on no shortest plan.

    :mod:`glide_plan.planning.relevance` bounds the length of the plans each operator
    can be in. A pass keeps the operators whose bound is at most ``L`` (at first the
    lower bound on the plan length) and searches to the depth below the next larger
    bound: every operator of a plan of that many steps is kept, so a goal found
    there gives exactly the shortest plans. A pass that finds none shows the plans
    are longer, and the next keeps the operators of the next bound.
    """
    bounds = shortest_bounds(task)
    values = sorted({b for b in bounds.length if b != math.inf and b > bounds.lower})
    length: float = bounds.lower
    while True:
        larger = [v for v in values if v > length]
        max_depth = int(larger[0]) - 1 if larger else None
        sub = restricted(task, bounds.kept(length)).projected()
        logger.info(
            "%d of %d operators can be on a plan of %s steps",
            len(sub.operators),
            len(task.operators),
            f"{length:g} to {max_depth}" if max_depth is not None else f"{length:g} or more",
        )
        result = _build_shortest(sub, _expander(sub), budget, alive, max_depth)
        if result is not None:
            return result
        assert larger, "a search without a depth limit returns a result"
        length = larger[0]


def _build_shortest(
    task: StripsTask,
    expand_fn: Callable[[int], list[tuple[int, int]]],
    budget: SearchBudget,
    alive: Callable[[int], bool] | None,
    max_depth: int | None = None,
) -> PlanningResult | None:
    """The ``slack = 0`` case: a DAG over states, edges from layer d to layer d+1.

    ``max_depth``: ``None`` when no goal state is within that many steps (or the
    states run out before); without it, the search goes on until the goal or the end.
    """
    goal = task.goal
    is_goal = (lambda s: s & goal == goal) if not task.goal_any else task.is_goal
    dead: set[int] = set()
    g = {task.initial: 0}
    layers = [[task.initial]]
    layer_succ: dict[int, list[tuple[int, int]]] = {}
    found = is_goal(task.initial)
    while not found:
        layer, depth = layers[-1], len(layers) - 1
        if max_depth is not None and depth >= max_depth:
            return None
        nxt: list[int] = []
        budget.start_layer(depth, len(layer))
        logger.debug("layer %d: %d states, %.2f s", depth, len(layer), budget.elapsed_s())
        for expanded, s in enumerate(layer, 1):
            out = []
            for op, t in expand_fn(s):
                gt = g.get(t)
                if gt is None:
                    if alive is not None:
                        if t in dead:
                            continue
                        ok = alive(t)
                        _check(budget, len(g), expanded - 1)  # a test can take 10 ms
                        if not ok:
                            dead.add(t)
                            continue
                    g[t] = depth + 1
                    nxt.append(t)
                    if is_goal(t):
                        found = True
                    out.append((op, t))
                elif gt == depth + 1:
                    out.append((op, t))
            layer_succ[s] = out
            _check(budget, len(g), expanded)
        if not nxt:
            return _unsolvable(len(g)) if max_depth is None else None
        layers.append(nxt)
    shortest = len(layers) - 1
    # Backward over the layers: count paths to a goal state of the last layer.
    count: dict[int, int] = {s: 1 for s in layers[-1] if is_goal(s)}
    for layer in reversed(layers[:-1]):
        for s in layer:
            c = 0
            for _, t in layer_succ[s]:
                c += count.get(t, 0)
            if c:
                count[s] = c
    node_of: dict[int, int] = {}
    node_state: list[int] = []
    node_depth: list[int] = []
    for depth, layer in enumerate(layers):
        for s in layer:
            if s in count:
                node_of[s] = len(node_state)
                node_state.append(s)
                node_depth.append(depth)
    edges = [
        [(op, node_of[t]) for op, t in layer_succ.get(s, ()) if t in count] for s in node_state
    ]
    final = [d == shortest for d in node_depth]
    count_from = [count[s] for s in node_state]
    graph = PlanGraph(task, 0, shortest, node_state, node_depth, edges, final, count_from)
    return _solved(graph, len(g))
