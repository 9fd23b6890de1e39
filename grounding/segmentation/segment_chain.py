"""Exact inference over segment boundaries: forward-backward on the segment chain.

A plan of L steps splits the fixation program into ``K = 2L - 1`` contiguous,
non-empty segments: item, transition, item, ..., item. With ``free_ends`` the
person may also look around before the first item and after the last one: two
optional (possibly empty) transition-like segments at the ends; without it, as in
the paper, the first item starts at the first fixation and the last ends at the
last one.

With a uniform prior over all such segmentations and a likelihood that factorises
over consecutive pairs (:mod:`grounding.model.likelihood`), the posterior over
boundaries is exact in ``O(T K)``: each of the K forward and backward passes is a
cumulative log-sum-exp over the T fixations (vectorised), rather than a loop over
samples.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from math import lgamma

import numpy as np

from grounding.errors import InfeasibleSegmentation
from grounding.model.likelihood import PairLogLik
from grounding.segmentation.segment_options import SegmentationOptions

_NEG = -np.inf


class Segmentation:
    """The posterior over segmentations for one plan length.

    Attributes:
        num_segments: K = 2L - 1.
        log_evidence: ``log p(F | L)`` under the uniform segmentation prior.
        map_bounds: shape ``(K, 2)``: MAP segmentation, inclusive ``[start, end]``
            fixation indices of each segment.

    The boundary posterior (:attr:`start_prob`, :attr:`end_prob`,
    :meth:`membership`) needs the backward pass; it runs on first use.
    """

    def __init__(
        self,
        num_segments: int,
        log_evidence: float,
        map_bounds: np.ndarray,
        backward: Callable[[], tuple[np.ndarray, np.ndarray]],
    ) -> None:
        self.num_segments = num_segments
        self.log_evidence = log_evidence
        self.map_bounds = map_bounds
        self._backward = backward
        self._posterior: tuple[np.ndarray, np.ndarray] | None = None

    def _post(self) -> tuple[np.ndarray, np.ndarray]:
        if self._posterior is None:
            self._posterior = self._backward()
        return self._posterior

    @property
    def start_prob(self) -> np.ndarray:
        """Shape ``(K, T)``: ``P(segment k starts at fixation a)``."""
        return self._post()[0]

    @property
    def end_prob(self) -> np.ndarray:
        """Shape ``(T,)``: ``P(the last segment ends at fixation b)``."""
        return self._post()[1]

    def membership(self) -> np.ndarray:
        """``P(fixation i belongs to segment k)``, shape ``(K, T)``."""
        started = np.cumsum(self.start_prob, axis=1)  # P(s_k <= i)
        ended = np.concatenate([[0.0], np.cumsum(self.end_prob)[:-1]])  # P(e_last < i)
        after = np.vstack([started[1:], ended[None, :]])
        return np.clip(started - after, 0.0, 1.0)


def chain_size(pairs: PairLogLik, num_steps: int) -> tuple[int, int]:
    """``(T, K)``: the program's fixations and the chain's 2L-1 segments.

    Raises:
        InfeasibleSegmentation: fewer fixations than segments.
    """
    t_len = pairs.item.shape[0] + 1
    k_len = 2 * num_steps - 1
    if t_len < k_len:
        raise InfeasibleSegmentation(f"{t_len} fixations cannot fill {k_len} segments")
    return t_len, k_len


def segment(
    pairs: PairLogLik,
    num_steps: int,
    t_s: np.ndarray | None = None,
    options: SegmentationOptions | None = None,
    normalise: bool = True,
) -> Segmentation:
    """The exact posterior over the 2L-1 segments of a fixation program.

    Args:
        pairs: per-pair log-likelihoods of a program of T fixations.
        num_steps: L, the number of plan steps.
        t_s: sample times, shape ``(T,)``, seconds (needed with ``options.min_item_s``
            or ``options.min_head_s``).
        options: free ends, minimum durations, per-fixation bonuses
            (:class:`~grounding.segmentation.segment_options.SegmentationOptions`;
            default: the paper's chain).
        normalise: divide by the number of admissible segmentations (the uniform
            prior); with ``False`` the evidence is the plain sum.

    Returns:
        The :class:`Segmentation`.

    Raises:
        InfeasibleSegmentation: fewer fixations than segments, or no split meets the
            minimum durations.
    """
    opts = options if options is not None else SegmentationOptions()
    free_ends, min_item_s = opts.free_ends, opts.min_item_s
    min_head_s, t0_s = opts.min_head_s, opts.t0_s
    item_bonus, trans_bonus = opts.item_bonus, opts.trans_bonus
    t_len, k_len = chain_size(pairs, num_steps)
    if min_head_s > 0 and (t_s is None or not free_ends):
        raise ValueError("min_head_s needs t_s and free_ends")
    # Per segment type (0: item, 1: transition): W = cumulative within-pair score,
    # D[a-1] = score of the pair entering a segment at a, minus W[a].
    # Per segment k: C[k] = cumulative within-pair score, N[k][a-1] = score of the pair
    # entering it at a, Y[k] = N[k] - C[k][1:]. Per-fixation bonuses (role priors) are
    # added to the pair that ends at the fixation.
    cache: dict[tuple[str, int], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def arrays(kind: str, bonus: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        key = (kind, id(bonus))
        if key not in cache:
            within = pairs.item if kind == "item" else pairs.trans
            enters = pairs.enters_item if kind == "item" else pairs.enters_trans
            if bonus is not None:
                within, enters = within + bonus[1:], enters + bonus[1:]
            c = np.concatenate([[0.0], np.cumsum(within)])
            cache[key] = (c, enters, enters - c[1:])
        return cache[key]

    per_segment = [
        arrays("item", item_bonus[k // 2] if item_bonus is not None else None)
        if k % 2 == 0
        else arrays("trans", trans_bonus)
        for k in range(k_len)
    ]
    C = [a[0] for a in per_segment]
    N = [a[1] for a in per_segment]
    Y = [a[2] for a in per_segment]
    cum_t, enters_t, _ = arrays("trans", trans_bonus)
    use_min = min_item_s > 0
    # shifted[k]: index into a buffer holding -inf then an accumulated array, so that
    # one take gives the value at the latest admissible start (-inf where none).
    if use_min:
        if t_s is None:
            raise ValueError("min_item_s needs t_s")
        # latest start for an item ending at b; earliest end for one starting at a
        latest = np.searchsorted(t_s, t_s - min_item_s, side="right") - 1
        latest_shifted = latest + 1
        earliest = np.searchsorted(t_s, t_s + min_item_s, side="left")
        earliest_ok = earliest < t_len
        earliest_idx = np.where(earliest_ok, earliest, 0)
    constrained = [use_min and k % 2 == 0 for k in range(k_len)]

    def at_earliest(acc_rev: np.ndarray, k: int) -> np.ndarray:
        if not constrained[k]:
            return acc_rev
        return np.where(earliest_ok, acc_rev[earliest_idx], _NEG)

    # head[a]: score of everything before segment 0 when it starts at a (minus W_0[a]).
    head = np.full(t_len, _NEG)
    head[0] = 0.0
    # tail[b]: score of everything after the last segment when it ends at b.
    tail = np.full(t_len, _NEG)
    tail[-1] = 0.0
    if free_ends:
        head[1:] = cum_t[:-1] + Y[0]
        tail[:-1] = enters_t + cum_t[-1] - cum_t[1:]
        if min_head_s > 0:
            assert t_s is not None
            start_s = float(t_s[0]) if t0_s is None else t0_s
            head[t_s - start_s < min_head_s] = _NEG
            if not np.isfinite(head[: t_len - k_len + 1]).any():
                raise InfeasibleSegmentation(
                    f"no {k_len} segments fit after the first {min_head_s:g} s (min_head_s)"
                )

    def run(
        maxima: bool, keep_starts: np.ndarray | None, keep_ends: np.ndarray | None
    ) -> np.ndarray:
        """The forward sums (or, with ``maxima``, the Viterbi maxima) over the chain.

        The end row of segment k at b is over segmentations of segments 0..k with k
        ending at b; its start row at a, the same with k starting at a (before its
        pairs). Rows are kept in ``keep_starts``/``keep_ends`` (shape ``(K, T)``) when
        given, else only the previous segment's: the chain's memory is then a few
        rows, not ``(K, T)`` per recursion. Returns the last segment's end row.
        """
        accumulate = np.maximum.accumulate if maxima else np.logaddexp.accumulate
        buf = np.empty(t_len + 1)
        buf[0] = _NEG
        prev, here, scratch = np.empty(t_len), np.empty(t_len), np.empty(t_len)
        for k in range(k_len):
            start = keep_starts[k] if keep_starts is not None else scratch
            if k == 0:
                start[:] = head
            else:
                start[0] = _NEG
                np.add(prev[:-1], Y[k], out=start[1:])
            accumulate(start, out=buf[1:])
            if constrained[k]:
                np.take(buf, latest_shifted, out=here)
            else:
                here[:] = buf[1:]
            here += C[k]
            if keep_ends is not None:
                keep_ends[k] = here
            prev, here = here, prev
        return prev

    # The MAP path needs the Viterbi start rows; the posterior (on first use) runs
    # the forward sums again, keeping their end rows.
    gvs = np.empty((k_len, t_len))
    vit = run(True, gvs, None)
    fwd_last = run(False, None, None)
    last = k_len - 1
    log_z = float(np.logaddexp.reduce(fwd_last + tail))
    if not np.isfinite(log_z):
        raise InfeasibleSegmentation(
            f"no way to split {t_len} fixations into {k_len} segments with items of at "
            f"least {min_item_s:g} s" + (f" after the first {min_head_s:g} s" if min_head_s else "")
        )

    bounds = np.zeros((k_len, 2), dtype=np.int64)
    end = int(np.argmax(vit + tail))
    for k in range(last, -1, -1):
        limit = int(latest[end]) if constrained[k] else end
        # the latest maximum among the admissible starts (as a running arg max gives)
        window = gvs[k, : limit + 1][::-1]
        start = limit - int(np.argmax(window))
        bounds[k] = (start, end)
        end = start - 1

    def backward() -> tuple[np.ndarray, np.ndarray]:
        fwd = np.empty((k_len, t_len))
        run(False, None, fwd)
        bwd = np.empty((k_len, t_len))
        rev = (C[last] + tail)[::-1]
        bwd[last] = -C[last] + at_earliest(np.logaddexp.accumulate(rev)[::-1], last)
        h = np.empty(t_len)
        h[-1] = _NEG
        for k in range(last - 1, -1, -1):
            np.add(C[k][:-1] + N[k + 1], bwd[k + 1, 1:], out=h[:-1])
            bwd[k] = -C[k] + at_earliest(np.logaddexp.accumulate(h[::-1])[::-1], k)
        start_prob = np.zeros((k_len, t_len))
        start_prob[0] = np.exp(head + C[0] + bwd[0] - log_z)
        for k in range(1, k_len):
            start_prob[k, 1:] = np.exp(fwd[k - 1, :-1] + N[k] + bwd[k, 1:] - log_z)
        end_prob = np.exp(fwd[last] + tail - log_z)
        return start_prob, end_prob

    # Uniform prior over the admissible segmentations: their number is the
    # partition function of the same recursion with every likelihood set to 0.
    if not normalise:
        log_prior = 0.0
    elif use_min or min_head_s > 0:
        shifted = latest_shifted if use_min else np.arange(1, t_len + 1)
        log_prior = -_log_count(head > _NEG, tail > _NEG, constrained, shifted)
    else:
        n_seg = k_len + 2 if free_ends else k_len
        n_total = t_len + 2 if free_ends else t_len
        log_prior = -_log_binom(n_total - 1, n_seg - 1)
    return Segmentation(k_len, log_z + log_prior, bounds, backward)


def _log_count(
    head_ok: np.ndarray,
    tail_ok: np.ndarray,
    constrained: Sequence[bool],
    latest_shifted: np.ndarray,
) -> float:
    """Log of the number of admissible segmentations (the forward pass, all scores 0).

    Counted as floats (cumulative sums: fast); should a count overflow, it is
    counted again in the log domain. ``latest_shifted[b]`` is one more than the
    latest start of a constrained segment ending at ``b`` (0: none).
    """
    t_len = head_ok.shape[0]
    buf = np.zeros(t_len + 1)
    count = np.empty(t_len)
    g = np.zeros(t_len)
    with np.errstate(over="ignore", invalid="ignore"):
        for k, limited in enumerate(constrained):
            if k == 0:
                g[:] = head_ok
            else:
                g[0] = 0.0
                g[1:] = count[:-1]
            np.cumsum(g, out=buf[1:])
            if limited:
                np.take(buf, latest_shifted, out=count)
            else:
                count[:] = buf[1:]
        total = float(count[tail_ok].sum())
    if np.isfinite(total) and total > 0:
        return float(np.log(total))
    lbuf = np.full(t_len + 1, _NEG)
    fwd = np.empty(t_len)
    g = np.full(t_len, _NEG)
    for k, limited in enumerate(constrained):
        if k == 0:
            g[:] = np.where(head_ok, 0.0, _NEG)
        else:
            g[0] = _NEG
            g[1:] = fwd[:-1]
        np.logaddexp.accumulate(g, out=lbuf[1:])
        fwd[:] = lbuf[latest_shifted] if limited else lbuf[1:]
    return float(np.logaddexp.reduce(np.where(tail_ok, fwd, _NEG)))


def _log_binom(n: int, k: int) -> float:
    return lgamma(n + 1) - lgamma(k + 1) - lgamma(n - k + 1)


# Dwell trimming: the main look inside an item segment that may hold glances too.


def dominant_dwell(
    table_xy_m: np.ndarray,
    step_m: float = 0.025,
    merge_m: float = 0.03,
    choose: str = "longest",
    min_share: float = 0.4,
) -> np.ndarray:
    """The fixations of the main dwell in a segment that may hold glances too.

    Consecutive fixations closer than ``step_m`` form runs; runs whose medians lie
    within ``merge_m`` of each other are one dwell. ``choose="longest"`` keeps the
    dwell with most fixations; ``"last"`` keeps the last dwell holding at least
    ``min_share`` of the longest one's fixations (the look right before the hand
    acts, after any search).

    Args:
        table_xy_m: a segment's fixations, shape ``(n, 2)``, metres.
        step_m: largest step inside a run.
        merge_m: largest distance between the medians of runs of one dwell.
        choose: ``"longest"`` or ``"last"``.
        min_share: with ``"last"``, how long a dwell must be, relative to the longest.

    Returns:
        Boolean mask, shape ``(n,)``.
    """
    n = table_xy_m.shape[0]
    bounds = np.array([[0, n - 1]])
    return dominant_dwells(table_xy_m, bounds, step_m, merge_m, choose, min_share)[0] > 0


def _run_medians(
    values: np.ndarray, run_id: np.ndarray, starts: np.ndarray, sizes: np.ndarray
) -> np.ndarray:
    """Median of ``values`` (shape ``(n,)``) within each run of consecutive samples."""
    ordered = values[np.lexsort((values, run_id))]
    return np.asarray(0.5 * (ordered[starts + (sizes - 1) // 2] + ordered[starts + sizes // 2]))


#: Run pairs compared at once in :func:`dominant_dwells` (bounds its memory: ~25 MB).
_PAIRS_AT_ONCE = 1_000_000


def _near_totals(
    medians: np.ndarray, run_seg: np.ndarray, sizes: np.ndarray, merge_m: float
) -> np.ndarray:
    """Per run: the sizes of the runs of its segment whose medians are within ``merge_m``.

    Runs are in time order, so each segment's runs are consecutive. Within a segment
    they are taken in order of x, a few rows at a time, each against the runs whose x
    is within ``merge_m`` of the rows' (a long recording's items hold thousands of
    runs: every pair at once would not fit in memory).
    """
    totals = np.zeros(run_seg.shape[0], dtype=np.int64)
    bounds = np.flatnonzero(np.diff(run_seg)) + 1
    for lo, hi in zip([0, *bounds.tolist()], [*bounds.tolist(), run_seg.shape[0]], strict=True):
        order = lo + np.argsort(medians[lo:hi, 0], kind="stable")
        xs = medians[order, 0]
        chunk = max(1, _PAIRS_AT_ONCE // (hi - lo))
        for a in range(0, hi - lo, chunk):
            b = min(hi - lo, a + chunk)
            # |dx| <= hypot(dx, dy): runs farther apart in x are not near (with a margin)
            c0 = int(np.searchsorted(xs, xs[a] - merge_m * (1 + 1e-9) - 1e-12, side="left"))
            c1 = int(np.searchsorted(xs, xs[b - 1] + merge_m * (1 + 1e-9) + 1e-12, side="right"))
            rows, cand = order[a:b], order[c0:c1]
            gap = medians[rows, None, :] - medians[None, cand, :]
            near = np.hypot(gap[..., 0], gap[..., 1]) < merge_m
            totals[rows] = near.astype(np.int64) @ sizes[cand]
    return totals


def dominant_dwells(
    table_xy_m: np.ndarray,
    item_bounds: np.ndarray,
    step_m: float = 0.025,
    merge_m: float = 0.03,
    choose: str = "longest",
    min_share: float = 0.4,
) -> np.ndarray:
    """:func:`dominant_dwell` of every item segment at once.

    Args:
        table_xy_m: fixations, shape ``(T, 2)``, metres.
        item_bounds: shape ``(L, 2)``: inclusive, disjoint, increasing fixation
            index ranges of the item segments.
        step_m: largest step inside a run (metres).
        merge_m: largest distance between the medians of runs of one dwell (metres).
        choose: ``"longest"`` or ``"last"`` (see :func:`dominant_dwell`).
        min_share: with ``"last"``, how long a dwell must be, relative to the longest.

    Returns:
        Weights, shape ``(L, T)``: 1 for the fixations of each segment's main dwell.
    """
    if choose not in ("longest", "last"):
        raise ValueError("choose must be 'longest' or 'last'")
    n_items, t_len = item_bounds.shape[0], table_xy_m.shape[0]
    lengths = item_bounds[:, 1] - item_bounds[:, 0] + 1
    seg = np.repeat(np.arange(n_items), lengths)
    idx = np.concatenate([np.arange(a, b + 1) for a, b in item_bounds])
    xy = table_xy_m[idx]
    steps = np.hypot(*np.diff(xy, axis=0).T)
    new_run = np.concatenate([[True], (steps >= step_m) | (np.diff(seg) != 0)])
    run_id = np.cumsum(new_run) - 1
    starts = np.flatnonzero(new_run)
    sizes = np.diff(np.append(starts, idx.shape[0]))
    run_seg = seg[starts]
    medians = np.stack(
        [_run_medians(xy[:, axis], run_id, starts, sizes) for axis in (0, 1)], axis=1
    )
    totals = _near_totals(medians, run_seg, sizes, merge_m)
    runs = np.arange(starts.shape[0])
    most = np.zeros(n_items, dtype=np.int64)
    np.maximum.at(most, run_seg, totals)
    if choose == "longest":  # the first run of the segment reaching its largest total
        hits = runs[totals == most[run_seg]]
        best = np.full(n_items, runs.shape[0])
        np.minimum.at(best, run_seg[hits], hits)
    else:  # the last run of the segment holding min_share of it
        hits = runs[totals >= min_share * most[run_seg]]
        best = np.full(n_items, -1)
        np.maximum.at(best, run_seg[hits], hits)
    to_best = medians[best[run_seg]] - medians  # each run against its segment's best
    near_best = np.hypot(to_best[:, 0], to_best[:, 1]) < merge_m
    keep = near_best[run_id] | (lengths[seg] < 3)
    weights = np.zeros((n_items, t_len))
    weights[seg, idx] = keep
    return weights
