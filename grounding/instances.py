"""Instances: which plan steps look at the same physical thing, and where it is.

A symbol that has not moved is one instance in every step that looks at it (the
building area in every place step, a bin in every drop into it). An action that
moves its object (``Step.moves``) makes a new instance of that object: where it is
afterwards. Instances are keyed ``(symbol, version)``; version 0 is where the
symbol was at the start.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from grounding.plans import Step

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
    """

    weights: np.ndarray
    mean_m: np.ndarray
    var_m2: np.ndarray
    n_eff: np.ndarray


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
    if n < 3:
        return np.ones(n, dtype=bool)
    steps = np.linalg.norm(np.diff(table_xy_m, axis=0), axis=1)
    run_id = np.concatenate([[0], np.cumsum(steps >= step_m)])
    n_runs = int(run_id[-1]) + 1
    if n_runs == 1:
        return np.ones(n, dtype=bool)
    sizes = np.bincount(run_id, minlength=n_runs)
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    medians = np.array(
        [np.median(table_xy_m[a : a + c], axis=0) for a, c in zip(starts, sizes, strict=True)]
    )
    near = np.linalg.norm(medians[:, None, :] - medians[None, :, :], axis=2) < merge_m
    totals = near.astype(np.int64) @ sizes
    best = int(np.argmax(totals))
    if choose == "last":
        best = int(np.flatnonzero(totals >= min_share * totals[best])[-1])
    return np.asarray(near[best][run_id])


def summarise(weights: np.ndarray, table_xy_m: np.ndarray) -> SegmentSummary:
    """Weighted mean and spread of each item segment.

    Args:
        weights: shape ``(L, T)``, non-negative.
        table_xy_m: fixations, shape ``(T, 2)``, metres.
    """
    n_eff = weights.sum(axis=1)
    safe = np.maximum(n_eff, 1e-12)[:, None]
    mean = weights @ table_xy_m / safe
    sq = weights @ (table_xy_m**2) / safe - mean**2
    var = np.maximum(sq.mean(axis=1), 0.0)
    return SegmentSummary(weights, mean, var, n_eff)


class GroupEvidence:
    """Log marginal likelihood of the segment means that one instance explains.

    Each look ``j`` at an instance at ``mu`` gives a segment mean
    ``m_j ~ N(mu, v_j I)`` with ``v_j = revisit_sigma² + var_j / n_j``, and ``mu`` is
    uniform over the table (density ``1 / area``). Integrating ``mu`` out:
    ``log(1/area) + sum_j log N-terms``, in closed form.
    """

    def __init__(self, summary: SegmentSummary, revisit_sigma_m: float, area_m2: float) -> None:
        self.mean_m = summary.mean_m
        self.v = revisit_sigma_m**2 + summary.var_m2 / np.maximum(summary.n_eff, 1.0)
        self.log_uniform = -math.log(area_m2)
        self._cache: dict[tuple[int, ...], float] = {(): 0.0}

    def __call__(self, group: tuple[int, ...]) -> float:
        """Log marginal of the steps in ``group`` (step indices) sharing one instance."""
        found = self._cache.get(group)
        if found is not None:
            return found
        if len(group) == 1:
            value = self.log_uniform
        else:
            idx = list(group)
            w = 1.0 / self.v[idx]
            m = self.mean_m[idx]
            total = float(w.sum())
            centre = (w[:, None] * m).sum(axis=0) / total
            sq = float((w * ((m - centre) ** 2).sum(axis=1)).sum())
            value = (
                self.log_uniform
                - float(np.log(2 * math.pi * self.v[idx]).sum())
                + math.log(2 * math.pi / total)
                - 0.5 * sq
            )
        self._cache[group] = value
        return value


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
    out = {}
    for key, idx in groups.items():
        w = summary.weights[idx].sum(axis=0)
        n = float(w.sum())
        if n <= 0:
            mean = summary.mean_m[idx].mean(axis=0)
            var = np.full(2, 0.05**2)
        else:
            mean = w @ table_xy_m / n
            var = w @ (table_xy_m - mean) ** 2 / n
        placing = [j for j in idx if steps[j].looks_at == "location"]
        if tower_drift and len(placing) >= 3 and len(placing) == len(idx):
            levels = np.arange(len(idx), dtype=float)
            wj = np.maximum(summary.n_eff[idx], 1e-9)
            design = np.stack([np.ones_like(levels), levels], axis=1)
            sw = np.sqrt(wj)[:, None]
            coef, *_ = np.linalg.lstsq(design * sw, summary.mean_m[idx] * sw, rcond=None)
            mean = coef[0]
            sq = np.zeros(2)
            for j, level in zip(idx, levels, strict=True):
                resid = table_xy_m - level * coef[1] - mean
                sq += summary.weights[j] @ resid**2
            var = sq / max(n, 1e-12)
        cov = np.diag(np.maximum(var, VAR_FLOOR_M2))
        out[key] = InstanceBelief(key, np.asarray(mean, dtype=float), cov, n, tuple(idx))
    return out
