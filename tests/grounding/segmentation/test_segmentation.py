"""The exact segment posterior equals brute-force enumeration of every segmentation."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from grounding.errors import InfeasibleSegmentation
from grounding.model.likelihood import PairLogLik, pair_loglik
from grounding.model.params import PAPER, ROBUST, LikelihoodParams
from grounding.segmentation.segment_chain import segment
from grounding.segmentation.segment_options import SegmentationOptions


def score_of(pl: PairLogLik, bounds: list[list[int]], t_len: int) -> float:
    p0, q = bounds[0][0], bounds[-1][1]
    score = 0.0
    if p0 > 0:
        score += pl.trans[: p0 - 1].sum() + pl.enters_item[p0 - 1]
    for k, (a, b) in enumerate(bounds):
        within = pl.item if k % 2 == 0 else pl.trans
        enters = pl.enters_item if k % 2 == 0 else pl.enters_trans
        score += within[a:b].sum() + (enters[a - 1] if k else 0.0)
    if q < t_len - 1:
        score += pl.enters_trans[q] + pl.trans[q + 1 :].sum()
    return float(score)


def brute_force(
    pl: PairLogLik,
    t_s: np.ndarray,
    k_len: int,
    free: bool,
    min_item_s: float,
    min_head_s: float = 0.0,
) -> tuple[float, list[list[int]], np.ndarray]:
    t_len = t_s.shape[0]
    found = []
    for p0 in range(t_len) if free else [0]:
        if t_s[p0] - t_s[0] < min_head_s:
            continue
        for q in range(t_len) if free else [t_len - 1]:
            if q - p0 + 1 < k_len:
                continue
            for cuts in itertools.combinations(range(p0 + 1, q + 1), k_len - 1):
                starts = [p0, *cuts]
                ends = [c - 1 for c in cuts] + [q]
                if any(t_s[ends[k]] - t_s[starts[k]] < min_item_s for k in range(0, k_len, 2)):
                    continue
                score = 0.0
                if p0 > 0:
                    score += pl.trans[: p0 - 1].sum() + pl.enters_item[p0 - 1]
                for k, (a, b) in enumerate(zip(starts, ends, strict=True)):
                    within = pl.item if k % 2 == 0 else pl.trans
                    enters = pl.enters_item if k % 2 == 0 else pl.enters_trans
                    score += within[a:b].sum() + (enters[a - 1] if k else 0.0)
                if q < t_len - 1:
                    score += pl.enters_trans[q] + pl.trans[q + 1 :].sum()
                found.append((score, starts, ends))
    scores = np.array([f[0] for f in found])
    log_z = float(np.logaddexp.reduce(scores))
    member = np.zeros((k_len, t_len))
    for score, starts, ends in found:
        for k in range(k_len):
            member[k, starts[k] : ends[k] + 1] += math.exp(score - log_z)
    best = max(found, key=lambda f: f[0])
    return (
        log_z - math.log(len(found)),
        [list(x) for x in zip(best[1], best[2], strict=True)],
        member,
    )


@pytest.mark.parametrize(
    "params",
    [PAPER.likelihood, ROBUST.likelihood, LikelihoodParams(kind="step")],
    ids=["paper", "robust", "step"],
)
@pytest.mark.parametrize("free", [False, True])
@pytest.mark.parametrize("min_item_s", [0.0, 0.07])
@pytest.mark.parametrize("steps", [2, 3])
def test_matches_brute_force(
    params: LikelihoodParams, free: bool, min_item_s: float, steps: int
) -> None:
    rng = np.random.default_rng(steps)
    xy = np.concatenate(
        [
            rng.normal([0.2, 0.0], 0.05, (2, 2)),
            rng.normal([0.0, 0.0], 0.005, (4, 2)),
            rng.normal([0.3, 0.0], 0.05, (2, 2)),
            rng.normal([0.3, 0.3], 0.005, (3, 2)),
            rng.normal([0.1, 0.1], 0.05, (2, 2)),
        ]
    )
    t_s = np.cumsum(rng.uniform(0.01, 0.05, xy.shape[0]))
    pl = pair_loglik(xy, 1.2, params)
    seg = segment(pl, steps, t_s, SegmentationOptions(free_ends=free, min_item_s=min_item_s))
    log_ev, best, member = brute_force(pl, t_s, 2 * steps - 1, free, min_item_s)
    assert seg.log_evidence == pytest.approx(log_ev, abs=1e-9)
    # the MAP may differ from brute force's only where two segmentations tie
    map_bounds = seg.map_bounds.tolist()
    assert score_of(pl, map_bounds, xy.shape[0]) == pytest.approx(
        score_of(pl, best, xy.shape[0]), abs=1e-9
    )
    assert all(b - a >= 0 for a, b in map_bounds)
    assert all(map_bounds[k + 1][0] == map_bounds[k][1] + 1 for k in range(len(map_bounds) - 1))
    if min_item_s:
        assert all(t_s[b] - t_s[a] >= min_item_s for a, b in map_bounds[::2])
    np.testing.assert_allclose(seg.membership(), member, atol=1e-9)


def test_too_few_fixations() -> None:
    pl = pair_loglik(np.zeros((4, 2)), 1.0, PAPER.likelihood)
    with pytest.raises(InfeasibleSegmentation, match="4 fixations cannot fill 5 segments"):
        segment(pl, 3)


def test_long_program_is_split_at_the_transitions() -> None:
    rng = np.random.default_rng(0)
    centres = np.array([[-0.4, 0.0], [0.0, 0.3], [0.4, 0.0], [0.0, -0.3], [-0.2, -0.2]])
    parts, truth, at = [], [], 0
    for i, c in enumerate(centres):
        parts.append(rng.normal(c, 0.004, (996, 2)))
        truth.append([at, at + 995])
        at += 996
        if i < len(centres) - 1:
            line = np.linspace(c, centres[i + 1], 6)[1:-1]
            parts.append(line)
            truth.append([at, at + 3])
            at += 4
    xy = np.concatenate(parts)
    pl = pair_loglik(xy, 1.2, LikelihoodParams(kind="step"))
    seg = segment(pl, 5)
    assert seg.start_prob.shape == (9, xy.shape[0])
    assert seg.map_bounds.tolist() == truth


@pytest.mark.parametrize(("t_len", "k_len"), [(50, 5), (3000, 301)])  # floats; log domain
def test_count_of_unconstrained_segmentations_is_the_binomial(t_len: int, k_len: int) -> None:
    from grounding.segmentation.segment_chain import _log_binom, _log_count

    head, tail = np.zeros(t_len, bool), np.zeros(t_len, bool)
    head[0] = tail[-1] = True
    latest_shifted = np.arange(t_len) + 1  # every start is admissible
    count = _log_count(head, tail, [k % 2 == 0 for k in range(k_len)], latest_shifted)
    assert count == pytest.approx(_log_binom(t_len - 1, k_len - 1), rel=1e-12)


@pytest.mark.parametrize("min_item_s", [0.0, 0.05])
@pytest.mark.parametrize("min_head_s", [0.05, 0.1])
def test_late_first_look_matches_brute_force(min_item_s: float, min_head_s: float) -> None:
    rng = np.random.default_rng(7)
    xy = np.concatenate(
        [rng.normal([0.0, 0.0], 0.005, (4, 2)), rng.normal([0.3, 0.0], 0.05, (3, 2))]
    )
    xy = np.concatenate([xy, rng.normal([0.3, 0.3], 0.005, (5, 2))])
    t_s = np.cumsum(rng.uniform(0.01, 0.05, xy.shape[0]))
    pl = pair_loglik(xy, 1.2, ROBUST.likelihood)
    seg = segment(pl, 2, t_s, SegmentationOptions(True, min_item_s, min_head_s=min_head_s))
    log_ev, best, _ = brute_force(pl, t_s, 3, True, min_item_s, min_head_s)
    assert seg.log_evidence == pytest.approx(log_ev, abs=1e-9)
    assert t_s[seg.map_bounds[0][0]] - t_s[0] >= min_head_s
    assert score_of(pl, seg.map_bounds.tolist(), xy.shape[0]) == pytest.approx(
        score_of(pl, best, xy.shape[0]), abs=1e-9
    )
    with pytest.raises(
        InfeasibleSegmentation, match="no way to split 12 fixations into 3 segments"
    ):
        segment(pl, 2, t_s, SegmentationOptions(True, 0.2, min_head_s=min_head_s))
    with pytest.raises(InfeasibleSegmentation, match="no 3 segments fit after the first 10 s"):
        segment(pl, 2, t_s, SegmentationOptions(True, min_head_s=10.0))
    with pytest.raises(ValueError, match="min_head_s needs t_s and free_ends"):
        segment(pl, 2, t_s, SegmentationOptions(False, min_head_s=0.1))
