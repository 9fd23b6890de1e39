"""Searching glances, resampling and the rate-true simulator.

The segment graph with glances equals brute-force enumeration of every path on tiny
programs, and the plain chain when no glance is allowed; resampling bins a fast
program to the model's rate; the simulator's durations are the same in seconds at
any rate; a hard-glances demo at 200 Hz grounds end to end.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
from support.paths import DOMAINS
from typer.testing import CliRunner

from glide_plan.cli.app import app
from grounding.demos.simulator import SimConfig, simulate
from grounding.model.likelihood import PairLogLik, pair_loglik
from grounding.model.params import ROBUST, with_values
from grounding.model.resample import bin_medians, resample
from grounding.segmentation.glances import LagTerms, segment_with_glances
from grounding.segmentation.segment_chain import segment
from grounding.segmentation.segment_options import SegmentationOptions
from perception.fixations.labels import FixationLabel
from perception.fixations.program import FixationProgram
from perception.geometry.table import CircleTable

TOWER = DOMAINS / "tower" / "domain.pddl"
TOWER5 = DOMAINS / "tower" / "problems" / "tower-5.pddl"
runner = CliRunner()


def _program(seed: int, t_len: int) -> tuple[PairLogLik, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    xy = np.cumsum(rng.normal(0.0, 0.03, (t_len, 2)), axis=0)
    t_s = np.cumsum(rng.uniform(0.01, 0.03, t_len))
    return pair_loglik(xy, 1.2, ROBUST.likelihood), t_s, xy


def _patterns(num_steps: int, max_glances: int, free_ends: bool) -> list[list[tuple[str, int]]]:
    """Every sequence of (kind, chain segment) a path may take; -1/-2: the free ends."""

    def transition(k: int) -> list[list[tuple[str, int]]]:
        out = []
        for g in range(max_glances + 1):
            parts = [("trans", k)]
            for _ in range(g):
                parts += [("glance", k), ("trans", k)]
            out.append(parts)
        return out

    ends = [[], *transition(0)] if free_ends else [[]]
    out = []
    middles: list[list[tuple[str, int]]] = [[("item", 0)]]
    for j in range(1, num_steps):
        middles = [m + t + [("item", 2 * j)] for m in middles for t in transition(2 * j - 1)]
    for head in ends:
        for tail in ends:
            for middle in middles:
                out.append(
                    [(kind, -1) for kind, _ in head] + middle + [(kind, -2) for kind, _ in tail]
                )
    return out


def _brute_force(
    pl: PairLogLik,
    t_s: np.ndarray,
    num_steps: int,
    max_glances: int,
    prob: float,
    mean_s: float,
    free_ends: bool,
    min_item_s: float,
    lag: tuple[LagTerms, np.ndarray] | None = None,
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """Evidence, MAP chain bounds, memberships and last-item end probabilities.

    With ``lag`` (the terms and the fixations), every fixation i of an item or glance
    [a, b] whose first fixation ``lag_s`` later is still inside adds its log ratio.
    """
    t_len = t_s.shape[0]
    k_len = 2 * num_steps - 1
    dt = np.diff(t_s)
    scores, priors, labels, last_ends = [], [], [], []
    for pattern in _patterns(num_steps, max_glances, free_ends):
        n = len(pattern)
        for cuts in itertools.combinations(range(1, t_len), n - 1):
            starts, ends = [0, *cuts], [c - 1 for c in cuts] + [t_len - 1]
            score, prior = 0.0, 0.0
            label = np.full(t_len, -1)
            ok = True
            for (kind, k), a, b in zip(pattern, starts, ends, strict=True):
                shortest = min_item_s if kind == "item" else 0.0
                if lag is not None and kind != "trans":
                    shortest = max(shortest, lag[0].lag_s)
                if t_s[b] - t_s[a] < shortest:
                    ok = False
                    break
                if lag is not None and kind != "trans":
                    terms, xy = lag
                    for i in range(a, b + 1):
                        j = int(np.searchsorted(t_s, t_s[i] + terms.lag_s, side="left"))
                        if j <= b:
                            d = np.linalg.norm(xy[j] - xy[i])
                            score += float(terms.log_ratio(np.array([d]))[0])
                within = pl.trans if kind == "trans" else pl.item
                enters = pl.enters_trans if kind == "trans" else pl.enters_item
                score += within[a:b].sum() + (enters[a - 1] if a > 0 else 0.0)
                if kind == "glance":
                    score += math.log(prob) - dt[a:b].sum() / mean_s
                    prior += math.log(prob)
                if k >= 0:
                    label[a : b + 1] = k
                if kind == "item" and k == k_len - 1:
                    last_end = b
            if ok:
                scores.append(score)
                priors.append(prior)
                labels.append(label)
                last_ends.append(last_end)
    s = np.asarray(scores)
    log_z = float(np.logaddexp.reduce(s))
    log_count = float(np.logaddexp.reduce(np.asarray(priors)))
    w = np.exp(s - log_z)
    member = np.zeros((k_len, t_len))
    end_prob = np.zeros(t_len)
    for weight, label, e in zip(w, labels, last_ends, strict=True):
        for k in range(k_len):
            member[k, label == k] += weight
        end_prob[e] += weight
    best = labels[int(np.argmax(s))]
    bounds = np.array(
        [[np.flatnonzero(best == k)[0], np.flatnonzero(best == k)[-1]] for k in range(k_len)]
    )
    return log_z - log_count, bounds, member, end_prob


@pytest.mark.parametrize("free_ends", [False, True], ids=["fixed-ends", "free-ends"])
@pytest.mark.parametrize("min_item_s", [0.0, 0.04])
def test_glance_segmentation_equals_brute_force(free_ends: bool, min_item_s: float) -> None:
    pl, t_s, _ = _program(3, 9)
    got = segment_with_glances(
        pl, 2, t_s, SegmentationOptions(free_ends, min_item_s),
        max_glances=1, glance_prob=0.3, glance_mean_s=0.05,
    )  # fmt: skip
    evidence, bounds, member, end_prob = _brute_force(
        pl, t_s, 2, 1, 0.3, 0.05, free_ends, min_item_s
    )
    assert got.log_evidence == pytest.approx(evidence, abs=1e-9)
    np.testing.assert_array_equal(got.map_bounds, bounds)
    np.testing.assert_allclose(got.membership(), member, atol=1e-9)
    np.testing.assert_allclose(got.end_prob, end_prob, atol=1e-9)


@pytest.mark.parametrize(
    ("free_ends", "min_item_s", "min_head_s"),
    [(False, 0.0, 0.0), (False, 0.05, 0.0), (True, 0.0, 0.0), (True, 0.05, 0.1)],
)
def test_no_glances_is_the_plain_chain(
    free_ends: bool, min_item_s: float, min_head_s: float
) -> None:
    pl, t_s, _ = _program(5, 40)
    options = SegmentationOptions(free_ends, min_item_s, min_head_s=min_head_s)
    chain = segment(pl, 3, t_s, options)
    graph = segment_with_glances(
        pl, 3, t_s, options, max_glances=0,
    )  # fmt: skip
    assert graph.log_evidence == pytest.approx(chain.log_evidence, abs=1e-9)
    np.testing.assert_array_equal(graph.map_bounds, chain.map_bounds)
    np.testing.assert_allclose(graph.membership(), chain.membership(), atol=1e-9)


@pytest.mark.parametrize("free_ends", [False, True], ids=["fixed-ends", "free-ends"])
def test_lagged_dwell_terms_equal_brute_force(free_ends: bool) -> None:
    pl, t_s, xy = _program(7, 9)
    terms = LagTerms(lag_s=0.03, same_m=0.015, apart_m=0.1, outlier_weight=0.005, d_max_m=1.2)
    got = segment_with_glances(
        pl, 2, t_s, SegmentationOptions(free_ends, 0.02),
        max_glances=1, glance_prob=0.3, glance_mean_s=0.05, lag=terms, table_xy_m=xy,
    )  # fmt: skip
    evidence, bounds, member, end_prob = _brute_force(
        pl, t_s, 2, 1, 0.3, 0.05, free_ends, 0.02, lag=(terms, xy)
    )
    assert got.log_evidence == pytest.approx(evidence, abs=1e-9)
    np.testing.assert_array_equal(got.map_bounds, bounds)
    np.testing.assert_allclose(got.membership(), member, atol=1e-9)
    np.testing.assert_allclose(got.end_prob, end_prob, atol=1e-9)


def test_bin_medians_keeps_one_median_point_per_interval() -> None:
    t_s = np.array([0.0, 0.004, 0.008, 0.0167, 0.02, 0.0333])
    xy = np.array([[0.0, 0.0], [1.0, 3.0], [2.0, 1.0], [5.0, 5.0], [7.0, 7.0], [9.0, 9.0]])
    t_out, xy_out = bin_medians(t_s, xy, 60.0)
    np.testing.assert_allclose(t_out, [0.004, 0.01835, 0.0333])
    np.testing.assert_allclose(xy_out, [[1.0, 1.0], [6.0, 6.0], [9.0, 9.0]])
    table = CircleTable(1.0)
    slow = FixationProgram(np.arange(10) / 60.0, np.zeros((10, 2)), table, "s", 10, 0, 0)
    assert resample(slow, 60.0) is slow  # at the model's rate: unchanged
    fast = FixationProgram(np.arange(40) / 240.0, np.zeros((40, 2)), table, "f", 40, 0, 0)
    assert len(resample(fast, 60.0)) == 11  # 40 samples over 0.1625 s


def _runs(labels: np.ndarray, code: int) -> list[int]:
    """Lengths (samples) of the runs of ``code`` in ``labels``."""
    hit = np.concatenate([[0], (labels == code).astype(int), [0]])
    edges = np.flatnonzero(np.diff(hit))
    return list(edges[1::2] - edges[0::2])


@pytest.mark.parametrize("rate_hz", [60.0, 240.0])
def test_simulator_durations_are_in_seconds_at_any_rate(rate_hz: float) -> None:
    from glide_plan.task.loading import load_task

    plan = load_task(TOWER, TOWER5).graph.sample(np.random.default_rng(0))
    config = SimConfig(
        rate_hz=rate_hz, glances=2, distractors=3, off_table_fraction=0.0, missing_fraction=0.0
    )
    glances, transitions, bursts, glanced, picks = [], [], [], 0, 0
    dt = 1.0 / rate_hz
    for seed in range(15):
        demo = simulate(plan, config, np.random.default_rng(seed))
        glances += [n * dt for n in _runs(demo.labels, FixationLabel.GLANCE)]
        transitions += [n * dt for n in _runs(demo.labels, FixationLabel.TRANSITION)]
        bursts += [n * dt for n in _runs(demo.labels, FixationLabel.OUTLIER)]
        for j, step in enumerate(demo.plan):
            if step.looks_at == "object":
                picks += 1
                before = np.flatnonzero(demo.labels == j)[0]
                prev = np.flatnonzero((demo.labels >= 0) & (np.arange(len(demo.labels)) < before))
                window = demo.labels[prev[-1] + 1 if prev.size else 0 : before]
                glanced += bool((window == FixationLabel.GLANCE).any())
    # a glance lasts 0.2-0.45 s, a transition 2/60-7/60 s, an outlier burst at most 5/60 s
    # (in continuous time: a run of samples is within one sample interval of it)
    assert 0.2 - dt <= min(glances) and max(glances) <= 0.45 + dt
    assert 2 / 60 - dt <= min(transitions) and max(transitions) <= 7 / 60 + dt
    assert max(bursts) <= 5 / 60 + dt
    assert 0.3 < glanced / picks < 0.7  # before about half of the picks


def test_a_hard_glances_demo_at_200_hz_grounds_every_cube(tmp_path: Path) -> None:
    demo = tmp_path / "d"
    # seed 0: the first whose demo holds more than 1 s of glances (the robot at the
    # table's centre: objects all around it)
    args = ["simulate", "-d", str(TOWER), "-p", str(TOWER5), "--out", str(demo), "--seed", "0"]
    args += ["--robot-pose", "0,0,0"]
    made = runner.invoke(app, [*args, "--glances", "2", "--distractors", "3", "--rate", "200"])
    assert made.exit_code == 0, made.output
    rows = (demo / "fixations.csv").read_text().splitlines()[1:]
    assert sum(r.endswith(f",{int(FixationLabel.GLANCE)}") for r in rows) > 200  # > 1 s of glances
    result = runner.invoke(app, ["evaluate", str(demo), "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["within_10cm"] == 1.0
    # the same demo defeats the model without glance segments and resampling
    before = tmp_path / "before.json"
    before.write_text(
        with_values(ROBUST, {"segmentation.glances": None, "resample_hz": None}).model_dump_json()
    )
    old = runner.invoke(app, ["evaluate", str(demo), "--json", "--params", str(before)])
    assert old.exit_code == 0, old.output
    assert json.loads(old.stdout)["within_10cm"] < 1.0


def _staged_brute_force(
    pl: PairLogLik,
    t_s: np.ndarray,
    num_steps: int,
    prob_before: list[float],
    prob_after: float,
    mean_s: float,
    min_s: float,
    free_ends: bool,
    min_item_s: float,
    rise_s: float,
    stages: int,
) -> tuple[float, np.ndarray, np.ndarray]:
    """Evidence, MAP chain bounds and memberships, with rising item stages (one glance).

    Every path is listed: each item a run of stages (entered at stage ``s0``, the
    ``s0`` stages before passed at once at ``s0`` leaving factors; not at the first
    fixation), the last one its main stage; each pair inside a rising stage costs
    ``dt / rise_s`` and leaving one ``log(1 - exp(-dt / rise_s))``, in the prior too.
    A glance before step j costs ``log(prob_before[j])`` (after the last:
    ``prob_after``).
    """
    t_len = t_s.shape[0]
    k_len = 2 * num_steps - 1
    dt = np.diff(t_s)
    leave = np.log(-np.expm1(-dt / rise_s))
    scores, priors, labels = [], [], []
    for pattern in _patterns(num_steps, 1, free_ends):
        # expand each item into its stage runs: ("stage", k, s, skipped or -1 = continued)
        variants: list[list[tuple[str, int, int, int]]] = [[]]
        for kind, k in pattern:
            if kind != "item":
                variants = [[*v, (kind, k, 0, 0)] for v in variants]
                continue
            runs = [
                [("item", k, s0, s0)] + [("item", k, s, -1) for s in range(s0 + 1, stages + 1)]
                for s0 in range(stages + 1)
            ]
            variants = [v + r for v in variants for r in runs]
        for parts in variants:
            n = len(parts)
            for cuts in itertools.combinations(range(1, t_len), n - 1):
                starts, ends = [0, *cuts], [c - 1 for c in cuts] + [t_len - 1]
                score, prior, ok = 0.0, 0.0, True
                label = np.full(t_len, -1)
                for (kind, k, s, skipped), a, b in zip(parts, starts, ends, strict=True):
                    if kind == "item" and s == stages and t_s[b] - t_s[a] < min_item_s:
                        ok = False
                    if kind == "glance" and t_s[b] - t_s[a] < min_s:
                        ok = False
                    if kind == "item" and a == 0 and skipped > 0:
                        ok = False  # only the first stage starts the program
                    if not ok:
                        break
                    within = pl.trans if kind == "trans" else pl.item
                    score += within[a:b].sum()
                    if a > 0:
                        if kind == "item" and skipped == -1:
                            score += pl.item[a - 1]  # a stage continues the look
                            prior += leave[a - 1]
                        else:
                            score += (
                                pl.enters_trans[a - 1] if kind == "trans" else pl.enters_item[a - 1]
                            )
                            if kind == "item":
                                prior += skipped * leave[a - 1]
                    if kind == "item" and s < stages:
                        prior -= dt[a:b].sum() / rise_s
                    if kind == "glance":
                        before = (k + 1) // 2 if k >= 0 else (0 if k == -1 else -1)
                        q = prob_before[before] if before >= 0 else prob_after
                        score -= dt[a:b].sum() / mean_s
                        prior += math.log(q)
                    if k >= 0:
                        label[a : b + 1] = k
                if ok:
                    scores.append(score + prior)
                    priors.append(prior)
                    labels.append(label)
    s_arr = np.asarray(scores)
    log_z = float(np.logaddexp.reduce(s_arr))
    log_count = float(np.logaddexp.reduce(np.asarray(priors)))
    w = np.exp(s_arr - log_z)
    member = np.zeros((k_len, t_len))
    for weight, label in zip(w, labels, strict=True):
        for k in range(k_len):
            member[k, label == k] += weight
    best = labels[int(np.argmax(s_arr))]
    bounds = np.array(
        [[np.flatnonzero(best == k)[0], np.flatnonzero(best == k)[-1]] for k in range(k_len)]
    )
    return log_z - log_count, bounds, member


@pytest.mark.parametrize("free_ends", [False, True], ids=["fixed-ends", "free-ends"])
@pytest.mark.parametrize("stages", [1, 2])
def test_rising_item_stages_equal_brute_force(free_ends: bool, stages: int) -> None:
    """Rising stages (a soft minimum look), glance priors by step and a shortest glance."""
    pl, t_s, _ = _program(11, 8)
    got = segment_with_glances(
        pl, 2, t_s, SegmentationOptions(free_ends, 0.02),
        max_glances=1, glance_prob=0.3, glance_mean_s=0.05, glance_min_s=0.01,
        item_rise_s=0.03, item_rise_stages=stages, glance_prob_before=[0.5, 0.1],
    )  # fmt: skip
    evidence, bounds, member = _staged_brute_force(
        pl, t_s, 2, [0.5, 0.1], 0.3, 0.05, 0.01, free_ends, 0.02, 0.03, stages
    )
    assert got.log_evidence == pytest.approx(evidence, abs=1e-9)
    np.testing.assert_array_equal(got.map_bounds, bounds)
    np.testing.assert_allclose(got.membership(), member, atol=1e-9)


def test_rising_stages_make_a_glance_long_look_an_unlikely_item() -> None:
    """The soft minimum: of a 0.15 s and a 0.6 s look, the short one is rarely the step's."""
    rng = np.random.default_rng(0)
    t_s = np.arange(0.0, 0.8, 1 / 60)
    n_short = 9  # 0.15 s, then a 3-sample saccade of 15 cm, then the long look
    xy = np.zeros((t_s.shape[0], 2))
    xy[n_short : n_short + 3, 0] = [0.05, 0.1, 0.15]
    xy[n_short + 3 :, 0] = 0.2
    xy += rng.normal(0.0, 0.003, xy.shape)
    pl = pair_loglik(xy, 1.2, ROBUST.likelihood)
    free = SegmentationOptions(free_ends=True)
    plain = segment_with_glances(pl, 1, t_s, free, max_glances=1, glance_mean_s=0.3)
    risen = segment_with_glances(
        pl, 1, t_s, free, max_glances=1, glance_mean_s=0.3, item_rise_s=0.1, item_rise_stages=3
    )
    plain_item, risen_item = plain.membership()[0], risen.membership()[0]
    # without the soft minimum the short look is the item in about one path in five
    assert plain_item[n_short // 2] > 0.15 and risen_item[n_short // 2] < 0.05
    assert risen_item[-5] > 0.9


def test_despiking_removes_a_burst_longer_than_half_its_window() -> None:
    """A 4-sample burst (5/60 s) inside a dwell: one round leaves its edges, rounds don't."""
    from grounding.model.despike import spike_mask
    from grounding.model.preparation import prepare

    rng = np.random.default_rng(3)
    xy = rng.normal(0.0, 0.003, (40, 2))
    xy[20:24] = np.array([0.4, 0.1]) + rng.normal(0.0, 0.01, (4, 2))
    t_s = np.arange(40) / 60.0
    once = spike_mask(xy)
    assert 0 < once[20:24].sum() < 4  # a single round: the burst's edges stay
    program = FixationProgram(t_s, xy, CircleTable(1.0), "s", 40, 0, 0)
    kept = prepare(program, ROBUST)
    assert len(kept) == 36 and np.abs(kept.table_xy_m).max() < 0.05
