"""Several demonstrations of one scene grounded jointly (the CLI: test_cli_fused.py)."""

from __future__ import annotations

import numpy as np
from support.paths import DOMAINS

from glide_plan.task.loading import load_task
from grounding.demos.simulator import SimConfig, SimulatedDemo, random_layout, simulate
from grounding.demos.simulator import symbols_needing_places as symbols
from grounding.methods.exact import ground_exact
from grounding.methods.fusion import FusionOptions, fuse_instances, ground_demos
from grounding.posterior.grounding_result import Grounding
from grounding.priors.known_places import KnownPlace, KnownPlaces
from perception.fixations.program import FixationProgram
from perception.geometry.table import CircleTable

SORT = DOMAINS / "sort" / "domain.pddl"
SORT3 = DOMAINS / "sort" / "problems" / "sort-3.pddl"
CLEAN = SimConfig(outlier_burst_prob=0.0, off_table_fraction=0.0, missing_fraction=0.0)


def program(demo: SimulatedDemo, drop_step: int | None, name: str) -> FixationProgram:
    """The demo's fixations, without the dwell of step ``drop_step`` (gaze lost there)."""
    keep = np.isfinite(demo.table_xy_m).all(axis=1)
    if drop_step is not None:
        keep &= demo.labels != drop_step
    return FixationProgram(
        demo.t_s[keep], demo.table_xy_m[keep], CircleTable(0.6), name, len(keep), 0, 0
    )


def pick_of(g: Grounding, symbol: str) -> np.ndarray:
    j = next(j for j, s in enumerate(g.plan) if s.looks_at == "object" and s.object == symbol)
    return g.instances[g.step_keys[j]].mean_m


def test_fused_place_is_the_densest_agreement() -> None:
    """Three demos agree within 2 cm, two put the symbol elsewhere (apart): the fused
    place is the agreeing three's, not the median pulled towards the others."""
    from dataclasses import dataclass

    @dataclass
    class Belief:
        mean_m: np.ndarray
        cov_m2: np.ndarray
        n_fixations: float

    @dataclass
    class G:
        instances: dict

    means = [(0.30, 0.10), (0.31, 0.11), (0.305, 0.095), (0.40, 0.10), (0.30, 0.25)]
    gs = [G({("b1", 0): Belief(np.array(m), np.eye(2) * 1e-4, 16.0)}) for m in means]
    fused = fuse_instances(gs)  # type: ignore[arg-type]
    np.testing.assert_allclose(fused[("b1", 0)].xy_m, (0.915 / 3, 0.305 / 3), atol=1e-12)
    # two that disagree: the better supported one wins
    two = [G({("b1", 0): Belief(np.array(m), np.eye(2) * 1e-4, n)}) for m, n in
           (((0.1, 0.1), 4.0), ((0.3, 0.3), 40.0))]  # fmt: skip
    assert fuse_instances(two)[("b1", 0)].xy_m == (0.3, 0.3)  # type: ignore[arg-type]


def test_a_look_one_demo_cannot_place_is_placed_by_the_other() -> None:
    """sort-3 in one layout, two orders, the bins' places known. Demo A lost gaze
    during its pick of red-1 (last pick); demo B saw it (first pick). A alone binds
    red-1 to a wrong look; fused, red-1 is where B saw it, and A's other cubes stay."""
    task = load_task(SORT, SORT3)
    graph = task.graph
    plan_a, plan_b = graph.plan_at(0), graph.plan_at(5)
    assert plan_a[4].object == "red-1" and plan_b[0].object == "red-1"
    layout = random_layout(symbols(plan_a), CLEAN, np.random.default_rng(7))
    a = program(simulate(plan_a, CLEAN, np.random.default_rng(1), layout), 4, "a")
    b = program(simulate(plan_b, CLEAN, np.random.default_rng(2), layout), None, "b")
    bins = {s: layout[s] for s in layout if s.endswith("-bin")}
    places = KnownPlaces(
        places={
            s: KnownPlace(xy_m=(float(p[0]), float(p[1])), sigma_m=0.03) for s, p in bins.items()
        }
    )
    plan_set = task.plan_set
    alone = ground_exact(a, plan_set, places=places)
    assert np.linalg.norm(pick_of(alone, "red-1") - layout["red-1"]) > 0.10
    fused = ground_demos([a, b], [plan_set], options=FusionOptions(places=places))
    assert fused.rounds == 1 and len(fused.groundings) == 2
    red = np.asarray(fused.instances[("red-1", 0)].xy_m)
    assert np.linalg.norm(red - layout["red-1"]) < 0.10
    for cube in ("blue-1", "green-1"):
        assert np.linalg.norm(np.asarray(fused.instances[(cube, 0)].xy_m) - layout[cube]) < 0.05
    # B's own grounding is not made worse by A's lost look
    assert np.linalg.norm(pick_of(fused.groundings[1], "red-1") - layout["red-1"]) < 0.10


def test_fused_instances_never_include_the_demo_itself() -> None:
    task = load_task(SORT, SORT3)
    plan = task.graph.plan_at(0)
    layout = random_layout(symbols(plan), CLEAN, np.random.default_rng(3))
    demo = simulate(plan, CLEAN, np.random.default_rng(4), layout)
    g = ground_exact(program(demo, None, "x"), task.plan_set)
    one = fuse_instances([g])
    assert set(one) == {k for k in g.instances if k[1] == 0}
    assert fuse_instances([]) == {}
