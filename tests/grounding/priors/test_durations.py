"""The step-duration prior: exact against brute force, fitted from labels, refused with glances."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError
from support.paths import DOMAINS

from glide_plan.jobs.demo_jobs import simulate_demo
from glide_plan.task.loading import load_task
from grounding.demos.demo_folder import read_truth
from grounding.demos.simulator import SimConfig
from grounding.errors import GroundingError, InfeasibleSegmentation
from grounding.methods.exact import ground_exact
from grounding.model.likelihood import PairLogLik, pair_loglik
from grounding.model.params import (
    Durations,
    FreeEnds,
    Glances,
    LikelihoodParams,
    ModelParams,
    SegmentationParams,
    with_values,
)
from grounding.priors.durations import (
    fit_durations,
    interval_log_prior,
    interval_samples,
    segment_with_durations,
    tempo_s,
)
from grounding.segmentation.segment_chain import segment
from grounding.segmentation.segment_options import SegmentationOptions
from perception.fixations.program import read_fixations

STEP = LikelihoodParams(kind="step", outlier_weight=0.01)


def _program(seed: int, t_len: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t_s = np.cumsum(rng.uniform(0.2, 0.6, t_len))
    xy = rng.uniform(0, 0.4, (t_len, 2))
    return t_s, xy


def _brute(
    pairs: PairLogLik,
    t_s: np.ndarray,
    num_steps: int,
    tempo: float,
    roles: list[str],
    params: Durations,
    min_item_s: float,
    min_head_s: float,
    item_bonus: list[np.ndarray] | None,
    trans_bonus: np.ndarray | None,
) -> tuple[float, np.ndarray]:
    """Every admissible segmentation scored directly: (log evidence, MAP bounds)."""
    t_len = len(t_s)
    k_len = 2 * num_steps - 1
    scores, priors, all_bounds = [], [], []
    # cut points: item 0 starts at a0 (head 0..a0-1), segments then tile up to the tail
    for cuts in itertools.combinations(range(t_len + 1), k_len + 1):
        a0, *inner, end = cuts
        if a0 >= t_len or end <= a0:
            continue
        starts = [a0, *inner]
        bounds = [(s, e - 1) for s, e in zip(starts, [*inner, end], strict=True)]
        if any(b < a for a, b in bounds):
            continue
        if t_s[a0] - t_s[0] < min_head_s:
            continue
        items = bounds[0::2]
        if any(t_s[b] - t_s[a] < min_item_s for a, b in items):
            continue
        kind = np.full(t_len, -1)  # -1: head / tail transition, else segment index
        for k, (a, b) in enumerate(bounds):
            kind[a : b + 1] = k
        score = 0.0
        for i in range(t_len - 1):
            k = kind[i + 1]
            is_item = k >= 0 and k % 2 == 0
            bonus = 0.0
            if is_item and item_bonus is not None:
                bonus = item_bonus[k // 2][i + 1]
            elif not is_item and trans_bonus is not None:
                bonus = trans_bonus[i + 1]
            if kind[i] == k:
                score += (pairs.item[i] if is_item else pairs.trans[i]) + bonus
            else:
                score += (pairs.enters_item[i] if is_item else pairs.enters_trans[i]) + bonus
        prior = 0.0
        for k in range(1, num_steps):
            gap = np.array([t_s[items[k][1]] - t_s[items[k - 1][1]]])
            mean = getattr(params, f"{roles[k]}_log_mean")
            sd = getattr(params, f"{roles[k]}_log_sd")
            prior += float(interval_log_prior(gap, tempo, mean, sd, params)[0])
        if not math.isfinite(prior):
            continue
        scores.append(score + prior)
        priors.append(prior)
        all_bounds.append(bounds)
    best = int(np.argmax(scores))
    evidence = float(np.logaddexp.reduce(scores) - np.logaddexp.reduce(priors))
    return evidence, np.asarray(all_bounds[best])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_exact_against_brute_force(seed: int) -> None:
    t_s, xy = _program(seed, 13)
    pairs = pair_loglik(xy, 0.8, STEP)
    params = Durations(object_log_mean=0.1, location_log_mean=-0.2, weight=1.5, max_ratio=4.0)
    roles = ["object", "location", "object"]
    rng = np.random.default_rng(seed + 10)
    item_bonus = [rng.normal(0, 0.5, len(t_s)) for _ in roles]
    trans_bonus = rng.normal(0, 0.5, len(t_s))
    seg = segment_with_durations(
        pairs,
        3,
        t_s,
        1.2,
        roles,
        params,
        SegmentationOptions(
            free_ends=True,
            min_item_s=0.3,
            min_head_s=0.5,
            t0_s=float(t_s[0]),
            item_bonus=item_bonus,
            trans_bonus=trans_bonus,
        ),
    )
    evidence, bounds = _brute(pairs, t_s, 3, 1.2, roles, params, 0.3, 0.5, item_bonus, trans_bonus)
    assert seg.log_evidence == pytest.approx(evidence, abs=1e-9)
    np.testing.assert_array_equal(seg.map_bounds, bounds)


def test_flat_prior_is_the_plain_chain() -> None:
    """With weight 0 and no upper bound in reach, the prior is uniform: the plain chain."""
    t_s, xy = _program(4, 40)
    pairs = pair_loglik(xy, 0.8, STEP)
    flat = Durations(weight=0.0, max_ratio=1000.0)
    options = SegmentationOptions(free_ends=True, min_item_s=0.3)
    seg = segment_with_durations(pairs, 4, t_s, 1.0, None, flat, options)
    plain = segment(pairs, 4, t_s, options)
    assert seg.log_evidence == pytest.approx(plain.log_evidence, abs=1e-9)
    np.testing.assert_array_equal(seg.map_bounds, plain.map_bounds)


def test_prior_restores_the_rhythm() -> None:
    """Five looks every 2 s, one a double look: the prior keeps the regular ends."""
    t_s = np.arange(0, 12, 0.1)
    place = np.array([[0.1 * (k % 5), 0.2] for k in range(6)])
    xy = np.zeros((len(t_s), 2))
    for i, t in enumerate(t_s):
        xy[i] = place[min(int(t // 2), 5)] + 0.004 * np.sin(7 * i)
    pairs = pair_loglik(xy, 0.8, STEP)
    seg = segment_with_durations(
        pairs, 6, t_s, 2.0, None, Durations(object_log_sd=0.1), SegmentationOptions(True, 0.3)
    )
    ends = t_s[seg.map_bounds[0::2, 1]]
    assert tempo_s(t_s, seg.map_bounds) == pytest.approx(2.0, abs=0.15)
    assert np.all(np.abs(np.diff(ends) - 2.0) < 0.5)


def test_no_split_within_max_ratio_is_infeasible() -> None:
    t_s, xy = _program(5, 30)
    pairs = pair_loglik(xy, 0.8, STEP)
    with pytest.raises(InfeasibleSegmentation, match=r"within 1\.5 x the tempo 0\.01 s"):
        segment_with_durations(pairs, 3, t_s, 0.01, None, Durations(max_ratio=1.5))


def test_memberships_are_refused() -> None:
    t_s, xy = _program(6, 20)
    seg = segment_with_durations(pair_loglik(xy, 0.8, STEP), 2, t_s, 1.0, None, Durations())
    with pytest.raises(GroundingError, match=r"not available with segmentation\.durations"):
        seg.membership()


def test_fit_from_labelled_ends() -> None:
    """Intervals 2, 3, 2, 3 s (tempo 2.5 s): picks end after 2 s, places after 3 s."""
    t_s = np.arange(0, 12, 0.1)
    labels = np.full(len(t_s), -1)
    for step, end in enumerate([1.0, 4.0, 6.0, 9.0, 11.0]):
        labels[(t_s > end - 0.55) & (t_s <= end + 1e-9)] = step
    roles = ["object", "location", "object", "location", "object"]
    logs, rs = interval_samples(t_s, labels, roles)
    assert rs == ["location", "object", "location", "object"]
    fitted = fit_durations([(logs, rs)], Durations(weight=2.0))
    assert fitted.location_log_mean == pytest.approx(math.log(3.0 / 2.5), abs=0.02)
    assert fitted.object_log_mean == pytest.approx(math.log(2.0 / 2.5), abs=0.02)
    assert fitted.weight == 2.0


def test_not_with_glances() -> None:
    with pytest.raises(ValidationError, match="durations cannot be combined with glances"):
        SegmentationParams(durations=Durations(), glances=Glances())


def test_posterior_estimate_grounds_without_the_prior(tmp_path: Path) -> None:
    """estimate=posterior (memberships) falls back to the chain without durations."""
    task = load_task(
        DOMAINS / "tower" / "domain.pddl", DOMAINS / "tower" / "problems" / "tower-3.pddl"
    )
    simulate_demo(task, tmp_path, SimConfig(), seed=2)
    program = read_fixations(
        tmp_path / "fixations.csv", read_truth(tmp_path / "truth.json").table.outline()
    )
    plain = ModelParams(segmentation=SegmentationParams(min_item_s=0.3, free_ends=FreeEnds()))
    timed = with_values(plain, {"segmentation.durations": Durations()})
    a = ground_exact(program, task.plan_set, timed, estimate="posterior")
    b = ground_exact(program, task.plan_set, plain, estimate="posterior")
    np.testing.assert_array_equal(a.step_bounds, b.step_bounds)
    assert a.params.segmentation.durations is None
    mapped = ground_exact(program, task.plan_set, timed)
    assert mapped.params.segmentation.durations is not None


def _options(t_s: np.ndarray, item_bonus: list[np.ndarray] | None) -> SegmentationOptions:
    return SegmentationOptions(
        free_ends=True, min_item_s=0.3, min_head_s=0.5, t0_s=float(t_s[0]), item_bonus=item_bonus
    )


def test_shared_bonuses_and_cached_tables_against_brute_force() -> None:
    """Steps with one bonus share their start windows; a second program with the same
    sample times and tempo reuses the first's tables and still gets its own answer."""
    t_s, xy = _program(7, 13)
    params = Durations(object_log_mean=0.1, location_log_mean=-0.2, weight=1.5, max_ratio=4.0)
    roles = ["object", "location", "object"]
    rng = np.random.default_rng(3)
    pick, place = rng.normal(0, 0.5, len(t_s)), rng.normal(0, 0.5, len(t_s))
    bonus = [pick, place, pick.copy()]  # equal values, distinct arrays
    for seed in (7, 8):  # the same times, other gaze: the cached tables are reused
        xy = _program(seed, 13)[1]
        pairs = pair_loglik(xy, 0.8, STEP)
        seg = segment_with_durations(pairs, 3, t_s, 1.2, roles, params, _options(t_s, bonus))
        evidence, bounds = _brute(pairs, t_s, 3, 1.2, roles, params, 0.3, 0.5, bonus, None)
        assert seg.log_evidence == pytest.approx(evidence, abs=1e-9)
        np.testing.assert_array_equal(seg.map_bounds, bounds)


def test_without_evidence_the_same_map_segmentation() -> None:
    t_s, xy = _program(9, 60)
    pairs = pair_loglik(xy, 0.8, STEP)
    roles = ["object", "location"] * 3
    options = _options(t_s, None)
    full = segment_with_durations(pairs, 6, t_s, 2.5, roles, Durations(), options)
    bare = segment_with_durations(pairs, 6, t_s, 2.5, roles, Durations(), options, evidence=False)
    np.testing.assert_array_equal(bare.map_bounds, full.map_bounds)
    assert math.isfinite(full.log_evidence)
    assert math.isnan(bare.log_evidence)


def test_normaliser_in_log_space_when_values_spread(monkeypatch: pytest.MonkeyPatch) -> None:
    """The likelihood-free pass gives the same evidence in linear and in log space."""
    from grounding.priors import durations

    t_s, xy = _program(10, 80)
    pairs = pair_loglik(xy, 0.8, STEP)
    options = _options(t_s, None)
    linear = segment_with_durations(pairs, 8, t_s, 2.0, None, Durations(), options)
    monkeypatch.setattr(durations, "LINEAR_SPAN", 0.0)
    durations._GEOMETRIES.clear()
    in_logs = segment_with_durations(pairs, 8, t_s, 2.0, None, Durations(), options)
    assert in_logs.log_evidence == pytest.approx(linear.log_evidence, abs=1e-9)
    np.testing.assert_array_equal(in_logs.map_bounds, linear.map_bounds)


def test_grounding_without_evidence_keeps_plan_and_instances(tmp_path: Path) -> None:
    """ExactOptions.log_evidence=False (the self-refinement's pass): the same grounding,
    its evidence NaN."""
    from grounding.methods.exact import run_exact
    from grounding.methods.exact_options import ExactOptions
    from grounding.model.plan_protocol import LinearPlan

    task = load_task(
        DOMAINS / "tower" / "domain.pddl", DOMAINS / "tower" / "problems" / "tower-3.pddl"
    )
    simulate_demo(task, tmp_path, SimConfig(), seed=4)
    program = read_fixations(
        tmp_path / "fixations.csv", read_truth(tmp_path / "truth.json").table.outline()
    )
    plain = ModelParams(segmentation=SegmentationParams(min_item_s=0.3, free_ends=FreeEnds()))
    timed = with_values(plain, {"segmentation.durations": Durations()})
    full = run_exact(program, task.plan_set, timed, ExactOptions())
    plan = LinearPlan(full.plan)
    bare = run_exact(program, plan, timed, ExactOptions(log_evidence=False))
    assert bare.plan == full.plan
    np.testing.assert_array_equal(bare.step_bounds, full.step_bounds)
    for key, belief in full.instances.items():
        np.testing.assert_allclose(bare.instances[key].mean_m, belief.mean_m, atol=1e-12)
    assert math.isnan(bare.log_evidence)
