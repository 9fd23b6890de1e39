"""The enumerating planner: the plan set P_T held as a graph over reachable states.

P_T is every plan that reaches the goal in at most ``d* + slack`` steps, where ``d*``
is the length of a shortest plan, with no state repeated within a plan and ending at
its first goal state. It is built as a layered DAG whose nodes are
``(state, depth)`` pairs (with ``slack = 0`` each state has one depth), so that it
supports without listing the plans:

* the exact count (Python integers: ``sort-12`` has 12! plans),
* uniform sampling (by unranking a uniform integer below the count),
* lazy enumeration in a fixed order (edges sorted by PDDL action name),
* an explicit list up to a limit, with a status saying whether it was truncated.

With ``slack >= 2`` a walk on the DAG can repeat a state (for instance pick a cube and
put it back). Such walks are not plans: enumeration skips them and the count is made
by enumeration (exact, but it costs time in the number of plans). Sampling and
grounding, which walk the graph, use :meth:`PlanGraph.as_plan_set` instead: the plans
listed once into a prefix tree (:class:`PlanTrie`), whose walks are exactly the plans.
With ``slack <= 1`` no walk can repeat a state (a cycle costs at least two steps), so
the DAG's path count is the plan count and the graph serves as it is.
"""

from __future__ import annotations

import enum
import logging
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

from glide_plan.strips import StripsTask
from grounding.plans import Step
from perception.errors import GlideError

logger = logging.getLogger(__name__)

DEFAULT_MAX_STATES = 2_000_000
#: With ``prune="auto"``, searches that pass this many states restart with pruning.
AUTO_PRUNE_STATES = 100_000
#: With ``slack >= 2``: the most plans listed into a prefix tree to walk them.
MAX_TRIE_PLANS = 200_000


class PlanningStatus(enum.Enum):
    """How building the plan set ended."""

    SOLVED = "solved"
    UNSOLVABLE = "unsolvable"
    STATE_LIMIT = "state-limit"


class ListStatus(enum.Enum):
    """Whether an explicit plan list holds the whole plan set."""

    COMPLETE = "complete"
    TRUNCATED = "truncated"


@dataclass(frozen=True)
class PlanList:
    """Plans listed explicitly.

    Attributes:
        plans: the plans, each a list of steps, in the planner's fixed order.
        total: the exact size of the plan set.
        status: ``TRUNCATED`` when ``len(plans) < total``.

    """

    plans: list[list[Step]]
    total: int
    status: ListStatus


class _Walks:
    """What the plan graph and the plans' prefix tree share: nodes walked from root 0.

    ``edges[n]``: ``(operator index, child)`` pairs; ``count_from[n]``: walks from
    ``n`` to a final node.
    """

    task: StripsTask
    node_depth: list[int]
    edges: list[list[tuple[int, int]]]
    final: list[bool]
    count_from: list[int]

    @property
    def root(self) -> int:
        """The start node."""
        return 0

    def successors(self, node: int) -> Sequence[tuple[Step, int]]:
        """Edges leaving ``node`` as ``(step, child)``."""
        ops = self.task.operators
        return [(ops[op].step, child) for op, child in self.edges[node]]

    def is_final(self, node: int) -> bool:
        """Whether a plan ends at ``node`` (plans end at their first goal state)."""
        return self.final[node]

    def depth(self, node: int) -> int:
        """Steps from the root to ``node``."""
        return self.node_depth[node]

    def _unrank(self, index: int) -> list[int]:
        """Operator indices of the ``index``-th walk from the root, in edge order."""
        node, ops = 0, []
        while not self.final[node]:
            for op, child in self.edges[node]:
                if index < self.count_from[child]:
                    ops.append(op)
                    node = child
                    break
                index -= self.count_from[child]
        return ops


@dataclass
class PlanGraph(_Walks):
    """The plan set as a DAG (satisfies :class:`grounding.plans.PlanSet`).

    Nodes are integers in topological order (by depth). ``count_from[n]`` is the
    number of DAG paths from ``n`` to a final node.
    """

    task: StripsTask
    slack: int
    shortest_length: int
    node_state: list[int]
    node_depth: list[int]
    edges: list[list[tuple[int, int]]]  # per node: (operator index, child node)
    final: list[bool]
    count_from: list[int]
    _plan_count: int | None = field(default=None, repr=False)
    _trie: PlanTrie | None = field(default=None, repr=False)

    def as_plan_set(self, max_plans: int = MAX_TRIE_PLANS) -> PlanGraph | PlanTrie:
        """A plan set whose walks are exactly the plans, for grounding and sampling.

        The graph itself when no walk can repeat a state (``slack <= 1``); else its
        plans listed once into a :class:`PlanTrie`.

        Raises:
            PlanSetTooLarge: with ``slack >= 2``, more than ``max_plans`` plans.
        """
        if not self._walk_may_repeat():
            return self
        if self._trie is None:
            if self.count() > max_plans:
                raise PlanSetTooLarge(
                    f"with --slack {self.slack} the {self.count():,} plans must be listed to "
                    f"walk them (a walk on the graph may repeat a state), more than "
                    f"{max_plans:,}: use a smaller --slack"
                )
            self._trie = PlanTrie.from_paths(self, self._simple_paths())
        return self._trie

    @property
    def num_nodes(self) -> int:
        """Number of nodes of the DAG."""
        return len(self.node_state)

    @property
    def num_edges(self) -> int:
        """Number of edges of the DAG."""
        return sum(len(e) for e in self.edges)

    def plan_lengths(self) -> list[int]:
        """The distinct plan lengths, ascending."""
        return sorted({self.node_depth[n] for n in range(self.num_nodes) if self.final[n]})

    def _walk_may_repeat(self) -> bool:
        return self.slack >= 2

    def count(self) -> int:
        """The exact number of plans (see the module notes for ``slack >= 2``)."""
        if self._plan_count is None:
            if self._walk_may_repeat():
                self._plan_count = sum(1 for _ in self._simple_paths())
            else:
                self._plan_count = self.count_from[0]
        return self._plan_count

    def _steps(self, ops: list[int]) -> list[Step]:
        return [self.task.operators[op].step for op in ops]

    def plan_at(self, index: int) -> list[Step]:
        """The ``index``-th plan in the fixed order (``0 <= index < count()``).

        Raises:
            IndexError: ``index`` out of range.
        """
        if not 0 <= index < self.count():
            raise IndexError(f"plan index {index} not in 0..{self.count() - 1}")
        if self._walk_may_repeat():
            trie = self.as_plan_set()
            assert isinstance(trie, PlanTrie)
            return self._steps(trie.ops_at(index))
        return self._steps(self._unrank(index))

    def sample(self, rng: np.random.Generator) -> list[Step]:
        """One plan drawn uniformly from P_T.

        Args:
            rng: the random generator (its state advances).

        """
        return self._steps(self.sample_ops(rng))

    def sample_ops(self, rng: np.random.Generator) -> list[int]:
        """Operator indices of one uniformly drawn plan.

        With ``slack >= 2``, drawn from the plans' prefix tree (rejecting the walks
        that repeat a state could take forever when few walks are plans).
        """
        if self._walk_may_repeat():
            trie = self.as_plan_set()
            assert isinstance(trie, PlanTrie)
            return trie.sample_ops(rng)
        return self._unrank(_randbelow(rng, self.count_from[0]))

    def _simple_paths(self) -> Iterator[list[int]]:
        """DAG paths from the root that repeat no state, in the fixed order."""
        ops: list[int] = []
        seen = {self.node_state[0]}
        check = self._walk_may_repeat()
        stack: list[Iterator[tuple[int, int]]] = [iter(self.edges[0])]
        nodes = [0]
        if self.final[0]:
            yield []
            return
        while stack:
            advanced = False
            for op, child in stack[-1]:
                state = self.node_state[child]
                if check and state in seen:
                    continue
                ops.append(op)
                if self.final[child]:
                    yield list(ops)
                    ops.pop()
                    continue
                seen.add(state)
                nodes.append(child)
                stack.append(iter(self.edges[child]))
                advanced = True
                break
            if not advanced:
                stack.pop()
                done = nodes.pop()
                seen.discard(self.node_state[done])
                if ops:
                    ops.pop()

    def iter_plans(self) -> Iterator[list[Step]]:
        """Every plan, lazily, in the fixed order."""
        for ops in self._simple_paths():
            yield self._steps(ops)

    def iter_plan_ops(self) -> Iterator[list[int]]:
        """Every plan as operator indices, lazily, in the fixed order."""
        return self._simple_paths()

    def list_plans(self, limit: int | None) -> PlanList:
        """Up to ``limit`` plans (all if ``None``) with a truncation status."""
        plans: list[list[Step]] = []
        for plan in self.iter_plans():
            if limit is not None and len(plans) >= limit:
                break
            plans.append(plan)
        total = self.count()
        status = ListStatus.COMPLETE if len(plans) == total else ListStatus.TRUNCATED
        return PlanList(plans, total, status)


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


def _state_limit(max_states: int, explored: int) -> PlanningResult:
    return PlanningResult(
        PlanningStatus.STATE_LIMIT,
        None,
        f"stopped after {max_states:,} states without completing the plan set (raise --max-states)",
        explored,
    )


class PlanSetTooLarge(GlideError):
    """The plans would have to be listed to walk them, and there are too many."""


@dataclass
class PlanTrie(_Walks):
    """P_T as the prefix tree of its plans (satisfies :class:`grounding.plans.PlanSet`).

    For plan graphs with walks that are not plans (``slack >= 2``): every walk from the
    root to a final node here is a plan, so the plan posterior and uniform sampling
    can run on it. Nodes are integers, the root is 0; ``count_from[n]`` is the number
    of plans through ``n``.
    """

    task: StripsTask
    edges: list[list[tuple[int, int]]]  # per node: (operator index, child node)
    node_depth: list[int]
    final: list[bool]
    count_from: list[int]

    @classmethod
    def from_paths(cls, graph: PlanGraph, paths: Iterator[list[int]]) -> PlanTrie:
        """The prefix tree of ``paths`` (operator indices), in their order."""
        edges: list[list[tuple[int, int]]] = [[]]
        depth, final = [0], [False]
        child_of: dict[tuple[int, int], int] = {}
        for ops in paths:
            node = 0
            for op in ops:
                nxt = child_of.get((node, op))
                if nxt is None:
                    nxt = len(edges)
                    child_of[(node, op)] = nxt
                    edges[node].append((op, nxt))
                    edges.append([])
                    depth.append(depth[node] + 1)
                    final.append(False)
                node = nxt
            final[node] = True
        count = [0] * len(edges)
        for node in range(len(edges) - 1, -1, -1):  # children come after their parent
            count[node] = int(final[node]) + sum(count[c] for _, c in edges[node])
        return cls(graph.task, edges, depth, final, count)

    def count(self) -> int:
        """The number of plans."""
        return self.count_from[0]

    def plan_lengths(self) -> list[int]:
        """The distinct plan lengths, ascending."""
        return sorted({d for d, f in zip(self.node_depth, self.final, strict=True) if f})

    def sample_ops(self, rng: np.random.Generator) -> list[int]:
        """Operator indices of one plan drawn uniformly."""
        return self.ops_at(_randbelow(rng, self.count_from[0]))

    def ops_at(self, index: int) -> list[int]:
        """Operator indices of the ``index``-th plan, in the order the plans were listed."""
        return self._unrank(index)

    def sample(self, rng: np.random.Generator) -> list[Step]:
        """One plan drawn uniformly from P_T."""
        return [self.task.operators[op].step for op in self.sample_ops(rng)]


def _randbelow(rng: np.random.Generator, n: int) -> int:
    """A uniform integer in ``[0, n)`` for arbitrarily large ``n``."""
    if n <= 0:
        raise ValueError("empty range")
    bits = n.bit_length()
    nbytes = (bits + 7) // 8
    while True:
        r = int.from_bytes(rng.bytes(nbytes), "little") >> (8 * nbytes - bits)
        if r < n:
            return r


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
    pruning it loses no plan. It costs a fixpoint over the operators per state.
    """
    pairs = [(op.pre, op.add) for op in task.operators]
    goal = task.goal

    def alive(state: int) -> bool:
        reached = state
        while reached & goal != goal:
            new = reached
            for pre, add in pairs:
                if new & pre == pre:
                    new |= add
            if new == reached:
                return False
            reached = new
        return True

    return alive


def build_plan_graph(
    task: StripsTask,
    slack: int = 0,
    max_states: int = DEFAULT_MAX_STATES,
    prune: str = "auto",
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

    Returns:
        A :class:`PlanningResult`; its graph is set only when ``SOLVED``.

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
    if prune == "auto":
        first = _build(task, slack, min(max_states, AUTO_PRUNE_STATES), None)
        if first.status is not PlanningStatus.STATE_LIMIT or max_states <= AUTO_PRUNE_STATES:
            return first
        logger.info("more than %d states: searching again with dead-end pruning", AUTO_PRUNE_STATES)
        return _build(task, slack, max_states, _relaxed_alive(task))
    return _build(task, slack, max_states, _relaxed_alive(task) if prune == "on" else None)


def _build(
    task: StripsTask, slack: int, max_states: int, alive: Callable[[int], bool] | None
) -> PlanningResult:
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

    if alive is not None and not alive(task.initial):
        return PlanningResult(
            PlanningStatus.UNSOLVABLE,
            None,
            "goal unreachable: not even reachable when delete effects are ignored",
            1,
        )
    if slack == 0:
        return _build_shortest(task, expand, max_states, alive)

    # 1. Forward breadth-first search until the first goal layer, then `slack` more.
    g = {task.initial: 0}
    succ: dict[int, list[tuple[int, int]]] = {}
    layer = [task.initial]
    shortest: int | None = 0 if task.is_goal(task.initial) else None
    depth = 0
    while layer and (shortest is None or depth < shortest + slack):
        nxt_layer = []
        for s in layer:
            if task.is_goal(s):
                succ[s] = []  # plans end at their first goal state
                continue
            out = expand(s)
            succ[s] = out
            if alive is not None:
                out = [(op, t) for op, t in out if t in g or alive(t)]
                succ[s] = out
            for _, t in out:
                if t not in g:
                    g[t] = depth + 1
                    nxt_layer.append(t)
                    if shortest is None and task.is_goal(t):
                        shortest = depth + 1
            if len(g) > max_states:
                return _state_limit(max_states, len(g))
        layer = nxt_layer
        depth += 1
    if shortest is None:
        return _unsolvable(len(g))
    bound = shortest + slack
    for s in layer:
        if s not in succ:
            out = [] if task.is_goal(s) else expand(s)
            if alive is not None:
                out = [(op, t) for op, t in out if t in g or alive(t)]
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
    final = [task.is_goal(s) for s in node_state]
    count_from = [0] * len(node_state)
    for n in range(len(node_state) - 1, -1, -1):
        count_from[n] = 1 if final[n] else sum(count_from[c] for _, c in edges[n])
    graph = PlanGraph(task, slack, shortest, node_state, node_depth, edges, final, count_from)
    return _solved(graph, len(g))


def _build_shortest(
    task: StripsTask,
    expand_fn: Callable[[int], list[tuple[int, int]]],
    max_states: int,
    alive: Callable[[int], bool] | None,
) -> PlanningResult:
    """The ``slack = 0`` case: a DAG over states, edges from layer d to layer d+1."""
    goal = task.goal
    dead: set[int] = set()
    g = {task.initial: 0}
    layers = [[task.initial]]
    layer_succ: dict[int, list[tuple[int, int]]] = {}
    found = task.initial & goal == goal
    while not found:
        layer, depth = layers[-1], len(layers) - 1
        nxt: list[int] = []
        for s in layer:
            out = []
            for op, t in expand_fn(s):
                gt = g.get(t)
                if gt is None:
                    if alive is not None:
                        if t in dead:
                            continue
                        if not alive(t):
                            dead.add(t)
                            continue
                    g[t] = depth + 1
                    nxt.append(t)
                    if t & goal == goal:
                        found = True
                    out.append((op, t))
                elif gt == depth + 1:
                    out.append((op, t))
            layer_succ[s] = out
        if len(g) > max_states:
            return _state_limit(max_states, len(g))
        if not nxt:
            return _unsolvable(len(g))
        layers.append(nxt)
    shortest = len(layers) - 1
    # Backward over the layers: count paths to a goal state of the last layer.
    count: dict[int, int] = {s: 1 for s in layers[-1] if s & goal == goal}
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
