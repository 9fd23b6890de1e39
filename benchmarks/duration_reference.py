"""The step-duration prior's segmentation as it was computed before (the benchmark's baseline).

:func:`segment_with_durations` here is the former
:func:`grounding.priors.durations.segment_with_durations`, kept verbatim so that
``bench_duplo_speed.py`` measures against it in the same run and checks that the
groundings are the same: a Viterbi pass, a summing pass and a likelihood-free summing
pass, each a windowed log-sum-exp over ``(T, W)`` tables, on every call.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from grounding.errors import GroundingError, InfeasibleSegmentation
from grounding.model.likelihood import PairLogLik
from grounding.model.params import Durations
from grounding.priors.durations import FREE_ENDS, interval_log_prior
from grounding.segmentation.segment_chain import Segmentation
from grounding.segmentation.segment_options import SegmentationOptions

_NEG = -np.inf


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
    evidence: bool = True,
) -> Segmentation:
    """The MAP segmentation and evidence of the segment chain with a step-duration prior.

    The previous code path: three windowed passes over ``(T, W)`` tables, every one
    each call (``evidence`` is ignored: the evidence is always computed).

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
