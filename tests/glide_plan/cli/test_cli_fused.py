"""glide ground with known places and with several demonstrations of one scene."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from support.cli import run_glide
from support.paths import DATA, DOMAINS

from glide_plan.jobs.gaipat_trials import import_trial
from glide_plan.task.loading import load_task
from grounding.demos.simulator import SimConfig, random_layout, simulate
from grounding.demos.simulator import symbols_needing_places as symbols
from grounding.priors.known_places import KnownPlace, KnownPlaces
from grounding.report.grounded_plan import GroundedPlan
from perception.fixations.program import write_fixations_csv

SORT = DOMAINS / "sort" / "domain.pddl"
SORT3 = DOMAINS / "sort" / "problems" / "sort-3.pddl"
DUPLO = DOMAINS / "duplo" / "domain.pddl"
GAIPAT = DATA / "gaipat"
CLEAN = SimConfig(outlier_burst_prob=0.0, off_table_fraction=0.0, missing_fraction=0.0)


@pytest.fixture(scope="module")
def two_sort_demos(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Path]:
    """Two simulated sort-3 demos in one layout (different orders) and the bins' places."""
    root = tmp_path_factory.mktemp("fused")
    graph = load_task(SORT, SORT3).graph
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
    result = run_glide(*args)
    assert result.returncode == 0, result.stderr
    assert "grounded 2 demonstrations jointly" in result.stderr
    assert sorted(p.name for p in out.iterdir()) == ["demo-0.json", "demo-1.json", "fused.json"]
    for i in range(2):
        model = GroundedPlan.model_validate_json((out / f"demo-{i}.json").read_text())
        assert len(model.plan.steps) == 6
        assert model.parameters["known_places"]["red-bin"]["sigma_m"] == 0.03
    fused = json.loads((out / "fused.json").read_text())
    assert fused["demos"] == [str(a), str(b)] and fused["rounds"] == 1
    assert {"red-1", "blue-1", "green-1", "red-bin"} <= set(fused["instances"])
    # again into the same folder: replaced, not nested or mixed
    assert run_glide(*args).returncode == 0
    assert sorted(p.name for p in out.iterdir()) == ["demo-0.json", "demo-1.json", "fused.json"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_cli_fused_folder_keeps_a_users_files_and_replaces_its_own(
    two_sort_demos: tuple[Path, Path, Path], tmp_path: Path
) -> None:
    a, b, places = two_sort_demos
    out = tmp_path / "joint"
    args = ["ground", str(a), str(b), "--domain", str(SORT), "--problem", str(SORT3)]
    args += ["--table-radius", "0.6", "--places", str(places), "--out", str(out)]
    out.mkdir()
    (out / "notes.txt").write_text("mine", encoding="utf-8")
    result = run_glide(*args)
    assert result.returncode == 1
    assert "output folder holds other files (notes.txt)" in result.stderr
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    (out / "notes.txt").unlink()
    # an earlier run with three demos left demo-2.json: this writer's own, replaced
    (out / "demo-2.json").write_text("{}", encoding="utf-8")
    assert run_glide(*args).returncode == 0
    assert sorted(p.name for p in out.iterdir()) == ["demo-0.json", "demo-1.json", "fused.json"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--method", "is"], "several demonstrations: --method exact, no --figure"),
        (
            ["--figure", "x.png"],
            "several demonstrations: --method exact, no --figure, --out a folder",
        ),
    ],
)
def test_cli_several_demos_refuses_what_it_cannot_do(
    two_sort_demos: tuple[Path, Path, Path], tmp_path: Path, extra: list[str], message: str
) -> None:
    a, b, _ = two_sort_demos
    out = tmp_path / "joint"
    args = ["ground", str(a), str(b), "--domain", str(SORT), "--problem", str(SORT3)]
    result = run_glide(*[*args, "--table-radius", "0.6", "--out", str(out), *extra])
    assert result.returncode == 1
    assert result.stderr.startswith(f"glide: {message}")
    assert message in result.stderr and result.stderr.count("\n") == 1
    assert not out.exists()


def test_cli_several_demos_bad_file_is_one_line_nothing_written(
    two_sort_demos: tuple[Path, Path, Path], tmp_path: Path
) -> None:
    a, _, _ = two_sort_demos
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y\n", encoding="utf-8")
    out = tmp_path / "joint"
    args = ["ground", str(a), str(bad), "--domain", str(SORT), "--problem", str(SORT3)]
    result = run_glide(*[*args, "--table-radius", "0.6", "--out", str(out)])
    assert result.returncode == 1
    assert result.stderr.startswith(f"glide: {bad}") and result.stderr.count("\n") == 1
    assert not out.exists()
    args = ["ground", str(a), str(a), "--domain", str(SORT), "--problem", str(SORT3)]
    same = run_glide(*[*args, "--table-radius", "0.6", "--out", str(out)])
    assert same.returncode == 1 and "a fixation file is given twice" in same.stderr


def test_cli_ground_gaipat_trial_uses_its_slots_places(tmp_path: Path) -> None:
    """glide import gaipat writes places.toml beside the problem; glide ground reads it
    (the grounded plan records it), --no-places ignores it, a bad one is one line."""
    demo = tmp_path / "demo"
    import_trial(GAIPAT / "participants" / "245213" / "tb" / "table", GAIPAT / "setup", demo, DUPLO)
    assert (demo / "places.toml").read_text().count("sigma_m") == 7
    args = ["ground", str(demo / "fixations.csv"), "--domain", str(DUPLO)]
    args += ["--problem", str(demo / "problem.pddl"), "--table-rect", "0,0,0.76,0.38"]
    result = run_glide(*[*args, "--out", str(tmp_path / "g.json")])
    assert result.returncode == 0, result.stderr
    model = GroundedPlan.model_validate_json((tmp_path / "g.json").read_text())
    assert set(model.parameters["known_places"]) == {f"d{i}" for i in range(1, 8)}
    result = run_glide(*[*args, "--no-places", "--out", str(tmp_path / "n.json")])
    assert result.returncode == 0, result.stderr
    plain = GroundedPlan.model_validate_json((tmp_path / "n.json").read_text())
    assert plain.parameters["known_places"] is None
    bad = tmp_path / "bad.toml"
    bad.write_text("[d1]\nxy_m = [0.1]\nsigma_m = 0.03\n", encoding="utf-8")
    result = run_glide(*[*args, "--places", str(bad), "--out", str(tmp_path / "b.json")])
    assert result.returncode == 1
    assert result.stderr.startswith(f"glide: {bad}: [d1] xy_m") and result.stderr.count("\n") == 1
    assert not (tmp_path / "b.json").exists()
