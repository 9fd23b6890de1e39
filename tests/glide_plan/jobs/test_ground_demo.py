"""``ground``: the method looked up in the registry, its options built from the keywords."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.paths import DOMAINS

from glide_plan.cli.flags import message_for
from glide_plan.jobs.demo_jobs import simulate_demo
from glide_plan.jobs.ground_demo import GroundResult, ground
from glide_plan.task.loading import Task, load_task
from grounding.demos.demo_folder import read_truth
from grounding.demos.simulator import SimConfig
from grounding.methods.exact_options import ExactOptions
from grounding.methods.importance_sampling import ISOptions
from grounding.methods.registry import METHODS, options_taking
from perception.errors import OptionError
from perception.geometry.table import TableOutline

SORT = DOMAINS / "sort" / "domain.pddl"
SORT3 = DOMAINS / "sort" / "problems" / "sort-3.pddl"


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> tuple[Task, Path, TableOutline]:
    task = load_task(SORT, SORT3)
    out = tmp_path_factory.mktemp("demo")
    simulate_demo(task, out, SimConfig(), seed=5)
    return task, out / "fixations.csv", read_truth(out / "truth.json").table.outline()


def test_every_method_has_a_runner_and_an_options_type() -> None:
    assert list(METHODS) == ["exact", "is"]
    assert METHODS["exact"].options is ExactOptions and METHODS["is"].options is ISOptions
    assert options_taking("beam") == ["exact"] and options_taking("n_samples") == ["is"]


def test_an_unknown_method_is_refused_by_its_parameter(demo: tuple) -> None:
    task, fixations, table = demo
    with pytest.raises(OptionError, match=r"^method= must be one of exact, is, got 'mcmc'$") as e:
        ground(task, fixations, table, "mcmc")  # type: ignore[arg-type]
    assert message_for(e.value) == "--method must be one of exact, is, got 'mcmc'"


def test_options_that_do_not_fit_the_method_name_their_parameter(demo: tuple) -> None:
    task, fixations, table = demo
    with pytest.raises(OptionError, match=r"^beam= applies to --method exact$"):
        ground(task, fixations, table, "is", beam=4)
    with pytest.raises(OptionError, match=r"^estimate= must be 'map' or 'posterior'") as e:
        ground(task, fixations, table, estimate="mode")  # type: ignore[arg-type]
    assert message_for(e.value).startswith("--estimate must be")
    with pytest.raises(OptionError, match=r"^options= must be ExactOptions for method 'exact'"):
        ground(task, fixations, table, options=ISOptions())
    with pytest.raises(OptionError, match=r"^options= replaces estimate, beam, samples"):
        ground(task, fixations, table, beam=4, options=ExactOptions())


def _same(a: GroundResult, b: GroundResult) -> None:
    assert a.grounding.plan == b.grounding.plan
    assert a.grounding.top[0].log_prob == b.grounding.top[0].log_prob
    assert a.model.parameters == b.model.parameters


def test_options_as_one_object_ground_as_the_keywords(demo: tuple) -> None:
    task, fixations, table = demo
    keywords = ground(task, fixations, table, estimate="posterior", beam=50)
    given = ground(task, fixations, table, options=ExactOptions(estimate="posterior", beam=50))
    _same(keywords, given)
    sampled = ground(task, fixations, table, "is", samples=300, seed=2)
    _same(sampled, ground(task, fixations, table, "is", options=ISOptions(300, 2)))
    assert sampled.model.parameters["n_samples"] == 300
    assert np.isfinite(sampled.grounding.top[0].log_prob)
