"""Any sample rate: one simulated behaviour sampled at two rates."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from support.paths import DOMAINS

from glide_plan.task.loading import load_task
from grounding.demos.simulator import SimConfig, draw_behaviour, sample_behaviour, simulate
from grounding.methods.exact import ground_exact
from grounding.model.params import ROBUST
from perception.fixations.labels import FixationLabel
from perception.fixations.program import FixationProgram
from perception.geometry.table import CircleTable

TOWER = DOMAINS / "tower" / "domain.pddl"
TOWER5 = DOMAINS / "tower" / "problems" / "tower-5.pddl"
HARD = SimConfig(glances=2, distractors=3)
TABLE = CircleTable(0.6)


def _at(rate_hz: float, seed: int, config: SimConfig = HARD) -> tuple:
    graph = load_task(TOWER, TOWER5).graph
    rng = np.random.default_rng(seed)
    plan = graph.sample(rng)
    return graph, simulate(plan, config.model_copy(update={"rate_hz": rate_hz}), rng)


def _program(t_s: np.ndarray, xy: np.ndarray) -> FixationProgram:
    ok = np.isfinite(xy).all(axis=1) & TABLE.contains(xy)
    return FixationProgram(t_s[ok], xy[ok], TABLE, "sim", len(ok), 0, 0)


def test_the_behaviour_is_drawn_before_the_rate() -> None:
    _, slow = _at(60.0, 3)
    _, fast = _at(240.0, 3)
    assert slow.plan == fast.plan and slow.segments == fast.segments
    np.testing.assert_array_equal(slow.targets_m, fast.targets_m)
    assert slow.positions_m.keys() == fast.positions_m.keys()
    assert abs(len(fast.t_s) - 4 * len(slow.t_s)) <= 4
    # every 60 Hz sample time is a 240 Hz one: the same look (or saccade, burst) there
    common = min(len(slow.t_s), len(fast.t_s) // 4)
    a, b = slow.labels[:common], fast.labels[: 4 * common : 4]
    dropped = (FixationLabel.OFF_TABLE, FixationLabel.MISSING)
    both = ~np.isin(a, dropped) & ~np.isin(b, dropped)
    assert both.sum() > 0.9 * common
    np.testing.assert_array_equal(a[both], b[both])


def test_looks_and_saccades_tile_the_demonstration() -> None:
    graph = load_task(TOWER, TOWER5).graph
    rng = np.random.default_rng(5)
    behaviour = draw_behaviour(graph.sample(rng), HARD, rng)
    spans = sorted(
        [(lk.start_s, lk.end_s) for lk in behaviour.looks]
        + [(sc.start_s, sc.end_s) for sc in behaviour.saccades]
    )
    assert spans[0][0] == 0.0 and spans[-1][1] == pytest.approx(behaviour.duration_s)
    for (_, end), (start, _) in itertools.pairwise(spans):
        assert start == pytest.approx(end, abs=1e-12)
    for burst in behaviour.bursts:  # inside one of the step looks
        assert any(
            lk.label >= 0 and lk.start_s <= burst.start_s < burst.end_s <= lk.end_s
            for lk in behaviour.looks
        )
    demo = sample_behaviour(behaviour, HARD.model_copy(update={"rate_hz": 120.0}))
    glance_s = sum(lk.end_s - lk.start_s for lk in behaviour.looks if lk.label < 0)
    # the samples of glances cover their duration, to one sample per glance
    n_glance = int(np.sum(demo.labels == FixationLabel.GLANCE))
    n_looks = sum(lk.label < 0 for lk in behaviour.looks)
    dropped = int(np.sum(np.isin(demo.labels, [FixationLabel.OFF_TABLE, FixationLabel.MISSING])))
    assert abs(n_glance / 120.0 - glance_s) <= (n_looks + dropped) / 120.0


@pytest.mark.parametrize("seed", range(4))
def test_the_same_behaviour_at_60_and_240_hz_grounds_the_same_cubes(seed: int) -> None:
    graph, slow = _at(60.0, seed)
    _, fast = _at(240.0, seed)
    a = ground_exact(_program(slow.t_s, slow.table_xy_m), graph, ROBUST)
    b = ground_exact(_program(fast.t_s, fast.table_xy_m), graph, ROBUST)
    assert [s.pddl for s in a.plan] == [s.pddl for s in b.plan] == [s.pddl for s in slow.plan]
    for j, step in enumerate(a.plan):
        ta, tb = a.program.t_s, b.program.t_s
        (a0, a1), (b0, b1) = a.step_bounds[j], b.step_bounds[j]
        assert abs(ta[int(a0)] - tb[int(b0)]) < 0.06 and abs(ta[int(a1)] - tb[int(b1)]) < 0.06
        if step.looks_at == "object":
            mean_a = a.instances[a.step_keys[j]].mean_m
            mean_b = b.instances[b.step_keys[j]].mean_m
            assert np.linalg.norm(mean_a - mean_b) < 0.015, j
            err_a = np.linalg.norm(mean_a - slow.targets_m[j])
            err_b = np.linalg.norm(mean_b - fast.targets_m[j])
            assert (err_a < 0.10) == (err_b < 0.10), j


@pytest.mark.parametrize("span", ["dwell_s", "transition_s", "outlier_burst_s", "glance_s"])
def test_a_duration_span_out_of_order_is_refused(span: str) -> None:
    with pytest.raises(ValueError, match=f"{span} must be \\(shortest, longest\\)"):
        SimConfig(**{span: (0.5, 0.2)})
    with pytest.raises(ValueError, match=f"{span} must be"):
        SimConfig(**{span: (-0.1, 0.2)})
