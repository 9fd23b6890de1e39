"""The layered plan posterior against the reference pass of ``tests/support``."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest
from support import reference_posterior as REFERENCE
from support.paths import DOMAINS

import grounding.methods.exact as exact
import grounding.methods.exact_pass as exact_pass
from glide_plan.task.loading import load_task
from grounding.demos.scoring import partition
from grounding.demos.simulator import SimConfig, simulate
from grounding.model.instances import summarise
from grounding.model.plan_protocol import Step
from grounding.posterior.plan_posterior import (
    GroupEvidence,
    PlanPosterior,
    PosteriorTooLarge,
    plan_posterior,
    state_lattice,
)
from grounding.posterior.state_lattice import StateLattice
from grounding.priors.known_places import KnownPlace, KnownPlaceEvidence, KnownPlaces
from perception.fixations.program import FixationProgram
from perception.geometry.table import CircleTable

TABLE = CircleTable(0.6)


TASKS = [
    "sort:sort-3",
    "sort:sort-5",
    "sort:sort-6",
    "tower:tower-free-4",
    "tower:tower-free-5",
    "duplo:tb",
    "duplo:car",
]


def _graph(name: str):  # type: ignore[no-untyped-def]
    domain, problem = name.split(":")
    return load_task(None, DOMAINS / domain / "problems" / f"{problem}.pddl").graph


def _evidence(length: int, seed: int, known: bool = False) -> GroupEvidence:
    """Random segments: clustered so that some groupings score far better than others."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-0.4, 0.4, (4, 2))
    xy = (centres[rng.integers(0, 4, 60)] + rng.normal(0, 0.02, (60, 2))).clip(-0.55, 0.55)
    weights = rng.random((length, 60)) ** 4
    summary = summarise(weights, xy)
    if not known:
        return GroupEvidence(summary, 0.02, TABLE.area_m2)
    places = KnownPlaces(places={"blue-bin": KnownPlace(xy_m=(0.1, 0.2), sigma_m=0.03)})
    return KnownPlaceEvidence(summary, 0.02, TABLE.area_m2, places)


def _score(evidence: GroupEvidence, steps: Sequence[Step]) -> float:
    """A plan's score summed from scratch (groups in order of first look)."""
    total = 0.0
    for group in sorted(partition(steps), key=min):
        j = min(group)
        total += evidence(steps[j].item, tuple(sorted(group)))
    return total


def _assert_same(
    old: REFERENCE.PlanPosterior,
    new: PlanPosterior,
    every: dict[tuple[Step, ...], tuple[float, int]],
) -> None:
    """``new`` equals ``old``; its best plans are the best of ``every`` plan.

    ``every``: each plan's score (from the reference pass) and its place in the plan
    graph's order. Ties of equal score go to the plan listed first.
    """
    assert new.num_plans == old.num_plans
    assert new.num_states == old.num_states
    assert new.pruned == old.pruned
    assert abs(new.log_z - old.log_z) <= 1e-12 * max(1.0, abs(old.log_z))
    # the same scores, best first, bit for bit (the same sums in the same order)
    assert [p.score for p in new.top] == [p.score for p in old.top]
    best = sorted(every.items(), key=lambda kv: (-kv[1][0], kv[1][1]))[: len(new.top)]
    assert [p.steps for p in new.top] == [steps for steps, _ in best]
    for p in new.top:
        assert p.log_prob == pytest.approx(p.score - new.log_z, abs=1e-12)


def _every(graph, length, evidence, **kwargs) -> dict[tuple[Step, ...], tuple[float, int]]:  # type: ignore[no-untyped-def]
    """Every plan's score from the reference pass, and its index in the plan graph's order."""
    order = {tuple(p): i for i, p in enumerate(graph.iter_plans())}
    listed = REFERENCE.plan_posterior(graph, length, evidence, top_k=len(order) + 1, **kwargs)
    return {p.steps: (p.score, order[p.steps]) for p in listed.top}


@pytest.mark.parametrize("name", TASKS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_pass_equals_the_reference_pass(name: str, seed: int) -> None:
    graph = _graph(name)
    length = graph.plan_lengths()[0]
    evidence = _evidence(length, seed)
    every = _every(graph, length, evidence)
    for top_k in (1, 5, 40):
        old = REFERENCE.plan_posterior(graph, length, evidence, top_k=top_k)
        new = plan_posterior(graph, length, evidence, top_k=top_k)
        _assert_same(old, new, every)
    # the MAP plan's class, as ground_exact asks for it
    plan = new.top[0].steps
    old = REFERENCE.plan_posterior(graph, length, evidence, top_k=1, same_groups_as=plan)
    new = plan_posterior(graph, length, evidence, top_k=1, same_groups_as=plan)
    _assert_same(old, new, _every(graph, length, evidence, same_groups_as=plan))
    assert new.num_plans >= 1


@pytest.mark.parametrize("seed", [0, 1])
def test_known_places_and_filters_equal_the_reference_pass(seed: int) -> None:
    graph = _graph("sort:sort-5")
    evidence = _evidence(10, seed, known=True)
    for accept in (None, lambda j, s: not (j == 1 and s.location == "red-bin")):
        old = REFERENCE.plan_posterior(graph, 10, evidence, accept=accept)
        new = plan_posterior(graph, 10, evidence, accept=accept)
        _assert_same(old, new, _every(graph, 10, evidence, accept=accept))
    # a wide beam prunes nothing and is the exact pass
    wide = plan_posterior(graph, 10, evidence, beam=10_000)
    old = REFERENCE.plan_posterior(graph, 10, evidence, beam=10_000)
    _assert_same(old, wide, _every(graph, 10, evidence))


def test_ties_go_to_the_plan_listed_first() -> None:
    graph = _graph("sort:sort-4")
    evidence = _evidence(8, 3)
    post = plan_posterior(graph, 8, evidence, top_k=6)
    scored = [(_score(evidence, p), i, p) for i, p in enumerate(graph.iter_plans())]
    best = sorted(scored, key=lambda s: (-s[0], s[1]))[:6]
    assert [tuple(p.steps) for p in post.top] == [tuple(p) for _, _, p in best]
    # sort-4 has two blue cubes: the best score is shared by plans that swap them
    assert post.top[0].score == post.top[1].score


def test_the_state_count_on_the_graph_is_the_pass_s() -> None:
    graph = _graph("sort:sort-7")
    evidence = _evidence(14, 0)
    lattice = StateLattice(graph, 14)
    counted = lattice.count_states(10**9)
    assert counted.complete and counted.depth == 14
    post = plan_posterior(graph, 14, evidence, lattice=lattice)
    assert (
        counted.states
        == post.num_states
        == REFERENCE.plan_posterior(graph, 14, evidence).num_states
    )
    with pytest.raises(ValueError, match="the lattice is for 14 steps, not 12"):
        plan_posterior(graph, 12, evidence, lattice=lattice)


class _Counting:
    """Evidence that counts its calls."""

    def __init__(self, inner: GroupEvidence) -> None:
        self.inner, self.calls = inner, 0

    def __call__(self, symbol: str, group: tuple[int, ...]) -> float:
        self.calls += 1
        return self.inner(symbol, group)


def test_a_pass_past_its_bound_refuses_before_any_evidence() -> None:
    graph = _graph("sort:sort-6")
    evidence = _Counting(_evidence(12, 0))
    with pytest.raises(
        PosteriorTooLarge,
        match=r"^the posterior over 720 plans needs more than 100 partial-plan states \("
        r"counted on the plan graph before any evidence: [0-9,]+ by step \d+ of 12; .*"
        r"ground with beam= \(approximate, e\.g\. 10\)",
    ):
        plan_posterior(graph, 12, evidence, max_states=100)
    assert evidence.calls == 0
    with pytest.raises(PosteriorTooLarge, match="needs more than 100 partial-plan states"):
        state_lattice(graph, 12, max_states=100)
    assert state_lattice(graph, 12, max_states=776) is not None  # sort-6 needs 776
    assert state_lattice(_graph("tower:tower-5"), 10) is None  # one plan: no pass


def test_ground_exact_refuses_before_segmenting(monkeypatch: pytest.MonkeyPatch) -> None:
    graph = _graph("sort:sort-6")
    rng = np.random.default_rng(0)
    demo = simulate(graph.sample(rng), SimConfig(), rng)
    ok = np.isfinite(demo.table_xy_m).all(axis=1) & TABLE.contains(demo.table_xy_m)
    program = FixationProgram(
        demo.t_s[ok], demo.table_xy_m[ok], TABLE, "demo.csv", int(ok.sum()), 0, 0
    )

    def no_segmentation(*args: object, **kwargs: object) -> None:
        raise AssertionError("segmented before refusing")

    monkeypatch.setattr(exact_pass, "DEFAULT_MAX_STATES", 100)
    monkeypatch.setattr(exact_pass, "segment_length", no_segmentation)
    with pytest.raises(exact.GroundingError, match=r"demo\.csv: .*ground with beam= "):
        exact.ground_exact(program, graph)


class _Wide:
    """A plan set of ``layers`` steps with four parallel edges each: 4**layers plans."""

    def __init__(self, layers: int) -> None:
        self.layers = layers

    @property
    def root(self) -> int:
        return 0

    def successors(self, node: int) -> list[tuple[Step, int]]:
        if node >= self.layers:
            return []
        return [
            (Step("take", f"o{node}-{k}", "here", "object", True, f"(take o{node}-{k})"), node + 1)
            for k in range(4)
        ]

    def is_final(self, node: int) -> bool:
        return node == self.layers

    def depth(self, node: int) -> int:
        return node

    def count(self) -> int:
        return 4**self.layers

    def plan_lengths(self) -> list[int]:
        return [self.layers]

    def sample(self, rng: np.random.Generator) -> list[Step]:
        return [self.successors(j)[int(rng.integers(4))][0] for j in range(self.layers)]


def test_plan_counts_past_64_bits_stay_exact() -> None:
    plan_set = _Wide(40)
    summary = summarise(np.ones((40, 5)), np.zeros((5, 2)))
    evidence = GroupEvidence(summary, 0.02, TABLE.area_m2)
    post = plan_posterior(plan_set, 40, evidence, top_k=2)
    assert post.num_plans == 4**40 > 2**64
    assert post.log_z == pytest.approx(40 * (evidence.log_uniform + math.log(4)), abs=1e-9)
    # every plan scores the same: the first listed ranks first, then the one after it
    assert [s.object for s in post.top[0].steps] == [f"o{j}-0" for j in range(40)]
    assert [s.object for s in post.top[1].steps][-1] == "o39-1"
    assert post.num_states == 41


def test_lattices_are_kept_for_the_next_demo_and_recounted_per_bound() -> None:
    from grounding.posterior.state_lattice import forget_lattices, lattice_of

    forget_lattices()
    graph = _graph("sort:sort-6")
    first = state_lattice(graph, 12)
    assert first is not None and lattice_of(graph, 12) is first
    with pytest.raises(PosteriorTooLarge, match=r"more than 500 .* [0-9,]+ by step \d+ of 12"):
        state_lattice(graph, 12, max_states=500)  # counted already, with a larger bound
    assert first.count_states(776).complete and not first.count_states(775).complete
    other = _graph("sort:sort-5")
    state_lattice(other, 10)
    state_lattice(_graph("sort:sort-4"), 8)
    assert lattice_of(graph, 12) is not first  # only the last two are kept
    forget_lattices()


class _ProtocolOnly:
    """A plan set seen through the :class:`~grounding.model.plan_protocol.PlanSet` protocol alone."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner

    @property
    def root(self) -> int:
        return int(self.inner.root)

    def successors(self, node: int) -> Any:
        return self.inner.successors(node)

    def is_final(self, node: int) -> bool:
        return bool(self.inner.is_final(node))

    def depth(self, node: int) -> int:
        return int(self.inner.depth(node))

    def count(self) -> int:
        return int(self.inner.count())

    def plan_lengths(self) -> Any:
        return self.inner.plan_lengths()

    def sample(self, rng: np.random.Generator) -> list[Step]:
        return list(self.inner.sample(rng))


@pytest.mark.parametrize("slack", [0, 2])
def test_the_edge_table_reads_the_graph_as_the_protocol_does(slack: int) -> None:
    task = load_task(None, DOMAINS / "tower" / "problems" / "tower-free-3.pddl", slack=slack)
    plan_set = task.plan_set  # with slack 2: the plans' prefix tree, numbered depth-first
    assert hasattr(plan_set, "edge_table")
    for length in plan_set.plan_lengths():
        evidence = _evidence(length, length)
        a = plan_posterior(plan_set, length, evidence, top_k=50)
        b = plan_posterior(_ProtocolOnly(plan_set), length, evidence, top_k=50)
        assert (a.num_plans, a.num_states, a.log_z) == (b.num_plans, b.num_states, b.log_z)
        assert [(p.steps, p.score) for p in a.top] == [(p.steps, p.score) for p in b.top]
        assert a.num_plans > 0


def test_signatures_merge_exactly_even_when_their_hashes_collide() -> None:
    from grounding.posterior.state_lattice import _merge

    rng = np.random.default_rng(5)
    nodes = rng.integers(10, 14, 300)
    rows = rng.integers(0, 3, (300, 3)).astype(np.int32)
    odd = rng.integers(1, 2**63, size=4, dtype=np.uint64) | 1
    for multipliers in (odd, np.zeros(4, dtype=np.uint64)):  # zeros: every hash collides
        child, merged_nodes, merged_rows = _merge(nodes, rows, multipliers)
        assert list(merged_nodes) == sorted(merged_nodes)
        np.testing.assert_array_equal(merged_nodes[child], nodes)
        np.testing.assert_array_equal(merged_rows[child], rows)
        pairs = {(n, *r) for n, r in zip(nodes.tolist(), rows.tolist(), strict=True)}
        assert len(merged_nodes) == len(pairs)


@pytest.mark.parametrize("name", ["sort:sort-6", "tower:tower-free-5", "duplo:car"])
def test_the_map_class_from_a_counted_lattice_equals_expanding_again(name: str) -> None:
    graph = _graph(name)
    length = graph.plan_lengths()[0]
    evidence = _evidence(length, 4)
    lattice = StateLattice(graph, length)
    assert lattice.count_states(10**6).complete
    best = plan_posterior(graph, length, evidence, lattice=lattice).top[0].steps
    for plan in (best, next(iter(graph.iter_plans()))):
        counted = plan_posterior(graph, length, evidence, same_groups_as=plan, lattice=lattice)
        expanded = plan_posterior(graph, length, evidence, same_groups_as=plan)
        old = REFERENCE.plan_posterior(graph, length, evidence, same_groups_as=plan)
        for post in (counted, expanded):
            assert (post.num_plans, post.num_states) == (old.num_plans, old.num_states)
            assert post.log_z == pytest.approx(old.log_z, abs=1e-12)
            assert [p.score for p in post.top] == [p.score for p in old.top]
        assert [p.steps for p in counted.top] == [p.steps for p in expanded.top]
        assert counted.num_plans >= 1
