"""Per-pair log-likelihoods of a fixation program (paper eqs. 3-5 and GLIDE's variant)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grounding.model.params import LikelihoodParams


@dataclass(frozen=True)
class PairLogLik:
    """Log-likelihood of each consecutive pair under each segment type.

    Attributes:
        item: shape ``(T-1,)``: pair ``(i, i+1)`` inside an item segment.
        trans: shape ``(T-1,)``: inside a transition segment.
        enters_item: shape ``(T-1,)``: the pair crosses into an item segment.
        enters_trans: shape ``(T-1,)``: the pair crosses into a transition.
    """

    item: np.ndarray
    trans: np.ndarray
    enters_item: np.ndarray
    enters_trans: np.ndarray


def _log_exp_density(d: np.ndarray, mean: float) -> np.ndarray:
    return np.asarray(-np.log(mean) - d / mean)


def pair_loglik(table_xy_m: np.ndarray, d_max_m: float, params: LikelihoodParams) -> PairLogLik:
    """Log-likelihoods of every consecutive pair of fixations.

    Args:
        table_xy_m: fixations, shape ``(T, 2)``, metres.
        d_max_m: D_max, the table's diameter or diagonal (metres).
        params: the likelihood.

    Returns:
        The :class:`PairLogLik` arrays, each of shape ``(T-1,)``.
    """
    d = np.linalg.norm(np.diff(table_xy_m, axis=0), axis=1)
    item = _log_exp_density(d, params.lambda_m_m)
    if params.outlier_weight > 0:
        item = np.logaddexp(
            np.log1p(-params.outlier_weight) + item,
            np.log(params.outlier_weight / d_max_m),
        )
    if params.kind == "paper":
        trans = _log_exp_density(np.maximum(d_max_m - d, 0.0), params.lambda_s_m)
    else:
        trans = _log_exp_density(d, params.lambda_s_m)
        if params.jump_weight > 0:
            trans = np.logaddexp(
                np.log1p(-params.jump_weight) + trans, np.log(params.jump_weight / d_max_m)
            )
    if params.glance_weight > 0:
        trans = np.logaddexp(
            np.log1p(-params.glance_weight) + trans,
            np.log(params.glance_weight) + item,
        )
    if params.kind == "paper":
        zero = np.zeros_like(d)
        return PairLogLik(item, trans, zero, zero)
    # A pair entering a segment is a jump: the transition density emits it.
    return PairLogLik(item, trans, trans, trans)


def per_second_weight(t_s: np.ndarray, rate_hz: float) -> float:
    """The weight of one pair of fixations (or one fixation) counted per second at ``rate_hz``.

    The program's median sampling interval (s) times ``rate_hz``: 2 at 30 Hz, 1 at 60 Hz
    (also within 5% of it: timing jitter), one weight for the whole program.

    Args:
        t_s: sample times, shape ``(T,)``, seconds.
        rate_hz: the rate the per-pair statistics are for (samples per second).
    """
    if t_s.shape[0] < 2:
        return 1.0
    weight = float(np.median(np.diff(t_s))) * rate_hz
    return 1.0 if abs(weight - 1.0) < 0.05 else weight


def per_second(pairs: PairLogLik, t_s: np.ndarray, rate_hz: float) -> PairLogLik:
    """The pair log-likelihoods weighted to count per second of gaze, as at ``rate_hz``.

    The per-pair statistics hold at ``rate_hz`` (60 Hz: the paper's tracker); a program
    sampled more slowly has fewer pairs per second of the same behaviour, so its
    evidence would weigh less against the model's priors, which are in seconds
    (durations of looks and glances). Each pair is weighted by the program's median
    sampling interval times ``rate_hz`` (2 at 30 Hz, 1 at 60 Hz), one weight for the
    whole program so that a gap of missing samples does not weigh more.

    Args:
        pairs: the per-pair log-likelihoods of a program of T fixations.
        t_s: its sample times, shape ``(T,)``, seconds.
        rate_hz: the rate the per-pair statistics are for (samples per second).

    Returns:
        The weighted :class:`PairLogLik` (``pairs`` itself when the weight is 1).
    """
    weight = per_second_weight(t_s, rate_hz)
    if weight == 1.0:
        return pairs
    return PairLogLik(
        pairs.item * weight,
        pairs.trans * weight,
        pairs.enters_item * weight,
        pairs.enters_trans * weight,
    )
