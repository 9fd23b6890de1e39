"""Several demonstrations of one scene grounded jointly: library and CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import DATA, DOMAINS
from typer.testing import CliRunner

from glide_plan.cli import app
from glide_plan.gaipat import import_trial
from glide_plan.planner import load_plan_set
from grounding.exact import ground_exact
from grounding.fusion import fuse_instances, ground_demos, weighted_median
from grounding.grounded_plan import GroundedPlan
from grounding.known_places import KnownPlace, KnownPlaces
from grounding.method import Grounding
from grounding.simulate import SimConfig, SimulatedDemo, random_layout, simulate
from grounding.simulate import symbols_needing_places as symbols
from perception.fixations import FixationProgram, write_fixations_csv
from perception.table import CircleTable

SORT = DOMAINS / "sort" / "domain.pddl"
SORT3 = DOMAINS / "sort" / "problems" / "sort-3.pddl"
DUPLO = DOMAINS / "duplo" / "domain.pddl"
GAIPAT = DATA / "gaipat"
runner = CliRunner()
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


def test_weighted_median() -> None:
    assert weighted_median(np.array([1.0, 2.0]), np.array([1.0, 1.0])) == 1.5
    assert weighted_median(np.array([1.0, 2.0, 10.0]), np.ones(3)) == 2.0
    assert weighted_median(np.array([1.0, 2.0]), np.array([1.0, 3.0])) == 2.0


def test_a_look_one_demo_cannot_place_is_placed_by_the_other() -> None:
    """sort-3 in one layout, two orders, the bins' places known. Demo A lost gaze
    during its pick of red-1 (last pick); demo B saw it (first pick). A alone binds
    red-1 to a wrong look; fused, red-1 is where B saw it, and A's other cubes stay."""
    loaded = load_plan_set(SORT, SORT3)
    graph = loaded.graph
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
    plan_set = graph.as_plan_set()
    alone = ground_exact(a, plan_set, places=places)
    assert np.linalg.norm(pick_of(alone, "red-1") - layout["red-1"]) > 0.10
    fused = ground_demos([a, b], [plan_set], places=places)
    assert fused.rounds == 1 and len(fused.groundings) == 2
    red = np.asarray(fused.instances[("red-1", 0)].xy_m)
    assert np.linalg.norm(red - layout["red-1"]) < 0.10
    for cube in ("blue-1", "green-1"):
        assert np.linalg.norm(np.asarray(fused.instances[(cube, 0)].xy_m) - layout[cube]) < 0.05
    # B's own grounding is not made worse by A's lost look
    assert np.linalg.norm(pick_of(fused.groundings[1], "red-1") - layout["red-1"]) < 0.10


def test_fused_instances_never_include_the_demo_itself() -> None:
    loaded = load_plan_set(SORT, SORT3)
    plan = loaded.graph.plan_at(0)
    layout = random_layout(symbols(plan), CLEAN, np.random.default_rng(3))
    demo = simulate(plan, CLEAN, np.random.default_rng(4), layout)
    g = ground_exact(program(demo, None, "x"), loaded.graph.as_plan_set())
    one = fuse_instances([g])
    assert set(one) == {k for k in g.instances if k[1] == 0}
    assert fuse_instances([]) == {}


@pytest.fixture(scope="module")
def two_sort_demos(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Path]:
    """Two simulated sort-3 demos in one layout (different orders) and the bins' places."""
    root = tmp_path_factory.mktemp("fused")
    graph = load_plan_set(SORT, SORT3).graph
    layout = random_layout(symbols(graph.plan_at(0)), CLEAN, np.random.default_rng(8))
    files = []
    for i, index in enumerate((1, 4)):
        demo = simulate(graph.plan_at(index), CLEAN, np.random.default_rng(20 + i), layout)
        f = root / f"demo{i}" / "fixations.csv"
        f.parent.mkdir()
        write_fixations_csv(f, demo.t_s, demo.table_xy_m, demo.labels)
        files.append(f)
    places = KnownPlaces(
        places={
            s: KnownPlace(xy_m=(float(p[0]), float(p[1])), sigma_m=0.03)
            for s, p in layout.items()
            if s.endswith("-bin")
        }
    )
    (root / "places.toml").write_text(places.to_toml(), encoding="utf-8")
    return files[0], files[1], root / "places.toml"


def test_cli_grounds_several_demos_into_a_folder(
    two_sort_demos: tuple[Path, Path, Path], tmp_path: Path
) -> None:
    a, b, places = two_sort_demos
    out = tmp_path / "joint"
    args = ["ground", str(a), str(b), "--domain", str(SORT), "--problem", str(SORT3)]
    args += ["--table-radius", "0.6", "--places", str(places), "--out", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "grounded 2 demonstrations jointly" in result.output
    assert sorted(p.name for p in out.iterdir()) == ["demo-0.json", "demo-1.json", "fused.json"]
    for i in range(2):
        model = GroundedPlan.model_validate_json((out / f"demo-{i}.json").read_text())
        assert len(model.plan.steps) == 6
        assert model.parameters["known_places"]["red-bin"]["sigma_m"] == 0.03
    fused = json.loads((out / "fused.json").read_text())
    assert fused["demos"] == [str(a), str(b)] and fused["rounds"] == 1
    assert {"red-1", "blue-1", "green-1", "red-bin"} <= set(fused["instances"])
    # again into the same folder: replaced, not nested or mixed
    assert runner.invoke(app, args).exit_code == 0
    assert sorted(p.name for p in out.iterdir()) == ["demo-0.json", "demo-1.json", "fused.json"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--method", "is"], "several demonstrations: --method exact only"),
        (["--figure", "x.png"], "several demonstrations: --method exact only, no --figure"),
    ],
)
def test_cli_several_demos_refuses_what_it_cannot_do(
    two_sort_demos: tuple[Path, Path, Path], tmp_path: Path, extra: list[str], message: str
) -> None:
    a, b, _ = two_sort_demos
    out = tmp_path / "joint"
    args = ["ground", str(a), str(b), "--domain", str(SORT), "--problem", str(SORT3)]
    result = runner.invoke(app, [*args, "--table-radius", "0.6", "--out", str(out), *extra])
    assert result.exit_code == 1
    assert result.output.startswith(f"glide: {message}")
    assert message in result.output and result.output.count("\n") == 1
    assert not out.exists()


def test_cli_several_demos_bad_file_is_one_line_nothing_written(
    two_sort_demos: tuple[Path, Path, Path], tmp_path: Path
) -> None:
    a, _, _ = two_sort_demos
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y\n", encoding="utf-8")
    out = tmp_path / "joint"
    args = ["ground", str(a), str(bad), "--domain", str(SORT), "--problem", str(SORT3)]
    result = runner.invoke(app, [*args, "--table-radius", "0.6", "--out", str(out)])
    assert result.exit_code == 1
    assert result.output.startswith(f"glide: {bad}") and result.output.count("\n") == 1
    assert not out.exists()
    args = ["ground", str(a), str(a), "--domain", str(SORT), "--problem", str(SORT3)]
    same = runner.invoke(app, [*args, "--table-radius", "0.6", "--out", str(out)])
    assert same.exit_code == 1 and "a fixation file is given twice" in same.output


def test_cli_ground_gaipat_trial_uses_its_slots_places(tmp_path: Path) -> None:
    """glide import gaipat writes places.toml beside the problem; glide ground reads it
    (the grounded plan records it), --no-places ignores it, a bad one is one line."""
    demo = tmp_path / "demo"
    import_trial(GAIPAT / "participants" / "245213" / "tb" / "table", GAIPAT / "setup", demo, DUPLO)
    assert (demo / "places.toml").read_text().count("sigma_m") == 7
    args = ["ground", str(demo / "fixations.csv"), "--domain", str(DUPLO)]
    args += ["--problem", str(demo / "problem.pddl"), "--table-rect", "0,0,0.76,0.38"]
    result = runner.invoke(app, [*args, "--out", str(tmp_path / "g.json")])
    assert result.exit_code == 0, result.output
    model = GroundedPlan.model_validate_json((tmp_path / "g.json").read_text())
    assert set(model.parameters["known_places"]) == {f"d{i}" for i in range(1, 8)}
    result = runner.invoke(app, [*args, "--no-places", "--out", str(tmp_path / "n.json")])
    assert result.exit_code == 0, result.output
    plain = GroundedPlan.model_validate_json((tmp_path / "n.json").read_text())
    assert plain.parameters["known_places"] is None
    bad = tmp_path / "bad.toml"
    bad.write_text("[d1]\nxy_m = [0.1]\nsigma_m = 0.03\n", encoding="utf-8")
    result = runner.invoke(app, [*args, "--places", str(bad), "--out", str(tmp_path / "b.json")])
    assert result.exit_code == 1
    assert result.output.startswith(f"glide: {bad}: [d1] xy_m") and result.output.count("\n") == 1
    assert not (tmp_path / "b.json").exists()
