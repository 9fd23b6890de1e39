"""The plan set P_T held as a graph over reachable states, and as a prefix tree of plans.

A :class:`PlanGraph` is a layered DAG whose nodes are ``(state, depth)`` pairs (with
``slack = 0`` each state has one depth), built by :mod:`glide_plan.planning.search`. It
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
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from glide_plan.errors import PlanSetTooLarge
from glide_plan.pddl.strips import StripsTask
from grounding.model.plan_protocol import EdgeTable, Step

if TYPE_CHECKING:  # numpy is imported where used: listing plans never imports it
    import numpy as np

#: With ``slack >= 2``: the most plans listed into a prefix tree to walk them.
MAX_TRIE_PLANS = 200_000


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

    def edge_table(self) -> EdgeTable:
        """Every edge as arrays, for the plan posterior (an ``EdgeTable``)."""
        import numpy as np

        count = np.array([len(out) for out in self.edges], dtype=np.int64)
        pairs = np.array([e for out in self.edges for e in out], dtype=np.int64).reshape(-1, 2)
        src = np.repeat(np.arange(len(self.edges), dtype=np.int64), count)
        first = np.repeat(np.cumsum(count) - count, count)
        return EdgeTable(
            depth=np.array(self.node_depth, dtype=np.int64),
            final=np.array(self.final, dtype=bool),
            src=src,
            child=pairs[:, 1],
            position=np.arange(len(src), dtype=np.int64) - first,
            step=pairs[:, 0],
            steps=[op.step for op in self.task.operators],
        )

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
    """The plan set as a DAG (satisfies :class:`grounding.model.plan_protocol.PlanSet`).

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
                    f"with {{param}} {self.slack} the {self.count():,} plans must be listed to "
                    f"walk them (a walk on the graph may repeat a state), more than "
                    f"{max_plans:,}: use a smaller {{param}}",
                    parameter="slack",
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


@dataclass
class PlanTrie(_Walks):
    """P_T as the prefix tree of its plans (a :class:`~grounding.model.plan_protocol.PlanSet`).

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
