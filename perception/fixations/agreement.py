"""Agreement between two sets of fixations: event F1 and sample-level Cohen's kappa.

Used to measure a detector of :mod:`perception.fixations.detection` against a vendor's
own fixations on the same samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Agreement:
    """How well detected fixations match reference ones.

    Attributes:
        n_detected: detected fixations.
        n_reference: reference fixations.
        n_matched: one-to-one pairs whose intervals overlap with IoU >= the threshold.
        f1: event F1 (``2 * matched / (detected + reference)``; 1 if both are empty).
        kappa: Cohen's kappa of fixation / not-fixation over the samples.
    """

    n_detected: int
    n_reference: int
    n_matched: int
    f1: float
    kappa: float


def interval_iou(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Intersection over union of two time intervals (0 if disjoint)."""
    inter = min(a[1], b[1]) - max(a[0], b[0])
    if inter <= 0:
        return 0.0
    union = max(a[1], b[1]) - min(a[0], b[0])
    return float(inter / union) if union > 0 else 1.0


def match_events(
    detected: list[tuple[float, float]], reference: list[tuple[float, float]], min_iou: float
) -> int:
    """Count one-to-one matches between intervals, greedily by decreasing IoU.

    Args:
        detected: ``(start_s, end_s)`` intervals.
        reference: ``(start_s, end_s)`` intervals.
        min_iou: the least IoU a pair needs to count.

    Returns:
        The number of matched pairs.
    """
    pairs = []
    j0 = 0
    ref_sorted = sorted(range(len(reference)), key=lambda j: reference[j][0])
    for i, d in enumerate(detected):
        for j in ref_sorted[j0:]:
            r = reference[j]
            if r[0] > d[1]:
                break
            iou = interval_iou(d, r)
            if iou >= min_iou:
                pairs.append((iou, i, j))
    pairs.sort(reverse=True)
    used_d: set[int] = set()
    used_r: set[int] = set()
    for _, i, j in pairs:
        if i not in used_d and j not in used_r:
            used_d.add(i)
            used_r.add(j)
    return len(used_d)


def samples_in(t_s: np.ndarray, start_s: np.ndarray, end_s: np.ndarray) -> np.ndarray:
    """Which samples lie inside any ``[start, end]`` interval.

    Args:
        t_s: sample times, shape ``(N,)``, seconds, increasing.
        start_s: interval starts, shape ``(K,)``, seconds.
        end_s: interval ends, shape ``(K,)``, seconds.

    Returns:
        Boolean mask, shape ``(N,)``.
    """
    inside = np.zeros(t_s.shape, dtype=bool)
    a = np.searchsorted(t_s, start_s, side="left")
    b = np.searchsorted(t_s, end_s, side="right")
    for i, j in zip(a.tolist(), b.tolist(), strict=True):
        inside[i:j] = True
    return inside


def cohen_kappa(a: np.ndarray, b: np.ndarray) -> float:
    """Cohen's kappa of two boolean labellings of the same samples.

    Returns:
        kappa in ``[-1, 1]``; 1.0 when both labellings are identical and constant.
    """
    a = np.asarray(a, dtype=bool)
    b = np.asarray(b, dtype=bool)
    n = a.size
    if n == 0:
        return float("nan")
    observed = float(np.mean(a == b))
    pa, pb = float(a.mean()), float(b.mean())
    expected = pa * pb + (1 - pa) * (1 - pb)
    if expected >= 1.0:
        return 1.0 if observed == 1.0 else 0.0
    return (observed - expected) / (1 - expected)


def agreement(
    t_s: np.ndarray,
    detected_start_s: np.ndarray,
    detected_end_s: np.ndarray,
    reference_start_s: np.ndarray,
    reference_end_s: np.ndarray,
    min_iou: float = 0.5,
) -> Agreement:
    """Event F1 at ``min_iou`` and sample kappa of detected against reference fixations.

    Args:
        t_s: the samples both labellings cover, shape ``(N,)``, seconds.
        detected_start_s: shape ``(K,)``, seconds.
        detected_end_s: shape ``(K,)``, seconds.
        reference_start_s: shape ``(M,)``, seconds.
        reference_end_s: shape ``(M,)``, seconds.
        min_iou: the least interval IoU for a match.

    Returns:
        The :class:`Agreement`.
    """
    det = list(zip(detected_start_s.tolist(), detected_end_s.tolist(), strict=True))
    ref = list(zip(reference_start_s.tolist(), reference_end_s.tolist(), strict=True))
    matched = match_events(det, ref, min_iou)
    total = len(det) + len(ref)
    f1 = 1.0 if total == 0 else 2.0 * matched / total
    kappa = cohen_kappa(
        samples_in(t_s, detected_start_s, detected_end_s),
        samples_in(t_s, reference_start_s, reference_end_s),
    )
    return Agreement(len(det), len(ref), matched, f1, kappa)
