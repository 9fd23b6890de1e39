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


@pytest.fixture(scope="module")
def fused_folder(
    two_sort_demos: tuple[Path, Path, Path], tmp_path_factory: pytest.TempPathFactory
) -> Path:
    """The folder ``glide ground A B`` writes for the two sort-3 demos."""
    a, b, places = two_sort_demos
    out = tmp_path_factory.mktemp("joint") / "joint"
    args = ["ground", str(a), str(b), "--domain", str(SORT), "--problem", str(SORT3)]
    done = run_glide(*args, "--table-radius", "0.6", "--places", str(places), "--out", str(out))
    assert done.returncode == 0, done.stderr
    return out


def _targets(result_stdout: str) -> list[dict[str, object]]:
    return list(json.loads(result_stdout)["targets"])


@pytest.mark.parametrize("demo", [0, 1])
def test_execute_acts_on_the_demos_plan_at_the_fused_places(fused_folder: Path, demo: int) -> None:
    fused = json.loads((fused_folder / "fused.json").read_text())["instances"]
    plan = GroundedPlan.model_validate_json((fused_folder / f"demo-{demo}.json").read_text())
    args: list[str | Path] = [
        "execute",
        fused_folder if demo == 0 else fused_folder / "demo-1.json",
    ]
    if demo == 1:
        args += ["--map", fused_folder / "fused.json"]
    done = run_glide(*args, "--out", "-")
    assert done.returncode == 0, done.stderr
    targets = _targets(done.stdout)
    picks = [t for t in targets if t["kind"] == "pick"]
    # the demonstration's own order, each object taken where the map puts it
    assert [t["object"] for t in picks] == [s.object for s in plan.plan.steps if s.kind == "pick"]
    for t in picks:
        place = fused[str(t["object"])]
        pose = t["pose"]["pose"]["position"]  # type: ignore[index]
        assert (pose["x"], pose["y"]) == pytest.approx(tuple(place["mean_m"]), abs=1e-9)
        assert t["sigma_m"] == pytest.approx(place["sigma_m"])
    alone = run_glide("execute", fused_folder / f"demo-{demo}.json", "--out", "-")
    assert alone.returncode == 0
    assert [t["object"] for t in _targets(alone.stdout)] == [t["object"] for t in targets]


def test_execute_with_a_map_refuses_what_does_not_fit(fused_folder: Path, tmp_path: Path) -> None:
    both = run_glide("execute", fused_folder, "--map", fused_folder / "fused.json")
    assert both.returncode == 1
    assert both.stderr == (
        f"glide: {fused_folder}: a fused folder brings its own fused.json; give "
        f"{fused_folder / 'demo-0.json'} --map FILE to act at another map\n"
    )
    empty = run_glide("execute", tmp_path)
    assert empty.returncode == 1
    assert empty.stderr == (
        f"glide: {tmp_path}: not a folder of glide ground A B ... (no fused.json in it)\n"
    )
    not_a_map = run_glide(
        "execute", fused_folder / "demo-0.json", "--map", fused_folder / "demo-1.json"
    )
    assert not_a_map.returncode == 1
    assert not_a_map.stderr.startswith(f"glide: {fused_folder / 'demo-1.json'}: not a fused map:")
    assert not_a_map.stderr.count("\n") == 1
    other = json.loads((fused_folder / "fused.json").read_text())
    other["instances"] = {"mug-9": {"mean_m": [0.1, 0.1], "sigma_m": 0.02}}
    (tmp_path / "other.json").write_text(json.dumps(other))
    out = tmp_path / "targets.json"
    wrong = run_glide(
        "execute", fused_folder / "demo-0.json", "--map", tmp_path / "other.json", "--out", out
    )
    assert wrong.returncode == 1
    assert wrong.stderr == (
        f"glide: {tmp_path / 'other.json'}: the fused map holds none of the plan's objects "
        "(a map of another scene?)\n"
    )
    assert not out.exists()


def test_joint_grounding_stays_on_the_table_and_agrees_with_the_map(fused_folder: Path) -> None:
    fused = json.loads((fused_folder / "fused.json").read_text())["instances"]
    close = []
    for i in range(2):
        model = GroundedPlan.model_validate_json((fused_folder / f"demo-{i}.json").read_text())
        assert all(np.hypot(*inst.mean) <= 0.6 for inst in model.instances.values())
        for name, inst in model.instances.items():
            if inst.version == 0 and name in fused:
                dist = np.hypot(*(np.asarray(inst.mean) - np.asarray(fused[name]["mean_m"])))
                close.append(dist < 0.03)
    assert all(np.hypot(*p["mean_m"]) <= 0.6 for p in fused.values())
    # two clean demos of one layout: most objects bound between each look and the map
    assert np.mean(close) > 0.5, close
