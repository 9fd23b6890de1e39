"""Step durations: a semi-Markov prior on the time between consecutive item ends.

In an assembly the hand sets the rhythm: each pick is followed by a place, and the
time from one item look's end (the grasp, the release) to the next one's is regular
within a demonstration. The plain segment chain (:mod:`grounding.segmentation.segment_chain`) puts
a uniform prior on segmentations, so nothing stops it from drifting by one step for
several picks (ending each pick look on the previous block). This module adds, for
every step ``k >= 1``, a prior on the *interval* ``t(end of item k) - t(end of item
k-1)`` (the transition before item ``k`` and item ``k`` itself), in seconds::

    log(interval / tempo) ~ (1 - w) N(mu_role, sd_role²) + w U(log range)

``role`` is what step ``k`` looks at (``object``: a pick, ``location``: a place),
``tempo`` is the demonstration's own median interval, estimated without labels from
its gaze (:func:`tempo_s`: the median interval of a first segmentation, an EM-like
step), and ``mu``, ``sd`` are learnt from labelled demonstrations
(:func:`fit_durations`). The head (before the first item) and the tail keep free
lengths, as with ``free_ends``.

Inference stays exact: a forward pass over the L item ends, each step summing over
the previous item's end (up to ``max_ratio`` tempos back) and, inside, over where
the item starts (a windowed log-sum-exp), ``O(T D L)`` for ``D`` samples in the
longest interval. The prior is normalised by the same recursion with every
likelihood zero, so evidences stay comparable across plan lengths. Only the MAP
segmentation is provided (posterior memberships raise).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from grounding.errors import GroundingError, InfeasibleSegmentation
from grounding.model.likelihood import PairLogLik
from grounding.model.params import Durations
from grounding.segmentation.segment_chain import Segmentation
from grounding.segmentation.segment_options import SegmentationOptions

logger = logging.getLogger(__name__)

_NEG = -np.inf
#: Shortest interval the outlier component of the prior spans (s).
MIN_INTERVAL_S = 0.05


#: The duration prior's default constraints: free ends, nothing else.
FREE_ENDS = SegmentationOptions(free_ends=True)


def tempo_s(t_s: np.ndarray, bounds: np.ndarray) -> float | None:
    """A demonstration's tempo: the median time between consecutive item ends (s).

    Args:
        t_s: sample times, shape ``(T,)``, seconds.
        bounds: a segmentation, shape ``(2L - 1, 2)``, inclusive sample indices.

    Returns:
        The median interval, or ``None`` with fewer than two items.
    """
    ends = t_s[np.asarray(bounds)[0::2, 1]]
    if ends.shape[0] < 2:
        return None
    return float(np.median(np.diff(ends)))


def interval_log_prior(
    interval_s: np.ndarray, tempo: float, log_mean: float, log_sd: float, params: Durations
) -> np.ndarray:
    """Log density of ``log(interval)`` under the prior, same shape as ``interval_s``.

    Intervals of at most 0 s or beyond ``max_ratio`` tempos are impossible (-inf).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        z = (np.log(interval_s) - math.log(tempo) - log_mean) / log_sd
    normal = -0.5 * z * z - math.log(log_sd * math.sqrt(2 * math.pi))
    top = params.max_ratio * tempo
    span = math.log(top / MIN_INTERVAL_S) if top > MIN_INTERVAL_S else 1.0
    w = params.outlier_weight
    out = np.logaddexp(math.log1p(-w) + normal, math.log(w) - math.log(span)) if w > 0 else normal
    out = params.weight * out
    return np.where((interval_s > 0) & (interval_s <= top), out, _NEG)


def _windows(values: np.ndarray, width: int) -> np.ndarray:
    """``out[b, o] = values[b - o]`` for ``o < width`` (-inf before index 0).

    Shape ``(T, width)``: a read-only view (callers that mask copy it).
    """
    t_len = values.shape[0]
    padded = np.concatenate([np.full(width, _NEG), values])
    view = sliding_window_view(padded, width)  # view[i] = padded[i : i + width]
    # values[b - o] = padded[b + width - o]: view[b + 1] reversed
    return view[1 : t_len + 1, ::-1]


def segment_with_durations(
    pairs: PairLogLik,
    num_steps: int,
    t_s: np.ndarray,
    tempo: float,
    roles: Sequence[str] | None,
    params: Durations,
    options: SegmentationOptions = FREE_ENDS,
) -> Segmentation:
    """The MAP segmentation and evidence of the segment chain with a step-duration prior.

    Args:
        pairs: per-pair log-likelihoods of a program of T fixations.
        num_steps: L, the number of plan steps.
        t_s: sample times, shape ``(T,)``, seconds, increasing.
        tempo: the demonstration's median interval between item ends (s).
        roles: what each step looks at (``"object"``, ``"location"``), L entries;
            ``None``: every interval takes the object prior.
        params: the duration prior.
        options: free ends, minimum durations, per-fixation bonuses
            (:class:`~grounding.segmentation.segment_options.SegmentationOptions`;
            default: free ends, nothing else).

    Raises:
        InfeasibleSegmentation: no segmentation meets the constraints (too few
            fixations, an interval longer than ``max_ratio`` tempos).
    """
    free_ends, min_item_s = options.free_ends, options.min_item_s
    min_head_s, t0_s = options.min_head_s, options.t0_s
    item_bonus, trans_bonus = options.item_bonus, options.trans_bonus
    if not (tempo > 0 and math.isfinite(tempo)):
        raise InfeasibleSegmentation(f"tempo {tempo!r} s is not a positive duration")
    t_len = pairs.item.shape[0] + 1
    k_len = 2 * num_steps - 1
    if t_len < k_len:
        raise InfeasibleSegmentation(f"{t_len} fixations cannot fill {k_len} segments")
    zero = np.zeros(t_len)
    trans_b = zero if trans_bonus is None else trans_bonus
    c_t = np.concatenate([[0.0], np.cumsum(pairs.trans + trans_b[1:])])
    n_t = pairs.enters_trans + trans_b[1:]
    items = []
    for k in range(num_steps):
        bonus = zero if item_bonus is None else item_bonus[k]
        c_i = np.concatenate([[0.0], np.cumsum(pairs.item + bonus[1:])])
        items.append((c_i, pairs.enters_item + bonus[1:]))
    # latest start of an item that ends at b
    if min_item_s > 0:
        latest = np.searchsorted(t_s, t_s - min_item_s, side="right") - 1
    else:
        latest = np.arange(t_len)
    # head[a]: everything before item 0 when it starts at a, minus C_0[a]
    c0, n0 = items[0]
    head = np.full(t_len, _NEG)
    head[0] = 0.0
    tail = np.full(t_len, _NEG)
    tail[-1] = 0.0
    if free_ends:
        head[1:] = c_t[:-1] + n0 - c0[1:]
        tail[:-1] = n_t + c_t[-1] - c_t[1:]
        if min_head_s > 0:
            start_s = float(t_s[0]) if t0_s is None else t0_s
            head[t_s - start_s < min_head_s] = _NEG
    top_s = params.max_ratio * tempo
    earliest_prev = np.searchsorted(t_s, t_s - top_s, side="left")
    width = max(int(np.max(np.arange(t_len) - earliest_prev)), 2) + 1  # D = 0 .. width - 1
    width = min(width, t_len)
    # dt[b, D] = t_b - t_{b-D}; the prior per role
    t_win = _windows(t_s, width)
    with np.errstate(invalid="ignore"):
        dt = t_s[:, None] - t_win
    dt = np.where(np.isfinite(dt), dt, np.inf)
    prior = {
        role: interval_log_prior(dt, tempo, mean, sd, params)
        for role, mean, sd in (
            ("object", params.object_log_mean, params.object_log_sd),
            ("location", params.location_log_mean, params.location_log_sd),
        )
    }
    role_of = list(roles) if roles is not None else ["object"] * num_steps
    offsets = np.arange(width)
    # an item starting at a = b - o needs o >= b - latest(b); a transition needs D >= 2
    too_late = offsets[None, :] < (np.arange(t_len) - latest)[:, None]

    def run(
        c_tr: np.ndarray,
        n_tr: np.ndarray,
        per_item: list[tuple[np.ndarray, np.ndarray]],
        h: np.ndarray,
        tl: np.ndarray,
        viterbi: bool,
    ) -> tuple[float, list[np.ndarray], list[np.ndarray]]:
        acc = np.maximum.accumulate if viterbi else np.logaddexp.accumulate
        c_first = per_item[0][0]
        ends = acc(h)[np.maximum(latest, 0)] + c_first
        ends[latest < 0] = _NEG
        rows, picks = [ends], []
        for k in range(1, num_steps):
            c_i, n_i = per_item[k]
            g = np.full(t_len, _NEG)
            g[1:] = c_tr[:-1] + n_i - c_i[1:]  # an item starting at a >= 1
            g_win = np.array(_windows(g, width))
            g_win[too_late] = _NEG
            inner = acc(g_win, axis=1)  # inner[b, o]: starts b - o' for o' <= o
            f = np.full(t_len, _NEG)
            f[:-1] = rows[-1][:-1] + n_tr - c_tr[1:]
            f_win = _windows(f, width)  # f_win[b, D] = f[b - D]
            total = np.full((t_len, width), _NEG)
            total[:, 2:] = f_win[:, 2:] + prior[role_of[k]][:, 2:] + inner[:, :-2]
            if viterbi:
                best = np.argmax(total, axis=1)
                picks.append(best)
                ends = total[np.arange(t_len), best] + c_i
            else:
                with np.errstate(invalid="ignore"):
                    ends = np.logaddexp.reduce(total, axis=1) + c_i
            rows.append(ends)
        final = rows[-1] + tl
        if viterbi:
            return float(np.max(final)), rows, picks
        return float(np.logaddexp.reduce(final)), rows, picks

    best, rows, picks = run(c_t, n_t, items, head, tail, viterbi=True)
    if not np.isfinite(best):
        raise InfeasibleSegmentation(
            f"no split of {t_len} fixations into {k_len} segments has every interval "
            f"between item ends within {params.max_ratio:g} x the tempo {tempo:.2f} s"
        )
    log_z, _, _ = run(c_t, n_t, items, head, tail, viterbi=False)
    zeros = np.zeros(t_len - 1)
    c_zero = np.zeros(t_len)
    z_items = [(c_zero, zeros)] * num_steps
    h0 = np.where(np.isfinite(head), 0.0, _NEG)
    t0 = np.where(np.isfinite(tail), 0.0, _NEG)
    log_count, _, _ = run(c_zero, zeros, z_items, h0, t0, viterbi=False)
    bounds = np.zeros((k_len, 2), dtype=np.int64)
    end = int(np.argmax(rows[-1] + tail))
    for k in range(num_steps - 1, -1, -1):
        c_i, n_i = items[k]
        if k == 0:
            lim = int(latest[end])
            window = head[: lim + 1][::-1]
            start = lim - int(np.argmax(window))
            bounds[0] = (start, end)
            break
        d = int(picks[k - 1][end])
        prev = end - d
        lim = int(latest[end])
        cand = np.arange(prev + 2, lim + 1)
        g = c_t[cand - 1] + n_i[cand - 1] - c_i[cand]
        start = int(cand[::-1][np.argmax(g[::-1])])
        bounds[2 * k] = (start, end)
        bounds[2 * k - 1] = (prev + 1, start - 1)
        end = prev

    def no_backward() -> tuple[np.ndarray, np.ndarray]:
        raise GroundingError(
            "posterior memberships are not available with segmentation.durations "
            "(use the MAP estimate)"
        )

    return Segmentation(k_len, log_z - log_count, bounds, no_backward)


def interval_samples(
    t_s: np.ndarray, labels: np.ndarray, roles: Sequence[str]
) -> tuple[list[float], list[str]]:
    """The log intervals between consecutive labelled item ends, over the demo's tempo.

    Args:
        t_s: sample times, shape ``(T,)``, seconds.
        labels: per-sample step index (``>= 0``: that step's item) or a negative code.
        roles: what each step looks at.

    Returns:
        ``log(interval / tempo)`` of each step after the first whose item and the
        previous one are labelled, and the step's role.
    """
    steps = np.unique(labels[labels >= 0])
    ends = {int(s): float(t_s[np.flatnonzero(labels == s)[-1]]) for s in steps}
    pairs = [(k, ends[k] - ends[k - 1]) for k in sorted(ends) if k - 1 in ends]
    gaps = [g for _, g in pairs if g > 0]
    if len(gaps) < 2:
        return [], []
    tempo = float(np.median(gaps))
    out, out_roles = [], []
    for k, gap in pairs:
        if gap > 0 and k < len(roles):
            out.append(math.log(gap / tempo))
            out_roles.append(roles[k])
    return out, out_roles


def fit_durations(
    samples: Sequence[tuple[Sequence[float], Sequence[str]]], base: Durations
) -> Durations:
    """The duration prior's means and spreads, learnt from labelled demonstrations.

    Args:
        samples: per demonstration, :func:`interval_samples`.
        base: the prior whose other settings (outlier weight, range, weight) are kept.

    Raises:
        GlideError: fewer than two intervals of a role.
    """
    from perception.errors import GlideError

    update: dict[str, float] = {}
    for role in ("object", "location"):
        values = np.asarray(
            [v for logs, rs in samples for v, r in zip(logs, rs, strict=True) if r == role]
        )
        if values.size < 2:
            raise GlideError(f"fewer than 2 labelled intervals ending at a {role} look")
        update[f"{role}_log_mean"] = float(np.mean(values))
        update[f"{role}_log_sd"] = float(max(np.std(values), 0.05))
    return base.model_copy(update=update)


def with_durations(
    first: Segmentation,
    params: Durations,
    pairs: PairLogLik,
    num_steps: int,
    t_s: np.ndarray,
    roles: Sequence[str] | None,
    options: SegmentationOptions,
) -> Segmentation:
    """Segment again with the duration prior, the tempo taken from ``first``'s MAP.

    ``options``: those ``first`` was segmented with.

    ``params.iterations`` rounds, each re-estimating the tempo from the last MAP
    segmentation (unsupervised, from the gaze). Falls back to ``first`` when the
    plan has a single step or no split fits the prior (logged).
    """
    seg = first
    for _ in range(params.iterations):
        tempo = tempo_s(t_s, seg.map_bounds)
        if tempo is None or tempo <= 0:
            return seg
        try:
            seg = segment_with_durations(
                pairs,
                num_steps,
                t_s,
                tempo,
                roles,
                params,
                options,
            )
        except InfeasibleSegmentation as err:
            logger.warning("step durations: %s; the segmentation without them is kept", err)
            return seg
    return seg
