"""From segment bounds to what a grounding reports: each fixation's segment, each item's weights."""

from __future__ import annotations

import numpy as np

from grounding.model.params import Trim
from grounding.segmentation.segment_chain import dominant_dwells


def labels_from_bounds(bounds: np.ndarray, t_len: int) -> np.ndarray:
    """Segment index of every fixation, shape ``(T,)``, from segment bounds ``(K, 2)``."""
    labels = np.zeros(t_len, dtype=np.int64)
    for k, (a, b) in enumerate(bounds):
        labels[int(a) : int(b) + 1] = k
    return labels


def item_weights(bounds: np.ndarray, xy: np.ndarray, trim: Trim | None) -> np.ndarray:
    """Item-segment weights (L, T) from all-segment bounds (K, 2).

    With ``trim``, only the main dwell of each segment counts (:func:`dominant_dwells`).
    """
    items = bounds[0::2]
    if trim is not None:
        return dominant_dwells(xy, items, choose=trim.choice)
    w = np.zeros((items.shape[0], xy.shape[0]))
    for j, (a, b) in enumerate(items):
        w[j, int(a) : int(b) + 1] = 1.0
    return w
