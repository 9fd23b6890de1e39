"""Instances: which plan steps look at the same physical thing, and where it is.

A symbol that has not moved is one instance in every step that looks at it (the
building area in every place step, a bin in every drop into it). An action that
moves its object (``Step.moves``) makes a new instance of that object: where it is
afterwards. Instances are keyed ``(symbol, version)``; version 0 is where the
symbol was at the start.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from grounding.model.plan_protocol import Step

InstanceKey = tuple[str, int]


def instance_keys(steps: Sequence[Step]) -> list[InstanceKey]:
    """The instance each step looks at.

    Args:
        steps: a plan.

    Returns:
        One ``(symbol, version)`` per step.
    """
    versions: dict[str, int] = {}
    keys = []
    for step in steps:
        keys.append((step.item, versions.get(step.item, 0)))
        if step.moves:
            versions[step.object] = versions.get(step.object, 0) + 1
    return keys


def key_name(key: InstanceKey) -> str:
    """``blue-1`` for version 0, ``blue-1@2`` for later versions."""
    symbol, version = key
    return symbol if version == 0 else f"{symbol}@{version}"


@dataclass(frozen=True)
class SegmentSummary:
    """Item segments of a fixation program, one per plan step.

    Attributes:
        weights: shape ``(L, T)``: weight of each fixation in each step's segment.
        mean_m: shape ``(L, 2)``: weighted mean of each segment (metres).
        var_m2: shape ``(L,)``: mean per-axis variance of each segment (m²).
        n_eff: shape ``(L,)``: effective number of fixations of each segment.
        second_m2: shape ``(L, 2)``: weighted mean of the squared coordinates (m²).
    """

    weights: np.ndarray
    mean_m: np.ndarray
    var_m2: np.ndarray
    n_eff: np.ndarray
    second_m2: np.ndarray


def summarise(weights: np.ndarray, table_xy_m: np.ndarray) -> SegmentSummary:
    """Weighted mean and spread of each item segment.

    Args:
        weights: shape ``(L, T)``, non-negative.
        table_xy_m: fixations, shape ``(T, 2)``, metres.
    """
    n_eff = weights.sum(axis=1)
    safe = np.maximum(n_eff, 1e-12)[:, None]
    mean = weights @ table_xy_m / safe
    second = weights @ (table_xy_m**2) / safe
    var = np.maximum((second - mean**2).mean(axis=1), 0.0)
    return SegmentSummary(weights, mean, var, n_eff, second)


@dataclass(frozen=True)
class InstanceBelief:
    """Where one instance is.

    Attributes:
        key: ``(symbol, version)``.
        mean_m: shape ``(2,)``, metres, table frame.
        cov_m2: shape ``(2, 2)``, diagonal, m².
        n_fixations: effective number of supporting fixations.
        steps: indices of the plan steps that look at it.
    """

    key: InstanceKey
    mean_m: np.ndarray
    cov_m2: np.ndarray
    n_fixations: float
    steps: tuple[int, ...]


#: Variance floor of an instance belief (1 mm standard deviation), m².
VAR_FLOOR_M2 = 1e-6


def beliefs(
    steps: Sequence[Step],
    summary: SegmentSummary,
    table_xy_m: np.ndarray,
    tower_drift: bool = False,
) -> dict[InstanceKey, InstanceBelief]:
    """A diagonal Gaussian per instance from the fixations of its steps' segments.

    With ``tower_drift``, an instance looked at in several place-like steps (the item
    is the location) is fitted as ``m_j = mu + level_j * delta``: each placement
    raises the tower, and fixations on its top, projected on the table, drift along
    the view direction. ``mu`` is the base; ``level_j`` counts earlier placements.

    Args:
        steps: the plan.
        summary: its item segments.
        table_xy_m: fixations, shape ``(T, 2)``, metres.
        tower_drift: fit the drift per level.
    """
    groups: dict[InstanceKey, list[int]] = {}
    for j, key in enumerate(instance_keys(steps)):
        groups.setdefault(key, []).append(j)
    # Per-segment sums (weight, first and second moments) are all a group needs; plain
    # floats, as groups are a handful of steps.
    n_seg = summary.n_eff.tolist()
    means = summary.mean_m.tolist()
    sum1 = (summary.mean_m * summary.n_eff[:, None]).tolist()
    sum2 = (summary.second_m2 * summary.n_eff[:, None]).tolist()
    out = {}
    for key, idx in groups.items():
        n = sum(n_seg[j] for j in idx)
        if n <= 0:
            mean = [sum(means[j][a] for j in idx) / len(idx) for a in (0, 1)]
            var = [0.05**2, 0.05**2]
        else:
            mean = [sum(sum1[j][a] for j in idx) / n for a in (0, 1)]
            var = [sum(sum2[j][a] for j in idx) / n - mean[a] ** 2 for a in (0, 1)]
        placing = [j for j in idx if steps[j].looks_at == "location"]
        if tower_drift and len(placing) >= 3 and len(placing) == len(idx):
            mean, var = _drift_fit(idx, n_seg, means, sum1, sum2)
        cov = np.diag(np.maximum(var, VAR_FLOOR_M2))
        out[key] = InstanceBelief(key, np.asarray(mean, dtype=float), cov, n, tuple(idx))
    return out


def _drift_fit(
    idx: list[int],
    n_seg: list[float],
    means: list[list[float]],
    sum1: list[list[float]],
    sum2: list[list[float]],
) -> tuple[list[float], list[float]]:
    """Base and per-axis variance of ``m_j = mu + level_j * delta`` (levels 0, 1, ...).

    Weighted least squares of the segment means on the level (weights: the segments'
    fixation counts), in closed form; the variance is that of the fixations about
    their level's centre.
    """
    w = [max(n_seg[j], 1e-9) for j in idx]
    levels = range(len(idx))
    s0 = sum(w)
    s1 = sum(wj * lv for wj, lv in zip(w, levels, strict=False))
    s2 = sum(wj * lv * lv for wj, lv in zip(w, levels, strict=False))
    det = s0 * s2 - s1 * s1
    n = max(sum(n_seg[j] for j in idx), 1e-12)
    base, var = [0.0, 0.0], [0.0, 0.0]
    for a in (0, 1):
        ty = sum(wj * means[j][a] for wj, j in zip(w, idx, strict=True))
        tly = sum(wj * lv * means[j][a] for wj, lv, j in zip(w, levels, idx, strict=False))
        mu = (s2 * ty - s1 * tly) / det
        delta = (s0 * tly - s1 * ty) / det
        # sum_j sum_i w_ji (x_i - c_j)^2 with c_j = mu + level_j * delta
        sq = 0.0
        for lv, j in zip(levels, idx, strict=False):
            c = mu + lv * delta
            sq += sum2[j][a] - 2 * c * sum1[j][a] + n_seg[j] * c * c
        base[a], var[a] = mu, sq / n
    return base, var
