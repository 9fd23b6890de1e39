"""Pick looks: where a picked object is, from the one look at it in its segment.

On sparse real gaze (GAIPAT: about 20 Hz, half the samples lost while the head turns
down to the storage area) a pick segment often holds only two or three fixations: one
on the block, one already back on the assembly. Their mean lies between the two,
often tens of centimetres from either. The look at the block is the one that is
*not* explained by something else the demonstration already places:

1. fixations near a known place or near an instance a place step of the MAP plan
   looks at (the assembly, where the hand goes next) are taken for looks there and
   dropped from the pick's estimate (within ``exclude_m``);
2. what remains is split into dwells (consecutive fixations closer than ``step_m``,
   dwells whose medians lie within ``merge_m`` of each other joined), and the pick's
   instance comes from the last dwell holding at least ``min_share`` of the longest
   one's fixations (the look before the hand acts), never from a mean across dwells.

If nothing remains after step 1 the segment's own main dwell is kept. The plan and
its posterior are not changed: only the fixations each pick step's instance is
estimated from (:class:`~grounding.model.instances.SegmentSummary` weights).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from grounding.model.instances import InstanceBelief, SegmentSummary, instance_keys, summarise
from grounding.model.plan_protocol import Step

logger = logging.getLogger(__name__)


def dwell_groups(table_xy_m: np.ndarray, step_m: float, merge_m: float) -> list[np.ndarray]:
    """Dwells of consecutive fixations, in order of their last fixation.

    Args:
        table_xy_m: fixations of one segment, shape ``(n, 2)``, metres.
        step_m: largest step between consecutive fixations of one run (m).
        merge_m: runs whose medians lie closer than this are one dwell (m).

    Returns:
        Index arrays into ``table_xy_m`` (sorted), one per dwell, ordered by their
        last index.
    """
    n = table_xy_m.shape[0]
    if n == 0:
        return []
    steps = np.hypot(*np.diff(table_xy_m, axis=0).T) if n > 1 else np.zeros(0)
    runs = np.split(np.arange(n), np.flatnonzero(steps >= step_m) + 1)
    medians = np.array([np.median(table_xy_m[r], axis=0) for r in runs])
    # runs whose medians lie closer than merge_m, transitively: components of that
    # graph (a k-d tree's pairs, not every pair of runs: segments of thousands of runs)
    pairs = cKDTree(medians).query_pairs(merge_m, output_type="ndarray")
    if pairs.size:
        near = np.hypot(*(medians[pairs[:, 0]] - medians[pairs[:, 1]]).T) < merge_m
        pairs = pairs[near]
    graph = coo_matrix(
        (np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(runs), len(runs))
    )
    _, component = connected_components(graph, directed=False)
    groups: dict[int, list[np.ndarray]] = {}
    for c, r in zip(component.tolist(), runs, strict=True):
        groups.setdefault(c, []).append(r)
    dwells = [np.sort(np.concatenate(v)) for v in groups.values()]
    return sorted(dwells, key=lambda d: int(d[-1]))


def pick_look_weights(
    table_xy_m: np.ndarray,
    item_bounds: np.ndarray,
    picks: Sequence[int],
    elsewhere_m: np.ndarray,
    exclude_m: float,
    step_m: float = 0.025,
    merge_m: float = 0.03,
    min_share: float = 0.4,
) -> dict[int, np.ndarray]:
    """The fixations each pick step's instance is estimated from.

    Args:
        table_xy_m: fixations, shape ``(T, 2)``, metres.
        item_bounds: shape ``(L, 2)``: inclusive fixation index range of every
            step's item segment.
        picks: the steps that look at an object (the ones re-estimated).
        elsewhere_m: shape ``(P, 2)``: places the demonstration looks at for other
            reasons (known places, place steps' instances), metres.
        exclude_m: a fixation closer than this to one of ``elsewhere_m`` is not a
            look at the picked object (m).
        step_m: largest step inside a run (m).
        merge_m: largest distance between the medians of runs of one dwell (m).
        min_share: the chosen dwell is the last one holding at least this share
            of the longest dwell's fixations.

    Returns:
        Per pick step with a usable look, weights of shape ``(T,)`` (1 on the
        fixations of its look); steps left out keep their own estimate.
    """
    out: dict[int, np.ndarray] = {}
    for j in picks:
        a, b = int(item_bounds[j][0]), int(item_bounds[j][1])
        idx = np.arange(a, b + 1)
        xy = table_xy_m[idx]
        if elsewhere_m.size:
            gap = xy[:, None, :] - elsewhere_m[None, :, :]
            keep = np.hypot(gap[..., 0], gap[..., 1]).min(axis=1) >= exclude_m
            idx, xy = idx[keep], xy[keep]
        dwells = dwell_groups(xy, step_m, merge_m)
        if not dwells:
            continue
        most = max(len(d) for d in dwells)
        chosen = [d for d in dwells if len(d) >= min_share * most][-1]
        w = np.zeros(table_xy_m.shape[0])
        w[idx[chosen]] = 1.0
        out[j] = w
    return out


def with_pick_looks(
    steps: Sequence[Step],
    summary: SegmentSummary,
    instances: dict[tuple[str, int], InstanceBelief],
    table_xy_m: np.ndarray,
    item_bounds: np.ndarray,
    known_xy_m: np.ndarray,
    exclude_m: float,
    min_share: float = 0.4,
) -> SegmentSummary:
    """``summary`` with every pick step's weights replaced by its look (module doc).

    Args:
        steps: the MAP plan.
        summary: its item segments' summary.
        instances: the instances estimated from ``summary`` (place steps' instances
            are places looked at for other reasons).
        table_xy_m: fixations, shape ``(T, 2)``, metres.
        item_bounds: shape ``(L, 2)``, the MAP segmentation's item segments.
        known_xy_m: shape ``(P, 2)``: known places as gaze sees them (m).
        exclude_m: see :func:`pick_look_weights` (m).
        min_share: see :func:`pick_look_weights`.
    """
    keys = instance_keys(steps)
    placed = [instances[keys[j]].mean_m for j, s in enumerate(steps) if s.looks_at != "object"]
    elsewhere = np.concatenate(
        [np.asarray(known_xy_m, dtype=float).reshape(-1, 2), np.asarray(placed).reshape(-1, 2)]
    )
    picks = [j for j, s in enumerate(steps) if s.looks_at == "object"]
    looks = pick_look_weights(
        table_xy_m, item_bounds, picks, elsewhere, exclude_m, min_share=min_share
    )
    if not looks:
        return summary
    weights = summary.weights.copy()
    for j, w in looks.items():
        weights[j] = w
    return summarise(weights, table_xy_m)
