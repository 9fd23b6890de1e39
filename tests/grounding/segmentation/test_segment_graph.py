"""The segment graph's forward-backward in bounded memory equals the one that keeps every row.

:class:`~grounding.segmentation.segment_graph.GraphPass` keeps only checkpoint rows and recomputes
one block of nodes at a time for the back-tracking and the backward pass; whatever
the block size (one node per block, the default, one block holding every node), the
evidence, the MAP segmentation and the boundary posterior are the same to the bit.
"""

from __future__ import annotations

import functools
import itertools

import numpy as np
import pytest

import grounding.segmentation.glances as glances
from grounding.model.likelihood import pair_loglik
from grounding.model.params import ROBUST
from grounding.segmentation.glances import LagTerms, segment_with_glances
from grounding.segmentation.segment_chain import Segmentation
from grounding.segmentation.segment_graph import GraphNode, GraphPass, _crossing, _cuts
from grounding.segmentation.segment_options import SegmentationOptions


def _demo(seed: int, t_len: int) -> tuple[np.ndarray, np.ndarray]:
    """Dwells joined by jumps: fixations (T, 2) in metres and times (T,) in seconds."""
    rng = np.random.default_rng(seed)
    xy = np.cumsum(rng.normal(0.0, 0.005, (t_len, 2)), axis=0)
    jumps = rng.random(t_len) < 0.06
    xy += np.cumsum(jumps[:, None] * rng.normal(0.0, 0.2, (t_len, 2)), axis=0)
    return xy, np.cumsum(rng.uniform(0.01, 0.03, t_len))


def _ground(
    monkeypatch: pytest.MonkeyPatch, block: int | None, seed: int, free_ends: bool
) -> Segmentation:
    xy, t_s = _demo(seed, 300)
    monkeypatch.setattr(glances, "GraphPass", functools.partial(GraphPass, block=block))
    pairs = pair_loglik(xy, 1.2, ROBUST.likelihood)
    return segment_with_glances(
        pairs, 4, t_s, SegmentationOptions(free_ends, 0.08, min_head_s=0.2 if free_ends else 0.0),
        max_glances=2, glance_prob=0.2, glance_mean_s=0.1,
        lag=LagTerms(0.05, 0.01, 0.2, 0.005, 1.2), table_xy_m=xy,
    )  # fmt: skip


@pytest.mark.parametrize("free_ends", [False, True], ids=["fixed-ends", "free-ends"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_checkpointed_blocks_give_the_same_bits_as_keeping_every_row(
    monkeypatch: pytest.MonkeyPatch, seed: int, free_ends: bool
) -> None:
    kept = _ground(monkeypatch, 10_000, seed, free_ends)  # one block: every row kept
    for block in (None, 1, 3):
        got = _ground(monkeypatch, block, seed, free_ends)
        assert got.log_evidence == kept.log_evidence
        np.testing.assert_array_equal(got.map_bounds, kept.map_bounds)
        np.testing.assert_array_equal(got.start_prob, kept.start_prob)
        np.testing.assert_array_equal(got.end_prob, kept.end_prob)
    # the posterior is a distribution over each segment's start
    np.testing.assert_allclose(kept.start_prob.sum(axis=1), 1.0, atol=1e-9)


def test_cuts_are_crossed_by_one_node_at_most() -> None:
    nodes = [
        GraphNode(n.preds, n.initial, n.final, np.zeros(3), np.zeros(3), np.zeros(2))
        for n in glances._graph(10, True, 2)
    ]
    starts = _cuts(nodes, 9)
    assert len(starts) > 3  # about sqrt(65) blocks, not one
    bounds = [*starts, len(nodes)]
    for lo, hi in itertools.pairwise(bounds):
        assert len(_crossing(nodes, lo, hi)) <= 1


def test_a_chain_of_three_nodes_scores_every_path() -> None:
    # nodes A -> B -> C over T = 4 fixations, each pair's score 0 inside, entering 0:
    # the paths are the C(3, 2) = 3 ways to place two boundaries
    zeros = np.zeros(4)
    a = GraphNode((), True, False, zeros, zeros, np.zeros(3))
    b = GraphNode((0,), False, False, zeros, zeros, np.zeros(3))
    c = GraphNode((1,), False, True, zeros, zeros, np.zeros(3))
    got = GraphPass([a, b, c], block=1)
    assert got.log_z == pytest.approx(np.log(3))
    assert got.log_count == pytest.approx(np.log(3))
    # ties go to the latest start: A = [0, 1], B = [2, 2], C = [3, 3]
    assert got.path == [(0, 0, 1), (1, 2, 2), (2, 3, 3)]
    start_prob, end_prob = got.posterior([0, 1, 2], [False, False, True], 3)
    np.testing.assert_allclose(start_prob[1], [0, 2 / 3, 1 / 3, 0])
    np.testing.assert_allclose(end_prob, [0, 0, 0, 1])


def _sequential_kernels(monkeypatch: pytest.MonkeyPatch) -> None:
    """The former kernels: numpy's sequential accumulate and the log-domain count."""
    import grounding.segmentation.segment_graph as segment_graph

    def sequential(x: np.ndarray, out: np.ndarray) -> np.ndarray:
        return np.logaddexp.accumulate(x, out=out)

    monkeypatch.setattr(segment_graph, "log_cumsum_exp", sequential)
    monkeypatch.setattr(GraphPass, "_count_is_linear", lambda self: False)


@pytest.mark.parametrize("seed", [0, 1])
def test_blocked_kernels_equal_the_sequential_ones_on_a_long_program(
    monkeypatch: pytest.MonkeyPatch, seed: int
) -> None:
    # T = 3,000 spans many blocks of the cumulative log-sum-exp; minimum durations, a
    # head start and glances exercise every kind of row
    xy, t_s = _demo(seed, 3000)
    pairs = pair_loglik(xy, 1.2, ROBUST.likelihood)

    def run() -> Segmentation:
        return segment_with_glances(
            pairs, 5, t_s, SegmentationOptions(True, 0.08, min_head_s=0.2),
            max_glances=2, glance_prob=0.2, glance_mean_s=0.1,
        )  # fmt: skip

    got = run()
    with monkeypatch.context() as m:
        _sequential_kernels(m)
        want = run()
    np.testing.assert_array_equal(got.map_bounds, want.map_bounds)  # the max pass: unchanged
    assert got.log_evidence == pytest.approx(want.log_evidence, rel=1e-12)
    np.testing.assert_allclose(got.start_prob, want.start_prob, atol=1e-10)
    np.testing.assert_allclose(got.end_prob, want.end_prob, atol=1e-10)


def test_linear_count_equals_the_log_domain_count(monkeypatch: pytest.MonkeyPatch) -> None:
    # 60 steps over 20,000 fixations: more segmentations than float64 holds (e^709),
    # so the linear rows' scaling is what keeps the count
    xy, t_s = _demo(3, 20_000)
    pairs = pair_loglik(xy, 1.2, ROBUST.likelihood)
    got: list[float] = []
    real = GraphPass.__init__

    def keep(self: GraphPass, *args: object, **kwargs: object) -> None:
        real(self, *args, **kwargs)  # type: ignore[arg-type]
        got.append(self.log_count)

    monkeypatch.setattr(GraphPass, "__init__", keep)
    for linear in (True, False):
        monkeypatch.setattr(GraphPass, "_count_is_linear", lambda self, v=linear: v)
        segment_with_glances(pairs, 60, t_s, SegmentationOptions(True, 0.1), max_glances=2)
    assert got[0] == pytest.approx(got[1], rel=1e-12)
    assert got[0] > 710


@pytest.mark.parametrize("estimate", ["map", "posterior"])
def test_the_tower_example_grounds_as_with_the_sequential_kernels(
    monkeypatch: pytest.MonkeyPatch, estimate: str
) -> None:
    from support.paths import ROOT

    from glide_plan.jobs.ground_demo import ground
    from glide_plan.task.loading import load_task
    from perception.geometry.table import CircleTable

    task = load_task(
        ROOT / "domains/tower/domain.pddl", ROOT / "domains/tower/problems/tower-5.pddl", None
    )
    path = ROOT / "examples/tower-5/fixations.csv"
    got = ground(task, path, CircleTable(0.6), estimate=estimate).grounding  # type: ignore[arg-type]
    with monkeypatch.context() as m:
        _sequential_kernels(m)
        want = ground(task, path, CircleTable(0.6), estimate=estimate).grounding  # type: ignore[arg-type]
    assert got.plan == want.plan
    np.testing.assert_array_equal(got.step_bounds, want.step_bounds)
    assert got.log_evidence == pytest.approx(want.log_evidence, rel=1e-12)
    for key, belief in want.instances.items():
        np.testing.assert_allclose(got.instances[key].mean_m, belief.mean_m, rtol=1e-9)
