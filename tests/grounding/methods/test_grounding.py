from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.paths import DOMAINS

from glide_plan.planning.plan_set import PlanGraph
from glide_plan.task.loading import load_task
from grounding.demos.scoring import partition
from grounding.demos.simulator import SimConfig, SimulatedDemo, simulate
from grounding.errors import GroundingError
from grounding.methods.exact import ground_exact
from grounding.methods.importance_sampling import ground_is
from grounding.model.instances import instance_keys, summarise
from grounding.model.params import PAPER, ROBUST
from grounding.posterior.plan_posterior import GroupEvidence, plan_posterior
from perception.fixations.program import FixationProgram
from perception.geometry.table import CircleTable

TABLE = CircleTable(0.6)


def task(domain: str, name: str) -> tuple[Path, Path]:
    return DOMAINS / domain / "domain.pddl", DOMAINS / domain / "problems" / f"{name}.pddl"


def program_of(demo_xy: np.ndarray, t_s: np.ndarray) -> FixationProgram:
    ok = np.isfinite(demo_xy).all(axis=1) & TABLE.contains(demo_xy)
    return FixationProgram(t_s[ok], demo_xy[ok], TABLE, "simulated", len(ok), 0, 0)


def test_instance_keys_follow_moves() -> None:
    graph = load_task(*task("tower", "tower-3")).graph
    [plan] = list(graph.iter_plans())
    assert instance_keys(plan) == [
        ("blue-1", 0),
        ("building-area", 0),
        ("red-1", 0),
        ("building-area", 0),
        ("green-1", 0),
        ("building-area", 0),
    ]


@pytest.mark.parametrize("name", ["sort:sort-4", "sort:sort-5", "sort:sort-6", "tower:tower-5"])
def test_plan_posterior_on_graph_equals_listing_every_plan(name: str) -> None:
    graph = load_task(*task(*name.split(":"))).graph
    length = graph.shortest_length
    rng = np.random.default_rng(0)
    summary = summarise(rng.random((length, 50)), rng.uniform(-0.5, 0.5, (50, 2)))
    evidence = GroupEvidence(summary, 0.02, TABLE.area_m2)
    post = plan_posterior(graph, length, evidence, top_k=3)

    def score(plan: list) -> float:
        return sum(evidence("", tuple(sorted(g))) for g in partition(plan))

    scores = [score(p) for p in graph.iter_plans()]
    assert post.num_plans == graph.count() == len(scores)
    assert post.log_z == pytest.approx(float(np.logaddexp.reduce(scores)), abs=1e-9)
    assert post.top[0].score == pytest.approx(max(scores), abs=1e-9)
    assert [p.score for p in post.top] == sorted([p.score for p in post.top], reverse=True)
    assert score(list(post.top[0].steps)) == pytest.approx(post.top[0].score, abs=1e-9)


def test_single_plan_posterior_keeps_only_plans_grouped_alike() -> None:
    graph = load_task(*task("tower", "tower-3")).graph
    [plan] = list(graph.iter_plans())
    rng = np.random.default_rng(2)
    summary = summarise(rng.random((6, 30)), rng.uniform(-0.5, 0.5, (30, 2)))
    evidence = GroupEvidence(summary, 0.02, TABLE.area_m2)
    assert plan_posterior(graph, 6, evidence, same_groups_as=plan).num_plans == 1
    regrouped = [*plan[:4], plan[1], plan[5]]  # the building area in place of green
    assert plan_posterior(graph, 6, evidence, same_groups_as=regrouped).num_plans == 0
    assert plan_posterior(graph, 5, evidence).num_plans == 0
    assert plan_posterior(graph, 6, evidence, accept=lambda j, s: j < 5).num_plans == 0


def test_plan_posterior_merges_states_on_factorial_sets() -> None:
    graph = load_task(*task("sort", "sort-8")).graph
    rng = np.random.default_rng(1)
    summary = summarise(rng.random((16, 40)), rng.uniform(-0.5, 0.5, (40, 2)))
    post = plan_posterior(graph, 16, GroupEvidence(summary, 0.02, TABLE.area_m2))
    assert post.num_plans == 40320
    assert post.num_states < 40320  # not one state per plan


def _demo(name: str, seed: int, **config: Any) -> tuple[PlanGraph, SimulatedDemo]:
    graph = load_task(*task(*name.split(":"))).graph
    rng = np.random.default_rng(seed)
    plan = graph.sample(rng)
    demo = simulate(plan, SimConfig(**config), rng)
    return graph, demo


@pytest.mark.parametrize("seed", range(3))
def test_exact_localises_the_tower5_cubes(seed: int) -> None:
    graph, demo = _demo("tower:tower-5", seed)
    program = program_of(demo.table_xy_m, demo.t_s)
    result = ground_exact(program, graph, ROBUST)
    assert [s.pddl for s in result.plan] == [s.pddl for s in demo.plan]
    t = result.program.t_s
    for j, step in enumerate(result.plan):
        # each step's segment is its true look, to within 0.1 s at both ends
        _, start_s, end_s = demo.segments[j]
        a, b = result.step_bounds[j]
        assert abs(t[int(a)] - start_s) < 0.1 and abs(t[int(b)] - end_s) < 0.1, j
        if step.looks_at == "object":
            mean_m = result.instances[result.step_keys[j]].mean_m
            # where the true look's gaze is (to 1 cm), and near the cube: gaze at a
            # cube's middle lands 3-5 cm behind it on the table, plus a grasp offset
            look_m = np.median(demo.table_xy_m[demo.labels == j], axis=0)
            assert np.linalg.norm(mean_m - look_m) < 0.01, j
            err = np.linalg.norm(mean_m - demo.targets_m[j])
            assert err < 0.12, (j, err)
    assert len(result.instances) == 6  # five cubes and the building area
    assert math.isclose(math.exp(result.top[0].log_prob), 1.0)


def test_is_follows_algorithm_1() -> None:
    graph, demo = _demo("tower:tower-5", 0)
    program = program_of(demo.table_xy_m, demo.t_s)
    a = ground_is(program, graph, PAPER, n_samples=2000, seed=4)
    b = ground_is(program, graph, PAPER, n_samples=2000, seed=4)
    np.testing.assert_array_equal(a.step_bounds, b.step_bounds)
    assert a.details["n_samples"] == 2000 and 1.0 <= a.details["effective_sample_size"] <= 2000
    assert a.step_bounds[0, 0] == 0 and a.step_bounds[-1, 1] == len(program) - 1  # s_1 = 1, l_L = T
    assert (np.diff(a.step_bounds[:, 0]) > 0).all()


def _algorithm_1_by_hand(
    program: FixationProgram, graph: PlanGraph, n: int, seed: int
) -> tuple[np.ndarray, dict[tuple[str, ...], float], float]:
    """Algorithm 1 one sample at a time, with eqs. 3-5 summed over every pair (no
    prefix sums), drawing from the generator in the order ``ground_is`` documents."""
    rng = np.random.default_rng(seed)
    xy, t_len = program.table_xy_m, len(program)
    d = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    lam_m, lam_s = PAPER.likelihood.lambda_m_m, PAPER.likelihood.lambda_s_m
    item = -np.log(lam_m) - d / lam_m
    trans = -np.log(lam_s) - np.maximum(program.table.d_max_m - d, 0.0) / lam_s
    plans = [tuple(s.pddl for s in graph.sample(rng)) for _ in range(n)]
    length = len(plans[0])
    assert all(len(p) == length for p in plans)
    k_len = 2 * length - 1
    props = rng.dirichlet(np.full(k_len, 2.0 * length), size=n)
    log_w, bounds = np.empty(n), np.empty((n, k_len, 2))
    for i in range(n):
        edges = np.rint(np.concatenate([[0.0], np.cumsum(props[i])]) * t_len).astype(int)
        edges[-1] = t_len
        total = 0.0
        for k in range(k_len):
            first, last = edges[k], edges[k + 1] - 1
            for j in range(first, last):  # pairs (j, j+1) inside segment k
                total += item[j] if k % 2 == 0 else trans[j]
            bounds[i, k] = (first, last)
        log_w[i] = total
    w = np.exp(log_w - log_w.max())
    mean = np.rint(np.tensordot(w / w.sum(), bounds, axes=1)).astype(int)
    mean[:, 1] = np.maximum(mean[:, 1], mean[:, 0])
    by_plan: dict[tuple[str, ...], float] = {}
    for plan, wi in zip(plans, w, strict=True):
        by_plan[plan] = by_plan.get(plan, 0.0) + wi / w.sum()
    return mean, by_plan, float(np.log(w.mean()) + log_w.max())


def test_is_equals_algorithm_1_computed_sample_by_sample() -> None:
    graph, demo = _demo("sort:sort-3", 2)
    program = program_of(demo.table_xy_m, demo.t_s)
    result = ground_is(program, graph, PAPER, n_samples=600, seed=11, top_k=6)
    bounds, by_plan, log_evidence = _algorithm_1_by_hand(program, graph, 600, 11)
    np.testing.assert_array_equal(result.step_bounds, bounds[0::2])
    assert result.log_evidence == pytest.approx(log_evidence, rel=1e-12)
    assert graph.count() == 6 and len(result.top) == len(by_plan)
    for scored in result.top:
        assert math.exp(scored.log_prob) == pytest.approx(
            by_plan[tuple(s.pddl for s in scored.steps)], rel=1e-9
        )
    assert [s.pddl for s in result.top[0].steps] == list(
        max(by_plan.items(), key=lambda kv: kv[1])[0]
    )


def test_sort_plan_posterior_identifies_the_executed_plan_up_to_renaming() -> None:
    hits = 0
    for seed in range(5):
        graph, demo = _demo("sort:sort-6", seed)
        program = program_of(demo.table_xy_m, demo.t_s)
        result = ground_exact(program, graph, ROBUST)
        hits += partition(result.plan) == partition(demo.plan)
        assert result.num_plans == 720
        # blue-1/blue-2 and red-1/red-2 swap, and so do the bins used twice and once: 16 plans
        assert result.details["map_class_size"] == 16
        assert math.exp(result.top[0].log_prob) * 16 == pytest.approx(
            result.details["map_class_probability"], rel=1e-6
        )
    assert hits >= 4


def test_fewer_fixations_than_segments() -> None:
    graph = load_task(*task("tower", "tower-5")).graph
    program = FixationProgram(np.arange(7.0), np.zeros((7, 2)), TABLE, "few.csv", 7, 0, 0)
    with pytest.raises(
        GroundingError, match=r"few\.csv: only 7 usable fixations for 19 segments \(10 plan steps\)"
    ):
        ground_exact(program, graph)
    with pytest.raises(GroundingError, match="only 7 usable fixations for 19 segments"):
        ground_is(program, graph)


def test_linear_plan_grounds_like_a_one_plan_graph() -> None:
    from grounding.model.plan_protocol import LinearPlan

    graph, demo = _demo("tower:tower-5", 1)
    program = program_of(demo.table_xy_m, demo.t_s)
    [plan] = list(graph.iter_plans())
    a = ground_exact(program, graph, ROBUST)
    b = ground_exact(program, LinearPlan(plan), ROBUST)
    np.testing.assert_array_equal(a.step_bounds, b.step_bounds)
    assert a.plan == b.plan and b.num_plans == 1
    with pytest.raises(ValueError, match="at least one step"):
        LinearPlan([])


def test_dominant_dwell_longest_or_last() -> None:
    from grounding.segmentation.segment_chain import dominant_dwell

    rng = np.random.default_rng(0)
    long_look = rng.normal([0.0, 0.0], 0.002, (30, 2))
    glance = rng.normal([0.2, 0.0], 0.002, (4, 2))
    last_look = rng.normal([0.4, 0.0], 0.002, (20, 2))
    xy = np.concatenate([long_look, glance, last_look])
    assert dominant_dwell(xy).tolist() == [True] * 30 + [False] * 24
    assert dominant_dwell(xy, choose="last").tolist() == [False] * 34 + [True] * 20
    assert dominant_dwell(xy, choose="last", min_share=0.9).tolist() == [True] * 30 + [False] * 24


def test_dwells_of_many_segments_are_trimmed_independently() -> None:
    from grounding.segmentation.segment_chain import dominant_dwell, dominant_dwells

    rng = np.random.default_rng(3)
    xy = np.cumsum(rng.normal(0.0, 0.015, (200, 2)), axis=0)
    xy[rng.random(200) < 0.1] += 0.2  # jumps that split runs
    bounds = np.array([[0, 1], [5, 40], [41, 41], [60, 120], [150, 199]])
    for choose in ("longest", "last"):
        weights = dominant_dwells(xy, bounds, choose=choose)
        assert weights.shape == (5, 200)
        for j, (a, b) in enumerate(bounds):
            alone = dominant_dwell(xy[a : b + 1], choose=choose)
            assert (weights[j, a : b + 1] > 0).tolist() == alone.tolist()
            assert weights[j].sum() == alone.sum()  # nothing outside the segment
    with pytest.raises(ValueError, match="choose"):
        dominant_dwells(xy, bounds, choose="first")


def test_beliefs_from_segment_sums_match_the_fixations() -> None:
    from grounding.model.instances import beliefs
    from grounding.model.plan_protocol import Step

    rng = np.random.default_rng(4)
    xy = rng.normal(0.0, 0.1, (120, 2))
    weights = np.zeros((6, 120))
    for j in range(6):
        weights[j, 20 * j : 20 * j + 15] = rng.random(15)
    summary = summarise(weights, xy)
    pick = Step("pick", "a", "table", "object", True, "(pick a)")
    place = Step("place", "a", "area", "location", True, "(place a area)")
    plan = [pick, place, pick, place, pick, place]
    got = beliefs(plan, summary, xy, tower_drift=True)
    w = weights[[1, 3, 5]]
    levels = np.array([0.0, 1.0, 2.0])
    # the drift fit by hand: weighted least squares of the segment means on the level
    n = w.sum(axis=1)
    means = w @ xy / n[:, None]
    design = np.stack([np.ones(3), levels], axis=1) * np.sqrt(n)[:, None]
    coef = np.linalg.lstsq(design, means * np.sqrt(n)[:, None], rcond=None)[0]
    resid = sum(w[i] @ (xy - coef[0] - levels[i] * coef[1]) ** 2 for i in range(3))
    area = got[("area", 0)]
    np.testing.assert_allclose(area.mean_m, coef[0], atol=1e-12)
    np.testing.assert_allclose(np.diag(area.cov_m2), resid / n.sum(), rtol=1e-9)
    first = got[("a", 0)]  # a plain instance: weighted mean and variance of its fixations
    m = weights[0] @ xy / weights[0].sum()
    np.testing.assert_allclose(first.mean_m, m, atol=1e-12)
    np.testing.assert_allclose(
        np.diag(first.cov_m2), weights[0] @ (xy - m) ** 2 / weights[0].sum(), rtol=1e-9
    )


def test_posterior_too_large_is_a_clear_error() -> None:
    from grounding.posterior.plan_posterior import PosteriorTooLarge

    graph = load_task(*task("sort", "sort-6")).graph
    rng = np.random.default_rng(0)
    summary = summarise(rng.random((12, 30)), rng.uniform(-0.5, 0.5, (30, 2)))
    with pytest.raises(
        PosteriorTooLarge,
        match=r"the posterior over 720 plans needs more than 10 partial-plan states .*"
        r"beam= \(approximate, e\.g\. 10\), the 'is' method",
    ):
        plan_posterior(graph, 12, GroupEvidence(summary, 0.02, TABLE.area_m2), max_states=10)


def test_exact_reports_progress_through_the_plan_posterior() -> None:
    graph, demo = _demo("sort:sort-6", 1)
    program = program_of(demo.table_xy_m, demo.t_s)
    calls: list[tuple[int, int]] = []
    ground_exact(program, graph, ROBUST, progress=lambda done, total: calls.append((done, total)))
    assert len(calls) > 10 and {t for _, t in calls} == {1000}
    done = [d for d, _ in calls]
    assert done == sorted(done) and done[0] == 0 and done[-1] == 1000


def test_beam_is_exact_when_wide_and_a_bounded_approximation_when_narrow() -> None:
    graph, demo = _demo("sort:sort-6", 3)
    program = program_of(demo.table_xy_m, demo.t_s)
    exact = ground_exact(program, graph, ROBUST, top_k=3)
    wide = ground_exact(program, graph, ROBUST, top_k=3, beam=10_000)
    assert not exact.details["pruned"] and not wide.details["pruned"]
    assert wide.log_evidence == exact.log_evidence
    assert [p.log_prob for p in wide.top] == [p.log_prob for p in exact.top]
    # Below the widest node's state count the beam prunes: its evidence is a lower
    # bound, its plans are among the exact ones and score no better.
    length = len(demo.plan)
    segs = exact.summary
    evidence = GroupEvidence(segs, ROBUST.instances.revisit_sigma_m, TABLE.area_m2)
    full = plan_posterior(graph, length, evidence, top_k=720)
    for width in (1, 2, 4):
        narrow = plan_posterior(graph, length, evidence, top_k=3, beam=width)
        assert narrow.pruned and narrow.num_states < full.num_states
        assert narrow.log_z < full.log_z
        assert narrow.num_plans < full.num_plans == 720
        exact_scores = {p.steps: p.score for p in full.top}
        for p in narrow.top:
            assert p.score == pytest.approx(exact_scores[p.steps], abs=1e-9)
        assert narrow.top[0].score <= full.top[0].score
    with pytest.raises(ValueError, match="beam must be at least 1"):
        plan_posterior(graph, length, evidence, beam=0)


@pytest.mark.parametrize("window", [1, 2, 5, 6, 9])
def test_window_medians_equal_numpy_medians(window: int) -> None:
    from numpy.lib.stride_tricks import sliding_window_view

    from grounding.model.despike import window_medians

    values = np.random.default_rng(window).normal(size=(40, 2))
    expected = np.median(sliding_window_view(values, window, axis=0), axis=2)
    np.testing.assert_allclose(window_medians(values, window), expected, rtol=0, atol=1e-15)
