from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from support.paths import DATA, DOMAINS, all_problems

from glide_plan.errors import PlanSetTooLarge, UnsolvableError
from glide_plan.pddl.reader import PddlTask
from glide_plan.pddl.validators import validate_up, validate_val
from glide_plan.planning.plan_set import ListStatus
from glide_plan.planning.search import PlanningStatus, build_plan_graph
from glide_plan.task.loading import Task, load_task

TOWER = DOMAINS / "tower" / "domain.pddl"
SORT = DOMAINS / "sort" / "domain.pddl"
SHELVES = DATA / "pddl" / "shelves"


def tower(name: str) -> Path:
    return DOMAINS / "tower" / "problems" / f"{name}.pddl"


def sort(n: int) -> Path:
    return DOMAINS / "sort" / "problems" / f"sort-{n}.pddl"


def reference_plans(task: PddlTask, max_len: int) -> set[tuple[str, ...]]:
    """Every plan of at most max_len steps that repeats no state, ending at its first
    goal state, found with unified-planning's own simulator (independent of pyperplan)."""
    from unified_planning.shortcuts import SequentialSimulator

    problem = task.up_problem
    found: set[tuple[str, ...]] = set()
    with SequentialSimulator(problem=problem) as sim:
        start = sim.get_initial_state()
        seen: list[object] = [start]

        def key(state: object) -> frozenset[tuple[str, bool]]:
            return frozenset(
                (str(f), bool(state.get_value(f).bool_constant_value()))  # type: ignore[attr-defined]
                for f in problem.initial_values  # type: ignore[attr-defined]
            )

        keys = {key(start)}

        def dfs(state: object, prefix: list[str]) -> None:
            if sim.is_goal(state):
                found.add(tuple(prefix))
                return
            if len(prefix) == max_len:
                return
            for action, params in sim.get_applicable_actions(state):
                nxt = sim.apply(state, action, params)
                k = key(nxt)
                if nxt is None or k in keys:
                    continue
                keys.add(k)
                dfs(nxt, [*prefix, f"({action.name} {' '.join(str(p) for p in params)})"])
                keys.discard(k)

        dfs(start, [])
        del seen
    return found


def test_tower5_has_exactly_one_plan_of_ten_steps() -> None:
    loaded = load_task(TOWER, tower("tower-5"))
    assert loaded.graph.count() == 1
    [plan] = loaded.graph.list_plans(None).plans
    assert " ".join(map(str, plan)) == (
        "(pick blue-1 table) (place blue-1 building-area) (pick red-1 table) "
        "(place red-1 building-area) (pick green-1 table) (place green-1 building-area) "
        "(pick yellow-1 table) (place yellow-1 building-area) (pick blue-2 table) "
        "(place blue-2 building-area)"
    )
    assert [s.item for s in plan[:2]] == ["blue-1", "building-area"]


@pytest.mark.parametrize("n", range(2, 13))
def test_sort_counts_are_factorial(n: int) -> None:
    graph = load_task(SORT, sort(n)).graph
    assert graph.count() == math.factorial(n)
    assert graph.shortest_length == 2 * n


@pytest.mark.parametrize("n", range(3, 11))
def test_free_tower_counts_are_factorial(n: int) -> None:
    assert load_task(TOWER, tower(f"tower-free-{n}")).graph.count() == math.factorial(n)


@pytest.mark.parametrize("n", range(3, 11))
def test_ordered_towers_have_one_plan(n: int) -> None:
    graph = load_task(TOWER, tower(f"tower-{n}")).graph
    assert graph.count() == 1
    assert graph.shortest_length == 2 * n


@pytest.mark.parametrize(
    ("domain", "problem", "slack"),
    [
        (SORT, sort(3), 0),
        (SORT, sort(3), 2),
        (TOWER, tower("tower-free-3"), 0),
        (TOWER, tower("tower-free-3"), 3),
        (SHELVES / "domain.pddl", SHELVES / "two-cubes.pddl", 0),
        (SHELVES / "domain.pddl", SHELVES / "two-cubes.pddl", 1),
        (SHELVES / "domain.pddl", SHELVES / "two-cubes.pddl", 2),
        (SHELVES / "domain.pddl", SHELVES / "two-cubes.pddl", 4),
    ],
    ids=lambda x: x.stem if isinstance(x, Path) else str(x),
)
def test_plan_set_equals_independent_search(domain: Path, problem: Path, slack: int) -> None:
    loaded = load_task(domain, problem, slack=slack)
    graph = loaded.graph
    mine = {tuple(s.pddl for s in plan) for plan in graph.iter_plans()}
    listed = list(graph.iter_plans())
    assert len(listed) == len(mine), "enumeration yields a plan twice"
    reference = reference_plans(loaded.pddl, graph.shortest_length + slack)
    assert mine == reference
    assert graph.count() == len(reference)


def test_slack_admits_longer_plans_without_repeated_states() -> None:
    counts = [
        load_task(SHELVES / "domain.pddl", SHELVES / "two-cubes.pddl", slack=k).graph.count()
        for k in range(5)
    ]
    assert counts[0] == 2  # a first or b first
    assert counts[1] == counts[0]  # one extra step cannot make a different plan here
    assert counts[0] < counts[2] < counts[4]


def test_enumeration_order_is_fixed_and_matches_unranking() -> None:
    graph = load_task(SORT, sort(4)).graph
    first = [tuple(map(str, p)) for p in graph.iter_plans()]
    again = [tuple(map(str, p)) for p in graph.iter_plans()]
    assert first == again
    unranked = [tuple(str(s) for s in graph.plan_at(i)) for i in range(graph.count())]
    assert unranked == first
    walks = load_task(SHELVES / "domain.pddl", SHELVES / "two-cubes.pddl", slack=4).graph
    listed = [tuple(map(str, p)) for p in walks.iter_plans()]
    assert [tuple(map(str, walks.plan_at(i))) for i in range(walks.count())] == listed
    with pytest.raises(IndexError, match=r"plan index 6 not in 0\.\.5"):
        walks.plan_at(6)


def test_list_limit_status() -> None:
    graph = load_task(SORT, sort(4)).graph
    part = graph.list_plans(5)
    assert len(part.plans) == 5 and part.total == 24 and part.status is ListStatus.TRUNCATED
    whole = graph.list_plans(100)
    assert len(whole.plans) == 24 and whole.status is ListStatus.COMPLETE


def test_sampling_is_uniform() -> None:
    graph = load_task(SORT, sort(3)).graph
    rng = np.random.default_rng(7)
    draws = Counter(tuple(map(str, graph.sample(rng))) for _ in range(6000))
    assert len(draws) == 6
    from scipy.stats import chisquare

    assert chisquare(list(draws.values())).pvalue > 0.001


def test_sampling_with_slack_rejects_repeated_states() -> None:
    graph = load_task(SHELVES / "domain.pddl", SHELVES / "two-cubes.pddl", slack=2).graph
    rng = np.random.default_rng(1)
    plans = {tuple(s.pddl for s in graph.sample(rng)) for _ in range(2000)}
    assert plans == {tuple(s.pddl for s in p) for p in graph.iter_plans()}


def test_slack_plan_set_for_grounding_walks_only_plans() -> None:
    from grounding.model.instances import summarise
    from grounding.posterior.plan_posterior import GroupEvidence, plan_posterior
    from perception.geometry.table import CircleTable

    exact = load_task(SHELVES / "domain.pddl", SHELVES / "two-cubes.pddl", slack=1).graph
    assert exact.as_plan_set() is exact  # no walk can repeat a state
    graph = load_task(SHELVES / "domain.pddl", SHELVES / "two-cubes.pddl", slack=4).graph
    trie = graph.as_plan_set()
    assert trie is not graph and trie is graph.as_plan_set()  # built once
    plans = {tuple(s.pddl for s in p) for p in graph.iter_plans()}
    assert trie.count() == graph.count() == len(plans) == 6
    assert trie.plan_lengths() == sorted({len(p) for p in plans})
    # the graph has walks that repeat a state, so it holds more lengths and paths than plans
    assert graph.count_from[0] > 6
    draw_rng = np.random.default_rng(2)
    draws = Counter(tuple(s.pddl for s in trie.sample(draw_rng)) for _ in range(3000))
    assert set(draws) == plans and min(draws.values()) > 350 and max(draws.values()) < 650
    # the plan posterior on it sums over the plans, each once
    rng = np.random.default_rng(0)
    for length in trie.plan_lengths():
        summary = summarise(rng.random((length, 40)), rng.uniform(-0.5, 0.5, (40, 2)))
        evidence = GroupEvidence(summary, 0.02, CircleTable(0.6).area_m2)
        post = plan_posterior(trie, length, evidence, top_k=10)
        assert post.num_plans == sum(len(p) == length for p in plans)
        assert {tuple(s.pddl for s in p.steps) for p in post.top} <= plans
    with pytest.raises(
        PlanSetTooLarge,
        match=r"with slack= 4 the 6 plans must be listed .* more than 5: use a smaller slack=",
    ):
        fresh = load_task(SHELVES / "domain.pddl", SHELVES / "two-cubes.pddl", slack=4).graph
        fresh.as_plan_set(max_plans=5)


def test_grounding_with_a_large_slack_does_not_hang_on_sampling() -> None:
    # tower-5 with --slack 16: one plan, and a graph of walks that almost never are one
    graph = load_task(TOWER, tower("tower-5"), slack=16).graph
    assert graph.count() == 1
    plan = graph.sample(np.random.default_rng(0))
    assert [s.pddl for s in plan] == [s.pddl for s in next(graph.iter_plans())]


def test_sampling_large_set_is_deterministic_per_seed() -> None:
    graph = load_task(SORT, sort(12)).graph
    a = graph.sample(np.random.default_rng(3))
    b = graph.sample(np.random.default_rng(3))
    assert a == b and len(a) == 24


def test_unsolvable_is_a_status_and_an_error(tmp_path: Path) -> None:
    text = (
        tower("tower-3")
        .read_text()
        .replace("(on red-1 blue-1)", "(on red-1 blue-1) (on blue-1 red-1)")
    )
    bad = tmp_path / "impossible.pddl"
    bad.write_text(text)
    with pytest.raises(
        UnsolvableError, match=r"impossible\.pddl: goal unreachable: none of the \d+ states"
    ):
        load_task(TOWER, bad)
    from glide_plan.pddl.reader import read_task
    from glide_plan.pddl.roles import default_roles_path, read_roles
    from glide_plan.pddl.strips import ground

    task = read_task(TOWER, bad)
    result = build_plan_graph(
        ground(task, read_roles(default_roles_path(TOWER), task.action_parameters()))
    )
    assert result.status is PlanningStatus.UNSOLVABLE and result.graph is None


def _validate_all(loaded: Task, plans: list[list[str]]) -> None:
    for plan in plans:
        assert validate_up(loaded.pddl, plan), plan
        assert validate_val(loaded.pddl, plan), plan


@pytest.mark.parametrize(("domain", "problem"), all_problems(), ids=lambda p: p.stem)
def test_plans_validate_in_unified_planning_and_val(domain: Path, problem: Path) -> None:
    loaded = load_task(domain, problem)
    graph = loaded.graph
    if graph.count() <= 24:
        plans = [[s.pddl for s in p] for p in graph.iter_plans()]
    else:
        rng = np.random.default_rng(0)
        plans = [[s.pddl for s in graph.sample(rng)] for _ in range(3)]
        plans.append([s.pddl for s in next(graph.iter_plans())])
    _validate_all(loaded, plans)


def test_validators_reject_a_broken_plan() -> None:
    loaded = load_task(TOWER, tower("tower-3"))
    [plan] = [[s.pddl for s in p] for p in loaded.graph.iter_plans()]
    assert not validate_up(loaded.pddl, plan[:-1])
    assert not validate_val(loaded.pddl, plan[:-1])
    swapped = [plan[1], plan[0], *plan[2:]]
    assert not validate_up(loaded.pddl, swapped)
    assert not validate_val(loaded.pddl, swapped)


def test_slack_plans_validate() -> None:
    loaded = load_task(SHELVES / "domain.pddl", SHELVES / "two-cubes.pddl", slack=3)
    _validate_all(loaded, [[s.pddl for s in p] for p in loaded.graph.iter_plans()])
