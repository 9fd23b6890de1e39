"""The MCAP bag decoded by Foxglove's JavaScript libraries, as Foxglove itself reads it.

``@mcap/core`` reads the records, ``@foxglove/rosmsg`` parses the embedded ``ros2msg``
schemas and ``@foxglove/rosmsg2-serialization`` decodes the CDR bytes
(``js/decode_bag.mjs``). The packages are installed with npm into a temporary folder
(the versions pinned in ``js/package.json``); without node or npm, or without the npm
registry, the test is skipped and says why.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest
from support.cli import run_glide
from support.ros2_bags import dry_run_targets

JS = Path(__file__).resolve().parent / "js"


@pytest.fixture(scope="module")
def foxglove_decoder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with ``decode_bag.mjs`` and its npm packages installed."""
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        pytest.skip("node and npm are needed to decode with Foxglove's libraries")
    folder = tmp_path_factory.mktemp("foxglove")
    for name in ("package.json", "decode_bag.mjs"):
        shutil.copy(JS / name, folder / name)
    try:
        subprocess.run(
            [npm, "install", "--no-audit", "--no-fund", "--loglevel=error"],
            cwd=folder,
            capture_output=True,
            text=True,
            timeout=180,
            check=True,
        )
    except subprocess.CalledProcessError as err:
        pytest.skip(f"npm could not install Foxglove's packages (offline?): {err.stderr[-300:]}")
    except subprocess.TimeoutExpired:
        pytest.skip("npm took over 180 s to install Foxglove's packages")
    return folder


def test_foxglove_decodes_every_message(
    foxglove_decoder: Path, grounded_tower5: Path, tmp_path: Path
) -> None:
    bag = tmp_path / "tower5"
    done = run_glide("export", "ros2", grounded_tower5, "--out", bag)
    assert done.returncode == 0, done.stderr
    decoded = subprocess.run(
        ["node", str(foxglove_decoder / "decode_bag.mjs"), str(bag / "tower5.mcap")],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    topics = json.loads(decoded.stdout)
    assert {k: len(v) for k, v in topics.items()} == {
        "/tf_static": 1,
        "/glide/plan": 1,
        "/glide/markers": 1,
        "/glide/targets": 10,
        "/glide/grasps": 5,
        "/glide/place_locations": 5,
    }
    targets = dry_run_targets(grounded_tower5)["targets"]
    for record, target in zip(topics["/glide/targets"], targets, strict=True):
        pose, want = record["message"]["pose"], target["pose"]["pose"]
        for part in ("position", "orientation"):
            for axis, value in want[part].items():
                assert pose[part][axis] == pytest.approx(value, abs=1e-6)
        assert record["message"]["header"] == target["pose"]["header"]
    picks = [t for t in targets if t["kind"] == "pick"]
    for record, target in zip(topics["/glide/grasps"], picks, strict=True):
        grasp = record["message"]
        assert record["schema"] == "moveit_msgs/msg/Grasp"
        assert grasp["grasp_pose"]["pose"]["position"]["z"] == pytest.approx(
            target["pose"]["pose"]["position"]["z"], abs=1e-6
        )
        assert grasp["pre_grasp_approach"]["desired_distance"] == pytest.approx(0.12, abs=1e-6)
    [markers] = topics["/glide/markers"]
    boxes = [m for m in markers["message"]["markers"] if m["ns"] == "instances"]
    assert len(boxes) == 6 and {m["type"] for m in boxes} == {1}
    [plan] = topics["/glide/plan"]
    assert (
        json.loads(plan["message"]["data"])["plan"]
        == json.loads(grounded_tower5.read_text())["plan"]
    )
