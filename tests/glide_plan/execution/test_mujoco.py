"""The ``mujoco`` backend: its shipped Panda model, its world, its grasp, the bundled examples."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from support.cli import run_glide
from support.paths import DOMAINS, ROOT

from glide_plan.errors import ExecutorError
from glide_plan.execution.backends import get_backend
from glide_plan.execution.targets import TargetPlan, make_targets, parse_table_pose, sizes_of
from grounding.demos.demo_folder import read_scene
from grounding.report.grounded_plan import read_grounded

# offscreen rendering without a display, chosen before mujoco is first imported (as the
# backend does when it imports it)
os.environ.setdefault("MUJOCO_GL", "egl")
mujoco = pytest.importorskip("mujoco")
pybullet = pytest.importorskip("pybullet")

from glide_plan.execution.backends import mujoco_skills  # noqa: E402
from glide_plan.execution.backends.mujoco_world import MODEL_XML, REST, World  # noqa: E402
from glide_plan.execution.backends.pybullet_world import (  # noqa: E402
    GRASP_ABOVE_CENTRE_M,
    top_down,
)

TOWER_SCENE = ROOT / "examples" / "tower-5" / "scene.json"


def _empty_plan() -> TargetPlan:
    return TargetPlan(
        frame_id="world",
        world_from_table=np.eye(4).tolist(),
        table_z_m=0.0,
        object_size_m={"*": 0.065},
        max_sigma_m=0.05,
        targets=[],
        uncertain_steps=[],
    )


def test_model_kinematics_agree_with_the_pybullet_panda() -> None:
    """The shipped MJCF's tool point is the pybullet URDF's grasp target at any joints."""
    import pybullet_data

    model = mujoco.MjModel.from_xml_path(str(MODEL_XML))
    data = mujoco.MjData(model)
    client = pybullet.connect(pybullet.DIRECT)
    try:
        pybullet.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=client)
        robot = pybullet.loadURDF(
            "franka_panda/panda.urdf", useFixedBase=True, physicsClientId=client
        )
        rng = np.random.default_rng(0)
        tool = model.site("tool").id
        for _ in range(20):
            q = rng.uniform(model.jnt_range[:7, 0], model.jnt_range[:7, 1])
            for j in range(7):
                pybullet.resetJointState(robot, j, q[j], physicsClientId=client)
            link = pybullet.getLinkState(
                robot, 11, computeForwardKinematics=True, physicsClientId=client
            )
            data.qpos[:7] = q
            mujoco.mj_kinematics(model, data)
            np.testing.assert_allclose(data.site_xpos[tool], link[4], atol=1e-6)
            rot = np.array(pybullet.getMatrixFromQuaternion(link[5])).reshape(3, 3)
            np.testing.assert_allclose(data.site_xmat[tool].reshape(3, 3), rot, atol=1e-6)
    finally:
        pybullet.disconnect(physicsClientId=client)
    # the Panda's datasheet: 18 kg with its hand, torque limits 87 / 12 N m
    assert 17.0 < model.body_subtreemass[model.body("link0").id] < 19.0
    assert model.actuator_forcerange[:7, 1].tolist() == [87.0] * 4 + [12.0] * 3


def test_world_holds_the_scene_at_rest() -> None:
    """Built from a scene, the cubes rest where it puts them and the arm holds its pose."""
    scene = read_scene(TOWER_SCENE)
    sim = World(_empty_plan(), scene)
    try:
        for name, obj in scene.objects.items():
            np.testing.assert_allclose(
                sim.position(name), [*obj.xy_m, obj.size_m / 2], atol=0.001, err_msg=name
            )
            assert sim.tilt_deg(name) < 0.5
            assert not sim.touching(name)
        np.testing.assert_allclose(sim.joints(), REST, atol=0.01)
        assert sum(sim.finger_positions()) == pytest.approx(0.08, abs=0.001)
        # the arm itself is solid to the objects: the hand lowered onto a cube collides
        cube = sim.position("blue-1")
        q = sim.ik(cube + np.array([0, 0, 0.02]), top_down(0.0), list(REST))
        assert sim.collides(q, ignore=set())
        assert not sim.collides(q, ignore={"blue-1"})
    finally:
        sim.close()


def test_world_builds_the_shapes_and_bins_of_a_scene() -> None:
    """Cylinders, plates, spheres and boxes stand on the table; a bin is a tray."""
    from perception.geometry.shapes import BIN_FLOOR_M, ObjectShape

    scene = read_scene(TOWER_SCENE)
    shapes = {
        "blue-1": ObjectShape(kind="cylinder", size_m=(0.06, 0.06, 0.1)),
        "red-1": ObjectShape(kind="plate", size_m=(0.07, 0.07, 0.015)),
        "green-1": ObjectShape(kind="sphere", size_m=(0.05, 0.05, 0.05)),
        "yellow-1": ObjectShape(kind="box", size_m=(0.04, 0.07, 0.03)),
    }
    objects = {n: o.model_copy(update={"shape": shapes.get(n)}) for n, o in scene.objects.items()}
    tray = ObjectShape(kind="bin", size_m=(0.2, 0.15, 0.05))
    scene = scene.model_copy(
        update={
            "objects": objects,
            "locations": {**scene.locations, "bin-1": (0.35, -0.1)},
            "containers": {"bin-1": tray},
        }
    )
    sim = World(_empty_plan(), scene)
    try:
        sim.settle(0.5)
        for name, obj in scene.objects.items():
            shape = obj.shape_or_cube()
            np.testing.assert_allclose(
                sim.position(name), [*obj.xy_m, shape.height_m / 2], atol=0.001, err_msg=name
            )
            assert sim.tilt_deg(name) < 0.5, name
        # the heavier the bigger: mass from the shape's volume at the cube's density
        assert sim.mass_kg("blue-1") > sim.mass_kg("red-1")
        assert sim.bins["bin-1"].holds(np.array([0.4, -0.1]))
        # the overhead camera stays above the table's centre, whatever else is built
        np.testing.assert_allclose(sim.model.cam_pos[0], [0.0, 0.0, 3.0])
        # the tray is solid: a cube let go above it comes to rest on its floor
        a = sim._qadr["blue-2"]
        sim.data.qpos[a : a + 3] = [0.35, -0.1, 0.06]
        sim.data.qvel[:] = 0.0
        sim.settle(0.5)
        assert sim.position("blue-2")[2] == pytest.approx(BIN_FLOOR_M + 0.0325, abs=0.001)
    finally:
        sim.close()


def test_pick_holds_the_cube_by_friction() -> None:
    """A pick closes the force-limited gripper on a cube and lifts it with the hand."""
    scene = read_scene(TOWER_SCENE)
    sim = World(_empty_plan(), scene)
    try:
        cube = sim.position("red-1")
        quat = top_down(0.0)  # the fingers close across two faces of the cube
        above = np.array([cube[0], cube[1], 0.3])
        record = mujoco_skills.pick(sim, cube + np.array([0, 0, GRASP_ABOVE_CENTRE_M]), quat, above)
        assert record.held == ["red-1"]
        assert record.width_m == pytest.approx(0.065, abs=0.002)  # the fingers on its faces
        # it rose with the hand, between the fingers, and the grip is the commanded force
        lifted = sim.position("red-1")
        np.testing.assert_allclose(lifted, sim.hand() - [0, 0, GRASP_ABOVE_CENTRE_M], atol=0.005)
        assert sim.finger_force_n("red-1") == pytest.approx(mujoco_skills.GRIP_FORCE_N, rel=0.1)
    finally:
        sim.close()


def test_execute_refuses_in_one_line(tmp_path: Path, grounded_tower5: Path) -> None:
    """No scene, and an object the scene lacks: one line each, exit code 1."""
    done = run_glide("execute", grounded_tower5, "--backend", "mujoco")
    assert done.returncode == 1
    assert done.stderr.strip() == (
        "glide: the mujoco backend needs --scene (the objects on the table)"
    )
    scene = json.loads(TOWER_SCENE.read_text())
    del scene["objects"]["blue-2"]
    partial = tmp_path / "scene.json"
    partial.write_text(json.dumps(scene))
    done = run_glide("execute", grounded_tower5, "--backend", "mujoco", "--scene", partial)
    assert done.returncode == 1
    assert done.stderr.strip() == (
        "glide: scene does not match the plan: no object 'blue-2' "
        "(scene has: blue-1, green-1, red-1, yellow-1)"
    )
    with pytest.raises(ExecutorError, match="needs --scene"):
        get_backend("mujoco")(make_targets(read_grounded(grounded_tower5)), None, {})


def _example_plan(name: str, domain: str, problem: str, tmp_path: Path) -> Path:
    out = tmp_path / f"{name}.json"
    done = run_glide(
        "ground",
        ROOT / "examples" / name / "fixations.csv",
        "--domain",
        DOMAINS / domain / "domain.pddl",
        "--problem",
        DOMAINS / domain / "problems" / problem,
        "--table-radius",
        "0.6",
        "--out",
        out,
    )
    assert done.returncode == 0, done.stderr
    return out


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "domain", "problem"),
    [
        ("tower-5", "tower", "tower-5.pddl"),
        ("sort-6", "sort", "sort-6.pddl"),
        ("tableware-2", "tableware", "tableware-2.pddl"),
    ],
)
def test_bundled_examples_execute_every_step(
    name: str, domain: str, problem: str, tmp_path: Path
) -> None:
    """The bundled examples, grounded as their README says, execute every step on MuJoCo."""
    grounded = _example_plan(name, domain, problem, tmp_path)
    scene = ROOT / "examples" / name / "scene.json"
    done = run_glide("execute", grounded, "--backend", "mujoco", "--scene", scene)
    assert done.returncode == 0, done.stderr
    steps = [line for line in done.stdout.splitlines() if line.startswith("step ")]
    assert len(steps) == {"tower-5": 10, "sort-6": 12, "tableware-2": 8}[name]
    assert all(" ok   " in line for line in steps), done.stdout
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    assert summary["success"]
    assert summary["message"] == "every object rests where the plan needs it"


@pytest.mark.slow
@pytest.mark.parametrize("shift_xy_m", [(0.01, 0.0), (0.0, -0.01), (-0.007, 0.007)])
def test_a_centimetre_off_does_not_flip_the_outcome(
    shift_xy_m: tuple[float, float], tmp_path: Path
) -> None:
    """Every target of the sort-6 example moved by 1 cm: still every step ok, sorted."""
    grounded = read_grounded(_example_plan("sort-6", "sort", "sort-6.pddl", tmp_path))
    plan = make_targets(grounded, parse_table_pose(None), sizes_of(grounded))
    moved = []
    for t in plan.targets:
        p = t.pose.pose.position
        pose = t.pose.pose.model_copy(
            update={
                "position": p.model_copy(
                    update={"x": p.x + shift_xy_m[0], "y": p.y + shift_xy_m[1]}
                )
            }
        )
        moved.append(t.model_copy(update={"pose": t.pose.model_copy(update={"pose": pose})}))
    shifted = plan.model_copy(update={"targets": moved})
    report = get_backend("mujoco")(
        shifted, read_scene(ROOT / "examples" / "sort-6" / "scene.json"), {"refine": True}
    )
    assert [o.success for o in report.steps] == [True] * 12, [o.message for o in report.steps]
    assert report.success
