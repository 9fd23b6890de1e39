"""The plan-set search's time bound: a prediction from the task and the first layers.

Real searches on generated towers and sort problems (``tools/make_problems.py``), and
the budget's arithmetic on a fake clock.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from support.cli import run_glide
from support.paths import DOMAINS, ROOT

from glide_plan.pddl.reader import read_task
from glide_plan.pddl.roles import read_roles
from glide_plan.pddl.strips import StripsTask, ground
from glide_plan.planning.budget import SearchBudget, plan_length_bound
from glide_plan.planning.search import (
    PlanningStatus,
    _has_dead_ends,
    _relaxed_alive,
    build_plan_graph,
)

sys.path.insert(0, str(ROOT / "tools"))
from make_problems import COLOURS, TOWER_5, sort_problem, tower_problem

TOWER = DOMAINS / "tower" / "domain.pddl"
SORT = DOMAINS / "sort" / "domain.pddl"


def _strips(domain: Path, problem: Path) -> StripsTask:
    pddl = read_task(domain, problem)
    return ground(pddl, read_roles(domain.parent / "roles.toml", pddl.action_parameters()))


def _tower(tmp_path: Path, n: int) -> Path:
    path = tmp_path / f"tower-{n}.pddl"
    colours = tuple(COLOURS[i % len(COLOURS)] for i in range(n))
    path.write_text(tower_problem(f"tower-{n}", colours, True))
    return path


def test_plan_length_bound_is_below_the_shortest_plan() -> None:
    for domain, name, shortest in [(TOWER, "tower-5", 10), (SORT, "sort-6", 12)]:
        task = _strips(domain, domain.parent / "problems" / f"{name}.pddl")
        bound = plan_length_bound(task.initial, task.goal, [op.add for op in task.operators])
        # one goal fact per step at most: the cubes to stack / to sort
        assert bound == shortest // 2
        assert build_plan_graph(task).graph.shortest_length == shortest  # type: ignore[union-attr]
    assert plan_length_bound(0b101, 0b100, [0b100]) == 0
    assert plan_length_bound(0b000, 0b110, [0b110]) == 1


def test_probe_finds_dead_ends_only_where_there_are_some() -> None:
    tower = _strips(TOWER, DOMAINS / "tower" / "problems" / "tower-6.pddl").projected()
    sort = _strips(SORT, DOMAINS / "sort" / "problems" / "sort-6.pddl").projected()
    assert _has_dead_ends(tower, _relaxed_alive(tower), 12)  # a cube stacked out of order
    assert not _has_dead_ends(sort, _relaxed_alive(sort), 12)  # every cube can still be sorted


def test_relaxed_alive_agrees_with_the_search() -> None:
    # pruning with the dead-end test keeps every plan of every shipped tower and sort task
    for domain, names in [(TOWER, ["tower-7", "tower-free-5"]), (SORT, ["sort-7"])]:
        for name in names:
            task = _strips(domain, domain.parent / "problems" / f"{name}.pddl")
            on = build_plan_graph(task, prune="on").graph
            off = build_plan_graph(task, prune="off").graph
            assert on is not None and off is not None
            assert on.count() == off.count(), name


def test_a_long_tower_is_refused_by_prediction_before_the_limit(tmp_path: Path) -> None:
    task = _strips(TOWER, _tower(tmp_path, 70))
    result = build_plan_graph(task, time_limit_s=3.0)
    assert result.status is PlanningStatus.STATE_LIMIT
    # predicted, not run into: "refused after", not "stopped after"
    assert result.message.startswith("refused after "), result.message
    assert "would take at least" in result.message
    assert "over its time limit of 3 CPU seconds (raise it with glide --time-limit" in (
        result.message
    )


def test_a_tower_within_the_limit_is_solved(tmp_path: Path) -> None:
    task = _strips(TOWER, _tower(tmp_path, 20))
    result = build_plan_graph(task, time_limit_s=30.0)
    assert result.status is PlanningStatus.SOLVED
    assert result.graph is not None and result.graph.count() == 1
    assert result.graph.shortest_length == 40


def test_state_bound_is_predicted_from_the_layers(tmp_path: Path) -> None:
    path = tmp_path / "sort-14.pddl"
    path.write_text(sort_problem(14))
    task = _strips(SORT, path)
    result = build_plan_graph(task, max_states=60_000, time_limit_s=600.0, options=["--max-states"])
    assert result.status is PlanningStatus.STATE_LIMIT
    assert "over --max-states 60,000" in result.message
    assert result.states_explored < 60_000 or result.message.startswith("stopped after 60,000")
    # a caller without the option (glide ground, the library) is not told to raise it
    result = build_plan_graph(task, max_states=60_000, time_limit_s=600.0)
    assert "over its bound of 60,000 states (give fewer objects)" in result.message
    assert "--max-states" not in result.message


def test_the_state_bound_is_advised_only_where_it_is_an_option() -> None:
    offered = SearchBudget(50, options=["--max-states", "--slack"]).check(51)
    assert offered == "stopped after 50 states without completing the plan set (raise --max-states)"
    plain = SearchBudget(50).check(51)
    assert plain == "stopped after 50 states without completing the plan set (give fewer objects)"
    task = _strips(SORT, DOMAINS / "sort" / "problems" / "sort-6.pddl")
    predicted = build_plan_graph(task, max_states=50, prune="off")
    assert predicted.message.endswith("over its bound of 50 states (give fewer objects)")


@pytest.mark.parametrize(
    ("command", "named", "not_named"),
    [
        (["plans", "--count"], ["--slack"], []),
        (["ground", str(ROOT / "examples" / "tower-5" / "fixations.csv"), "--out", "g.json",
          "--table-radius", "0.6"], ["--slack"], ["--max-states"]),
        (["simulate", "--out", "demo"], [], ["--max-states", "--slack"]),
    ],
    ids=["plans", "ground", "simulate"],
)  # fmt: skip
def test_each_refusal_names_only_the_commands_options(
    tmp_path: Path, command: list[str], named: list[str], not_named: list[str]
) -> None:
    p70 = str(_tower(tmp_path, 30))
    args = [a if not a.endswith((".json", "demo")) else str(tmp_path / a) for a in command]
    done = run_glide("--time-limit", "0.2", args[0], "-d", str(TOWER), "-p", p70, *args[1:])
    line = done.stderr.strip()
    assert done.returncode == 1 and line.startswith(f"glide: {p70}: stopped after "), line
    assert "reached its time limit of 0.2 CPU seconds (raise it with glide --time-limit" in line
    for option in named:
        assert option in line
    for option in not_named:
        assert option not in line


def test_unused_surfaces_are_refused_within_the_limit(tmp_path: Path) -> None:
    # put-back can take any surface, so they are not pruned: 5 cubes x 300 surfaces
    text = tower_problem("tower-5", TOWER_5, True)
    spare = " ".join(f"spot-{i}" for i in range(300))
    path = tmp_path / "tower-5-spots.pddl"
    path.write_text(text.replace("table - surface", f"table {spare} - surface"))
    result = build_plan_graph(_strips(TOWER, path), time_limit_s=1.0)
    assert result.status is PlanningStatus.STATE_LIMIT
    assert "time limit of 1 CPU seconds" in result.message


class _Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _expand_layers(budget: SearchBudget, clock: _Clock, layers: list[tuple[int, float]]) -> str:
    """Expand layers of (states, seconds per state) until the budget says stop."""
    states = 1
    for depth, (size, per_state_s) in enumerate(layers):
        budget.start_layer(depth, size)
        for expanded in range(1, size + 1):
            clock.now += per_state_s
            states += 1
            stop = budget.check(states, expanded)
            if stop:
                return stop
    return ""


def test_prediction_from_the_current_layer_and_the_layers_to_come() -> None:
    clock = _Clock()
    budget = SearchBudget(10**9, time_limit_s=10.0, min_layers=100, clock=clock)
    # 20 states a layer at 10 ms: 0.2 s a layer, 100 layers needed: at least 20 s
    stop = _expand_layers(budget, clock, [(20, 0.01)] * 100)
    assert stop.startswith("refused after 0.")
    assert "over its time limit of 10 CPU seconds" in stop
    assert clock.now < 1.0  # soon after the prediction is trusted (0.5 s)


def test_no_refusal_when_the_layers_to_come_fit() -> None:
    clock = _Clock()
    budget = SearchBudget(10**9, time_limit_s=10.0, min_layers=30, clock=clock)
    # 30 layers of 0.2 s: 6 s in all, within 10 s
    assert _expand_layers(budget, clock, [(20, 0.01)] * 30) == ""


def test_hard_time_limit_outside_the_layers() -> None:
    clock = _Clock()
    budget = SearchBudget(10**9, time_limit_s=5.0, min_layers=3, clock=clock)
    # after the last layer (building the graph) nothing is predicted: the limit holds
    stop = None
    states = 0
    while stop is None and states < 10**6:
        clock.now += 0.001
        states += 1
        stop = budget.check(states)
    assert stop is not None and stop.startswith("stopped after 5 s and ")
    assert "reached its time limit of 5 CPU seconds (raise it with glide --time-limit" in stop
    assert clock.now < 5.01


def test_time_limit_option_is_one_line(tmp_path: Path) -> None:
    p70 = str(_tower(tmp_path, 70))
    done = run_glide("--time-limit", "2", "plans", "-d", str(TOWER), "-p", p70, "--count")
    assert done.returncode == 1
    line = done.stderr.strip()
    assert "\n" not in line
    assert line.startswith(f"glide: {p70}: refused after ")
    assert "time limit of 2 CPU seconds (raise it with glide --time-limit SECONDS" in line
    for bad, why in [("0", "outside the range"), ("nan", "not a finite number")]:
        done = run_glide("--time-limit", bad, "plans", "-d", str(TOWER), "-p", p70, "--count")
        assert done.returncode == 1
        assert "--time-limit" in done.stderr and why in done.stderr
        assert len(done.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("limit", ["0.5"])
def test_a_small_task_is_unaffected_by_a_small_limit(limit: str) -> None:
    p = str(DOMAINS / "sort" / "problems" / "sort-8.pddl")
    done = run_glide("--time-limit", limit, "plans", "-d", str(SORT), "-p", p, "--count")
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "40320"
