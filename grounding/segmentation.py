"""Exact inference over segment boundaries: forward-backward on the segment chain.

A plan of L steps splits the fixation program into ``K = 2L - 1`` contiguous,
non-empty segments: item, transition, item, ..., item. With ``free_ends`` the
person may also look around before the first item and after the last one: two
optional (possibly empty) transition-like segments at the ends; without it, as in
the paper, the first item starts at the first fixation and the last ends at the
last one.

With a uniform prior over all such segmentations and a likelihood that factorises
over consecutive pairs (:mod:`grounding.likelihood`), the posterior over
boundaries is exact in ``O(T K)``: each of the K forward and backward passes is a
cumulative log-sum-exp over the T fixations (vectorised), rather than a loop over
samples.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from math import lgamma

import numpy as np

from grounding.likelihood import PairLogLik

_NEG = -np.inf


@dataclass(frozen=True)
class Segmentation:
    """The posterior over segmentations for one plan length.

    Attributes:
        num_segments: K = 2L - 1.
        log_evidence: ``log p(F | L)`` under the uniform segmentation prior.
        start_prob: shape ``(K, T)``: ``P(segment k starts at fixation a)``.
        end_prob: shape ``(T,)``: ``P(the last segment ends at fixation b)``.
        map_bounds: shape ``(K, 2)``: MAP segmentation, inclusive ``[start, end]``
            fixation indices of each segment.
    """

    num_segments: int
    log_evidence: float
    start_prob: np.ndarray
    end_prob: np.ndarray
    map_bounds: np.ndarray

    def membership(self) -> np.ndarray:
        """``P(fixation i belongs to segment k)``, shape ``(K, T)``."""
        started = np.cumsum(self.start_prob, axis=1)  # P(s_k <= i)
        ended = np.concatenate([[0.0], np.cumsum(self.end_prob)[:-1]])  # P(e_last < i)
        after = np.vstack([started[1:], ended[None, :]])
        return np.clip(started - after, 0.0, 1.0)


def _log_cumsumexp(x: np.ndarray) -> np.ndarray:
    return np.asarray(np.logaddexp.accumulate(x))


def _running_argmax(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    best = np.maximum.accumulate(x)
    idx = np.arange(x.shape[0])
    arg = np.maximum.accumulate(np.where(x >= best, idx, 0))
    return best, arg


def segment(
    pairs: PairLogLik,
    num_steps: int,
    free_ends: bool = False,
    t_s: np.ndarray | None = None,
    min_item_s: float = 0.0,
    normalise: bool = True,
) -> Segmentation:
    """The exact posterior over the 2L-1 segments of a fixation program.

    Args:
        pairs: per-pair log-likelihoods of a program of T fixations.
        num_steps: L, the number of plan steps.
        free_ends: allow a look-around before the first and after the last item.
        t_s: sample times, shape ``(T,)``, seconds (needed with ``min_item_s``).
        min_item_s: an item segment lasts at least this long (first to last
            fixation); shorter looks can only be glances inside a transition.
        normalise: divide by the number of admissible segmentations (the uniform
            prior); with ``False`` the evidence is the plain sum.

    Returns:
        The :class:`Segmentation`.

    Raises:
        ValueError: fewer fixations than segments.
    """
    n_pairs = pairs.item.shape[0]
    t_len = n_pairs + 1
    k_len = 2 * num_steps - 1
    if t_len < k_len:
        raise ValueError(f"{t_len} fixations cannot fill {k_len} segments")
    within = [pairs.item if k % 2 == 0 else pairs.trans for k in range(k_len)]
    enters = [pairs.enters_item if k % 2 == 0 else pairs.enters_trans for k in range(k_len)]
    cum = [np.concatenate([[0.0], np.cumsum(w)]) for w in within]  # W_k, shape (T,)
    cum_t = np.concatenate([[0.0], np.cumsum(pairs.trans)])
    idx = np.arange(t_len)
    if min_item_s > 0:
        if t_s is None:
            raise ValueError("min_item_s needs t_s")
        # latest start for an item ending at b; earliest end for one starting at a
        latest = np.searchsorted(t_s, t_s - min_item_s, side="right") - 1
        earliest = np.searchsorted(t_s, t_s + min_item_s, side="left")
    else:
        latest, earliest = idx, idx

    def at_latest(acc: np.ndarray, k: int) -> np.ndarray:
        if k % 2 or min_item_s <= 0:
            return acc
        out = np.full(t_len, _NEG)
        ok = latest >= 0
        out[ok] = acc[latest[ok]]
        return out

    def at_earliest(acc_rev: np.ndarray, k: int) -> np.ndarray:
        if k % 2 or min_item_s <= 0:
            return acc_rev
        out = np.full(t_len, _NEG)
        ok = earliest < t_len
        out[ok] = acc_rev[earliest[ok]]
        return out

    def argmax_at_latest(
        best: np.ndarray, arg: np.ndarray, k: int
    ) -> tuple[np.ndarray, np.ndarray]:
        if k % 2 or min_item_s <= 0:
            return best, arg
        ok = latest >= 0
        b2 = np.full(t_len, _NEG)
        a2 = np.zeros(t_len, dtype=np.int64)
        b2[ok] = best[latest[ok]]
        a2[ok] = arg[latest[ok]]
        return b2, a2

    # head[a]: score of everything before segment 0 when it starts at a (minus W_0[a]).
    head = np.full(t_len, _NEG)
    head[0] = 0.0
    # tail[b]: score of everything after the last segment when it ends at b.
    tail = np.full(t_len, _NEG)
    tail[-1] = 0.0
    if free_ends:
        head[1:] = cum_t[:-1] + enters[0] - cum[0][1:]
        tail[:-1] = pairs.enters_trans + cum_t[-1] - cum_t[1:]
    else:
        head[1:] = _NEG

    fwd = np.full((k_len, t_len), _NEG)
    vit = np.full((k_len, t_len), _NEG)
    arg = np.zeros((k_len, t_len), dtype=np.int64)
    fwd[0] = cum[0] + at_latest(_log_cumsumexp(head), 0)
    best0, arg[0] = argmax_at_latest(*_running_argmax(head), 0)
    vit[0] = cum[0] + best0
    for k in range(1, k_len):
        g = np.full(t_len, _NEG)
        g[1:] = fwd[k - 1, :-1] + enters[k] - cum[k][1:]
        fwd[k] = cum[k] + at_latest(_log_cumsumexp(g), k)
        gv = np.full(t_len, _NEG)
        gv[1:] = vit[k - 1, :-1] + enters[k] - cum[k][1:]
        best, arg[k] = argmax_at_latest(*_running_argmax(gv), k)
        vit[k] = cum[k] + best
    last = k_len - 1
    log_z = float(np.logaddexp.reduce(fwd[last] + tail))

    bwd = np.full((k_len, t_len), _NEG)
    bwd[last] = -cum[last] + at_earliest(_log_cumsumexp((cum[last] + tail)[::-1])[::-1], last)
    for k in range(last - 1, -1, -1):
        h = np.full(t_len, _NEG)
        h[:-1] = cum[k][:-1] + enters[k + 1] + bwd[k + 1, 1:]
        bwd[k] = -cum[k] + at_earliest(_log_cumsumexp(h[::-1])[::-1], k)

    start_prob = np.zeros((k_len, t_len))
    start_prob[0] = np.exp(head + cum[0] + bwd[0] - log_z)
    for k in range(1, k_len):
        logp = np.full(t_len, _NEG)
        logp[1:] = fwd[k - 1, :-1] + enters[k] + bwd[k, 1:] - log_z
        start_prob[k] = np.exp(logp)
    end_prob = np.exp(fwd[last] + tail - log_z)

    bounds = np.zeros((k_len, 2), dtype=np.int64)
    end = int(np.argmax(vit[last] + tail))
    for k in range(last, -1, -1):
        start = int(arg[k, end])
        bounds[k] = (start, end)
        end = start - 1
    # Uniform prior over the admissible segmentations: their number is the
    # partition function of the same recursion with every likelihood set to 0.
    if not normalise:
        log_prior = 0.0
    elif min_item_s > 0:
        log_prior = -_log_count(head > _NEG, tail > _NEG, k_len, at_latest)
    else:
        n_seg = k_len + 2 if free_ends else k_len
        n_total = t_len + 2 if free_ends else t_len
        log_prior = -_log_binom(n_total - 1, n_seg - 1)
    return Segmentation(k_len, log_z + log_prior, start_prob, end_prob, bounds)


def _log_count(
    head_ok: np.ndarray,
    tail_ok: np.ndarray,
    k_len: int,
    at_latest: Callable[[np.ndarray, int], np.ndarray],
) -> float:
    """Log of the number of admissible segmentations (the forward pass, all scores 0)."""
    t_len = head_ok.shape[0]
    fwd = at_latest(_log_cumsumexp(np.where(head_ok, 0.0, _NEG)), 0)
    for k in range(1, k_len):
        g = np.full(t_len, _NEG)
        g[1:] = fwd[:-1]
        fwd = at_latest(_log_cumsumexp(g), k)
    return float(np.logaddexp.reduce(np.where(tail_ok, fwd, _NEG)))


def _log_binom(n: int, k: int) -> float:
    return lgamma(n + 1) - lgamma(k + 1) - lgamma(n - k + 1)
