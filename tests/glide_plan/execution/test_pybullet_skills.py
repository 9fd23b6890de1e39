"""The simulated Panda's pick and place skills on real physics (pybullet, headless)."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest

from glide_plan.execution.backends.pybullet_skills import PlaceRecord, pick, place
from glide_plan.execution.backends.pybullet_world import GRASP_ABOVE_CENTRE_M, World, top_down
from glide_plan.execution.poses import transform
from glide_plan.execution.targets import TargetPlan
from grounding.demos.demo_folder import Scene, SceneObject, TableModel

SIZE_M = 0.065
TRANSIT_Z_M = 0.30


@pytest.fixture
def world() -> Iterator[World]:
    """A red cube to carry and a blue one to stack it on, 30 cm apart, in reach."""
    scene = Scene(
        table=TableModel(radius_m=0.6),
        objects={
            "red-1": SceneObject(xy_m=(0.40, -0.15), size_m=SIZE_M, colour="red"),
            "blue-1": SceneObject(xy_m=(0.40, 0.15), size_m=SIZE_M, colour="blue"),
        },
        locations={},
    )
    plan = TargetPlan(
        frame_id="world",
        world_from_table=transform((0.0, 0.0, 0.0), 0.0).tolist(),
        table_z_m=0.0,
        object_size_m={"*": SIZE_M},
        max_sigma_m=0.03,
        targets=[],
        uncertain_steps=[],
    )
    sim = World(plan, scene)
    yield sim
    sim.close()


def _carry_red(sim: World, quat: tuple[float, float, float, float]) -> None:
    red = sim.position("red-1")
    grasp = red + np.array([0.0, 0.0, GRASP_ABOVE_CENTRE_M])
    above = np.array([red[0], red[1], TRANSIT_Z_M])
    sim.move(above, quat)
    assert pick(sim, grasp, quat, above).held == ["red-1"]


@pytest.mark.slow
@pytest.mark.parametrize("axis", ["fingers", "pads"])
@pytest.mark.parametrize("height_error_m", [0.0, -0.004])
def test_a_place_7_mm_off_the_stack_centre_still_stacks(
    world: World, axis: str, height_error_m: float
) -> None:
    """7 mm off the support's centre, with the stack where planned or 4 mm higher.

    Dropping from a fixed height above the planned rest pushed the pair 3.5 mm when
    the stack stood 4 mm higher than planned; the sensed place does not push it.
    """
    quat = top_down(0.0)
    _carry_red(world, quat)
    blue = world.position("blue-1")
    # 7 mm off the support's centre, along the finger axis or along the pads
    rot = np.array(world.p.getMatrixFromQuaternion(quat)).reshape(3, 3)
    direction = rot[:, 1] if axis == "fingers" else rot[:, 0]
    target_xy = blue[:2] + 0.007 * direction[:2] / np.linalg.norm(direction[:2])
    rest_z = blue[2] + SIZE_M  # the red cube's centre when it stands on the blue one
    release = np.array([target_xy[0], target_xy[1], rest_z + GRASP_ABOVE_CENTRE_M + height_error_m])
    above = np.array([target_xy[0], target_xy[1], TRANSIT_Z_M])
    world.transit(above, quat)
    record = place(world, "red-1", release, quat, above, blue[:2])
    assert record.contact_below_m == pytest.approx(height_error_m, abs=0.0015)
    world.settle(120)
    red = world.position("red-1")
    assert record.contact and not record.still_held and not record.lifted
    assert record.offset_m == pytest.approx(0.007, abs=0.003)
    # it rests on the blue cube where it was put: not thrown, not dragged
    assert float(np.hypot(*(red[:2] - target_xy))) < 0.0015
    assert record.slid_m < 0.001
    assert red[2] - blue[2] == pytest.approx(SIZE_M, abs=0.002)
    assert float(np.hypot(*(world.position("blue-1")[:2] - blue[:2]))) < 0.002
    assert record.max_speed_m_s < 0.1
    assert world.hand()[2] == pytest.approx(TRANSIT_Z_M, abs=0.01)
    # it retreated straight up: no sideways move across the object
    assert record.freed_m == 0.0
    assert float(np.hypot(*(world.hand()[:2] - target_xy))) < 0.002


@pytest.mark.slow
def test_a_place_with_nothing_under_it_says_so(world: World) -> None:
    quat = top_down(0.0)
    _carry_red(world, quat)
    # the plan thinks a cube stands at an empty spot: the release is a cube too high
    spot = np.array([0.45, 0.0])
    release = np.array([spot[0], spot[1], SIZE_M * 1.5 + GRASP_ABOVE_CENTRE_M])
    above = np.array([spot[0], spot[1], TRANSIT_Z_M])
    world.transit(above, quat)
    record = place(world, "red-1", release, quat, above, spot)
    assert not record.contact
    assert record.describe().startswith("no support felt; held ")
    world.settle(120)
    assert world.position("red-1")[2] == pytest.approx(SIZE_M / 2, abs=0.005)


def test_place_record_describes_what_was_sensed() -> None:
    record = PlaceRecord(
        contact=True,
        contact_below_m=0.0012,
        offset_m=0.0046,
        finger_force_n=38.6,
        max_speed_m_s=0.154,
        slid_m=0.0062,
        freed_m=0.003,
        lifted=True,
        still_held=False,
    )
    assert record.describe() == (
        "contact +1 mm from the expected height; held 5 mm off centre; object at up to "
        "0.15 m/s after opening; it slid 6 mm; hand moved 3 mm to free a finger; it rose with the hand "
        "and was put down again"
    )


@pytest.mark.slow
def test_reaching_behind_a_tower_does_not_knock_it_over() -> None:
    """A cube 15 cm behind a four-cube tower, on the same bearing from the base.

    The default posture's forearm swept through the tower's top on the way down
    (layout 1010 of bench_executor); the pick takes a posture that clears it.
    """
    tower_xy, far_xy = (0.088, -0.348), (0.155, -0.483)
    names = ["blue-1", "red-1", "green-1", "yellow-1"]
    objects = {n: SceneObject(xy_m=(0.3, 0.3 * k), size_m=SIZE_M) for k, n in enumerate(names)}
    objects["blue-2"] = SceneObject(xy_m=far_xy, size_m=SIZE_M)
    scene = Scene(table=TableModel(radius_m=0.6), objects=objects, locations={})
    plan = TargetPlan(
        frame_id="world",
        world_from_table=transform((0.0, 0.0, 0.0), 0.0).tolist(),
        table_z_m=0.0,
        object_size_m={"*": SIZE_M},
        max_sigma_m=0.03,
        targets=[],
        uncertain_steps=[],
    )
    sim = World(plan, scene)
    try:
        for k, name in enumerate(names):  # stack them
            sim.p.resetBasePositionAndOrientation(
                sim.objects[name],
                [tower_xy[0], tower_xy[1], SIZE_M / 2 + k * SIZE_M],
                [0.0, 0.0, 0.0, 1.0],
                physicsClientId=sim.client,
            )
        sim.settle(120)
        before = {n: sim.position(n) for n in names}
        far = sim.position("blue-2")
        grasp = far + np.array([0.0, 0.0, GRASP_ABOVE_CENTRE_M])
        above = np.array([far[0], far[1], 0.445])
        quat = top_down(math.atan2(far[1], far[0]))
        assert pick(sim, grasp, quat, above).held == ["blue-2"]
        moved_mm = {n: float(np.linalg.norm(sim.position(n) - before[n])) * 1000 for n in names}
        assert max(moved_mm.values()) < 5.0, moved_mm  # it drifts ~1 mm untouched
    finally:
        sim.close()
