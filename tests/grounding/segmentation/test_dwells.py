"""The main dwell of each item segment: every run pair at once, or a few rows at a time."""

from __future__ import annotations

import numpy as np
import pytest

import grounding.segmentation.segment_chain as segmentation
from grounding.segmentation.segment_chain import dominant_dwells


def _all_pairs(xy: np.ndarray, items: np.ndarray, choose: str) -> np.ndarray:
    """The direct definition: every pair of runs compared at once (small programs)."""
    step_m, merge_m, min_share = 0.025, 0.03, 0.4
    lengths = items[:, 1] - items[:, 0] + 1
    seg = np.repeat(np.arange(len(items)), lengths)
    idx = np.concatenate([np.arange(a, b + 1) for a, b in items])
    pts = xy[idx]
    new_run = np.concatenate(
        [[True], (np.hypot(*np.diff(pts, axis=0).T) >= step_m) | (np.diff(seg) != 0)]
    )
    run_id = np.cumsum(new_run) - 1
    starts = np.flatnonzero(new_run)
    sizes = np.diff(np.append(starts, len(idx)))
    medians = np.array([np.median(pts[run_id == r], axis=0) for r in range(len(starts))])
    run_seg = seg[starts]
    gap = medians[:, None, :] - medians[None, :, :]
    near = (np.hypot(gap[..., 0], gap[..., 1]) < merge_m) & (run_seg[:, None] == run_seg[None, :])
    totals = near.astype(np.int64) @ sizes
    weights = np.zeros((len(items), xy.shape[0]))
    for k in range(len(items)):
        runs = np.flatnonzero(run_seg == k)
        most = totals[runs].max()
        if choose == "longest":
            best = runs[np.flatnonzero(totals[runs] == most)[0]]
        else:
            best = runs[np.flatnonzero(totals[runs] >= min_share * most)[-1]]
        keep = near[best, run_id] | (lengths[seg] < 3)
        weights[k, idx[(seg == k) & keep]] = 1.0
    return weights


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("choose", ["longest", "last"])
@pytest.mark.parametrize("pairs_at_once", [7, 1_000_000])
def test_rows_at_a_time_equal_all_pairs(
    monkeypatch: pytest.MonkeyPatch, seed: int, choose: str, pairs_at_once: int
) -> None:
    monkeypatch.setattr(segmentation, "_PAIRS_AT_ONCE", pairs_at_once)
    rng = np.random.default_rng(seed)
    t_len = 600
    xy = np.cumsum(rng.normal(0.0, 0.01, (t_len, 2)), axis=0)
    xy += np.cumsum((rng.random(t_len) < 0.05)[:, None] * rng.normal(0.0, 0.05, (t_len, 2)), axis=0)
    cuts = np.sort(rng.choice(np.arange(1, t_len), 7, replace=False))
    edges = np.concatenate([[0], cuts, [t_len]])
    items = np.array([[edges[2 * j], edges[2 * j + 1] - 1] for j in range(4)])
    np.testing.assert_array_equal(
        dominant_dwells(xy, items, choose=choose), _all_pairs(xy, items, choose)
    )


def test_an_item_of_many_runs_fits_in_memory() -> None:
    # every sample its own run: all pairs at once would be 40,000^2 comparisons (38 GB)
    rng = np.random.default_rng(0)
    xy = np.cumsum(rng.normal(0.0, 0.03, (40_000, 2)), axis=0)
    weights = dominant_dwells(xy, np.array([[0, 39_999]]))
    assert 0 < weights.sum() < 40_000
