"""PDDL beyond STRIPS, counted against an independent enumeration by unified-planning.

Each feature's plan count (``glide plans --count``) is compared with a brute-force
depth-first enumeration through unified-planning's SequentialSimulator over the
uncompiled problem: every plan of at most shortest + slack steps that repeats no
state and ends at its first goal state.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from support.cli import run_glide
from support.paths import DATA

from glide_plan.errors import PDDLError
from glide_plan.pddl.reader import read_task
from glide_plan.pddl.validators import validate_up
from glide_plan.task.loading import load_plan_set

ADL = DATA / "pddl" / "adl"


def files(name: str) -> tuple[Path, Path]:
    return ADL / f"{name}-domain.pddl", ADL / f"{name}.pddl"


def simulator_plans(domain: Path, problem: Path, max_len: int) -> set[tuple[str, ...]]:
    """Plans of at most max_len steps, no state repeated, ending at the first goal state."""
    from unified_planning.shortcuts import SequentialSimulator

    up = read_task(domain, problem).up_problem.clone()  # type: ignore[attr-defined]
    up.clear_quality_metrics()  # the simulator takes no costs; they change no plan
    _define_missing_numbers(up)
    found: set[tuple[str, ...]] = set()
    with SequentialSimulator(problem=up) as sim:
        fluents = [f for f in up.initial_values if f.type.is_bool_type()]

        def key(state: object) -> tuple[bool, ...]:
            return tuple(state.get_value(f).bool_constant_value() for f in fluents)  # type: ignore[attr-defined]

        seen = set()

        def dfs(state: object, prefix: list[str]) -> None:
            if sim.is_goal(state):
                found.add(tuple(prefix))
                return
            if len(prefix) == max_len:
                return
            for action, params in sim.get_applicable_actions(state):
                nxt = sim.apply(state, action, params)
                if nxt is None or key(nxt) in seen:
                    continue
                seen.add(key(nxt))
                name = " ".join([action.name, *(str(p) for p in params)])
                dfs(nxt, [*prefix, f"({name})"])
                seen.discard(key(nxt))

        start = sim.get_initial_state()
        seen.add(key(start))
        dfs(start, [])
    return found


def _define_missing_numbers(up: object) -> None:
    """Give 0 to each number the problem leaves undefined (the simulator needs them all).

    Only actions GLIDE leaves out as inapplicable read them, and no plan reaches those.
    """
    import itertools

    for fluent in up.fluents:  # type: ignore[attr-defined]
        if fluent.type.is_bool_type():
            continue
        domains = [list(up.objects(p.type)) for p in fluent.signature]  # type: ignore[attr-defined]
        for combo in itertools.product(*domains):
            atom = fluent(*combo)
            if atom not in up.explicit_initial_values:  # type: ignore[attr-defined]
                up.set_initial_value(atom, 0)  # type: ignore[attr-defined]


CASES = [
    "set-table",
    "blocks",
    "gripper",
    "lamps",
    "rooms",
    "costs",
    "partial-costs",
    "implicit",
    "borrowed",
    "unused",
    "clash",
]


@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("slack", [0, 1, 2])
def test_counts_match_the_simulator(name: str, slack: int) -> None:
    domain, problem = files(name)
    task = load_plan_set(domain, problem, slack=slack)
    shortest = task.graph.shortest_length
    reference = simulator_plans(domain, problem, shortest + slack)
    assert min(len(p) for p in reference) == shortest
    assert task.graph.count() == len(reference)
    listed = {tuple(s.pddl for s in plan) for plan in task.graph.list_plans(None).plans}
    assert listed == reference
    if name == "partial-costs":
        return  # unified-planning's validators refuse a problem with undefined numbers
    for plan in list(listed)[:3]:
        assert validate_up(task.pddl, list(plan))


@pytest.mark.parametrize(
    ("name", "fast"),
    [("blocks", True), ("unused", True), ("set-table", False), ("clash", False)],
)
def test_plain_strips_keeps_the_fast_reader(name: str, fast: bool) -> None:
    assert (read_task(*files(name)).fast is not None) is fast


def test_plans_count_needs_no_roles_file() -> None:
    domain, problem = files("lamps")
    done = run_glide("plans", "-d", str(domain), "-p", str(problem), "--count")
    assert done.returncode == 0 and done.stdout.strip() == "24"


def test_costs_are_carried_into_the_plan_list() -> None:
    domain, problem = files("costs")
    args = ("plans", "-d", str(domain), "-p", str(problem), "--slack", "1")
    text = run_glide(*args).stdout.splitlines()
    assert text == [
        "(load p1 c1) (drive c1 c2) (drive c2 c3) (unload p1 c3)  ; cost 7",
        "(load p1 c1) (drive c1 c3) (unload p1 c3)  ; cost 9",
    ]
    listed = json.loads(run_glide(*args, "--json").stdout)
    assert listed["costs"] == [7.0, 9.0]
    assert [s["cost"] for s in listed["plans"][1]] == [1.0, 7.0, 1.0]


@pytest.mark.parametrize(
    ("name", "roles", "plan"),
    [
        (
            "blocks",
            "blocks-roles.toml",
            "(unstack c a) (put-down c table) (pick-up b) (stack b c) (pick-up a) (stack a b)",
        ),
        (
            "gripper",
            "gripper-roles.toml",
            "(pick ball1 rooma) (move robot roomb) (drop ball1 roomb) (move robot rooma) "
            "(pick ball2 rooma) (move robot roomb) (drop ball2 roomb)",
        ),
    ],
)
def test_one_parameter_actions_are_described(name: str, roles: str, plan: str) -> None:
    task = load_plan_set(*files(name), roles=ADL / roles)
    first = task.graph.list_plans(1).plans[0]
    assert " ".join(map(str, first)) == plan
    assert first[0].item == first[0].object


def test_roles_suggest_writes_a_draft_that_reads(tmp_path: Path) -> None:
    for name in ("set-table", "blocks", "gripper"):
        domain, problem = files(name)
        out = tmp_path / f"{name}.toml"
        done = run_glide("roles", "suggest", "-d", str(domain), "-p", str(problem), "-o", str(out))
        assert done.returncode == 0, done.stderr
        assert out.read_text().count("# ") >= 3
        assert load_plan_set(domain, problem, roles=out).graph.count() >= 1


def test_ground_without_roles_names_roles_suggest(tmp_path: Path) -> None:
    domain, problem = files("blocks")
    fixations = Path(__file__).parents[3] / "examples" / "tower-5" / "fixations.csv"
    done = run_glide(
        "ground", str(fixations), "-d", str(domain), "-p", str(problem),
        "--table-radius", "0.6", "--out", str(tmp_path / "g.json"),
    )  # fmt: skip
    assert done.returncode == 1
    assert "write a draft with 'glide roles suggest -d" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("name", "message"),
    [
        (
            "durative",
            "durative-domain.pddl: durative actions (:durative-action) are not supported: "
            "GLIDE enumerates sequential plans of instantaneous actions over true/false "
            "facts (see docs/guide/tasks.md)",
        ),
        (
            "derived",
            "derived-domain.pddl: derived predicates (:derived) are not supported: GLIDE "
            "enumerates sequential plans of instantaneous actions over true/false facts "
            "(see docs/guide/tasks.md)",
        ),
        (
            "numeric",
            "numeric-domain.pddl: numeric fluents ((:functions ...) beyond (total-cost)) are "
            "not supported: GLIDE enumerates sequential plans of instantaneous actions over "
            "true/false facts (see docs/guide/tasks.md)",
        ),
    ],
)
def test_unsupported_features_are_one_line(name: str, message: str) -> None:
    domain, problem = files(name)
    with pytest.raises(PDDLError) as err:
        read_task(domain, problem)
    assert str(err.value) == f"{domain}: {message.split(': ', 1)[1]}"
    done = run_glide("plans", "-d", str(domain), "-p", str(problem), "--count")
    assert done.returncode == 1
    assert done.stderr.strip().splitlines() == [f"glide: {domain}: {message.split(': ', 1)[1]}"]


def test_a_type_and_an_object_of_one_name_plan(tmp_path: Path) -> None:
    """IPC's tidybot declares ``cart - cart``: PDDL never writes one where the other goes."""
    domain = tmp_path / "domain.pddl"
    domain.write_text(
        "(define (domain k) (:requirements :strips :typing :negative-preconditions)\n"
        " (:types item counter)\n"
        " (:predicates (on ?x - item ?c - counter) (full ?c - counter))\n"
        " (:action put :parameters (?x - item ?c - counter) :precondition (not (full ?c))\n"
        "  :effect (and (on ?x ?c) (full ?c))))\n"
    )
    problem = tmp_path / "problem.pddl"
    problem.write_text(
        "(define (problem p) (:domain k) (:objects cup - item counter shelf - counter)\n"
        " (:init) (:goal (on cup counter)))\n"
    )
    task = load_plan_set(domain, problem)
    listed = [tuple(s.pddl for s in plan) for plan in task.graph.list_plans(None).plans]
    assert listed == [("(put cup counter)",)]
    assert validate_up(task.pddl, list(listed[0]))


def test_a_type_and_a_predicate_of_one_name_are_refused(tmp_path: Path) -> None:
    domain, problem = files("clash")
    bad = tmp_path / "domain.pddl"
    bad.write_text(domain.read_text().replace("(:types door)", "(:types door open)"))
    with pytest.raises(PDDLError) as err:
        read_task(bad, problem)
    assert str(err.value) == (
        f"{bad}: name 'open' is both a type and a predicate: a predicate needs a name no "
        "type or object has (only an action may share it)"
    )


def test_a_derived_predicates_requirement_alone_refuses_nothing(tmp_path: Path) -> None:
    domain, problem = files("derived")
    plain = tmp_path / "domain.pddl"
    text = domain.read_text()
    plain.write_text(text.replace("  (:derived (reachable ?s - spot) (at ?s))\n", ""))
    assert ":derived-predicates" in plain.read_text()
    done = run_glide("plans", "-d", str(plain), "-p", str(problem), "--count")
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "1"
