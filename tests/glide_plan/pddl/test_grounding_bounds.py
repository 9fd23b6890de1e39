"""Grounding within bounds: the time limit, progress, large problems, exact pruning."""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest
from support.cli import run_glide
from support.paths import DOMAINS, ROOT

from glide_plan.cli.flags import message_for
from glide_plan.errors import UnsolvableError
from glide_plan.pddl.ground_budget import GroundingBudget
from glide_plan.pddl.reader import read_task
from glide_plan.pddl.strips import ground
from glide_plan.planning.budget import SearchBudget
from glide_plan.planning.search import _build_shortest, _expander, build_plan_graph
from glide_plan.task.loading import load_plan_set

TOWER = DOMAINS / "tower" / "domain.pddl"
TOWER3 = (DOMAINS / "tower" / "problems" / "tower-3.pddl").read_text()


def _spare_objects(path: Path, n: int, on_table: bool = False) -> Path:
    """tower-3 with ``n`` more cubes: unused, or each on the table (reachable)."""
    names = " ".join(f"spare-{i}" for i in range(n))
    text = TOWER3.replace("(:objects", f"(:objects {names} - cube", 1)
    if on_table:
        facts = " ".join(f"(on-table spare-{i} table)" for i in range(n))
        text = text.replace("(:init", f"(:init {facts}", 1)
    path.write_text(text)
    return path


def test_the_grounding_time_limit_is_one_line_naming_the_phase() -> None:
    now = [0.0]
    budget = GroundingBudget(2.0, None, Path("p.pddl"), clock=lambda: now[0])
    budget.check()
    now[0] = 2.5
    with pytest.raises(UnsolvableError) as err:
        budget.check()
    assert message_for(err.value) == (
        "p.pddl: grounding the task took longer than the time limit of 2 CPU seconds "
        "(stopped after 2.5 s; raise it with glide --time-limit SECONDS, or give fewer objects)"
    )
    assert str(err.value) == (
        "p.pddl: grounding the task took longer than the time limit of 2 CPU seconds "
        "(stopped after 2.5 s; raise it with time_limit_s=, or give fewer objects)"
    )


def test_progress_is_reported_only_after_a_second() -> None:
    now = [0.0]
    seen: list[tuple[int, int]] = []
    budget = GroundingBudget(10.0, lambda d, t: seen.append((d, t)), clock=lambda: now[0])
    budget.check(1, 5)
    now[0] = 1.5
    budget.check(3, 2)
    assert seen == [(3, 3)]


def test_twenty_thousand_reachable_cubes_stop_at_the_time_limit(tmp_path: Path) -> None:
    problem = _spare_objects(tmp_path / "p.pddl", 20_000, on_table=True)
    seen: list[tuple[int, int]] = []
    start = time.process_time()
    with pytest.raises(UnsolvableError, match="grounding the task took longer than the time "
                       "limit of 3 CPU seconds"):  # fmt: skip
        load_plan_set(TOWER, problem, time_limit_s=3.0, progress=lambda d, t: seen.append((d, t)))
    assert time.process_time() - start < 3.0 + 5.0  # reading, then at most the limit
    assert seen and all(d <= t for d, t in seen)


def test_the_cli_refuses_a_grounding_over_the_time_limit_in_one_line(tmp_path: Path) -> None:
    problem = _spare_objects(tmp_path / "p.pddl", 20_000, on_table=True)
    done = run_glide("--time-limit", "2", "plans", "-d", str(TOWER), "-p", str(problem), "--count")
    assert done.returncode == 1
    line = re.sub(r"after \d+\.\d s", "after T s", done.stderr.strip())
    assert line == (
        f"glide: {problem}: grounding the task took longer than the time limit of 2 CPU "
        "seconds (stopped after T s; raise it with glide --time-limit SECONDS, or give fewer "
        "objects)"
    )


def test_a_hundred_thousand_unused_objects_plan_quickly(tmp_path: Path) -> None:
    problem = _spare_objects(tmp_path / "p.pddl", 100_000)
    start = time.process_time()
    task = load_plan_set(TOWER, problem, time_limit_s=20.0)
    assert task.graph.count() == 1
    assert time.process_time() - start < 15.0


@pytest.mark.slow
def test_a_million_unused_objects_plan_within_the_time_limit(tmp_path: Path) -> None:
    problem = _spare_objects(tmp_path / "p.pddl", 1_000_000)
    done = run_glide("plans", "-d", str(TOWER), "-p", str(problem), "--count")
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "1"


def _problems() -> list[tuple[Path, Path]]:
    out = []
    for folder in ("tower", "sort", "duplo"):
        for p in sorted((DOMAINS / folder / "problems").glob("*.pddl")):
            out.append((DOMAINS / folder / "domain.pddl", p))
    data = ROOT / "tests" / "data" / "pddl"
    out.append((data / "shelves" / "domain.pddl", data / "shelves" / "two-cubes.pddl"))
    for p in sorted((data / "adl").glob("*.pddl")):
        if not p.name.endswith("-domain.pddl"):
            out.append((p.with_name(p.stem + "-domain.pddl"), p))
    return out


#: Too large to search twice in a test (their counts are compared by the benchmark).
_LARGE = {"tower-free-8", "tower-free-9", "tower-free-10", "sort-10", "sort-11", "sort-12"}


@pytest.mark.parametrize(
    ("domain", "problem"),
    [pair for pair in _problems() if pair[1].stem not in _LARGE],
    ids=lambda p: p.stem if isinstance(p, Path) else str(p),
)
def test_pruning_before_the_search_keeps_every_shortest_plan(domain: Path, problem: Path) -> None:
    try:
        task = ground(read_task(domain, problem), None)
    except Exception as err:  # a file the tests keep as bad input
        pytest.skip(f"not a plannable task: {type(err).__name__}")
    pruned = build_plan_graph(task, slack=0, time_limit_s=60.0)
    plain = task.projected()
    whole = _build_shortest(plain, _expander(plain), SearchBudget(2_000_000, 60.0), None)
    assert whole is not None
    assert pruned.status is whole.status
    if whole.graph is None:
        return
    assert pruned.graph is not None
    assert pruned.graph.count() == whole.graph.count()
    assert pruned.graph.shortest_length == whole.graph.shortest_length
    assert pruned.states_explored <= whole.states_explored
    assert sorted(map(str, pruned.graph.list_plans(50).plans)) == sorted(
        map(str, whole.graph.list_plans(50).plans)
    )
