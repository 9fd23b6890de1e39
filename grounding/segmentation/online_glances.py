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
from grounding.segmentation.glances import LagTerms, _graph, _Node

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
        lag: optional lagged-pair terms of dwells
            (:class:`~grounding.segmentation.glances.LagTerms`): each fixation of an
            item or a glance is compared with the first one ``lag.lag_s`` later, as
            offline; dwells then last at least ``lag.lag_s``.
            Feed each fixation's position (``xy_m`` of :meth:`push`).

    A lagged pair is scored when its later fixation comes, so a dwell's start is
    weighed into the running maxima and sums once the pairs before it are known (a
    few fixations later, at most ``lag_s``); the dwells begun since are scored without
    lagged pairs, which they do not have yet.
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
        lag: LagTerms | None = None,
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
        lag_s = lag.lag_s if lag is not None else 0.0
        shortest = [
            max(min_item_s, lag_s)
            if v.kind == "item"
            else max(glance_min_s, lag_s)
            if v.kind == "glance"
            else 0.0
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
        # lagged pairs: the dwells' running maxima and sums of ``start - R[start]``, R
        # the cumulative lagged-pair scores of the fixations whose partner came
        self.lag = lag
        self.per_s: np.ndarray | None = None  # 1 / mean duration (1/s), with durations
        self.hazard_enters = np.zeros(n, dtype=bool)
        self.dwell = self.kind != _TRANS
        self.xy_m: list[tuple[float, float]] = []
        self.cum_r: list[float] = [0.0]
        self.folded = 0  # starts weighed into the lagged accumulators
        self.lacc_max = np.full(n, _NEG)
        self.lacc_sum = np.full(n, _NEG)
        self.lacc_arg = np.zeros(n, dtype=np.int64)
        self.kept_start_max = _Rows(n, np.float64)
        self.kept_start_sum = _Rows(n, np.float64)
        self.kept_lacc_max = _Rows(n, np.float64)
        self.kept_lacc_sum = _Rows(n, np.float64)
        self.kept_lacc_arg = _Rows(n, np.int64)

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
        xy_m: tuple[float, float] | None = None,
    ) -> None:
        """Add one fixation.

        Args:
            t_s: its time (s), after the last one's.
            pair: the pair with the fixation before, ``(item, trans, enters_item,
                enters_trans)`` log-likelihoods (:class:`~grounding.model.likelihood.PairLogLik`'s
                fields; ``None`` for the first fixation).
            item_bonus: shape ``(L,)``: each step's item bonus at this fixation.
            trans_bonus: the transition bonus at this fixation.
            xy_m: its position (table frame, m): needed with lagged pairs.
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
            if self.per_s is not None:  # exponential durations of items and transitions
                within = within - dt * self.per_s
                hazard = np.zeros(n)
                np.log(np.minimum(dt * self.per_s, 1.0), out=hazard, where=self.hazard_enters)
                enters = enters + hazard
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
        lag = self.lag
        if lag is not None:
            self._push_lagged(a, t_s, xy_m, start, start_sum)
        end_max = self.acc_max.copy()
        end_sum = self.acc_sum.copy()
        end_cnt = self.acc_cnt.copy()
        for d, idx in enumerate(self.constrained):
            p = self._latest_ptr[d]
            if p < 0:
                end_max[idx] = _NEG
                end_sum[idx] = _NEG
                end_cnt[idx] = _NEG
            elif lag is not None:  # a dwell: its lagged pairs up to the newest known
                end_max[idx] = self.kept_lacc_max[p][idx] + self.cum_r[-1]
                end_sum[idx] = self.kept_lacc_sum[p][idx] + self.cum_r[-1]
                end_cnt[idx] = self.kept_acc_cnt[p][idx]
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

    def _push_lagged(
        self,
        a: int,
        t_s: float,
        xy_m: tuple[float, float] | None,
        start: np.ndarray,
        start_sum: np.ndarray,
    ) -> None:
        """The lagged pairs fixation ``a`` closes, and the dwell starts they let be weighed."""
        lag = self.lag
        assert lag is not None
        if xy_m is None:
            raise ValueError("lagged pairs need each fixation's xy_m")
        self.xy_m.append(xy_m)
        # the fixations whose first partner at least lag_s later is this one
        i = len(self.cum_r) - 1
        x, y = xy_m
        while i < a and self.t_s[i] + lag.lag_s <= t_s:
            px, py = self.xy_m[i]
            r = float(lag.log_ratio(np.array(math.hypot(x - px, y - py))))
            self.cum_r.append(self.cum_r[-1] + r)
            i += 1
        self.kept_start_max.append(start)
        self.kept_start_sum.append(start_sum)
        known = len(self.cum_r) - 1  # R[k] is known for k <= known
        while self.folded <= min(known, a):
            f = self.folded
            shift = self.cum_r[f]
            s_max = self.kept_start_max[f] - shift
            self.lacc_arg = np.where(s_max >= self.lacc_max, f, self.lacc_arg)
            self.lacc_max = np.fmax(self.lacc_max, s_max)
            self.lacc_sum = np.logaddexp(self.lacc_sum, self.kept_start_sum[f] - shift)
            self.kept_lacc_max.append(self.lacc_max)
            self.kept_lacc_sum.append(self.lacc_sum)
            self.kept_lacc_arg.append(self.lacc_arg)
            self.folded += 1

    def _pending(self) -> range:
        """The dwell starts not yet weighed into the lagged accumulators (fixations)."""
        return range(self.folded, len(self.t_s))

    def snapshot(self) -> tuple[object, ...]:
        """The filter's state now, to :meth:`restore` (a sample pushed after it is undone)."""
        return (
            len(self.t_s), self.c, self.acc_max, self.acc_sum, self.acc_cnt,
            self.end_max.copy(), self.end_sum.copy(), self.end_cnt.copy(), self.arg,
            list(self._latest_ptr), len(self.cum_r), self.folded, self.lacc_max, self.lacc_sum,
            self.lacc_arg,
        )  # fmt: skip

    def restore(self, state: tuple[object, ...]) -> None:
        """Go back to a :meth:`snapshot`: the samples pushed since are forgotten."""
        n, c, acc_max, acc_sum, acc_cnt, end_max, end_sum, end_cnt, arg, ptr = state[:10]
        n_r, folded, lacc_max, lacc_sum, lacc_arg = state[10:]
        assert isinstance(n, int) and isinstance(ptr, list)
        assert isinstance(n_r, int) and isinstance(folded, int)
        del self.t_s[n:]
        del self.xy_m[n:]
        del self.cum_r[n_r:]
        self.folded = folded
        self.kept_start_max.n = self.kept_start_sum.n = len(self.xy_m)
        for rows in (self.kept_lacc_max, self.kept_lacc_sum, self.kept_lacc_arg):
            rows.n = folded
        self.lacc_max, self.lacc_sum, self.lacc_arg = lacc_max, lacc_sum, lacc_arg  # type: ignore[assignment]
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
        if self.lag is None:
            return self.acc_max + self.c, self.acc_sum + self.c
        best = self.lacc_max + self.cum_r[-1]
        total = self.lacc_sum + self.cum_r[-1]
        pending = self._pending()
        if len(pending):
            rows_max = np.array([self.kept_start_max[a] for a in pending])
            rows_sum = np.array([self.kept_start_sum[a] for a in pending])
            best = np.fmax(best, rows_max.max(axis=0))
            total = np.logaddexp(total, self._log_sum(rows_sum.T))
        best = np.where(self.dwell, best, self.acc_max)
        total = np.where(self.dwell, total, self.acc_sum)
        return best + self.c, total + self.c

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

    def set_durations(self, look_s: float, transition_s: float) -> None:
        """Give items and transitions exponential durations of these means (s).

        A Markov prior on the chain in place of the uniform prior over segmentations:
        each fixation inside an item or a transition costs ``dt / mean`` and entering
        one ``log(dt / mean)``; glances keep their own prior, and the look-arounds
        before the first and after the last step, and entering the first step's look,
        cost nothing (how long the person looks around first says nothing of the
        pace). The forward sums then weigh the number of segments begun so far by the
        pace, and :meth:`node_posterior` needs no count of the completions. Call it
        before the first :meth:`push`.
        """
        if not (look_s > 0 and transition_s > 0):
            raise ValueError("look_s and transition_s must be > 0")
        ends = np.array([v.segment < 0 for v in self.nodes])
        first = np.array([v.segment == 0 for v in self.nodes])
        per_s = np.where(self.kind == _ITEM, 1.0 / look_s, 1.0 / transition_s)
        self.per_s = np.where((self.kind == _GLANCE) | ends, 0.0, per_s)
        self.hazard_enters = (self.per_s > 0) & ~first

    def node_posterior(self, rounds: int = 2) -> np.ndarray:
        """``P(the current fixation is in node i | the fixations so far)``, shape ``(nodes,)``.

        With durations (:meth:`set_durations`), the normalised forward sums. Else the
        forward sums of the paths inside each node, times their completions
        (:meth:`log_completions`) at the pace of the chain place the posterior expects:
        from the best path's place, ``rounds`` times.
        """
        best, total = self.open_scores()
        if self.per_s is not None:  # a Markov prior: the forward sums are the posterior
            top = float(total.max())
            if top == _NEG:
                return np.zeros(self.width)
            w = np.exp(total - top)
            return np.asarray(w / w.sum())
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
            start = self._start_of(node_i, limit)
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

    def _start_of(self, node_i: int, limit: int) -> int:
        """The start of the best path in ``node_i`` begun at most at ``limit`` (the latest tie)."""
        if self.lag is None or not self.dwell[node_i]:
            return int(self.kept_arg[limit][node_i])
        if limit < self.folded:
            return int(self.kept_lacc_arg[limit][node_i])
        # the path now going on: the weighed starts or one begun since
        start = int(self.lacc_arg[node_i])
        best = float(self.lacc_max[node_i]) + self.cum_r[-1]
        for a in range(self.folded, limit + 1):
            v = float(self.kept_start_max[a][node_i])
            if v >= best:
                start, best = a, v
        return start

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
