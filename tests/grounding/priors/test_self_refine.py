"""Self-refinement: a demonstration's own pick looks as look priors, segmented again."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.paths import DATA, DOMAINS

from glide_plan.jobs.gaipat_trials import import_trial
from glide_plan.jobs.ground_demo import ground
from glide_plan.task.loading import load_task
from grounding.demos.demo_folder import read_truth
from grounding.model.params import SelfRefine, with_values
from grounding.posterior.grounding_result import Grounding
from grounding.priors.known_places import KnownPlace, KnownPlaces
from grounding.priors.self_refine import look_priors
from perception.fixations.program import read_fixations

GAIPAT = DATA / "gaipat"
DUPLO = DOMAINS / "duplo" / "domain.pddl"


def _demo(tmp_path: Path, who: str, figure: str) -> Path:
    demo = tmp_path / f"{who}-{figure}"
    import_trial(GAIPAT / "participants" / who / figure / "table", GAIPAT / "setup", demo, DUPLO)
    return demo


def test_settings_are_validated() -> None:
    with pytest.raises(ValueError, match="look_sigma_m"):
        SelfRefine(look_sigma_m=0.0)
    with pytest.raises(ValueError, match="look_weight"):
        SelfRefine(look_weight=1.5)


def test_real_trial_first_pick_is_found_by_its_own_look(tmp_path: Path) -> None:
    """GAIPAT 26300024/tb with the shipped model: the first pick's segment ends a
    sample before the look at the block; segmented again with the demo's own looks
    as priors, it covers it. The plan and its posterior are the first pass's."""
    demo = _demo(tmp_path, "26300024", "tb")
    truth = read_truth(demo / "truth.json")
    task = load_task(DUPLO, demo / "problem.pddl")
    program = read_fixations(demo / "fixations.csv", truth.table.outline())
    shipped = task.params_for("exact")
    assert shipped.instances.self_refine is not None  # the shipped model refines
    on = ground(task, program, params=shipped).grounding
    off = ground(task, program, params=with_values(shipped, {"instances.self_refine": None}))
    off_g = off.grounding
    assert on.details["self_refined"] is True and "self_refined" not in off_g.details
    assert [s.pddl for s in on.plan] == [s.pddl for s in off_g.plan]
    assert [p.log_prob for p in on.top] == [p.log_prob for p in off_g.top]

    def errors(g: Grounding) -> np.ndarray:
        picks = [j for j, s in enumerate(g.plan) if s.looks_at == "object"]
        true = [np.asarray(truth.targets_m[2 * k]) for k in range(len(picks))]
        return np.asarray(
            [
                np.linalg.norm(g.instances[g.step_keys[j]].mean_m - t)
                for j, t in zip(picks, true, strict=True)
            ]
        )

    e_on, e_off = errors(on), errors(off_g)
    assert e_off[0] > 0.10 > 0.05 > e_on[0]
    assert (e_on < 0.10).all()


def test_look_priors_follow_the_plan(tmp_path: Path) -> None:
    """Known places win; picks of objects where they started get the first estimate;
    steps without either get none."""
    demo = _demo(tmp_path, "245213", "tb")
    truth = read_truth(demo / "truth.json")
    task = load_task(DUPLO, demo / "problem.pddl")
    program = read_fixations(demo / "fixations.csv", truth.table.outline())
    first = ground(task, program, params=task.params_for("exact"), use_places=False).grounding
    slot = first.plan[1].item
    places = KnownPlaces(places={slot: KnownPlace(xy_m=(0.38, 0.14), sigma_m=0.01)})
    priors = look_priors(first, places, 0.03)
    assert len(priors) == len(first.plan)
    assert priors[1] == places.places[slot]
    for j, step in enumerate(first.plan):
        p = priors[j]
        if step.looks_at == "object":
            assert p is not None and p.sigma_m == 0.03
            mean = first.instances[first.step_keys[j]].mean_m
            assert p.xy_m == pytest.approx(tuple(mean))
        elif step.item != slot:
            assert p is None
