"""Online grounding: per-sample filters whose end is the offline exact grounding.

Simulated hard demos (searching glances, distractors) of small tower and sort tasks,
at 60 and 200 Hz, are fed one sample at a time: the prepared samples are the offline
``prepare``'s bit for bit, the final grounding has the offline MAP plan, segments and
instances, and the estimates along the way name real steps of the plan set. Bad
streams and models online grounding cannot run end in one clear message.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from support.paths import DOMAINS

from glide_plan.task.loading import load_task
from grounding.demos.simulator import SimConfig, SimulatedDemo, simulate
from grounding.methods.exact import ground_exact
from grounding.methods.online import WEIGHT_SAMPLES, OnlineGrounder
from grounding.model.online_preparation import OnlinePreparation
from grounding.model.params import ROBUST, with_values
from grounding.model.plan_protocol import PlanSet
from grounding.model.preparation import prepare
from grounding.model.resample import resample
from perception.errors import InputFileError, OptionError
from perception.fixations.program import FixationProgram
from perception.geometry.table import CircleTable

TABLE = CircleTable(0.6)
HARD = SimConfig(glances=2, distractors=3)


def _graph(domain: str, problem: str) -> PlanSet:
    root = DOMAINS / domain
    return load_task(root / "domain.pddl", root / "problems" / f"{problem}.pddl").graph


@pytest.fixture(scope="module")
def tower3() -> PlanSet:
    return _graph("tower", "tower-3")


@pytest.fixture(scope="module")
def sort3() -> PlanSet:
    return _graph("sort", "sort-3")


def _demo(
    graph: PlanSet, seed: int, rate_hz: float
) -> tuple[SimulatedDemo, np.ndarray, FixationProgram]:
    """A hard demo, its raw rows ``(t, x, y)`` (NaN and off-table rows kept), its program."""
    rng = np.random.default_rng(seed)
    demo = simulate(graph.sample(rng), HARD.model_copy(update={"rate_hz": rate_hz}), rng)
    rows = np.column_stack([demo.t_s, demo.table_xy_m])
    ok = np.isfinite(demo.table_xy_m).all(axis=1) & TABLE.contains(demo.table_xy_m)
    program = FixationProgram(
        demo.t_s[ok], demo.table_xy_m[ok], TABLE, "sim", len(ok), 0, 0,
        start_s=float(demo.t_s[0]),
    )  # fmt: skip
    return demo, rows, program


def _fed(graph: PlanSet, rows: np.ndarray) -> tuple[OnlineGrounder, list]:
    online = OnlineGrounder(graph, TABLE, ROBUST)
    updates = [u for t, x, y in rows.tolist() if (u := online.feed(t, x, y)) is not None]
    return online, updates


def test_preparation_one_sample_at_a_time_equals_offline(tower3: PlanSet) -> None:
    for seed, rate in ((1, 60.0), (2, 200.0)):
        demo, _, program = _demo(tower3, seed, rate)
        # a two-sample glitch 10 cm towards the centre in the middle of the first look
        _, start_s, end_s = demo.segments[0]
        i = int(np.searchsorted(program.t_s, 0.5 * (start_s + end_s)))
        xy = program.table_xy_m.copy()
        xy[i : i + 2] -= 0.1 * xy[i] / np.linalg.norm(xy[i])
        program = replace(program, table_xy_m=xy)
        online = OnlinePreparation(ROBUST.resample_hz, ROBUST.despike)
        got = [s for t, (x, y) in zip(program.t_s, xy.tolist(), strict=True)
               for s in online.push(float(t), x, y)]  # fmt: skip
        got += online.flush()
        offline = prepare(program, ROBUST)
        assert len(offline) < len(program) - (1 if rate > 60 else 0)  # despiked (and binned)
        assert np.array_equal(np.array(got), np.column_stack([offline.t_s, offline.table_xy_m]))


@pytest.mark.parametrize(
    ("problem", "seed", "rate_hz"),
    [("tower-3", 11, 60.0), ("tower-3", 12, 200.0), ("sort-3", 13, 60.0), ("sort-3", 14, 200.0)],
)
def test_end_of_stream_is_the_offline_grounding(
    problem: str, seed: int, rate_hz: float, tower3: PlanSet, sort3: PlanSet
) -> None:
    graph = tower3 if problem == "tower-3" else sort3
    _, rows, program = _demo(graph, seed, rate_hz)
    offline = ground_exact(program, graph, ROBUST)
    online, updates = _fed(graph, rows)
    final = online.finish()
    assert not online.recomputed  # the filters' own segmentation, not an offline one
    if problem == "tower-3":  # spikes dropped after they went in: the filters went back
        assert online.undone > 0
    assert final.plan == offline.plan
    assert np.array_equal(final.step_bounds, offline.step_bounds)
    assert final.instances.keys() == offline.instances.keys()
    for key, belief in offline.instances.items():
        assert np.linalg.norm(final.instances[key].mean_m - belief.mean_m) < 0.01
    assert final.log_evidence == pytest.approx(offline.log_evidence, abs=1e-6)
    # one update per binned sample once the filters run (before the despike rounds
    # decide it; the last interval is closed at the end of the stream only)
    assert ROBUST.resample_hz is not None
    binned = len(resample(program, ROBUST.resample_hz))
    assert len(updates) == binned - 1 - WEIGHT_SAMPLES + 1
    # the last estimate, 0.3 s before the end, is the offline plan so far (its last look
    # may not have been recognised yet)
    prefix = updates[-1].prefix
    assert len(prefix) >= len(offline.plan) - 1
    assert prefix == tuple(str(s) for s in offline.plan[: len(prefix)])
    for u in updates:
        assert 0.0 <= u.step_p <= 1.0
        assert u.step_text == (u.prefix[u.step] if u.step >= 0 else None)


def test_estimates_follow_the_demo(tower3: PlanSet) -> None:
    demo, rows, _ = _demo(tower3, 21, 60.0)
    _, updates = _fed(tower3, rows)
    last = updates[-1]
    assert last.step == len(demo.plan) - 1 and last.next_target is None
    # every step is reported at some time, in order
    seen = [u.step for u in updates if u.step >= 0]
    assert sorted(set(seen)) == list(range(len(demo.plan)))
    # the instances so far have a mean on the table and a positive covariance
    for inst in last.instances:
        assert TABLE.contains(inst.mean_m[None, :])[0]
        assert np.all(np.linalg.eigvalsh(inst.cov_m2) > 0)
    # after a pick, the place step's target is the tower, seen before (tower-3: the base)
    mid = next(u for u in updates if u.step == 2 and u.next_target is not None)
    assert mid.next_target is not None and mid.next_target.text.startswith("(place")
    assert mid.next_target.xy_m is not None
    assert 0.0 < mid.next_target.probability <= 1.0
    assert all(u.compute_ms > 0 for u in updates)
    line = last.to_json()
    assert set(line) == {
        "t_s", "at_s", "step", "step_text", "step_p", "prefix", "instances", "next_target",
        "compute_ms",
    }  # fmt: skip


def test_stream_errors_are_one_line(tower3: PlanSet) -> None:
    online = OnlineGrounder(tower3, TABLE, ROBUST, source="gaze.csv")
    online.feed(1.0, 0.1, 0.1)
    online.feed(float("nan"), 0.1, 0.1)  # missing: counted, not an error
    with pytest.raises(InputFileError, match=r"gaze.csv: timestamps not increasing at sample 3"):
        online.feed(0.5, 0.1, 0.1)
    with pytest.raises(InputFileError, match=r"duplicate timestamp at sample 4"):
        online.feed(1.0, 0.1, 0.1)
    empty = OnlineGrounder(tower3, TABLE, ROBUST, source="gaze.csv")
    empty.feed(1.0, 5.0, 5.0)  # off the table
    with pytest.raises(InputFileError, match=r"gaze.csv: no usable sample in 1 rows"):
        empty.finish()


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"segmentation.glances": None}, r"segmentation.glances is null: online grounding needs"),
        ({"instances.self_refine": {}}, r"instances.self_refine is set: self-refinement needs"),
    ],
)
def test_models_it_cannot_run_are_refused(
    values: dict[str, object], message: str, tower3: PlanSet
) -> None:
    with pytest.raises(OptionError, match=message):
        OnlineGrounder(tower3, TABLE, with_values(ROBUST, values))


def test_a_lagged_pair_model_ends_as_offline(tower3: PlanSet) -> None:
    lagged = with_values(ROBUST, {"segmentation.glances.lag_s": 0.1})
    _, rows, program = _demo(tower3, 12, 200.0)
    offline = ground_exact(program, tower3, lagged)
    online = OnlineGrounder(tower3, TABLE, lagged)
    for t, x, y in rows.tolist():
        online.feed(t, x, y)
    final = online.finish()
    assert not online.recomputed
    assert final.plan == offline.plan
    assert np.array_equal(final.step_bounds, offline.step_bounds)
    assert final.log_evidence == pytest.approx(offline.log_evidence, abs=1e-6)


def _right(demo: SimulatedDemo, updates: list) -> float:
    """The share of updates whose step is the true one, or the one before in its first 0.5 s."""
    right = []
    for u in updates:
        begun = [(start, j) for j, start, _ in demo.segments if start <= u.t_s]
        start, j = max(begun) if begun else (-np.inf, -1)
        right.append(u.step == j or (u.step == j - 1 and u.t_s - start < 0.5))
    return float(np.mean(right))


@pytest.mark.slow  # two hard demos replayed (about 3 s)
def test_the_step_under_way_on_hard_demos(tower3: PlanSet, sort3: PlanSet) -> None:
    # searching glances before half of the picks, three distractors, outlier bursts
    # (measured: 0.97 and 0.69; the whole-set figures are benchmarks/bench_live.py's)
    shares = []
    for graph, seed, rate in ((tower3, 31, 60.0), (sort3, 32, 200.0)):
        demo, rows, _ = _demo(graph, seed, rate)
        shares.append(_right(demo, _fed(graph, rows)[1]))
    assert float(np.mean(shares)) >= 0.75, shares
