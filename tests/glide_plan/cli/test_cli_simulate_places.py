"""``glide simulate`` honours the problem's initial state; ``--places`` and ``evaluate --places``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from support.cli import CliRun, run_glide
from support.paths import DATA, DOMAINS

from glide_plan.task.loading import load_task
from glide_plan.task.start_places import at_predicates, fixed_locations, start_places
from grounding.demos.simulator import SimConfig, StartPlace, simulate
from grounding.priors.known_places import read_places

TABLE = DATA / "pddl" / "table"
TWO_CUPS = TABLE / "two-cups.pddl"


def glide(*args: object) -> CliRun:
    return run_glide(*(str(a) for a in args))


def test_the_roles_tell_which_initial_facts_put_an_object_somewhere() -> None:
    task = load_task(None, TWO_CUPS)
    assert at_predicates(task.strips) == {("at", 0, 1), ("on", 0, 1)}
    assert start_places(task.strips) == {
        "cup-2": StartPlace("coaster-1", 0),
        "plate-1": StartPlace("mat-1", 0),
        "cup-1": StartPlace("plate-1", 1),
    }
    assert fixed_locations(task.plan_set) == ["coaster-1", "coaster-2"]


def test_cubes_side_by_side_on_the_table_are_drawn_as_before() -> None:
    tower = load_task(None, DOMAINS / "tower" / "problems" / "tower-5.pddl")
    assert start_places(tower.strips) == {}  # five cubes on one table: a surface
    plan = tower.graph.sample(np.random.default_rng(3))
    old = simulate(plan, SimConfig(), np.random.default_rng(3))
    new = simulate(plan, SimConfig(), np.random.default_rng(3), starts={}, fixed={})
    assert old.positions_m.keys() == new.positions_m.keys()
    for name, xy in old.positions_m.items():
        assert np.array_equal(xy, new.positions_m[name])
    assert np.array_equal(old.table_xy_m, new.table_xy_m, equal_nan=True)


def test_truth_puts_objects_where_the_initial_state_does(tmp_path: Path) -> None:
    out = tmp_path / "demos"
    run = glide("simulate", "-p", TWO_CUPS, "--out", out, "--count", "2", "--places", "--seed", 4)
    assert run.returncode == 0, run.stderr
    truths = [json.loads((out / f"demo-000{i}" / "truth.json").read_text()) for i in (4, 5)]
    for truth in truths:
        where = truth["positions_m"]
        assert where["cup-2"] == where["coaster-1"]  # (at cup-2 coaster-1)
        assert where["cup-1"] == where["plate-1"] == where["mat-1"]  # on the plate on the mat
        assert where["coaster-1"] != where["coaster-2"]
    # the fixed locations are placed once: the same in both demos, and in places.toml
    places = read_places(out / "places.toml")
    assert sorted(places.places) == ["coaster-1", "coaster-2"]
    for name, place in places.places.items():
        assert truths[0]["positions_m"][name] == truths[1]["positions_m"][name]
        assert np.allclose(truths[0]["positions_m"][name], place.xy_m, atol=1e-5)
    assert "known places of 2 fixed locations" in run.stderr


def test_evaluate_reads_the_places_and_names_symbol_errors(tmp_path: Path) -> None:
    out = tmp_path / "demos"
    assert glide("simulate", "-p", TWO_CUPS, "--out", out, "--places").returncode == 0
    assert (out / "places.toml").is_file() and (out / "truth.json").is_file()
    run = glide("evaluate", out, "--places", out / "places.toml")
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert any(
        ln.startswith("objects up to renaming (k-th pick vs k-th true pick)") for ln in lines
    )
    assert any(ln.startswith("objects by name (symbol error, 2 symbols)") for ln in lines)
    assert any(ln.startswith("locations by name (symbol error, 2 symbols)") for ln in lines)
    summary = json.loads(glide("evaluate", out, "--places", out / "places.toml", "--json").stdout)
    assert summary["n_location_symbols"] == 2
    assert summary["location_symbol_within_10cm"] == 1.0
    assert set(summary["demos"][0]["location_symbol_errors_m"]) == {"coaster-1", "coaster-2"}


def test_evaluate_places_file_errors_are_one_line(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    assert glide("simulate", "-p", TWO_CUPS, "--out", out).returncode == 0
    assert not (out / "places.toml").exists()
    missing = tmp_path / "none.toml"
    run = glide("evaluate", out, "--places", missing)
    assert run.returncode == 1
    assert run.stderr == f"glide: {missing}: known-places file not found\n"
    moved = tmp_path / "moved.toml"
    moved.write_text("[cup-1]\nxy_m = [0.1, 0.1]\nsigma_m = 0.01\n")
    run = glide("evaluate", out, "--places", moved)
    assert run.returncode == 1 and run.stderr.count("\n") == 1, run.stderr
    assert run.stderr.startswith(f"glide: {moved}: ")
