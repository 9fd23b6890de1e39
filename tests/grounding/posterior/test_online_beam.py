"""The plan filter with a beam: bounded states, and the offline beam pass at the end.

Hard simulated sort demos (searching glances, distractors) are fed one sample at a
time to an :class:`OnlineGrounder` with a beam narrow enough to drop states: each
layer keeps at most ``beam`` merged states per plan-graph node, the estimates along the
way name steps of the plan set, and the end is ``ground_exact`` with the same beam
(the same plan and instances). Without a beam the plan filter is the exact one.
"""

from __future__ import annotations

import numpy as np
import pytest
from support.paths import DOMAINS

from glide_plan.task.loading import load_task
from grounding.demos.simulator import SimConfig, simulate
from grounding.methods.exact import ground_exact
from grounding.methods.exact_options import ExactOptions
from grounding.methods.online import OnlineGrounder
from grounding.model.params import ROBUST
from grounding.model.plan_protocol import PlanSet, edge_steps
from grounding.posterior.online_beam import OnlineBeamPlanFilter, _beam_keep
from grounding.posterior.online_plans import OnlinePlanFilter
from perception.fixations.program import FixationProgram
from perception.geometry.table import CircleTable

TABLE = CircleTable(0.6)
HARD = SimConfig(glances=2, distractors=3)


def _graph(problem: str) -> PlanSet:
    root = DOMAINS / "sort"
    return load_task(root / "domain.pddl", root / "problems" / f"{problem}.pddl").graph


@pytest.fixture(scope="module")
def sort5() -> PlanSet:
    return _graph("sort-5")


@pytest.fixture(scope="module")
def sort3() -> PlanSet:
    return _graph("sort-3")


def _fed(
    graph: PlanSet, seed: int, beam: int | None
) -> tuple[OnlineGrounder, list, FixationProgram]:
    rng = np.random.default_rng(seed)
    demo = simulate(graph.sample(rng), HARD, rng)
    online = OnlineGrounder(graph, TABLE, ROBUST, ExactOptions(beam=beam))
    updates = []
    for t, (x, y) in zip(demo.t_s.tolist(), demo.table_xy_m.tolist(), strict=True):
        u = online.feed(t, x, y)
        if u is not None:
            updates.append(u)
    ok = np.isfinite(demo.table_xy_m).all(axis=1) & TABLE.contains(demo.table_xy_m)
    program = FixationProgram(
        demo.t_s[ok], demo.table_xy_m[ok], TABLE, "sim", len(ok), 0, 0,
        start_s=float(demo.t_s[0]),
    )  # fmt: skip
    return online, updates, program


def test_a_narrow_beam_keeps_few_states_and_ends_as_the_offline_beam_pass(
    sort5: PlanSet,
) -> None:
    texts = {str(s) for s in edge_steps(sort5)}
    for seed in (1,):
        online, updates, program = _fed(sort5, seed, beam=1)
        plans = online.plans
        assert isinstance(plans, OnlineBeamPlanFilter)
        assert plans.pruned  # sort-5: 184 merged states on 112 nodes
        for states in plans._states:  # at most one merged state per plan-graph node
            assert len(np.unique(states.node)) == len(states.node)
        assert all(u.step_text is None or u.step_text in texts for u in updates)
        assert any(u.next_target is not None for u in updates)
        final = online.finish()
        offline = ground_exact(program, sort5, ROBUST, beam=1)
        assert [str(s) for s in final.plan] == [str(s) for s in offline.plan]
        assert final.instances.keys() == offline.instances.keys()
        for key, belief in offline.instances.items():
            assert np.allclose(final.instances[key].mean_m, belief.mean_m, atol=1e-9)


def test_a_beam_wide_enough_gives_the_exact_filters_estimates(sort3: PlanSet) -> None:
    exact, exact_updates, _ = _fed(sort3, 3, beam=None)
    wide, wide_updates, _ = _fed(sort3, 3, beam=10_000)
    assert type(exact.plans) is OnlinePlanFilter
    assert not wide.plans.pruned  # type: ignore[attr-defined]
    assert len(exact_updates) == len(wide_updates)
    for a, b in zip(exact_updates, wide_updates, strict=True):
        assert (a.step, a.step_text, a.prefix) == (b.step, b.step_text, b.prefix)
        assert a.step_p == pytest.approx(b.step_p, abs=1e-9)
        ta, tb = a.next_target, b.next_target
        assert (ta is None) == (tb is None)
        if ta is not None and tb is not None:
            assert (ta.text, ta.probability) == (tb.text, pytest.approx(tb.probability))


def test_beam_keep_takes_the_most_probable_states_of_each_node() -> None:
    node = np.array([0, 0, 0, 2, 2, 5])
    log_sum = np.array([-3.0, -1.0, -2.0, -1.0, -1.0, 0.0])
    assert _beam_keep(node, log_sum, 3) is None
    one, two = _beam_keep(node, log_sum, 1), _beam_keep(node, log_sum, 2)
    assert one is not None and one.tolist() == [1, 3, 5]  # ties: the earlier state
    assert two is not None and two.tolist() == [1, 2, 3, 4, 5]
