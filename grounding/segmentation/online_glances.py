"""The segment graph with glances, filtered forward one fixation at a time.

The offline pass (:mod:`grounding.segmentation.glances` on
:mod:`grounding.segmentation.segment_graph`) runs each node's recursion over the whole
recording: a start row (the best or total score of the paths entering the node at
``a``), its running maximum or log-sum-exp, and an end row. Every value at fixation
``a`` depends only on values at ``a - 1`` and before, so the same recursions run one
fixation at a time over all nodes at once: each sample costs ``O(nodes)`` (a few
dozen numpy operations on rows of the graph's width), whatever the recording's
length. The Viterbi maxima are the offline ones to the bit (the same additions and
maxima in the same order); each node keeps, per fixation, the latest start of its
best path (what the offline back-tracking finds by scanning its start row), so the
MAP path is traced back in one step per segment, at the end (:meth:`map_path`, the
offline answer) or at any time from the node the best open path is in
(:meth:`open_path`). The forward sums and the prior count of the segmentations are
summed in another order than offline (a pairwise log-sum-exp per sample instead of
blocks along each row): equal to a few units in the last place.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.special import gammaln

from grounding.errors import InfeasibleSegmentation
from grounding.segmentation.glances import _graph, _Node

_NEG = -np.inf


#: Fixations per block of the kept rows (rows are kept in blocks: no copies as they grow).
_BLOCK = 1024

#: Node kinds, as indices into the per-sample base scores.
_ITEM, _TRANS, _GLANCE = 0, 1, 2


class _Rows:
    """Per-fixation rows of ``width`` values, appended one at a time, kept in blocks."""

    def __init__(self, width: int, dtype: type | np.dtype) -> None:
        self.width = width
        self.dtype = dtype
        self.blocks: list[np.ndarray] = []
        self.n = 0

    def append(self, row: np.ndarray) -> None:
        b, i = divmod(self.n, _BLOCK)
        if b == len(self.blocks):
            self.blocks.append(np.empty((_BLOCK, self.width), dtype=self.dtype))
        self.blocks[b][i] = row
        self.n += 1

    def __getitem__(self, a: int) -> np.ndarray:
        b, i = divmod(a, _BLOCK)
        return self.blocks[b][i]


class _Ints:
    """A growing list of ints in blocks (the latest admissible start of each fixation)."""

    def __init__(self) -> None:
        self.rows = _Rows(1, np.int64)

    def append(self, v: int) -> None:
        self.rows.append(np.array([v]))

    def __getitem__(self, a: int) -> int:
        return int(self.rows[a][0])


class OnlineGlanceGraph:
    """Forward filter over the segment graph of ``num_steps`` steps with glances.

    The arguments are those of :func:`~grounding.segmentation.glances.segment_with_glances`
    (without lagged pairs or rising stages). Feed one fixation at a time with
    :meth:`push`: its pair scores with the fixation before (``None`` for the first),
    its time and its per-fixation bonuses.

    Args:
        num_steps: L.
        free_ends: look-arounds before the first and after the last item.
        min_item_s: an item's shortest look (s).
        min_head_s: with free ends, the first item starts at least this late after
            ``t0_s`` (s).
        t0_s: when the recording started (s).
        max_glances: most glances in one transition.
        glance_prob: prior factor of each glance.
        glance_mean_s: mean glance duration (s).
        glance_min_s: shortest glance (s).
        glance_prob_before: prior factor of a glance by the step it precedes (L values).
    """

    def __init__(
        self,
        num_steps: int,
        free_ends: bool,
        min_item_s: float,
        min_head_s: float,
        t0_s: float,
        max_glances: int,
        glance_prob: float,
        glance_mean_s: float,
        glance_min_s: float = 0.0,
        glance_prob_before: Sequence[float] | None = None,
    ) -> None:
        if min_head_s > 0 and not free_ends:
            raise ValueError("min_head_s needs free_ends")
        self.num_steps = num_steps
        self.num_segments = 2 * num_steps - 1
        self.nodes: list[_Node] = _graph(num_steps, free_ends, max_glances, 0)
        nodes = self.nodes
        n = len(nodes)
        self.width = n
        self.glance_mean_s = glance_mean_s
        self.min_head_s = min_head_s
        self.min_item_s = min_item_s
        self.t0_s = t0_s
        log_glance = math.log(glance_prob)
        before = (
            [math.log(q) for q in glance_prob_before]
            if glance_prob_before is not None
            else [log_glance] * num_steps
        )
        kinds = {"item": _ITEM, "trans": _TRANS, "glance": _GLANCE}
        self.kind = np.array([kinds[v.kind] for v in nodes], dtype=np.int64)
        # bonus column: the item's step among L item bonuses, L for the transition bonus
        self.bonus_col = np.array(
            [v.bonus if v.kind == "item" else num_steps for v in nodes], dtype=np.int64
        )
        self.prior_enters = np.array(
            [
                (before[v.before] if v.before >= 0 else log_glance) if v.kind == "glance" else 0.0
                for v in nodes
            ]
        )
        width = max((len(v.preds) for v in nodes), default=1) or 1
        self.preds = np.full((n, width), n, dtype=np.int64)  # n: a -inf sentinel
        for i, v in enumerate(nodes):
            self.preds[i, : len(v.preds)] = v.preds
        # each node's place in the chain: 0 the look-around before the first item (with
        # free ends), then the 2L - 1 segments, then the look-around after the last
        first = 1 if free_ends else 0
        self.position = np.array(
            [
                0 if v.segment == -1 else first + self.num_segments if v.segment == -2
                else first + v.segment
                for v in nodes
            ],
            dtype=np.float64,
        )  # fmt: skip
        self.places = first + self.num_segments + (1 if free_ends else 0)
        self.initial = np.array([v.initial for v in nodes])
        self.final = np.array([v.final for v in nodes])
        self.head = np.array(
            [v.kind == "item" and v.segment == 0 and min_head_s > 0 for v in nodes]
        )
        # shortest durations: 0 (none) or one of a few values, each with its latest start
        shortest = [
            min_item_s if v.kind == "item" else glance_min_s if v.kind == "glance" else 0.0
            for v in nodes
        ]
        self.durations = sorted(set(shortest) - {0.0})
        self.duration_of = np.array(
            [self.durations.index(s) if s > 0 else -1 for s in shortest], dtype=np.int64
        )
        self.constrained = [
            np.flatnonzero(self.duration_of == d) for d in range(len(self.durations))
        ]
        self._latest_ptr = [-1] * len(self.durations)
        self.latest = [_Ints() for _ in self.durations]
        self.t_s: list[float] = []
        # the current rows (index n: the sentinel) and the kept ones
        self.c = np.zeros(n)
        self.acc_max = np.full(n, _NEG)
        self.acc_sum = np.full(n, _NEG)
        self.acc_cnt = np.full(n, _NEG)
        self.end_max = np.full(n + 1, _NEG)
        self.end_sum = np.full(n + 1, _NEG)
        self.end_cnt = np.full(n + 1, _NEG)
        self.arg = np.zeros(n, dtype=np.int64)
        self.kept_acc_max = _Rows(n, np.float64)
        self.kept_acc_sum = _Rows(n, np.float64)
        self.kept_acc_cnt = _Rows(n, np.float64)
        self.kept_end_max = _Rows(n, np.float64)
        self.kept_arg = _Rows(n, np.int64)
        self.kept_enters = _Rows(n, np.float64)
        self._base = np.zeros(3)
        self._enter_base = np.zeros(3)
        self._bonus = np.zeros(num_steps + 1)

    def __len__(self) -> int:
        return len(self.t_s)

    @staticmethod
    def _log_sum(rows: np.ndarray) -> np.ndarray:
        """Per row, the log of the sum of the exponentials (``-inf`` for all ``-inf``)."""
        top = rows.max(axis=1)
        safe = np.where(top == _NEG, 0.0, top)
        with np.errstate(divide="ignore"):
            return np.log(np.exp(rows - safe[:, None]).sum(axis=1)) + safe

    def push(
        self,
        t_s: float,
        pair: tuple[float, float, float, float] | None,
        item_bonus: np.ndarray | None = None,
        trans_bonus: float = 0.0,
    ) -> None:
        """Add one fixation.

        Args:
            t_s: its time (s), after the last one's.
            pair: the pair with the fixation before, ``(item, trans, enters_item,
                enters_trans)`` log-likelihoods (:class:`~grounding.model.likelihood.PairLogLik`'s
                fields; ``None`` for the first fixation).
            item_bonus: shape ``(L,)``: each step's item bonus at this fixation.
            trans_bonus: the transition bonus at this fixation.
        """
        a = len(self.t_s)
        n = self.width
        self.t_s.append(t_s)
        for d, v in enumerate(self.durations):  # the latest start of a look ending here
            p = self._latest_ptr[d]
            bound = t_s - v
            while p + 1 <= a and self.t_s[p + 1] <= bound:
                p += 1
            self._latest_ptr[d] = p
            self.latest[d].append(p)
        if pair is None:
            if a:
                raise ValueError("only the first fixation has no pair")
            start = np.where(self.initial, 0.0, _NEG)
            start_sum = start.copy()
            start_cnt = start.copy()
            enters = np.zeros(n)
        else:
            item, trans, enters_item, enters_trans = pair
            dt = t_s - self.t_s[a - 1]
            base, enter_base, bonus = self._base, self._enter_base, self._bonus
            base[_ITEM], base[_TRANS], base[_GLANCE] = item, trans, item - dt / self.glance_mean_s
            enter_base[_ITEM], enter_base[_TRANS], enter_base[_GLANCE] = (
                enters_item,
                enters_trans,
                enters_item,
            )
            if item_bonus is not None:
                bonus[:-1] = item_bonus
            bonus[-1] = trans_bonus
            node_bonus = bonus[self.bonus_col]
            within = base[self.kind] + node_bonus
            enters = enter_base[self.kind] + node_bonus + self.prior_enters
            self.c = self.c + within
            # the best pred: the maxima (exact in any order), then its entering score
            start = self.end_max[self.preds].max(axis=1) + enters - self.c
            start_sum = self._log_sum(self.end_sum[self.preds]) + enters - self.c
            start_cnt = self._log_sum(self.end_cnt[self.preds]) + self.prior_enters
        if self.min_head_s > 0 and t_s - self.t0_s < self.min_head_s:
            start[self.head] = _NEG
            start_sum[self.head] = _NEG
            start_cnt[self.head] = _NEG
        # the latest maximum: a start at least as good as every earlier one
        self.arg = np.where(start >= self.acc_max, a, self.arg)
        self.acc_max = np.fmax(self.acc_max, start)
        self.acc_sum = np.logaddexp(self.acc_sum, start_sum)
        self.acc_cnt = np.logaddexp(self.acc_cnt, start_cnt)
        self.kept_acc_max.append(self.acc_max)
        self.kept_acc_sum.append(self.acc_sum)
        self.kept_acc_cnt.append(self.acc_cnt)
        self.kept_arg.append(self.arg)
        self.kept_enters.append(enters)
        end_max = self.acc_max.copy()
        end_sum = self.acc_sum.copy()
        end_cnt = self.acc_cnt.copy()
        for d, idx in enumerate(self.constrained):
            p = self._latest_ptr[d]
            if p < 0:
                end_max[idx] = _NEG
                end_sum[idx] = _NEG
                end_cnt[idx] = _NEG
            else:
                end_max[idx] = self.kept_acc_max[p][idx]
                end_sum[idx] = self.kept_acc_sum[p][idx]
                end_cnt[idx] = self.kept_acc_cnt[p][idx]
        end_max += self.c
        end_sum += self.c
        self.end_max[:n] = end_max
        self.end_sum[:n] = end_sum
        self.end_cnt[:n] = end_cnt
        self.kept_end_max.append(end_max)

    def snapshot(self) -> tuple[object, ...]:
        """The filter's state now, to :meth:`restore` (a sample pushed after it is undone)."""
        return (
            len(self.t_s), self.c, self.acc_max, self.acc_sum, self.acc_cnt,
            self.end_max.copy(), self.end_sum.copy(), self.end_cnt.copy(), self.arg,
            list(self._latest_ptr),
        )  # fmt: skip

    def restore(self, state: tuple[object, ...]) -> None:
        """Go back to a :meth:`snapshot`: the samples pushed since are forgotten."""
        n, c, acc_max, acc_sum, acc_cnt, end_max, end_sum, end_cnt, arg, ptr = state
        assert isinstance(n, int) and isinstance(ptr, list)
        del self.t_s[n:]
        for rows in (
            self.kept_acc_max, self.kept_acc_sum, self.kept_acc_cnt, self.kept_end_max,
            self.kept_arg, self.kept_enters,
        ):  # fmt: skip
            rows.n = n
        for latest in self.latest:
            latest.rows.n = n
        self._latest_ptr = list(ptr)
        self.c, self.acc_max, self.acc_sum, self.acc_cnt = c, acc_max, acc_sum, acc_cnt  # type: ignore[assignment]
        self.end_max, self.end_sum, self.end_cnt = end_max, end_sum, end_cnt  # type: ignore[assignment]
        self.arg = arg  # type: ignore[assignment]

    # -- estimates -------------------------------------------------------------------

    def open_scores(self) -> tuple[np.ndarray, np.ndarray]:
        """Per node, the best and the total log score of the paths now inside it.

        A path inside a node started it at some fixation up to now and may go on
        (its shortest duration is not yet asked for). Shapes ``(nodes,)``.
        """
        return self.acc_max + self.c, self.acc_sum + self.c

    def log_completions(self, reached: float) -> np.ndarray:
        """Per node, the log number of ways the rest of the chain fits the rest of the stream.

        The uniform prior over segmentations weighs a path so far by the number of
        segmentations that complete it: the ``r`` segments after its node placed in the
        samples still to come. How many are to come is unknown until the end; it is
        taken as the demonstration keeps its pace: the samples so far per chain place
        ``reached``, for each place still to come. Shape ``(nodes,)``.
        """
        n = float(len(self.t_s))
        r = self.places - 1 - self.position
        free = np.maximum((self.places - 1 - reached) * n / (reached + 1.0), r)
        return np.asarray(gammaln(free + 1.0) - gammaln(r + 1.0) - gammaln(free - r + 1.0))

    def node_posterior(self, rounds: int = 2) -> np.ndarray:
        """``P(the current fixation is in node i | the fixations so far)``, shape ``(nodes,)``.

        The forward sums of the paths inside each node, times their completions
        (:meth:`log_completions`) at the pace of the chain place the posterior expects:
        from the best path's place, ``rounds`` times.
        """
        best, total = self.open_scores()
        reached = float(self.position[int(np.argmax(best))])
        post = np.zeros(self.width)
        for _ in range(rounds):
            weighed = total + self.log_completions(reached)
            top = float(weighed.max())
            if top == _NEG:
                return np.zeros(self.width)
            w = np.exp(weighed - top)
            post = w / w.sum()
            reached = float(post @ self.position)
        return np.asarray(post)

    def _trace(self, node_i: int, end: int, limit: int) -> list[tuple[int, int, int]]:
        """The best path ending in ``node_i`` at ``end`` (its start at most ``limit``)."""
        path: list[tuple[int, int, int]] = []
        while True:
            start = int(self.kept_arg[limit][node_i])
            path.append((node_i, start, end))
            if start == 0:
                break
            preds = self.nodes[node_i].preds
            ends = self.kept_end_max[start - 1]
            entering = float(self.kept_enters[start][node_i])
            node_i = max(preds, key=lambda p: float(ends[p] + entering))
            end = start - 1
            d = int(self.duration_of[node_i])
            limit = self.latest[d][end] if d >= 0 else end
        path.reverse()
        return path

    def open_path(self, among: np.ndarray | None = None) -> list[tuple[int, int, int]]:
        """The MAP path of the fixations so far, as ``(node, start, end)`` triples.

        From the node whose best open path scores highest (among the nodes ``among``,
        a boolean mask, if given); its last node is still going on (``end`` is the
        current fixation).
        """
        best, _ = self.open_scores()
        if among is not None:
            best = np.where(among, best, _NEG)
        node_i = int(np.argmax(best))
        end = len(self.t_s) - 1
        return self._trace(node_i, end, end)

    def log_z(self) -> float:
        """``log`` of the summed score of every complete path (the stream ended here)."""
        return float(np.logaddexp.reduce(self.end_sum[:-1][self.final]))

    def log_count(self) -> float:
        """``log`` of the prior-weighted number of complete paths."""
        return float(np.logaddexp.reduce(self.end_cnt[:-1][self.final]))

    def map_path(self) -> list[tuple[int, int, int]]:
        """The MAP path of the whole stream (it ended at the last fixation), as offline.

        Raises:
            InfeasibleSegmentation: no path fits.
        """
        finals = np.flatnonzero(self.final).tolist()
        node_i = max(finals, key=lambda i: float(self.end_max[i]))
        end = len(self.t_s) - 1
        d = int(self.duration_of[node_i])
        limit = self.latest[d][end] if d >= 0 else end
        if limit < 0:
            raise InfeasibleSegmentation("no complete path")
        return self._trace(node_i, end, limit)

    def bounds_of(self, path: list[tuple[int, int, int]]) -> np.ndarray:
        """The chain segments' ``[start, end]`` fixations on ``path``, shape ``(k, 2)``.

        ``k``: the segments the path reaches (all ``2L - 1`` for a complete path); a
        glance counts in the transition that holds it.
        """
        bounds = np.zeros((self.num_segments, 2), dtype=np.int64)
        seen: set[int] = set()
        for node_i, a, b in path:
            k = self.nodes[node_i].segment
            if k < 0:
                continue
            if k not in seen:
                bounds[k] = (a, b)
                seen.add(k)
            else:
                bounds[k, 1] = b
        return bounds[: max(seen) + 1] if seen else bounds[:0]

    def check_feasible(self) -> None:
        """Raise as offline when the stream cannot be split into the chain's segments.

        Raises:
            InfeasibleSegmentation: too few fixations, or no split meets the minimum
                durations.
        """
        t_len, k_len = len(self.t_s), self.num_segments
        if t_len < k_len:
            raise InfeasibleSegmentation(f"{t_len} fixations cannot fill {k_len} segments")
        if self.min_head_s > 0:
            ok = [t - self.t0_s >= self.min_head_s for t in self.t_s[: t_len - k_len + 1]]
            if not any(ok):
                raise InfeasibleSegmentation(
                    f"no {k_len} segments fit after the first {self.min_head_s:g} s (min_head_s)"
                )
        if not np.isfinite(self.log_z()):
            head = f" after the first {self.min_head_s:g} s" if self.min_head_s else ""
            raise InfeasibleSegmentation(
                f"no way to split {t_len} fixations into {k_len} segments with items of at "
                f"least {self.min_item_s:g} s" + head
            )
