"""A robot where robots stand, objects beyond cubes, bins, and success judged by the world."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from support.cli import CliRun, run_glide
from support.paths import DOMAINS, ROOT

from glide_plan.execution.backends.verify import (
    BodyState,
    verify_outcome,
    verify_pick,
    verify_place,
)
from glide_plan.execution.targets import make_targets, robot_frame
from glide_plan.jobs.demo_jobs import simulate_demo
from glide_plan.jobs.ground_demo import ground
from glide_plan.task.loading import load_task
from grounding.demos.demo_folder import read_scene
from grounding.demos.simulator import SimConfig
from perception.geometry.robot_base import PANDA_WORKSPACE, RobotPose, default_robot_pose
from perception.geometry.shapes import ObjectShape, slots_in
from perception.geometry.table import CircleTable

TABLEWARE = DOMAINS / "tableware" / "problems" / "tableware-2.pddl"
TOWER = DOMAINS / "tower" / "problems" / "tower-5.pddl"
SORT = DOMAINS / "sort" / "problems" / "sort-6.pddl"


def glide(*args: object) -> CliRun:
    return run_glide(*(str(a) for a in args))


def test_default_robot_stands_at_the_edge_facing_the_centre() -> None:
    pose = default_robot_pose(0.6)
    assert pose.base_xy_m == pytest.approx((0.0, -0.6))
    assert pose.yaw_deg == pytest.approx(90.0)
    # the base frame's x axis points at the table's centre
    centre_in_base = pose.base_from_table() @ np.array([0.0, 0.0, 0.0, 1.0])
    assert centre_in_base[:3] == pytest.approx([0.6, 0.0, 0.0])
    assert SimConfig().robot_pose() == pose


def test_simulated_layouts_lie_inside_the_workspace(tmp_path: Path) -> None:
    task = load_task(None, TOWER)
    config = SimConfig()
    base = np.asarray(config.robot_pose().base_xy_m)
    for seed in range(3):
        simulate_demo(task, tmp_path / f"d{seed}", config, seed)
        scene = read_scene(tmp_path / f"d{seed}" / "scene.json")
        assert scene.robot == config.robot_pose()
        for xy in [*(o.xy_m for o in scene.objects.values()), *scene.locations.values()]:
            r = float(np.hypot(*(np.asarray(xy) - base)))
            assert config.keep_out_m <= r <= PANDA_WORKSPACE.max_radius_m - 0.07 + 1e-9


def test_cli_and_api_keep_out_agree() -> None:
    import inspect

    from glide_plan.cli.commands.simulate import simulate

    assert inspect.signature(simulate).parameters["keep_out"].default == SimConfig().keep_out_m


def test_a_scene_without_a_robot_puts_it_at_the_centre() -> None:
    scene = read_scene(ROOT / "examples" / "tower-5" / "scene.json")
    assert scene.robot is None
    world_from_table, pose = robot_frame(scene)
    assert pose == RobotPose.at_centre()
    np.testing.assert_allclose(world_from_table, np.eye(4))


@pytest.fixture(scope="module")
def tower_demo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("reach") / "demo"
    task = load_task(None, TOWER)
    simulate_demo(task, folder, SimConfig(), seed=4)
    model = ground(task, folder / "fixations.csv", CircleTable(0.6)).model
    (folder / "grounded.json").write_text(model.model_dump_json())
    return folder


def test_dry_run_checks_reach_from_the_scenes_robot(tower_demo: Path, tmp_path: Path) -> None:
    grounded, scene = tower_demo / "grounded.json", tower_demo / "scene.json"
    ok = glide("execute", grounded, "--scene", scene, "--out", tmp_path / "t.json")
    assert ok.returncode == 0, ok.stderr
    targets = json.loads((tmp_path / "t.json").read_text())
    assert targets["robot"] == {"base_xy_m": [0.0, -0.6], "yaw_deg": 90.0}
    # the same scene with the robot moved 1.5 m away: refused before anything moves
    far = json.loads(scene.read_text())
    far["robot"] = {"base_xy_m": [1.5, 0.0], "yaw_deg": 180.0}
    moved = tmp_path / "far.json"
    moved.write_text(json.dumps(far))
    r = glide("execute", grounded, "--scene", moved, "--out", tmp_path / "t2.json")
    assert r.returncode == 1
    line = r.stderr.strip()
    assert "\n" not in line
    assert line.startswith("glide: step 0 (pick ")
    assert "target of '" in line
    assert "m from the arm's base axis, beyond its 0.72 m" in line
    assert not (tmp_path / "t2.json").exists()
    # without a scene or table pose the robot's place is unknown: reach is not checked
    unplaced = glide("execute", grounded, "--out", tmp_path / "t3.json")
    assert unplaced.returncode == 0
    assert "note: reach not checked: the robot's place is unknown" in unplaced.stderr
    both = glide("execute", grounded, "--scene", scene, "--table-pose", "0,0,0,0")
    assert both.returncode == 1
    assert 'the scene\'s "robot" both place the robot: give one of them' in both.stderr


def test_dry_run_refuses_an_object_wider_than_the_gripper(tmp_path: Path) -> None:
    domain = tmp_path / "tableware"
    shutil.copytree(DOMAINS / "tableware", domain)
    geometry = (domain / "geometry.toml").read_text()
    (domain / "geometry.toml").write_text(
        geometry.replace("diameter-m = 0.07", "diameter-m = 0.09")
    )
    problem = domain / "problems" / "tableware-2.pddl"
    assert glide("simulate", "-p", problem, "--out", tmp_path / "demo", "--seed", 1).returncode == 0
    g = glide(
        "ground", tmp_path / "demo" / "fixations.csv", "-p", problem, "--table-radius", 0.6,
        "--out", tmp_path / "g.json",
    )  # fmt: skip
    assert g.returncode == 0, g.stderr
    r = glide("execute", tmp_path / "g.json", "--scene", tmp_path / "demo" / "scene.json")
    assert r.returncode == 1
    assert r.stderr.strip().endswith(
        "(plate 9.0 cm across, 2.5 cm high) is 9.0 cm wide where the fingers close, wider "
        "than the gripper's 8 cm opening"
    )
    assert r.stderr.startswith("glide: step 0 (pick plate-")


def test_geometry_shapes_by_type_and_bad_shapes(tmp_path: Path) -> None:
    task = load_task(None, TABLEWARE)
    shapes = task.object_shapes
    assert shapes["plate-1"] == ObjectShape(kind="plate", size_m=(0.07, 0.07, 0.025))
    assert shapes["cup-2"].kind == "cylinder" and shapes["cup-2"].height_m == 0.08
    assert "mat-1" not in shapes
    domain = tmp_path / "tw"
    shutil.copytree(DOMAINS / "tableware", domain)
    (domain / "geometry.toml").write_text('[shapes.cup]\nkind = "cylinder"\nsize-m = [1, 1, 1]\n')
    r = glide("plans", "-p", domain / "problems" / "tableware-2.pddl")
    assert r.returncode == 0  # listing plans reads no geometry
    r = glide("simulate", "-p", domain / "problems" / "tableware-2.pddl", "--out", tmp_path / "d")
    assert r.returncode == 1
    assert r.stderr.strip() == (
        f"glide: {domain / 'geometry.toml'}: not a geometry file: shapes.cup: a cylinder "
        "takes diameter-m and height-m"
    )


def test_bins_hold_objects_side_by_side_then_stacked() -> None:
    big = ObjectShape(kind="bin", size_m=(0.25, 0.25, 0.04))
    slots = slots_in(big, (0.065, 0.065), 8)
    assert len(slots) == 4  # a 2 x 2 grid, the objects 3 cm apart
    gaps = {round(math.dist(a, b), 3) for a in slots for b in slots if a != b}
    assert min(gaps) == pytest.approx(0.095)
    small = ObjectShape(kind="bin", size_m=(0.12, 0.12, 0.03))
    assert slots_in(small, (0.065, 0.065), 2) == [(0.0, 0.0)]


def test_sort_targets_fill_a_big_bin_side_by_side(tmp_path: Path) -> None:
    domain = tmp_path / "sort"
    shutil.copytree(DOMAINS / "sort", domain)
    text = (domain / "geometry.toml").read_text().replace("[0.12, 0.12, 0.03]", "[0.2, 0.1, 0.03]")
    (domain / "geometry.toml").write_text(text)
    task = load_task(None, domain / "problems" / "sort-6.pddl")
    simulate_demo(task, tmp_path / "demo", SimConfig(), seed=3)
    model = ground(task, tmp_path / "demo" / "fixations.csv", CircleTable(0.6)).model
    plan = make_targets(model)
    places = [t for t in plan.targets if t.kind == "place"]
    by_bin: dict[str, list[tuple[float, float, float]]] = {}
    for t in places:
        p = t.pose.pose.position
        by_bin.setdefault(t.location, []).append((p.x, p.y, p.z))
        assert t.support is None and t.level == 0
    two = [v for v in by_bin.values() if len(v) == 2]
    assert two, by_bin
    for (xa, ya, za), (xb, yb, zb) in two:
        assert za == zb == pytest.approx(0.004 + 0.0325)  # both on the bin's floor
        assert math.hypot(xa - xb, ya - yb) == pytest.approx(0.095, abs=1e-6)


def _cube(z: float, tilt: float = 0.0) -> BodyState:
    return BodyState((0.3, 0.0, z), tilt)


def test_a_pick_is_judged_by_the_world() -> None:
    before = _cube(0.035)
    # the hand rose 15 cm, the object stayed on the table: not held, whatever touched
    stayed = verify_pick("plate-1", ["plate-1"], before, _cube(0.036), 0.15, (0.3, 0.0), 0.07)
    assert (stayed.ok, stayed.check) == (False, "lift")
    assert stayed.message == "plate-1 rose 0.1 cm as the hand rose 15.0 cm"
    hanging = verify_pick("a", ["a"], before, BodyState((0.36, 0, 0.18)), 0.15, (0.3, 0.0), 0.065)
    assert (hanging.ok, hanging.check) == (False, "slipped")
    assert verify_pick("a", [], before, before, 0.15, (0.3, 0.0), 0.065).check == "grasp"
    held = verify_pick("a", ["a"], before, _cube(0.185), 0.15, (0.3, 0.0), 0.065)
    assert held.ok and held.message == "held, rose 15.0 cm with the hand"


def test_a_place_is_judged_by_where_the_object_rests() -> None:
    cube = ObjectShape.cube(0.065)
    shapes = {"a": cube, "b": cube}
    on_b = {"a": BodyState((0.301, 0.0, 0.0975)), "b": BodyState((0.3, 0.0, 0.0325))}
    assert verify_place("a", on_b, shapes, 0.0, support="b").ok
    tilted = {**on_b, "a": BodyState((0.31, 0.0, 0.09), 17.0)}
    check = verify_place("a", tilted, shapes, 0.0, support="b")
    assert (check.check, check.message) == ("tilt", "tilted 17 deg")
    beside = {**on_b, "a": BodyState((0.5, 0.0, 0.0325))}
    check = verify_place("a", beside, shapes, 0.0, support="b")
    assert (check.check, check.message) == ("support", "on the table, not on b")
    assert verify_place("a", on_b, shapes, 0.0, support="b", still_held=True).check == "released"


def test_a_run_that_puts_everything_where_needed_succeeds_whatever_the_target(
    tower_demo: Path,
) -> None:
    model = json.loads((tower_demo / "grounded.json").read_text())
    from grounding.report.grounded_plan import GroundedPlan

    plan = make_targets(GroundedPlan.model_validate(model))
    cube = ObjectShape.cube(0.065)
    order = [t.object for t in plan.targets if t.kind == "place"]
    # the tower stands 20 cm from where the grounding guessed its base: still as planned
    far = {o: BodyState((0.9, 0.4, 0.0325 + 0.065 * k)) for k, o in enumerate(order)}
    shapes = dict.fromkeys(order, cube)
    assert verify_outcome(plan, far, shapes, 0.0) == []
    swapped = {**far, order[1]: far[order[2]], order[2]: far[order[1]]}
    wrong = verify_outcome(plan, swapped, shapes, 0.0)
    assert [c.check for c in wrong] == ["support", "support", "support"]


@pytest.mark.slow
def test_tableware_example_executes_on_pybullet(tmp_path: Path) -> None:
    pytest.importorskip("pybullet")
    example = ROOT / "examples" / "tableware-2"
    g = glide(
        "ground", example / "fixations.csv", "-p", TABLEWARE, "--table-radius", 0.6,
        "--out", tmp_path / "g.json",
    )  # fmt: skip
    assert g.returncode == 0, g.stderr
    r = glide(
        "execute", tmp_path / "g.json", "--backend", "pybullet", "--scene", example / "scene.json"
    )
    assert r.returncode == 0, r.stderr
    assert '"success": true' in r.stdout and r.stdout.count(" ok ") == 8


@pytest.mark.slow
def test_sort6_example_executes_on_pybullet(tmp_path: Path) -> None:
    pytest.importorskip("pybullet")
    example = ROOT / "examples" / "sort-6"
    g = glide(
        "ground", example / "fixations.csv", "--domain", DOMAINS / "sort" / "domain.pddl",
        "--problem", SORT, "--table-radius", 0.6, "--out", tmp_path / "g.json",
    )  # fmt: skip
    assert g.returncode == 0, g.stderr
    r = glide(
        "execute", tmp_path / "g.json", "--backend", "pybullet", "--scene", example / "scene.json"
    )
    assert r.returncode == 0, r.stderr
    assert '"success": true' in r.stdout and r.stdout.count(" ok ") == 12


def test_simulate_robot_pose_option(tmp_path: Path) -> None:
    r = glide("simulate", "-p", TOWER, "--out", tmp_path / "c", "--robot-pose", "0,0,0")
    assert r.returncode == 0, r.stderr
    scene = read_scene(tmp_path / "c" / "scene.json")
    assert scene.robot == RobotPose.at_centre()
    assert all(np.hypot(*o.xy_m) >= 0.25 for o in scene.objects.values())
    bad = glide("simulate", "-p", TOWER, "--out", tmp_path / "d", "--robot-pose", "0,0")
    assert bad.returncode == 1
    assert (
        bad.stderr.strip() == "glide: --robot-pose must be X,Y,YAW_DEG (metres, degrees), got '0,0'"
    )
    assert not (tmp_path / "d").exists()
