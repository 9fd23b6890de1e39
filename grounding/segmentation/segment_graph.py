"""Forward-backward over a graph of segments, in memory that does not grow with the graph.

A segmentation model as a graph (:mod:`grounding.segmentation.glances`: items, transitions and the
glances inside them) runs, per node, a cumulative log-sum-exp over the T fixations.
Keeping every node's forward rows for the Viterbi back-tracking and the backward
pass costs ``nodes x rows x T`` floats: 65 nodes x 6 rows x 8 bytes is 1.5 GB for
tower-5 at T = 500,000. Here the forward pass keeps only the rows of nodes whose
successors are still to come, plus, at a few cut points, the end rows of the nodes an
edge crosses the cut from (checkpoints: about ``sqrt(nodes)`` cuts, one row each).
The back-tracking and the backward pass then recompute one block of nodes at a time
from its checkpoint, with the same operations in the same order, so every value,
the MAP path and the posterior are the same as when every row is kept (a test
compares the two). The cost is one more Viterbi pass (max-accumulates, cheap beside
the log-sum-exp passes) for the MAP path, and two more forward-sum passes when the
posterior is asked for.

Three recursions run one after the other, each holding only its own live rows: the
forward sums (the evidence), the same with the prior-only scores (the number of
admissible segmentations, with their prior weights: the normaliser of the uniform
prior), and the Viterbi maxima. Rows are reused from a pool: a fresh array per node
costs page faults that cost more than the arithmetic on long recordings.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from grounding.segmentation.log_cumsum import log_cumsum_exp

_NEG = -np.inf

#: Entering factors up to ``exp(this)`` keep the linear count rows finite.
_MAX_LOG_FACTOR = 30.0

#: A row-wise combination of two arrays into ``out`` (``np.logaddexp``, ``np.maximum``).
Combine = Callable[..., np.ndarray]


@dataclass(frozen=True, eq=False)
class GraphNode:
    """One segment of a segmentation graph, with its scores over T fixations.

    A node spanning fixations ``[a, b]`` scores ``f[b] - g[a]`` inside and
    ``enters[a - 1]`` for the pair that enters it at ``a > 0``.

    Attributes:
        preds: nodes it may follow (earlier in the list).
        initial: may start at the first fixation.
        final: may end at the last fixation.
        g: shape ``(T,)``.
        f: shape ``(T,)``.
        enters: shape ``(T - 1,)``, the prior factor of entering included.
        count_g: the prior-only part of ``g`` (``None``: zero), for counting.
        count_f: the prior-only part of ``f`` (``None``: zero).
        count_enters: the prior-only part of ``enters``: shape ``(T - 1,)`` or a
            number.
        latest: shape ``(T,)``, int: the latest admissible start of the node when
            it ends at ``b`` (-1: none); ``None``: any start up to ``b``.
        earliest: shape ``(T,)``, int: the earliest admissible end when it starts
            at ``a`` (``>= T``: none); ``None``: any end from ``a``.
        start_ok: shape ``(T,)``, bool: admissible starts (``None``: all).
    """

    preds: tuple[int, ...]
    initial: bool
    final: bool
    g: np.ndarray
    f: np.ndarray
    enters: np.ndarray
    count_g: np.ndarray | None = None
    count_f: np.ndarray | None = None
    count_enters: np.ndarray | float = 0.0
    latest: np.ndarray | None = None
    earliest: np.ndarray | None = None
    start_ok: np.ndarray | None = None


class _Pool:
    """Rows of T floats, reused."""

    def __init__(self, t_len: int) -> None:
        self.t_len = t_len
        self._free: list[np.ndarray] = []

    def get(self) -> np.ndarray:
        return self._free.pop() if self._free else np.empty(self.t_len)

    def put(self, *rows: np.ndarray | None) -> None:
        """Return rows (or views of their prefixes) to the pool."""
        self._free.extend(r if r.base is None else r.base for r in rows if r is not None)

    def clear(self) -> None:
        self._free.clear()


def _cuts(nodes: Sequence[GraphNode], block: int) -> list[int]:
    """Start indices of the blocks: each cut is crossed by edges from one node at most."""
    n = len(nodes)
    earliest_pred = [min(node.preds, default=i) for i, node in enumerate(nodes)]
    starts = [0]
    m = block
    while m < n:
        # nodes before m that a node at or after m follows
        crossing = {p for q in range(m, n) if earliest_pred[q] < m for p in nodes[q].preds if p < m}
        if len(crossing) <= 1:
            starts.append(m)
            m += block
        else:
            m += 1
    return starts


def _crossing(nodes: Sequence[GraphNode], lo: int, hi: int) -> set[int]:
    """Nodes before ``lo`` that a node in ``[lo, hi)`` follows."""
    return {p for q in range(lo, hi) for p in nodes[q].preds if p < lo}


class GraphPass:
    """The forward pass over a segment graph: evidence, prior count, MAP path, posterior.

    Attributes:
        log_z: log of the sum over all paths of their scores.
        log_count: log of the prior-weighted number of admissible paths.
        path: the MAP path as ``(node, start, end)`` triples in time order (inclusive
            fixation indices).
    """

    def __init__(self, nodes: Sequence[GraphNode], block: int | None = None) -> None:
        """Run the forward pass and the Viterbi back-tracking.

        Args:
            nodes: the graph, in topological order (preds before a node).
            block: nodes per recomputed block (default ``ceil(sqrt(len(nodes)))``;
                ``len(nodes)``: one block, every row kept while back-tracking).
        """
        self.nodes = list(nodes)
        n = len(self.nodes)
        self.t_len = self.nodes[0].g.shape[0]
        self._pool = _Pool(self.t_len)
        self._take: dict[int, np.ndarray] = {}
        self._factors: dict[int, tuple[float, np.ndarray | float]] = {}
        self._succs: list[list[int]] = [[] for _ in range(n)]
        for i, node in enumerate(self.nodes):
            for p in node.preds:
                self._succs[p].append(i)
        self._starts = _cuts(self.nodes, block or max(1, math.isqrt(n - 1) + 1))
        self._bounds = [*self._starts, n]
        self._pinned: set[int] = set()
        for b in range(len(self._starts)):
            self._pinned |= _crossing(self.nodes, self._bounds[b], self._bounds[b + 1])
        # checkpoints: the end rows of the nodes edges cross a cut from (max: for the
        # back-tracking; sum: made by the posterior's own forward pass)
        self._pinned_sum: dict[int, np.ndarray] = {}
        self._pinned_max: dict[int, np.ndarray] = {}
        final_sum = self._forward("sum")
        final_count = self._forward("count")
        final_max = self._forward("max", self._pinned_max)
        self._finals = list(final_sum)
        self.log_z = float(np.logaddexp.reduce([final_sum[i] for i in self._finals]))
        self.log_count = float(np.logaddexp.reduce([final_count[i] for i in self._finals]))
        self.path: list[tuple[int, int, int]] = []
        if np.isfinite(self.log_z):
            self.path = self._backtrack(max(self._finals, key=lambda i: float(final_max[i])))
        self._pool.clear()
        self._factors.clear()

    def _forward(self, kind: str, pinned: dict[int, np.ndarray] | None = None) -> dict[int, float]:
        """One recursion over the graph (``"sum"``, ``"count"``, ``"max"``).

        Keeps a node's end row while a successor is still to come, and in ``pinned``
        the rows of the checkpoint nodes. Returns the final nodes' last values.
        """
        finals: dict[int, float] = {}
        live: dict[int, np.ndarray] = {}
        waiting = [len(s) for s in self._succs]
        combine: Combine = np.maximum if kind == "max" else np.logaddexp
        linear = kind == "count" and self._count_is_linear()
        scales: dict[int, float] = {}
        for i, node in enumerate(self.nodes):
            preds = [live[p] for p in node.preds]
            if linear:
                start, end, scales[i] = self._count_row_linear(
                    node, preds, [scales[p] for p in node.preds]
                )
            elif kind == "count":
                start, end = self._count_row(node, preds)
            else:
                start, end = self._row(node, preds, node.enters, combine, True)
            self._pool.put(start)
            if node.final:
                if linear:
                    last = float(end[-1])
                    finals[i] = math.log(last) + scales[i] if last > 0 else _NEG
                else:
                    finals[i] = end[-1]
            for p in node.preds:
                waiting[p] -= 1
                if waiting[p] == 0:
                    self._release(p, live.pop(p), pinned)
            live[i] = end
            if pinned is not None and i in self._pinned:
                pinned[i] = end
            if waiting[i] == 0:
                self._release(i, live.pop(i), pinned)
        for i in list(live):
            self._release(i, live.pop(i), pinned)
        return finals

    def _release(self, i: int, row: np.ndarray, pinned: dict[int, np.ndarray] | None) -> None:
        if pinned is None or i not in pinned:
            self._pool.put(row)

    def _indices(self, values: np.ndarray, latest: bool, length: int) -> np.ndarray:
        """Indices below ``length`` where ``values`` is negative or false, cached.

        Negative for ``latest``, false for ``start_ok``. They are few (ends with no
        admissible start, starts in the first seconds).
        """
        key = id(values)
        if key not in self._take:
            self._take[key] = np.flatnonzero(values < 0 if latest else ~values)
        found = self._take[key]
        if length < self.t_len:
            return found[: int(np.searchsorted(found, length))]
        return found

    def _start_row(
        self,
        node: GraphNode,
        pred_ends: Sequence[np.ndarray],
        enters: np.ndarray | float,
        combine: Combine,
        g: np.ndarray | None,
        length: int,
    ) -> np.ndarray:
        """The start row of ``node`` over the first ``length`` fixations (from the pool).

        ``start[a]``: the best (max) or total (sum) score of the paths up to the node
        starting at ``a``, minus ``g[a]``. Each value depends only on the pred rows at
        ``a - 1``, so a prefix is the full row's prefix, bit for bit.
        """
        m = length
        start = self._pool.get()[:m]
        start[0] = 0.0 if node.initial else _NEG
        if pred_ends:
            e = enters[: m - 1] if isinstance(enters, np.ndarray) else enters
            rows = [row[: m - 1] for row in pred_ends]
            if len(rows) == 1:
                np.add(rows[0], e, out=start[1:])
            elif combine is np.maximum:
                # the best pred, then its entering score: max(a + e, b + e) is
                # max(a, b) + e to the bit (rounding keeps order)
                np.fmax(rows[0], rows[1], out=start[1:])
                for row in rows[2:]:
                    np.fmax(start[1:], row, out=start[1:])
                start[1:] += e
            else:
                self._log_sum_rows(rows, start[1:])
                start[1:] += e
        else:
            start[1:] = _NEG
        if node.start_ok is not None:
            start[self._indices(node.start_ok, False, m)] = _NEG
        if g is not None:
            start -= g[:m]
        return start

    def _log_sum_rows(self, rows: Sequence[np.ndarray], out: np.ndarray) -> None:
        """``out = log(sum(exp(rows)))`` elementwise, by the largest row's value.

        Vectorised ``exp`` and ``log`` (numpy's ``logaddexp`` runs a scalar ``exp`` and
        ``log1p`` per element and pair): about half the time for three rows.
        """
        top = self._pool.get()[: out.shape[0]]
        np.fmax(rows[0], rows[1], out=top)
        for row in rows[2:]:
            np.fmax(top, row, out=top)
        top[top == _NEG] = 0.0  # all -inf: the sum is 0, its log -inf
        term = self._pool.get()[: out.shape[0]]
        np.subtract(rows[0], top, out=out)
        np.exp(out, out=out)
        for row in rows[1:]:
            np.subtract(row, top, out=term)
            np.exp(term, out=term)
            out += term
        with np.errstate(divide="ignore"):
            np.log(out, out=out)
        out += top
        self._pool.put(top, term)

    def _row(
        self,
        node: GraphNode,
        pred_ends: Sequence[np.ndarray],
        enters: np.ndarray | float,
        combine: Combine,
        with_scores: bool,
        g: np.ndarray | None = None,
        f: np.ndarray | None = None,
        length: int | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """One recursion's start and end rows of ``node`` (new rows from the pool).

        ``start[a]``: see :meth:`_start_row`; ``end[b]``: the best or total score of
        the paths up to the node ending at ``b``. With ``length``, the rows' first
        ``length`` values only (the recursion is causal: they equal the full rows').
        """
        if with_scores:
            g, f = node.g, node.f
        m = self.t_len if length is None else length
        start = self._start_row(node, pred_ends, enters, combine, g, m)
        acc = self._pool.get()[:m]
        if combine is np.maximum:
            np.fmax.accumulate(start, out=acc)  # as maximum (no NaN here), faster
        else:
            log_cumsum_exp(start, acc)
        if node.latest is not None:
            end = self._pool.get()[:m]
            np.take(acc, node.latest[:m], out=end, mode="clip")  # -1 -> 0: masked next
            end[self._indices(node.latest, True, m)] = _NEG
            self._pool.put(acc)
        else:
            end = acc
        if f is not None:
            end += f[:m]
        return start, end

    def _count_row(
        self, node: GraphNode, pred_ends: Sequence[np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray]:
        return self._row(
            node, pred_ends, node.count_enters, np.logaddexp, False, node.count_g, node.count_f
        )

    def _count_is_linear(self) -> bool:
        """Whether the count runs on scaled linear rows (no prior inside any node)."""
        return all(
            n.count_g is None
            and n.count_f is None
            and float(np.max(n.count_enters, initial=_NEG)) <= _MAX_LOG_FACTOR
            for n in self.nodes
        )

    def _entering_factor(
        self, count_enters: np.ndarray | float
    ) -> tuple[float, np.ndarray | float]:
        """``count_enters`` as ``offset + log(factor)``, cached.

        A constant has factor 1; else the largest value is the offset and
        ``factor = exp(count_enters - offset)``.
        """
        if not isinstance(count_enters, np.ndarray):
            return float(count_enters), 1.0
        key = id(count_enters)
        if key not in self._factors:
            values = count_enters
            top = float(values.max(initial=_NEG))
            if values.size == 0 or bool((values == values[0]).all()):
                self._factors[key] = (top, 1.0)
            else:
                self._factors[key] = (top, np.exp(values - top))
        return self._factors[key]

    def _count_row_linear(
        self, node: GraphNode, pred_ends: Sequence[np.ndarray], pred_scales: Sequence[float]
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """The prior count's start and end rows as linear values times ``exp(scale)``.

        The count has no likelihood, so its rows are smooth and grow slowly with the
        end (polynomially in T): a plain cumulative sum of rows scaled to their last
        value replaces the log-domain accumulate. Values far below a row's last one
        (``1e-308`` of it) are dropped; their paths weigh nothing beside the others.
        Returns ``(start, end, scale)``: ``end * exp(scale)`` is the count.
        """
        offset, factor = self._entering_factor(node.count_enters)
        parts = [s + offset for s in pred_scales if s > _NEG]
        if node.initial:
            parts.append(0.0)
        base = max(parts, default=0.0)
        start = self._pool.get()
        start[0] = math.exp(-base) if node.initial else 0.0
        if pred_ends and parts:
            first = True
            cand = None
            for row, s in zip(pred_ends, pred_scales, strict=True):
                if s == _NEG:
                    continue
                coef = math.exp(s + offset - base)
                if first:
                    np.multiply(row[:-1], coef, out=start[1:])
                    first = False
                else:
                    if cand is None:
                        cand = self._pool.get()
                    np.multiply(row[:-1], coef, out=cand[:-1])
                    start[1:] += cand[:-1]
            self._pool.put(cand)
            if first:
                start[1:] = 0.0
            elif isinstance(factor, np.ndarray):
                start[1:] *= factor
        else:
            start[1:] = 0.0
        if node.start_ok is not None:
            start[self._indices(node.start_ok, False, self.t_len)] = 0.0
        acc = self._pool.get()
        np.cumsum(start, out=acc)
        if node.latest is not None:
            end = self._pool.get()
            np.take(acc, node.latest, out=end, mode="clip")
            end[self._indices(node.latest, True, self.t_len)] = 0.0
            self._pool.put(acc)
        else:
            end = acc
        last = float(end[-1])  # the largest: the rows do not decrease
        if last > 0.0:
            end *= 1.0 / last
            return start, end, base + math.log(last)
        return start, end, _NEG

    def _block_of(self, i: int) -> int:
        b = 0
        while self._bounds[b + 1] <= i:
            b += 1
        return b

    def _recompute(
        self, b: int, combine: Combine
    ) -> tuple[dict[int, np.ndarray], dict[int, np.ndarray]]:
        """Start and end rows of the nodes of block ``b``, of the max or sum recursion."""
        pinned = self._pinned_max if combine is np.maximum else self._pinned_sum
        starts: dict[int, np.ndarray] = {}
        ends: dict[int, np.ndarray] = {}
        for i in range(self._bounds[b], self._bounds[b + 1]):
            node = self.nodes[i]
            preds = [ends[p] if p in ends else pinned[p] for p in node.preds]
            starts[i], ends[i] = self._row(node, preds, node.enters, combine, True)
        return starts, ends

    def _recompute_max_ends(self, b: int, length: int) -> dict[int, np.ndarray]:
        """The Viterbi end rows of the nodes of block ``b``, first ``length`` values.

        The back-tracking needs no later ones.
        """
        ends: dict[int, np.ndarray] = {}
        for i in range(self._bounds[b], self._bounds[b + 1]):
            preds = [ends[p] if p in ends else self._pinned_max[p] for p in self.nodes[i].preds]
            start, ends[i] = self._row(
                self.nodes[i], preds, self.nodes[i].enters, np.maximum, True, length=length
            )
            self._pool.put(start)
        return ends

    def _free_block(self, rows: tuple[dict[int, np.ndarray], dict[int, np.ndarray]]) -> None:
        for part in rows:
            self._pool.put(*part.values())

    def _backtrack(self, node_i: int) -> list[tuple[int, int, int]]:
        """The MAP path ending in ``node_i`` at the last fixation, as the chain's.

        One block at a time from its checkpoint, its end rows only and only up to
        where the path is; the start row of each node on the path is made again from
        its preds' end rows (the same operations: the same values).
        """
        end = self.t_len - 1
        path: list[tuple[int, int, int]] = []
        b = self._block_of(node_i)
        ends = self._recompute_max_ends(b, end + 1)
        while True:
            node = self.nodes[node_i]
            limit = int(node.latest[end]) if node.latest is not None else end
            vend = {p: ends[p] if p in ends else self._pinned_max[p] for p in node.preds}
            window = self._start_row(
                node, [vend[p] for p in node.preds], node.enters, np.maximum, node.g, limit + 1
            )
            # the latest maximum among the admissible starts
            start = int(np.flatnonzero(window == window.max())[-1])
            self._pool.put(window)
            path.append((node_i, start, end))
            if start == 0:  # an initial node at the first fixation
                break
            entering = float(node.enters[start - 1])
            node_i = max(node.preds, key=lambda p: float(vend[p][start - 1] + entering))
            end = start - 1
            if node_i < self._bounds[b]:
                self._pool.put(*ends.values())
                b = self._block_of(node_i)
                ends = self._recompute_max_ends(b, end + 1)
        self._pool.put(*ends.values())
        path.reverse()
        return path

    def posterior(
        self, start_segment: Sequence[int], counts_end: Sequence[bool], num_segments: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """The boundary posterior by the backward pass (recomputing the forward rows).

        Args:
            start_segment: per node, the segment ``k`` whose start its start is, or
                -1 (a node inside a segment).
            counts_end: per node, whether its end is the end of the last segment.
            num_segments: K.

        Returns:
            ``(start_prob, end_prob)`` of shapes ``(K, T)`` and ``(T,)``: ``P(segment
            k starts at a)`` and ``P(the last segment ends at b)``.
        """
        t_len, log_z = self.t_len, self.log_z
        start_prob = np.zeros((num_segments, t_len))
        end_prob = np.zeros(t_len)
        bwd: dict[int, np.ndarray] = {}
        if not self._pinned_sum:
            self._forward("sum", self._pinned_sum)
        for b in range(len(self._starts) - 1, -1, -1):
            starts, ends = self._recompute(b, np.logaddexp)
            for i in range(self._bounds[b + 1] - 1, self._bounds[b] - 1, -1):
                node = self.nodes[i]
                after = np.full(t_len, _NEG)  # everything after node i when it ends at b
                if node.final:
                    after[-1] = 0.0
                for q in self._succs[i]:
                    nq = self.nodes[q]
                    after[:-1] = np.logaddexp(after[:-1], nq.enters - nq.g[1:] + bwd[q][1:])
                h = (node.f + after)[::-1]
                acc = np.logaddexp.accumulate(h)[::-1]  # over ends b >= a
                if node.earliest is not None:
                    ok = node.earliest < t_len
                    acc = np.where(ok, acc[np.where(ok, node.earliest, 0)], _NEG)
                bwd[i] = acc
                if counts_end[i]:
                    end_prob += np.exp(ends[i] + after - log_z)
                k = start_segment[i]
                if k >= 0:
                    start_prob[k] += np.exp(starts[i] + acc - log_z)
                for q in self._succs[i]:  # q's backward row is used by its preds only
                    if min(self.nodes[q].preds) == i:
                        del bwd[q]
            self._free_block((starts, ends))
        self._pool.clear()
        return start_prob, end_prob
