from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from support.cli import run_glide
from support.paths import DOMAINS
from typer.testing import CliRunner

from glide_plan.cli.app import app
from glide_plan.errors import ExecutorError
from glide_plan.execution.backends import get_backend
from glide_plan.execution.targets import make_targets, parse_table_pose
from glide_plan.jobs.demo_jobs import simulate_demo
from glide_plan.jobs.ground_demo import ground
from glide_plan.task.loading import load_task
from grounding.demos.demo_folder import read_scene
from grounding.demos.simulator import SimConfig
from grounding.report.grounded_plan import GroundedPlan, read_grounded
from perception.geometry.robot_base import RobotPose
from perception.geometry.table import CircleTable

TOWER = DOMAINS / "tower" / "domain.pddl"
TOWER5 = DOMAINS / "tower" / "problems" / "tower-5.pddl"
runner = CliRunner()


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, GroundedPlan]:
    folder = tmp_path_factory.mktemp("exec") / "demo"
    loaded = load_task(TOWER, TOWER5)
    # the robot at the table's centre: targets in the table frame are in its base frame
    simulate_demo(loaded, folder, SimConfig(robot=RobotPose.at_centre()), seed=2)
    job = ground(loaded, folder / "fixations.csv", CircleTable(0.6))
    (folder / "grounded.json").write_text(job.model.model_dump_json())
    return folder, job.model


def test_targets_track_the_tower(demo: tuple[Path, GroundedPlan]) -> None:
    _, grounded = demo
    plan = make_targets(grounded, parse_table_pose(None))
    assert [t.kind for t in plan.targets] == ["pick", "place"] * 5
    picks = [t for t in plan.targets if t.kind == "pick"]
    places = [t for t in plan.targets if t.kind == "place"]
    for t in picks:
        assert t.pose.pose.position.z == pytest.approx(0.0325)
        mean = grounded.instances[t.instance].mean
        assert (t.pose.pose.position.x, t.pose.pose.position.y) == pytest.approx(mean)
    # each place goes one cube higher, on top of the previous one, at the tower's base
    assert [round(t.pose.pose.position.z, 4) for t in places] == [
        0.0325,
        0.0975,
        0.1625,
        0.2275,
        0.2925,
    ]
    assert [t.support for t in places] == [None, "blue-1", "red-1", "green-1", "yellow-1"]
    base = grounded.instances["building-area"].mean
    for t in places:
        assert (t.pose.pose.position.x, t.pose.pose.position.y) == pytest.approx(base)
    for t in plan.targets:
        q = t.pose.pose.orientation
        assert q.x**2 + q.y**2 + q.z**2 + q.w**2 == pytest.approx(1.0)
        # a top-down grasp: the tool's z axis points down (rotation's third column)
        z_axis_z = 1 - 2 * (q.x**2 + q.y**2)
        assert z_axis_z == pytest.approx(-1.0)
        assert t.pose.header.frame_id == "world"
        assert t.approach.direction.vector.z == -1.0 and t.retreat.direction.vector.z == 1.0
        assert math.isclose(math.remainder(t.yaw_rad, math.pi / 2), 0.0, abs_tol=1e-9)


def test_table_pose_transforms_targets(demo: tuple[Path, GroundedPlan]) -> None:
    _, grounded = demo
    moved = make_targets(grounded, parse_table_pose("0.5,0.1,0.75,90"), {"*": 0.065})
    base = make_targets(grounded, parse_table_pose(None), {"*": 0.065})
    a, b = moved.targets[0].pose.pose.position, base.targets[0].pose.pose.position
    assert (a.x, a.y, a.z) == pytest.approx((0.5 - b.y, 0.1 + b.x, 0.75 + b.z))


def test_uncertain_instances_are_flagged_and_strict_refuses(
    demo: tuple[Path, GroundedPlan],
) -> None:
    _, grounded = demo
    plan = make_targets(grounded, parse_table_pose(None), {"*": 0.065}, max_sigma_m=1e-4)
    assert plan.uncertain_steps == list(range(10))
    assert all(t.uncertain for t in plan.targets)
    with pytest.raises(
        ExecutorError,
        match=r"step 0 \(pick blue-1 table\): instance 'blue-1' is too uncertain to act on \(1-sigma \S+ cm > 0\.0 cm; max_sigma_m=\)",
    ):
        make_targets(grounded, parse_table_pose(None), {"*": 0.065}, max_sigma_m=1e-4, strict=True)
    relaxed = make_targets(grounded, parse_table_pose(None), {"*": 0.065})
    assert relaxed.uncertain_steps == []


def test_missing_symbol(demo: tuple[Path, GroundedPlan]) -> None:
    _, grounded = demo
    instances = {k: v for k, v in grounded.instances.items() if k != "red-1"}
    broken = grounded.model_copy(update={"instances": instances})
    with pytest.raises(
        ExecutorError,
        match=r"step 2 \(pick red-1 table\): the grounded plan has no instance 'red-1'",
    ):
        make_targets(broken, parse_table_pose(None), {"*": 0.065})


def test_unknown_backend_reach_and_scene_mismatch(demo: tuple[Path, GroundedPlan]) -> None:
    folder, grounded = demo
    with pytest.raises(
        ExecutorError, match=r"unknown backend 'ros' \(choose from dry-run, pybullet, mujoco\)"
    ):
        get_backend("ros")
    far = make_targets(grounded, parse_table_pose("1.2,0,0,0"), {"*": 0.065})
    scene = read_scene(folder / "scene.json")
    with pytest.raises(
        ExecutorError,
        match=r"step \d \(\w+ [\w-]+ [\w-]+\): the \w+ target of '[\w-]+' is \d\.\d\d m "
        r"from the arm's base axis, beyond its 0\.72 m \(Franka Panda at the world origin\)",
    ):
        get_backend("pybullet")(far, scene, {})
    objects = {k: v for k, v in scene.objects.items() if k != "blue-2"}
    partial = scene.model_copy(update={"objects": objects})
    plan = make_targets(grounded, parse_table_pose(None), {"*": 0.065})
    with pytest.raises(
        ExecutorError,
        match=r"scene does not match the plan: no object 'blue-2' \(scene has: blue-1, green-1, red-1, yellow-1\)",
    ):
        get_backend("pybullet")(plan, partial, {})
    red = scene.objects["red-1"].model_copy(update={"colour": "crimson"})
    odd = scene.model_copy(update={"objects": {**scene.objects, "red-1": red}})
    with pytest.raises(
        ExecutorError,
        match=r"scene object 'red-1' has colour 'crimson', which the simulator cannot draw "
        r"\(it knows blue, red, green, yellow, purple, orange, cyan, magenta; leave it out for grey\)",
    ):
        get_backend("pybullet")(plan, odd, {})


def test_pybullet_builds_the_tower_from_the_grounded_plan(demo: tuple[Path, GroundedPlan]) -> None:
    folder, grounded = demo
    plan = make_targets(grounded, parse_table_pose(None))
    report = get_backend("pybullet")(plan, read_scene(folder / "scene.json"), {"refine": True})
    assert [o.success for o in report.steps] == [True] * 10, [o.message for o in report.steps]
    assert report.stacks["building-area"] == ["blue-1", "red-1", "green-1", "yellow-1", "blue-2"]
    z = [report.final_world_xyz_m[c][2] for c in report.stacks["building-area"]]
    np.testing.assert_allclose(z, [0.0325 + 0.065 * k for k in range(5)], atol=0.01)
    assert report.success


def test_cli_end_to_end_and_dry_run(demo: tuple[Path, GroundedPlan], tmp_path: Path) -> None:
    folder, _ = demo
    out = tmp_path / "targets.json"
    result = runner.invoke(
        app, ["execute", str(folder / "grounded.json"), "--backend", "dry-run", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    targets = json.loads(out.read_text())
    assert len(targets["targets"]) == 10
    assert set(targets["targets"][0]["pose"]) == {"header", "pose"}
    assert set(targets["targets"][0]["pose"]["pose"]["orientation"]) == {"x", "y", "z", "w"}
    done = run_glide(
        "execute",
        str(folder / "grounded.json"),
        "--backend",
        "dry-run",
        "--strict",
        "--max-sigma",
        "0.0001",
        "--out",
        str(tmp_path / "t2.json"),
    )
    assert done.returncode == 1
    assert done.stderr.strip().splitlines() == [done.stderr.strip()]
    assert "step 0 (pick blue-1 table): instance 'blue-1' is too uncertain" in done.stderr
    assert not (tmp_path / "t2.json").exists()
    bad = tmp_path / "bad.json"
    bad.write_text('{"plan": 1}')
    done = run_glide("execute", str(bad))
    assert done.returncode == 1 and "bad.json: not a grounded plan" in done.stderr
    grounded = str(folder / "grounded.json")
    zero = runner.invoke(app, ["execute", grounded, "--object-size", "0", "--out", str(out)])
    assert zero.exit_code == 1
    assert (
        zero.output.strip()
        == "glide: --object-size must be a size in metres (0.0001 to 10), got 0.0"
    )
    negative = runner.invoke(app, ["execute", grounded, "--max-sigma", "-1"])
    assert negative.exit_code == 1
    assert negative.output.strip() == (
        "glide: Invalid value for '--max-sigma': -1 is outside the range [0, 100] m"
    )


def test_read_grounded_missing(tmp_path: Path) -> None:
    from perception.errors import InputFileError

    with pytest.raises(InputFileError, match=r"nope\.json: grounded plan not found"):
        read_grounded(tmp_path / "nope.json")
