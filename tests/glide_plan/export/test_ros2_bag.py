"""``glide export ros2``: the bag of tower-5, every message decoded by an independent reader.

The targets must be what ``glide execute --backend dry-run`` writes with the same
options; one grasp per pick, one place location per place; a box per instance; the
table frame in ``/tf_static``; the grounded plan in ``/glide/plan``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.cli import run_glide
from support.ros2_bags import decode_mcap, decode_sqlite3, dry_run_targets

from grounding.report.grounded_plan import GroundedPlan, read_grounded

TOL = 1e-6
#: (storage, distro, the targets' options): each exported once, decoded by its reader
CASES = {
    "mcap-jazzy": ("mcap", "jazzy", ()),
    "sqlite3-humble": ("sqlite3", "humble", ()),
    "mcap-humble-moved-table": (
        "mcap",
        "humble",
        ("--table-pose", "0.02,-0.01,0.75,30", "--frame-id", "base_link"),
    ),
}
Decoded = dict[str, list[tuple[int, str, dict[str, Any]]]]


@pytest.fixture(scope="module", params=list(CASES))
def exported(
    request: pytest.FixtureRequest, grounded_tower5: Path, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Decoded, dict[str, Any], Path, tuple[str, ...]]:
    storage, distro, options = CASES[request.param]
    bag = tmp_path_factory.mktemp("bags") / f"tower5-{request.param}"
    done = run_glide(
        "export", "ros2", grounded_tower5, "--out", bag, "--distro", distro,
        "--storage", storage, *options,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in bag.iterdir()) == sorted(
        ["metadata.yaml", f"{bag.name}.{'mcap' if storage == 'mcap' else 'db3'}"]
    )
    decoded = decode_mcap(bag / f"{bag.name}.mcap") if storage == "mcap" else decode_sqlite3(bag)
    return decoded, dry_run_targets(grounded_tower5, *options), bag, options


def _close(a: Any, b: Any, path: str = "") -> None:
    """``a`` equals ``b``: numbers within TOL, everything else exactly."""
    if isinstance(b, dict):
        assert isinstance(a, dict) and set(a) >= set(b), f"{path}: {a} lacks {b}"
        for k in b:
            _close(a[k], b[k], f"{path}.{k}")
    elif isinstance(b, list):
        assert isinstance(a, list) and len(a) == len(b), f"{path}: {a} != {b}"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _close(x, y, f"{path}[{i}]")
    elif isinstance(b, float) and not isinstance(a, bool):
        assert abs(a - b) <= TOL, f"{path}: {a} != {b}"
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"


def test_every_topic_holds_its_type_and_count(exported: Any) -> None:
    decoded, targets, _, _ = exported
    n_pick = sum(t["kind"] == "pick" for t in targets["targets"])
    n_place = sum(t["kind"] == "place" for t in targets["targets"])
    expect = {
        "/tf_static": ("tf2_msgs/msg/TFMessage", 1),
        "/glide/plan": ("std_msgs/msg/String", 1),
        "/glide/markers": ("visualization_msgs/msg/MarkerArray", 1),
        "/glide/targets": ("geometry_msgs/msg/PoseStamped", len(targets["targets"])),
        "/glide/grasps": ("moveit_msgs/msg/Grasp", n_pick),
        "/glide/place_locations": ("moveit_msgs/msg/PlaceLocation", n_place),
    }
    got = {topic: ({name for _, name, _ in msgs}, len(msgs)) for topic, msgs in decoded.items()}
    assert got == {topic: ({name}, n) for topic, (name, n) in expect.items()}
    assert (n_pick, n_place) == (5, 5)


def test_one_pose_per_target_equal_to_the_dry_run(exported: Any) -> None:
    decoded, targets, _, _ = exported
    poses = decoded["/glide/targets"]
    assert len(poses) == len(targets["targets"]) == 10
    for (t_ns, _, pose), target in zip(poses, targets["targets"], strict=True):
        _close(pose, target["pose"])  # header (frame, stamp) and pose, to 1e-6
        stamp = target["pose"]["header"]["stamp"]
        assert t_ns == stamp["sec"] * 10**9 + stamp["nanosec"]  # record time = the stamp
        assert stamp["sec"] + stamp["nanosec"] * 1e-9 == pytest.approx(target["t_s"], abs=1e-9)
    assert [t for t, _, _ in poses] == sorted(t for t, _, _ in poses)


def test_grasps_and_places_carry_the_targets(exported: Any) -> None:
    decoded, targets, _, _ = exported
    picks = [t for t in targets["targets"] if t["kind"] == "pick"]
    places = [t for t in targets["targets"] if t["kind"] == "place"]
    size = targets["object_size_m"]["*"]
    for (_, _, grasp), target in zip(decoded["/glide/grasps"], picks, strict=True):
        assert grasp["id"] == f"step-{target['step']}-{target['object']}"
        _close(grasp["grasp_pose"], target["pose"])
        _close(grasp["pre_grasp_approach"], target["approach"])
        _close(grasp["post_grasp_retreat"], target["retreat"])
        fingers = ["panda_finger_joint1", "panda_finger_joint2"]
        for posture, finger_m in (("pre_grasp_posture", 0.04), ("grasp_posture", size / 2 - 0.002)):
            trajectory = grasp[posture]
            assert trajectory["joint_names"] == fingers
            assert trajectory["points"][0]["positions"] == pytest.approx([finger_m] * 2)
        assert grasp["grasp_quality"] == (0.0 if target["uncertain"] else 1.0)
    for (_, _, place), target in zip(decoded["/glide/place_locations"], places, strict=True):
        assert place["id"] == f"step-{target['step']}-{target['object']}"
        _close(place["place_pose"], target["pose"])
        _close(place["pre_place_approach"], target["approach"])
        _close(place["post_place_retreat"], target["retreat"])
        assert place["post_place_posture"]["points"][0]["positions"] == pytest.approx([0.04] * 2)


def test_tf_static_places_the_table_in_the_world(exported: Any) -> None:
    decoded, targets, _, _ = exported
    [(t_ns, _, message)] = decoded["/tf_static"]
    [tf] = message["transforms"]
    assert t_ns == 0
    assert tf["header"]["frame_id"] == targets["frame_id"]
    assert tf["child_frame_id"] == targets["table_frame_id"] == "table"
    world_from_table = np.asarray(targets["world_from_table"])
    tr, q = tf["transform"]["translation"], tf["transform"]["rotation"]
    assert [tr["x"], tr["y"], tr["z"]] == pytest.approx(world_from_table[:3, 3].tolist(), abs=TOL)
    x, y, z, w = q["x"], q["y"], q["z"], q["w"]
    rotation = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    assert rotation == pytest.approx(world_from_table[:3, :3], abs=TOL)


def test_markers_show_each_instance_its_sigma_and_the_steps(
    exported: Any, grounded_tower5: Path
) -> None:
    decoded, targets, _, _ = exported
    grounded = read_grounded(grounded_tower5)
    [(_, _, array)] = decoded["/glide/markers"]
    by_ns: dict[str, list[dict[str, Any]]] = {}
    for m in array["markers"]:
        by_ns.setdefault(m["ns"], []).append(m)
    boxes, ellipses = by_ns["instances"], by_ns["sigma"]
    assert len(boxes) == len(ellipses) == len(grounded.instances) == 6
    assert {m["type"] for m in boxes} == {1}  # CUBE
    assert {m["type"] for m in ellipses} == {3}  # CYLINDER
    assert {m["header"]["frame_id"] for m in boxes + ellipses} == {"table"}
    blue = grounded.instances["blue-1"]
    [box] = [m for m in boxes if m["pose"]["position"]["x"] == pytest.approx(blue.mean[0])]
    assert (box["scale"]["x"], box["scale"]["z"]) == pytest.approx((0.065, 0.065))
    assert box["pose"]["position"]["z"] == pytest.approx(0.0325)
    assert (box["color"]["r"], box["color"]["g"], box["color"]["b"]) == pytest.approx(
        (0.1, 0.2, 0.9), abs=1e-6
    )  # the palette's blue
    for m, inst in zip(ellipses, grounded.instances.values(), strict=True):
        sigmas = sorted(2 * math.sqrt(inst.cov[i][i]) for i in range(2))
        assert sorted([m["scale"]["x"], m["scale"]["y"]]) == pytest.approx(sigmas, rel=1e-9)
    labels = by_ns["steps"]
    assert [m["type"] for m in labels] == [9] * len(targets["targets"])  # TEXT_VIEW_FACING
    assert [m["text"] for m in labels] == [
        f"{t['step']}: {t['step_text']}" for t in targets["targets"]
    ]
    assert {m["header"]["frame_id"] for m in labels} == {targets["frame_id"]}
    assert sorted(m["text"] for m in by_ns["names"]) == sorted(grounded.instances)


def test_the_plan_string_is_the_grounded_plan(exported: Any, grounded_tower5: Path) -> None:
    decoded, _, _, _ = exported
    [(_, _, message)] = decoded["/glide/plan"]
    as_read = read_grounded(grounded_tower5)
    assert GroundedPlan.model_validate_json(message["data"]) == as_read
    written = json.loads(grounded_tower5.read_text())
    bagged = json.loads(message["data"])
    assert {k: v for k, v in bagged.items() if k != "task"} == {
        k: v for k, v in written.items() if k != "task"
    }
    assert Path(bagged["task"]["domain"]).is_absolute()  # the bag stands alone


def test_metadata_names_the_clock_and_frames(exported: Any) -> None:
    from ruamel.yaml import YAML

    yaml = YAML(typ="safe")
    _, targets, bag, _ = exported
    info = yaml.load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 8
    assert info["starting_time"]["nanoseconds_since_epoch"] == 0
    assert info["custom_data"]["glide.world_frame"] == targets["frame_id"]
    assert info["custom_data"]["glide.table_frame"] == "table"
    assert info["custom_data"]["glide.clock"].startswith("demo:")
    for topic in info["topics_with_message_count"]:
        qos = yaml.load(topic["topic_metadata"]["offered_qos_profiles"])
        assert qos[0]["durability"] == 1 and qos[0]["reliability"] == 1  # transient local
        assert qos[0]["depth"] == topic["message_count"]
