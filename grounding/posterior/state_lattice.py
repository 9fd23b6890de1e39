"""The merged states of the plan posterior, laid out layer by layer from the plan graph.

The plan posterior (:mod:`grounding.posterior.plan_posterior`) sums over plans by merging
partial plans that have the same future: the same plan-graph node and the same
*signature* (for each symbol a later step may still look at, the steps that looked at
its current instance). Which signatures a node gets depends only on the plan graph,
never on the evidence, so the whole lattice of merged states (and how many there are)
is known before any evidence is computed. That is what lets a pass that would exceed
its state bound refuse before it starts.

Here a signature is a row of integers, one column per plan symbol: the id of the
*group* (the tuple of step indices) at the symbol's current instance, 0 for none. A
group is extended by one step at a time, so a new group id is made per distinct
(group, symbol) pair of a layer, and the rows of a layer are merged by hashing them
(checked exactly, so a hash collision cannot merge two different signatures).

Layer ``j`` holds the states at depth ``j``; :class:`Transition` records, for every
(state, edge) pair of layer ``j``, the state it leads to in layer ``j + 1`` and which
look (a symbol's group before and after the step) it adds. The numeric pass then
needs no dictionaries: only these arrays and one evidence call per distinct look.
"""

from __future__ import annotations

import logging
import weakref
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from grounding.model.plan_protocol import EdgeTable, PlanSet, Step

logger = logging.getLogger(__name__)

#: Seed of the odd 64-bit multipliers that hash signature rows (any values work:
#: merges are checked exactly).
_HASH_SEED = 20261216

#: One look a step adds: its symbol, and the symbol's group before and after it.
Look = tuple[str, tuple[int, ...], tuple[int, ...]]


@dataclass(frozen=True)
class LayerEdges:
    """The plan-graph edges leaving the nodes of one depth (arrays over edges ``E``).

    Attributes:
        nodes: shape ``(N,)``: the layer's nodes, ascending.
        start: shape ``(N,)``: index of each node's first edge.
        count: shape ``(N,)``: number of edges of each node.
        child: shape ``(E,)``: the node each edge leads to.
        item: shape ``(E,)``: column of the symbol the step looks at (of all ``Y``).
        item_before: shape ``(E,)``: that column among the layer's columns (their
            number if it has none: no group yet).
        item_after: shape ``(E,)``: that column among the next layer's columns, or -1
            when the child's signature does not keep it.
        gather: shape ``(A,)``: for each of the next layer's ``A`` columns, its index
            among this layer's (their number if new).
        keep: shape ``(E, A)``: next-layer columns the child's signature keeps (the
            symbols later steps look at, less an object the step moves).
        position: shape ``(E,)``: the edge's index among its node's successors (the
            plan graph's fixed plan order).
        steps: the step of each edge.
    """

    nodes: np.ndarray
    start: np.ndarray
    count: np.ndarray
    child: np.ndarray
    item: np.ndarray
    item_before: np.ndarray
    item_after: np.ndarray
    gather: np.ndarray
    keep: np.ndarray
    position: np.ndarray
    steps: list[Step]


@dataclass(frozen=True)
class States:
    """The merged states of one layer.

    Attributes:
        node: shape ``(S,)``: each state's plan-graph node, grouped by node.
        rows: shape ``(S, A)``: each state's signature (group id per symbol column,
            for the layer's ``A`` columns: :attr:`StateLattice.columns`).
    """

    node: np.ndarray
    rows: np.ndarray

    def __len__(self) -> int:
        return len(self.node)

    def subset(self, index: np.ndarray) -> States:
        """The states at ``index`` (ascending indices keep the grouping by node)."""
        return States(self.node[index], self.rows[index])


@dataclass(frozen=True)
class Transition:
    """Every (state, edge) pair of a layer and where it leads (arrays over pairs ``P``).

    Attributes:
        src: shape ``(P,)``: the state in this layer.
        edge: shape ``(P,)``: the edge (index into the layer's :class:`LayerEdges`).
        child: shape ``(P,)``: the state it leads to in the next layer.
        look: shape ``(P,)``: index into ``looks``.
        looks: the distinct looks of the layer's pairs.
        num_children: the number of states of the next layer.
    """

    src: np.ndarray
    edge: np.ndarray
    child: np.ndarray
    look: np.ndarray
    looks: list[Look]
    num_children: int


@dataclass(frozen=True)
class StateCount:
    """How many merged states an exact pass visits, counted on the plan graph.

    Attributes:
        states: the states counted (all of them when ``complete``).
        complete: the count reached the last layer within the limit.
        depth: the last layer counted.
        length: the plan length (the last layer).
    """

    states: int
    complete: bool
    depth: int
    length: int


def _within(g: EdgeTable, length: int) -> EdgeTable:
    """The edges of ``g`` a pass over ``length`` steps follows, by depth and source."""
    out = ~g.final[g.src] & (g.depth[g.src] < length)
    src, child, position, step = g.src[out], g.child[out], g.position[out], g.step[out]
    by_depth = g.depth[src]
    if not (np.all(np.diff(by_depth) >= 0) and np.all(np.diff(src) >= 0)):
        order = np.lexsort((position, src, by_depth))
        src, child, position, step = src[order], child[order], position[order], step[order]
    return EdgeTable(g.depth, g.final, src, child, position, step, g.steps)


def _read_graph(plan_set: PlanSet, length: int) -> EdgeTable:
    """The plan graph within ``length`` steps of the root, read once.

    From the plan set's :class:`~grounding.model.plan_protocol.EdgeTable` when it offers one, else
    through the protocol: nodes then get dense ids in breadth-first order (the root
    is 0) and steps are interned (plan graphs share them per operator). Either way,
    edges from final nodes and from depth ``length`` on are left out, and the rest
    are listed by depth, then source node, then place among its successors.
    """
    table: Callable[[], EdgeTable] | None = getattr(plan_set, "edge_table", None)
    if table is not None and plan_set.root == 0:
        return _within(table(), length)
    ids = [plan_set.root]
    dense = {plan_set.root: 0}
    depth = [plan_set.depth(plan_set.root)]
    final = [plan_set.is_final(plan_set.root)]
    src: list[int] = []
    child: list[int] = []
    position: list[int] = []
    step_of: list[int] = []
    steps: list[Step] = []
    step_ids: dict[int, int] = {}  # id(step) -> index
    node = 0
    while node < len(ids):
        if not final[node] and depth[node] < length:
            for pos, (step, nxt) in enumerate(plan_set.successors(ids[node])):
                c = dense.get(nxt)
                if c is None:
                    c = dense[nxt] = len(ids)
                    ids.append(nxt)
                    depth.append(plan_set.depth(nxt))
                    final.append(plan_set.is_final(nxt))
                s = step_ids.get(id(step))
                if s is None:
                    s = step_ids[id(step)] = len(steps)
                    steps.append(step)
                src.append(node)
                child.append(c)
                position.append(pos)
                step_of.append(s)
        node += 1
    return EdgeTable(
        depth=np.array(depth, dtype=np.int64),
        final=np.array(final, dtype=bool),
        src=np.array(src, dtype=np.int64),
        child=np.array(child, dtype=np.int64),
        position=np.array(position, dtype=np.int64),
        step=np.array(step_of, dtype=np.int64),
        steps=steps,
    )


class StateLattice:
    """The plan graph's nodes that can end a plan of ``length`` steps, by depth.

    Each layer keeps only the symbol columns that some state of it can have a
    non-empty group in (for ``sort``: the bins, not the cubes, whose one look is
    followed by their move).

    Args:
        plan_set: the plan graph.
        length: L, the plan length the pass scores.
        accept: optional filter ``(step index, step) -> bool`` on the edges.
    """

    def __init__(
        self,
        plan_set: PlanSet,
        length: int,
        accept: Callable[[int, Step], bool] | None = None,
    ) -> None:
        self.length = length
        self.root = 0
        g = _read_graph(plan_set, length)
        col: dict[str, int] = {}
        used = np.zeros(len(g.steps), dtype=bool)
        used[g.step] = True
        step_item = [
            col.setdefault(s.item, len(col)) if u else 0
            for s, u in zip(g.steps, used.tolist(), strict=True)
        ]
        self.symbols = sorted(col, key=col.__getitem__)
        n_cols = len(col)
        rng = np.random.default_rng(_HASH_SEED)
        self._multipliers = rng.integers(1, 2**63, size=n_cols + 1, dtype=np.uint64) | 1
        # bit masks of columns: int64 while they fit, Python integers past that
        masks: type | np.dtype = np.int64 if n_cols < 63 else object
        item_col = np.array(step_item, dtype=np.int64)
        item_bit = np.array([1 << c for c in step_item], dtype=masks)
        moved_bit = np.array(
            [1 << col[s.object] if s.moves and s.object in col else 0 for s in g.steps],
            dtype=masks,
        )
        # future[n]: the columns of the symbols later steps look at; live: can end a plan
        n_nodes = len(g.depth)
        future = np.zeros(n_nodes, dtype=masks)
        live = g.final & (g.depth == length)
        edge_depth = g.depth[g.src]
        bounds = np.searchsorted(edge_depth, np.arange(length + 1))
        for j in reversed(range(length)):
            sl = slice(bounds[j], bounds[j + 1])
            src, child = g.src[sl], g.child[sl]
            ok = live[child]  # (``accept`` is applied to the edges only, as before)
            if ok.any():
                np.bitwise_or.at(future, src[ok], future[child[ok]] | item_bit[g.step[sl][ok]])
                live[src[ok]] = True
        self.empty = not live[0]
        self.nodes_at = [int(np.count_nonzero(live & (g.depth == j))) for j in range(length + 1)]
        self.num_nodes = sum(self.nodes_at)
        self.layers: list[LayerEdges] = []
        self.max_position = 1
        active = 0  # columns some state of the layer has a non-empty group in
        self.columns: list[np.ndarray] = [np.zeros(0, dtype=np.int64)]
        for j in range(length):
            sl = slice(bounds[j], bounds[j + 1])
            ok = live[g.child[sl]]
            if accept is not None:
                ok &= np.array([accept(j, g.steps[s]) for s in g.step[sl].tolist()], dtype=bool)
            src, child = g.src[sl][ok], g.child[sl][ok]
            step, position = g.step[sl][ok], g.position[sl][ok]
            nodes = np.flatnonzero(live & (g.depth == j))
            count = np.bincount(np.searchsorted(nodes, src), minlength=len(nodes))
            keep_mask = future[child] & ~moved_bit[step]
            looked = int(np.bitwise_or.reduce(item_bit[step] & keep_mask)) if len(step) else 0
            kept = int(np.bitwise_or.reduce(keep_mask)) if len(step) else 0
            if len(position):
                self.max_position = max(self.max_position, int(position.max()) + 1)
            before = self.columns[-1]
            active = (active | looked) & kept
            after = np.array([c for c in range(n_cols) if active >> c & 1], dtype=np.int64)
            self.columns.append(after)
            where_before = np.full(n_cols, len(before), dtype=np.int64)  # absent: a 0 column
            where_before[before] = np.arange(len(before))
            where_after = np.full(n_cols, -1, dtype=np.int64)
            where_after[after] = np.arange(len(after))
            item = item_col[step]
            shifts = after if masks is np.int64 else after.astype(object)
            keep = ((keep_mask[:, None] >> shifts[None, :]) & 1).astype(bool)
            keep = keep.reshape(len(child), len(after))
            item_after = where_after[item]
            stored = item_after >= 0
            stored[stored] = keep[np.flatnonzero(stored), item_after[stored]]
            self.layers.append(
                LayerEdges(
                    nodes=nodes,
                    start=np.cumsum(count) - count,
                    count=count,
                    child=child,
                    item=item,
                    item_before=where_before[item],
                    item_after=np.where(stored, item_after, -1),
                    gather=where_before[after],
                    keep=keep,
                    position=position,
                    steps=[g.steps[s] for s in step.tolist()],
                )
            )
        self._exact: list[Transition] | None = None
        self._exact_sizes: list[int] = []

    def start(self) -> States:
        """The root's one state (no looks yet)."""
        return States(np.zeros(1, dtype=np.int64), np.zeros((1, 0), dtype=np.int32))

    def expand(
        self,
        j: int,
        states: States,
        groups: list[tuple[int, ...]],
        wanted: dict[int, tuple[int, ...]] | None = None,
    ) -> tuple[Transition, States]:
        """Apply every edge of layer ``j`` to every state of it.

        Args:
            j: the depth of ``states``.
            states: the layer's states, grouped by node.
            groups: group id -> step indices; new groups are appended.
            wanted: keep only pairs whose new group is the prefix (steps up to ``j``)
                of ``wanted[j]``, the group of step ``j`` in a given plan.

        Returns:
            The pairs and the next layer's states (grouped by node).
        """
        edges = self.layers[j]
        n_cols = max(len(self.symbols), 1)
        local = np.searchsorted(edges.nodes, states.node)
        per_state = edges.count[local]
        n_pairs = int(per_state.sum())
        src = np.repeat(np.arange(len(states), dtype=np.int64), per_state)
        first = np.cumsum(per_state) - per_state
        edge = np.repeat(edges.start[local] - first, per_state) + np.arange(n_pairs)
        # rows with one more column of zeros, for symbols without a group yet
        rows = np.concatenate([states.rows, np.zeros((len(states), 1), dtype=np.int32)], axis=1)
        before = rows[src, edges.item_before[edge]].astype(np.int64)
        key = before * n_cols + edges.item[edge]
        n_keys = len(groups) * n_cols
        if n_keys <= 4 * n_pairs + (1 << 20):  # a dense table: no sort
            seen = np.zeros(n_keys, dtype=bool)
            seen[key] = True
            codes = np.flatnonzero(seen)
            dense = np.empty(n_keys, dtype=np.int64)
            dense[codes] = np.arange(len(codes))
            code_of = dense[key]
        else:
            codes, code_of = np.unique(key, return_inverse=True)
            code_of = code_of.reshape(-1)
        new_gid = np.zeros(len(codes), dtype=np.int32)
        valid = np.ones(len(codes), dtype=bool)
        looks: list[Look] = []
        target = None if wanted is None else tuple(x for x in wanted[j] if x <= j)
        for u, code in enumerate(codes.tolist()):
            old, column = divmod(code, n_cols)
            group = (*groups[old], j)
            if target is not None and group != target:
                valid[u] = False
                continue
            new_gid[u] = len(groups)
            groups.append(group)
            looks.append((self.symbols[column], groups[old], group))
        look_of_code = np.cumsum(valid) - 1
        if not valid.all():
            ok = valid[code_of]
            src, edge, code_of = src[ok], edge[ok], code_of[ok]
            n_pairs = len(src)
        new_rows = rows[:, edges.gather][src]
        where = edges.item_after[edge]
        stored = np.flatnonzero(where >= 0)
        new_rows[stored, where[stored]] = new_gid[code_of[stored]]
        new_rows *= edges.keep[edge]
        child, nodes, kept = _merge(edges.child[edge], new_rows, self._multipliers)
        transition = Transition(  # int32: the exact pass keeps these for every layer
            src=src.astype(np.int32),
            edge=edge.astype(np.int32),
            child=child.astype(np.int32),
            look=look_of_code[code_of].astype(np.int32),
            looks=looks,
            num_children=len(nodes),
        )
        return transition, States(nodes, kept)

    def count_states(self, limit: int) -> StateCount:
        """Count the merged states an exact pass visits, stopping once past ``limit``.

        The transitions counted are kept, so an exact pass run after a complete count
        does not redo them (:meth:`exact_transitions`).
        """
        if self.empty:
            return StateCount(0, True, 0, self.length)
        if self._exact is not None:  # counted already (perhaps with another limit)
            running = np.cumsum(self._exact_sizes)
            if running[-1] <= limit:
                return StateCount(int(running[-1]), True, self.length, self.length)
            depth = int(np.argmax(running > limit))
            return StateCount(int(running[depth]), False, depth, self.length)
        groups: list[tuple[int, ...]] = [()]
        states = self.start()
        total = len(states)
        transitions: list[Transition] = []
        sizes = [len(states)]
        for j in range(self.length):
            transition, states = self.expand(j, states, groups)
            transitions.append(transition)
            total += len(states)
            sizes.append(len(states))
            if total > limit:
                logger.debug("over %d merged states at depth %d of %d", limit, j + 1, self.length)
                return StateCount(total, False, j + 1, self.length)
        self._exact, self._exact_sizes = transitions, sizes
        return StateCount(total, True, self.length, self.length)

    def class_transitions(self, wanted: dict[int, tuple[int, ...]]) -> list[Transition] | None:
        """The exact transitions restricted to plans that group steps as ``wanted`` says.

        The same states and pairs :meth:`expand` makes with ``wanted``, taken from a
        complete :meth:`count_states` instead of expanding again (``None`` before one).

        Args:
            wanted: for each step ``j``, the steps of its group in a given plan.
        """
        if self._exact is None:
            return None
        out = []
        alive = np.ones(1, dtype=bool)
        for j, tr in enumerate(self._exact):
            target = tuple(x for x in wanted[j] if x <= j)
            fits = np.array([after == target for _, _, after in tr.looks], dtype=bool)
            ok = np.flatnonzero(fits[tr.look] & alive[tr.src]) if len(fits) else np.zeros(0, int)
            src_index = np.cumsum(alive) - 1
            alive = np.zeros(tr.num_children, dtype=bool)
            alive[tr.child[ok]] = True
            child_index = np.cumsum(alive) - 1
            used = np.flatnonzero(fits)
            look_index = np.cumsum(fits) - 1
            out.append(
                Transition(
                    src=src_index[tr.src[ok]].astype(np.int32),
                    edge=tr.edge[ok],
                    child=child_index[tr.child[ok]].astype(np.int32),
                    look=look_index[tr.look[ok]].astype(np.int32),
                    looks=[tr.looks[u] for u in used.tolist()],
                    num_children=int(alive.sum()),
                )
            )
        return out

    def exact_transitions(self) -> tuple[list[Transition], list[int]] | None:
        """The transitions of a complete :meth:`count_states`, and the layer sizes."""
        if self._exact is None:
            return None
        return self._exact, self._exact_sizes


def _merge(
    child_node: np.ndarray, rows: np.ndarray, multipliers: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Merge equal (node, signature) pairs.

    Args:
        child_node: shape ``(P,)``.
        rows: shape ``(P, A)``.
        multipliers: shape ``(A + 1,)`` or longer: odd ``uint64`` hash multipliers.

    Returns:
        For each pair its merged state, the states' nodes (ascending, so states are
        grouped by node) and their rows.
    """
    if len(child_node) == 0:
        return child_node.copy(), child_node.copy(), rows.copy()
    n_cols = rows.shape[1]
    h = child_node.astype(np.uint64) * multipliers[0]
    if n_cols:
        h += (rows.astype(np.uint64) * multipliers[1 : n_cols + 1]).sum(axis=1, dtype=np.uint64)
    _, inverse = np.unique(h, return_inverse=True)  # (no return_index: a faster sort)
    inverse = inverse.reshape(-1)
    first = np.empty(int(inverse.max()) + 1, dtype=np.int64)
    first[inverse[::-1]] = np.arange(len(inverse) - 1, -1, -1)  # each one's first pair
    rep = first[inverse]
    if not (
        np.array_equal(child_node[rep], child_node) and np.array_equal(rows[rep], rows)
    ):  # a hash collision: merge on the full rows instead
        logger.debug("signature hash collision: merging on full rows")
        stacked = np.concatenate([child_node[:, None], rows.astype(np.int64)], axis=1)
        _, first, inverse = np.unique(stacked, axis=0, return_index=True, return_inverse=True)
        inverse = inverse.reshape(-1)
    nodes = child_node[first]
    low = int(nodes.min())
    if int(nodes.max()) - low < 1 << 16:  # a depth's nodes are near each other: radix sort
        order = np.argsort((nodes - low).astype(np.uint16), kind="stable")
    else:
        order = np.argsort(nodes, kind="stable")
    rank = np.empty(len(order), dtype=np.int64)
    rank[order] = np.arange(len(order))
    return rank[inverse], nodes[order], rows[first[order]]


#: The lattices :func:`lattice_of` made last: (plan set, weakly; length; lattice).
_RECENT: list[tuple[weakref.ref[PlanSet], int, StateLattice]] = []

#: How many lattices :func:`lattice_of` keeps (each holds its exact pass's arrays: a
#: few MB for ``sort-9``, at most some tens of MB near the state bound).
RECENT_LATTICES = 2


def lattice_of(plan_set: PlanSet, length: int) -> StateLattice:
    """The lattice of ``plan_set`` for ``length``-step plans, kept for the next demo.

    The lattice depends on the plan graph only, so grounding several demonstrations
    of one task (``glide evaluate``, fused demos) lays it out and counts it once. The
    last :data:`RECENT_LATTICES` are kept, by plan-set identity (held weakly: a plan
    set that is dropped is not kept alive).
    """
    for ref, n, lattice in _RECENT:
        if n == length and ref() is plan_set:
            return lattice
    lattice = StateLattice(plan_set, length)
    try:
        ref = weakref.ref(plan_set)
    except TypeError:  # a plan set without weak references: not kept
        return lattice
    _RECENT.insert(0, (ref, length, lattice))
    del _RECENT[RECENT_LATTICES:]
    return lattice


def forget_lattices() -> None:
    """Drop the lattices :func:`lattice_of` keeps (benchmarks time cold passes with it)."""
    _RECENT.clear()
