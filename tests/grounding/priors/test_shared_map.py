"""A demonstration's own looks against the other demonstrations' places of its objects."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from support.paths import DOMAINS

from glide_plan.task.loading import load_task
from grounding.demos.simulator import SimConfig, SimulatedDemo, random_layout, simulate
from grounding.demos.simulator import symbols_needing_places as symbols
from grounding.methods.exact import ground_exact
from grounding.methods.fusion import fuse_instances, look_error, shared_places
from grounding.model.instances import InstanceKey, SegmentSummary
from grounding.model.plan_protocol import LinearPlan, start_looked_symbols
from grounding.posterior.grounding_result import Grounding
from grounding.posterior.plan_posterior import InstanceEvidence
from grounding.priors.shared_map import (
    MAP_LOOK_SLIP,
    LookError,
    MapPlaceEvidence,
    SharedPlace,
    bind_to_map,
    on_table,
    p_same_look,
)
from perception.fixations.program import FixationProgram, fixations_from_arrays
from perception.geometry.table import CircleTable, RectTable

SORT = DOMAINS / "sort" / "domain.pddl"
SORT3 = DOMAINS / "sort" / "problems" / "sort-3.pddl"
CLEAN = SimConfig(outlier_burst_prob=0.0, off_table_fraction=0.0, missing_fraction=0.0)
ERROR = LookError(sigma_m=0.02)


@pytest.fixture(scope="module")
def grounding() -> Grounding:
    graph = load_task(SORT, SORT3).graph
    layout = random_layout(symbols(graph.plan_at(0)), CLEAN, np.random.default_rng(8))
    demo = simulate(graph.plan_at(1), CLEAN, np.random.default_rng(20), layout)
    program = fixations_from_arrays(demo.t_s, demo.table_xy_m, CircleTable(0.6))
    return ground_exact(program, load_task(SORT, SORT3).plan_set)


def _starts(g: Grounding) -> list[InstanceKey]:
    return sorted(k for k in g.instances if k[1] == 0)


def _near(g: Grounding, offset_m: float) -> dict[InstanceKey, SharedPlace]:
    return {
        k: SharedPlace(
            xy_m=(float(g.instances[k].mean_m[0] + offset_m), float(g.instances[k].mean_m[1])),
            sigma_m=0.01,
            n_demos=4,
        )
        for k in _starts(g)
    }


def test_a_look_that_agrees_is_bound_between_it_and_the_map(grounding: Grounding) -> None:
    shared = _near(grounding, 0.02)
    bound = bind_to_map(grounding, shared, ERROR)
    for key in _starts(grounding):
        own, place = grounding.instances[key].mean_m, np.asarray(shared[key].xy_m)
        mean = bound.instances[key].mean_m
        # the product of the look (2 cm) and the map (1 cm): 4/5 of the way to the map
        w = (1 / 0.01**2) / (1 / 0.01**2 + 1 / (0.02**2 + 1e-9))
        assert mean == pytest.approx(own + w * (place - own), abs=2e-3)
        assert bound.details["map_bound"][key[0]]["bound"] is True
        assert np.sqrt(bound.instances[key].cov_m2[0, 0]) < 0.01


def test_a_reliable_look_far_from_the_map_keeps_its_own_place(grounding: Grounding) -> None:
    # 5 other looks agree with the map (a slip share of 0.5 / 6); in a scene whose objects
    # stood elsewhere one time in five, a look 30 cm off says the object did
    shared = _near(grounding, 0.0)
    far = _starts(grounding)[0]
    shared[far] = replace(shared[far], xy_m=(shared[far].xy_m[0] + 0.3, shared[far].xy_m[1]))
    assert bind_to_map(grounding, shared, ERROR).details["map_bound"][far[0]]["bound"]
    bound = bind_to_map(grounding, shared, ERROR, prior=0.8)
    assert bound.details["map_bound"][far[0]]["bound"] is False
    np.testing.assert_allclose(bound.instances[far].mean_m, grounding.instances[far].mean_m)


def test_a_look_of_a_demo_that_keeps_slipping_takes_the_maps_place(grounding: Grounding) -> None:
    keys = _starts(grounding)
    shared = {
        k: SharedPlace(
            xy_m=(
                float(-grounding.instances[k].mean_m[0]),
                float(grounding.instances[k].mean_m[1]),
            ),
            sigma_m=0.01,
            n_demos=4,
        )
        for k in keys
    }  # every look of this demo is far from the others' places: its looks slip
    far = {k for k in keys if np.linalg.norm(grounding.instances[k].mean_m - shared[k].xy_m) > 0.2}
    assert len(far) >= 3
    bound = bind_to_map(grounding, shared, ERROR)
    for k in far:
        assert bound.details["map_bound"][k[0]]["slipped"] is True
        np.testing.assert_allclose(bound.instances[k].mean_m, shared[k].xy_m)


def test_the_task_known_places_are_kept(grounding: Grounding) -> None:
    shared = _near(grounding, 0.02)
    key = _starts(grounding)[0]
    bound = bind_to_map(grounding, shared, ERROR, keep=frozenset({key[0]}))
    np.testing.assert_allclose(bound.instances[key].mean_m, grounding.instances[key].mean_m)
    assert key[0] not in bound.details["map_bound"]


def test_the_posterior_of_same_falls_with_distance_and_rises_with_slips() -> None:
    place = SharedPlace(xy_m=(0.3, 0.2), sigma_m=0.015, n_demos=4)
    here = p_same_look(np.array([0.31, 0.2]), 0.0, place, ERROR, 0.05, 0.29)
    there = p_same_look(np.array([0.6, 0.2]), 0.0, place, ERROR, 0.05, 0.29)
    slipping = p_same_look(np.array([0.6, 0.2]), 0.0, place, ERROR, 0.5, 0.29)
    assert here > 0.99 and there < 0.5 < slipping


def test_an_instance_off_the_table_is_moved_onto_its_edge(grounding: Grounding) -> None:
    key = _starts(grounding)[0]
    off = replace(grounding.instances[key], mean_m=np.array([0.9, 0.0]))
    moved = on_table(replace(grounding, instances={**grounding.instances, key: off}))
    np.testing.assert_allclose(moved.instances[key].mean_m, [0.6, 0.0])
    rect = RectTable((0.0, 0.0, 0.76, 0.38))
    np.testing.assert_allclose(
        rect.nearest(np.array([[-0.027, 0.2], [0.3, 0.5]])), [[0, 0.2], [0.3, 0.38]]
    )


def test_the_look_error_is_measured_on_the_demos_and_shrinks_the_map(grounding: Grounding) -> None:
    rng = np.random.default_rng(3)
    demos = []
    for _ in range(5):
        moved = {
            k: replace(b, mean_m=b.mean_m + rng.normal(0, 0.02, 2))
            for k, b in grounding.instances.items()
        }
        demos.append(replace(grounding, instances=moved))
    error = look_error(demos)
    assert 0.012 < error.sigma_m < 0.035  # 2 cm per axis, from 5 demos of 6 objects
    places = shared_places(demos, error)
    fused = fuse_instances(demos, error=error)
    for key, place in places.items():
        assert place.n_demos >= 3
        assert place.sigma_m == pytest.approx(max(0.015, error.sigma_m / np.sqrt(place.n_demos)))
        assert fused[key].sigma_m == pytest.approx(place.sigma_m)


def test_one_other_demo_never_outvotes_a_far_look(grounding: Grounding) -> None:
    keys = _starts(grounding)
    shared = {
        k: SharedPlace(
            xy_m=(
                float(-grounding.instances[k].mean_m[0]),
                float(grounding.instances[k].mean_m[1]),
            ),
            sigma_m=0.02,
            n_demos=1,
        )
        for k in keys
    }  # two demonstrations that disagree everywhere: either may have slipped
    bound = bind_to_map(grounding, shared, ERROR)
    for k in keys:
        if np.linalg.norm(grounding.instances[k].mean_m - shared[k].xy_m) >= 0.05:
            assert bound.details["map_bound"][k[0]]["bound"] is False
            np.testing.assert_allclose(bound.instances[k].mean_m, grounding.instances[k].mean_m)


def test_every_symbol_of_sort_is_looked_at_where_it_starts_but_a_repicked_cube_is_not() -> None:
    task = load_task(SORT, SORT3)
    assert start_looked_symbols(task.plan_set) == {
        "blue-1", "red-1", "green-1", "blue-bin", "red-bin", "green-bin",
    }  # fmt: skip
    pick, drop = task.graph.plan_at(0)[:2]
    # the cube picked again from the bin it was dropped in: its second pick is not its start
    again = LinearPlan([pick, drop, pick])
    assert start_looked_symbols(again) == {drop.item}


@pytest.fixture(scope="module")
def sort3_demo() -> tuple[FixationProgram, SimulatedDemo, dict[str, np.ndarray]]:
    task = load_task(SORT, SORT3)
    plan = task.graph.plan_at(4)
    layout = random_layout(symbols(task.graph.plan_at(0)), CLEAN, np.random.default_rng(8))
    demo = simulate(plan, CLEAN, np.random.default_rng(21), layout)
    program = fixations_from_arrays(demo.t_s, demo.table_xy_m, CircleTable(0.6))
    return program, demo, layout


def test_the_maps_places_of_the_cubes_tell_the_order_the_demo_picked_them(
    sort3_demo: tuple[FixationProgram, SimulatedDemo, dict[str, np.ndarray]],
) -> None:
    program, demo, layout = sort3_demo
    plan_set = load_task(SORT, SORT3).plan_set
    executed = [s.pddl for s in demo.plan]
    alone = ground_exact(program, plan_set, top_k=6)
    # gaze alone: every order of the three cubes explains the looks equally well
    assert alone.top[0].log_prob == pytest.approx(alone.top[-1].log_prob)
    cubes = {"blue-1", "red-1", "green-1"}
    places = {
        c: SharedPlace(xy_m=(float(layout[c][0]), float(layout[c][1])), sigma_m=0.015, n_demos=4)
        for c in cubes
    }

    def with_map(evidence: InstanceEvidence, summary: SegmentSummary) -> InstanceEvidence:
        return MapPlaceEvidence(evidence, summary, places, ERROR, 0.02, program.table.area_m2)

    fused = ground_exact(program, plan_set, top_k=6, evidence_with=with_map)
    assert [s.pddl for s in fused.plan] == executed
    assert fused.top[0].log_prob > np.log(0.99)


def test_a_look_far_from_the_maps_place_costs_at_most_the_slip(
    sort3_demo: tuple[FixationProgram, SimulatedDemo, dict[str, np.ndarray]],
) -> None:
    program = sort3_demo[0]
    g = ground_exact(program, load_task(SORT, SORT3).plan_set)
    j = next(i for i, s in enumerate(g.plan) if s.looks_at == "object")
    cube = g.plan[j].object
    look = g.instances[g.step_keys[j]].mean_m

    def gain(offset_m: float) -> float:
        place = SharedPlace(
            xy_m=(float(look[0] + offset_m), float(look[1])), sigma_m=0.015, n_demos=3
        )
        zero = lambda symbol, group: 0.0  # noqa: E731
        return MapPlaceEvidence(zero, g.summary, {cube: place}, ERROR, 0.02, 1.13)(cube, (j,))

    # at the place: about log(0.9 area / (2 pi var)), var = 1.5² + 2² (look) + 2² (revisit) cm²
    assert gain(0.0) == pytest.approx(np.log(0.9 * 1.13 / (2 * np.pi * 0.001025)), abs=0.1)
    assert gain(0.5) == pytest.approx(np.log(MAP_LOOK_SLIP), abs=1e-6)
    assert gain(0.0) > gain(0.05) > gain(0.5)


def test_an_empty_segment_tells_nothing_of_where_its_object_is(
    sort3_demo: tuple[FixationProgram, SimulatedDemo, dict[str, np.ndarray]],
) -> None:
    g = ground_exact(sort3_demo[0], load_task(SORT, SORT3).plan_set)
    j = next(i for i, s in enumerate(g.plan) if s.looks_at == "object")
    empty = replace(g.summary, n_eff=np.where(np.arange(len(g.plan)) == j, 0.0, g.summary.n_eff))
    place = SharedPlace(xy_m=(0.3, 0.3), sigma_m=0.015, n_demos=3)
    evidence = MapPlaceEvidence(
        lambda s, grp: -1.0, empty, {g.plan[j].object: place}, ERROR, 0.02, 1.13
    )
    assert evidence(g.plan[j].object, (j,)) == -1.0
