"""Pick looks: a picked object's instance from its one look, not the segment's mean."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.paths import DATA, DOMAINS

from glide_plan.jobs.gaipat_trials import import_trial
from glide_plan.jobs.ground_demo import ground
from glide_plan.task.loading import load_task
from grounding.demos.demo_folder import read_truth
from grounding.model.params import ModelParams, PickLooks, with_values
from grounding.priors.pick_looks import dwell_groups, pick_look_weights
from perception.fixations.program import read_fixations

GAIPAT = DATA / "gaipat"
DUPLO = DOMAINS / "duplo" / "domain.pddl"


def test_dwells_join_runs_that_return_to_one_place() -> None:
    xy = np.array([[0.10, 0.10], [0.105, 0.10], [0.40, 0.20], [0.11, 0.10], [0.60, 0.30]])
    groups = dwell_groups(xy, step_m=0.025, merge_m=0.03)
    # the look at (0.1, 0.1) is interrupted by a glance and resumed: one dwell
    assert [g.tolist() for g in groups] == [[2], [0, 1, 3], [4]]


def test_a_two_sample_segment_is_not_averaged_across_the_table() -> None:
    """One sample on the block at the plate's edge, one already back on the assembly
    slot: the block's estimate is the first, not their mean 23 cm from both."""
    block, slot = np.array([0.002, 0.234]), np.array([0.469, 0.222])
    xy = np.array([[0.30, 0.10], block, slot, [0.46, 0.22]])
    bounds = np.array([[1, 2], [3, 3]])
    looks = pick_look_weights(xy, bounds, [0], slot[None, :], exclude_m=0.06)
    assert looks[0].tolist() == [0.0, 1.0, 0.0, 0.0]
    # with nothing known to explain the other sample, the last main dwell is kept
    last = pick_look_weights(xy, bounds, [0], np.zeros((0, 2)), exclude_m=0.06)
    assert last[0].tolist() == [0.0, 0.0, 1.0, 0.0]
    # a segment whose every fixation lies at a known place keeps its own estimate
    assert pick_look_weights(xy, np.array([[2, 3]]), [0], slot[None, :], 0.06) == {}


def test_the_last_main_dwell_is_kept_after_a_search() -> None:
    search = np.tile([0.70, 0.05], (3, 1))  # a long look at another block first
    target = np.tile([0.10, 0.30], (2, 1))  # then the block the hand takes
    xy = np.concatenate([search, target])
    w = pick_look_weights(xy, np.array([[0, 4]]), [0], np.zeros((0, 2)), 0.06, min_share=0.5)
    assert w[0].tolist() == [0, 0, 0, 1, 1]
    w = pick_look_weights(xy, np.array([[0, 4]]), [0], np.zeros((0, 2)), 0.06, min_share=0.9)
    assert w[0].tolist() == [1, 1, 1, 0, 0]


def test_pick_looks_is_validated() -> None:
    with pytest.raises(ValueError, match="exclude_m"):
        PickLooks(exclude_m=-0.01)
    with pytest.raises(ValueError, match="min_share"):
        PickLooks(min_share=0.0)


def _pick_errors(demo: Path, params: ModelParams) -> tuple[np.ndarray, list[np.ndarray]]:
    truth = read_truth(demo / "truth.json")
    task = load_task(DUPLO, demo / "problem.pddl")
    program = read_fixations(demo / "fixations.csv", truth.table.outline())
    g = ground(task, program, params=params).grounding
    picks = [j for j, s in enumerate(g.plan) if s.looks_at == "object"]
    errors = [
        np.linalg.norm(g.instances[g.step_keys[j]].mean_m - np.asarray(truth.targets_m[2 * k]))
        for k, j in enumerate(picks)
    ]
    support = [g.program.table_xy_m[g.summary.weights[j] > 0] for j in picks]
    return np.asarray(errors), support


def test_real_trial_picks_come_from_looks_off_the_assembly(tmp_path: Path) -> None:
    """GAIPAT 52687171/tc with the shipped duplo model (without self-refinement): two
    picks whose segments mix
    a look at the block with looks at the assembly are placed within 10 cm only with
    pick looks on; no pick gets worse."""
    demo = tmp_path / "demo"
    import_trial(
        GAIPAT / "participants" / "52687171" / "tc" / "table", GAIPAT / "setup", demo, DUPLO
    )
    shipped = load_task(DUPLO, demo / "problem.pddl").params_for("exact")
    looks = shipped.instances.pick_looks
    assert looks is not None  # the shipped model uses them
    alone = with_values(shipped, {"instances.self_refine": None})  # pick looks alone
    on, support = _pick_errors(demo, alone)
    off, _ = _pick_errors(demo, with_values(alone, {"instances.pick_looks": None}))
    assert int((on < 0.10).sum()) == int((off < 0.10).sum()) + 2
    assert (on <= off + 1e-9).all()
    slots = read_truth(demo / "truth.json").positions_m
    slot_xy = np.array([v for k, v in slots.items() if k.startswith("d")])
    for pts in support:  # no supporting fixation within 6 cm of a slot's true place
        assert pts.size
        gap = np.linalg.norm(pts[:, None, :] - slot_xy[None], axis=2).min(axis=1)
        assert gap.min() > looks.exclude_m


def test_dwell_groups_join_runs_transitively_through_near_medians() -> None:
    # runs at 0, 3.5 and 7 cm (each 3.5 cm from the next: three dwells), then a run
    # back beside the first, which joins its dwell
    xy = np.array([[0.0, 0.0], [0.035, 0.0], [0.07, 0.0], [0.005, 0.0], [0.0, 0.001]])
    dwells = dwell_groups(xy, step_m=0.025, merge_m=0.03)
    assert [d.tolist() for d in dwells] == [[1], [2], [0, 3, 4]]
    chain = np.array([[0.0, 0.0], [0.028, 0.0], [0.056, 0.0]])  # A~B, B~C, not A~C
    assert [d.tolist() for d in dwell_groups(chain, 0.025, 0.03)] == [[0, 1, 2]]
