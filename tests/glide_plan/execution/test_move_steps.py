"""Steps that move an object in one action, ``(move cup-1 seat-1 seat-3)``: a pick, then a place.

The set-table domain has one action that takes a dish from one place to another while
the person looks at the destination; the robot must pick the dish where it lies first.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from support.cli import run_glide
from support.paths import DATA, DOMAINS

from glide_plan.errors import ExecutorError
from glide_plan.execution.targets import make_targets
from glide_plan.task.loading import load_task
from grounding.report.grounded_plan import read_grounded

ADL = DATA / "pddl" / "adl"


def _task_folder(tmp_path: Path, problem: str) -> tuple[Path, Path]:
    """The set-table domain with its roles beside it, and ``problem``."""
    shutil.copy(ADL / "set-table-domain.pddl", tmp_path / "domain.pddl")
    shutil.copy(ADL / "set-table-roles.toml", tmp_path / "roles.toml")
    shutil.copy(ADL / f"{problem}.pddl", tmp_path / f"{problem}.pddl")
    return tmp_path / "domain.pddl", tmp_path / f"{problem}.pddl"


def _grounded(tmp_path: Path, problem: str, seed: int) -> Path:
    domain, prob = _task_folder(tmp_path, problem)
    demos = tmp_path / "demos"
    args = ["-d", str(domain), "-p", str(prob), "--table-radius", "0.6"]
    done = run_glide("simulate", *args, "--out", str(demos), "--seed", str(seed))
    assert done.returncode == 0, done.stderr
    out = tmp_path / "grounded.json"
    done = run_glide("ground", str(demos / "fixations.csv"), *args, "--out", str(out))
    assert done.returncode == 0, done.stderr
    return out


def test_a_moving_step_knows_where_its_object_comes_from(tmp_path: Path) -> None:
    domain, problem = _task_folder(tmp_path, "set-table")
    task = load_task(domain, problem)
    sources = {op.step.pddl: op.step.source for op in task.strips.operators}
    assert sources["(move cup-1 tray seat-1)"] == "tray"
    assert sources["(move plate-1 seat-1 seat-2)"] == "seat-1"
    tower = load_task(None, DOMAINS / "tower" / "problems" / "tower-5.pddl")
    # a pick and a stack take nothing from a place the roles name: no source
    assert {op.step.source for op in tower.strips.operators} == {""}


def test_each_move_is_a_pick_at_its_source_then_a_place(tmp_path: Path) -> None:
    grounded = read_grounded(_grounded(tmp_path, "swap-table", seed=3))
    plan = make_targets(grounded)
    steps = grounded.plan.steps
    assert [t.kind for t in plan.targets] == ["pick", "place"] * len(steps)
    for step, pick, place in zip(steps, plan.targets[::2], plan.targets[1::2], strict=True):
        assert pick.step == place.step == step.index
        assert pick.object == place.object == step.object
        assert (pick.location, place.location) == (step.source, step.location)
    # the first move picks its dish at the grounded place of its source; a dish moved
    # again is picked where the robot put it
    first, later = plan.targets[0], plan.targets[4]
    source = grounded.instances[steps[0].source].mean
    assert (first.pose.pose.position.x, first.pose.pose.position.y) == pytest.approx(source)
    put = plan.targets[1].pose.pose.position
    assert steps[2].object == steps[0].object  # either plan moves one dish twice
    assert (later.pose.pose.position.x, later.pose.pose.position.y) == pytest.approx((put.x, put.y))


def test_a_move_from_a_place_nobody_looked_at_is_refused(tmp_path: Path) -> None:
    path = _grounded(tmp_path, "set-table", seed=1)
    steps = json.loads(path.read_text())["plan"]["steps"]
    tray = next(s for s in steps if s["source"] == "tray")
    with pytest.raises(ExecutorError) as err:
        make_targets(read_grounded(path))
    assert str(err.value) == (
        f"step {tray['index']} (move {tray['object']} {tray['location']}): where "
        f"'{tray['object']}' lies before the step is unknown: the person looked at neither "
        "it nor its source 'tray', and no known place gives 'tray' (glide ground --places)"
    )


def test_a_move_from_a_fixed_place_is_picked_at_its_known_place(tmp_path: Path) -> None:
    """simulate --places writes the tray's place too; ground --places carries it to the robot."""
    domain, prob = _task_folder(tmp_path, "set-table")
    demos = tmp_path / "demos"
    args = ["-d", str(domain), "-p", str(prob), "--table-radius", "0.6"]
    done = run_glide("simulate", *args, "--out", str(demos), "--seed", "1", "--places")
    assert done.returncode == 0, done.stderr
    places = demos / "places.toml"
    assert "[tray]" in places.read_text()
    out = tmp_path / "grounded.json"
    ground = ("ground", str(demos / "fixations.csv"), *args, "--places", str(places))
    done = run_glide(*ground, "--out", str(out))
    assert done.returncode == 0, done.stderr
    grounded = read_grounded(out)
    assert "tray" not in grounded.instances  # nobody looked at it
    plan = make_targets(grounded)
    tray_step = next(s for s in grounded.plan.steps if s.source == "tray")
    pick = next(t for t in plan.targets if t.step == tray_step.index and t.kind == "pick")
    scene = json.loads((demos / "scene.json").read_text())
    assert (pick.pose.pose.position.x, pick.pose.pose.position.y) == pytest.approx(
        scene["locations"]["tray"], abs=1e-5
    )


@pytest.mark.slow
def test_pybullet_swaps_the_dishes_through_the_free_seat(tmp_path: Path) -> None:
    grounded = _grounded(tmp_path, "swap-table", seed=3)
    done = run_glide(
        "execute", str(grounded), "--backend", "pybullet",
        "--scene", str(tmp_path / "demos" / "scene.json"),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result["success"], result
    # the free seat is empty again; each dish stands where the goal puts it
    assert result["stacks"] == {"seat-1": ["plate-1"], "seat-2": ["cup-1"], "seat-3": []}


def test_evaluate_says_a_task_without_picks_has_no_pick_figure(tmp_path: Path) -> None:
    _grounded(tmp_path, "swap-table", seed=3)
    done = run_glide("evaluate", str(tmp_path / "demos"))
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert "objects up to renaming: no pick steps (the person looks at no object)" in lines
    assert any(line.startswith("locations by name (symbol error, 3 symbols)") for line in lines)
    assert "nan" not in done.stdout
