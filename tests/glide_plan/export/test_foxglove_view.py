"""``glide view``: tower-5 on its own clock, decoded with the ``mcap`` reader (protobuf schemas
embedded in the file): scene updates spanning the whole demonstration; the same served
live and read with a websocket client; the gaze's drawing rate; failed writes.
"""

from __future__ import annotations

import base64
import json
import queue
import shutil
import socket
import struct
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.cli import run_glide
from support.paths import ROOT

from grounding.report.grounded_plan import read_grounded


def _decode(path: Path) -> dict[str, list[tuple[int, object]]]:
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    out: dict[str, list[tuple[int, object]]] = {}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out


@pytest.fixture(scope="module")
def view(grounded_tower5: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    pytest.importorskip("foxglove", reason="glide view needs foxglove-sdk (the view extra)")
    demo = tmp_path_factory.mktemp("demo")
    shutil.copy(grounded_tower5, demo / "grounded.json")
    shutil.copy(ROOT / "examples" / "tower-5" / "fixations.csv", demo / "fixations.csv")
    out = demo / "view.mcap"
    done = run_glide("view", demo, "--out", out)
    assert done.returncode == 0, done.stderr
    return out


def test_scene_updates_span_the_demonstration(view: Path, grounded_tower5: Path) -> None:
    grounded = read_grounded(grounded_tower5)
    topics = _decode(view)
    assert set(topics) == {
        "/tf",
        "/glide/table",
        "/glide/gaze",
        "/glide/step",
        "/glide/instances",
        "/glide/targets",
    }  # fmt: skip  (no known places in tower-5, no video: those topics are left out)
    gaze = topics["/glide/gaze"]
    t0, t1 = grounded.fixations.t_start_s, grounded.fixations.t_end_s
    assert gaze[0][0] == pytest.approx(t0 * 1e9, abs=1e6)
    assert gaze[-1][0] == pytest.approx(t1 * 1e9, abs=0.1e9)
    for topic, records in topics.items():
        for log_ns, update in records:
            if topic == "/tf":
                continue
            for entity in update.entities:  # type: ignore[attr-defined]
                stamp_ns = entity.timestamp.seconds * 10**9 + entity.timestamp.nanos
                assert stamp_ns == log_ns  # stamps on the demo clock, logged then
    steps = [u.entities[0].texts[0].text for _, u in topics["/glide/step"]]  # type: ignore[attr-defined]
    assert steps[0] == "step 0: (pick blue-1 table)" and len(steps) == len(grounded.plan.steps)
    shown = {u.entities[0].id: t for t, u in topics["/glide/instances"]}  # type: ignore[attr-defined]
    assert set(shown) == {f"instance/{k}" for k in grounded.instances}
    for key, inst in grounded.instances.items():  # each appears once gaze has grounded it
        assert shown[f"instance/{key}"] == pytest.approx(inst.segments_s[0][1] * 1e9, abs=1)
    [(_, first)] = topics["/glide/instances"][:1]
    assert first.entities[0].cubes and first.entities[0].cylinders and first.entities[0].texts  # type: ignore[attr-defined]
    assert len(topics["/glide/targets"]) == len(grounded.plan.steps)


def test_without_foxglove_it_says_to_install_the_extra(
    grounded_tower5: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "foxglove", None)
    out = tmp_path / "view.mcap"
    done = run_glide("view", grounded_tower5, "--out", out)
    assert (done.returncode, done.stderr.strip().splitlines()[-1]) == (
        1,
        f"glide: {out}: glide view needs foxglove-sdk: pip install 'glide[view]'",
    )
    assert not out.exists()


def test_gaze_is_drawn_at_gaze_hz_and_every_sample_at_the_recording_rate() -> None:
    from glide_plan.export.foxglove_view import first_per_bin

    t_s = np.arange(1200) / 200.0  # 6 s at 200 Hz, exactly spaced
    assert first_per_bin(t_s, 200.0).tolist() == list(range(1200))
    kept = first_per_bin(t_s, 30.0)
    assert len(kept) == 181 and kept[-1] == 1199  # 30 per second and the last sample
    assert np.diff(t_s[kept])[:-1].min() >= 1 / 30 - 1 / 200


def test_a_failed_write_leaves_nothing(grounded_tower5: Path, tmp_path: Path) -> None:
    pytest.importorskip("foxglove", reason="glide view needs foxglove-sdk (the view extra)")
    from glide_plan.export.foxglove_view import VideoFrame, write_view
    from perception.errors import InputFileError

    def frames() -> Iterator[VideoFrame]:
        yield VideoFrame(0.5, b"\xff\xd8 not decoded here")
        raise InputFileError("the video decodes to 1 frames but states 2", "scene.mp4")

    out = tmp_path / "view.mcap"
    with pytest.raises(InputFileError, match="decodes to 1 frames"):
        write_view(read_grounded(grounded_tower5), out, frames=frames())
    assert list(tmp_path.iterdir()) == []  # neither the file nor its temporary


def test_out_or_serve_is_required_one_at_a_time(grounded_tower5: Path, tmp_path: Path) -> None:
    both: list[str | Path] = ["--out", tmp_path / "v.mcap", "--serve"]
    for args in ([], both):
        done = run_glide("view", grounded_tower5, *args)
        assert (done.returncode, done.stderr.strip()) == (
            1,
            "glide: give --out FILE.mcap or --serve (one of them)",
        )
    done = run_glide("view", grounded_tower5, "--serve", "--layout", tmp_path / "l.json")
    assert (done.returncode, done.stderr.strip()) == (
        1,
        "glide: --layout with --serve would appear only when the serving ends: write it first "
        "(glide view SOURCE --layout FILE)",
    )
    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen()
    port = busy.getsockname()[1]
    with busy:
        done = run_glide("view", grounded_tower5, "--serve", "--port", port)
    assert done.returncode == 1
    assert (
        done.stderr.strip()
        .splitlines()[-1]
        .startswith(f"glide: ws://127.0.0.1:{port}: cannot listen there: ")
    )
    assert "Address already in use" in done.stderr
    done = run_glide("view", grounded_tower5, "--out", tmp_path / "v.mcap", "--gaze-hz", "0")
    assert (done.returncode, done.stderr.strip().splitlines()[-1]) == (
        1,
        "glide: --gaze-hz must be positive, got 0",
    )
    assert list(tmp_path.iterdir()) == []


def test_serve_streams_the_view_to_a_websocket_client(grounded_tower5: Path) -> None:
    """foxglove-sdk's server read by a plain websocket client on 127.0.0.1."""
    pytest.importorskip("foxglove", reason="glide view needs foxglove-sdk (the view extra)")
    pytest.importorskip("websockets", reason="the test reads the server with websockets")
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    from websockets.sync.client import connect
    from websockets.typing import Subprotocol

    from glide_plan.export.foxglove_view import serve_view

    grounded = read_grounded(grounded_tower5)
    program = np.genfromtxt(ROOT / "examples" / "tower-5" / "fixations.csv", delimiter=",",
                            names=True)  # fmt: skip
    urls: queue.Queue[str] = queue.Queue()
    served: list[object] = []

    def serve() -> None:
        served.append(
            serve_view(
                grounded,
                port=0,
                speed=50.0,
                on_listening=urls.put,
                wait_s=20,
                gaze_t_s=program["t"],
                gaze_xy_m=np.column_stack([program["x"], program["y"]]),
            )
        )

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    url = urls.get(timeout=20)
    assert url.startswith("ws://127.0.0.1:")
    with connect(url, subprotocols=[Subprotocol("foxglove.sdk.v1")], open_timeout=10) as ws:
        assert ws.subprotocol == "foxglove.sdk.v1"
        channels: dict[str, dict[str, object]] = {}
        while "/glide/gaze" not in channels:
            op = json.loads(ws.recv(timeout=10))
            if op["op"] == "advertise":
                channels.update({c["topic"]: c for c in op["channels"]})
        gaze = channels["/glide/gaze"]
        assert (gaze["encoding"], gaze["schemaName"]) == ("protobuf", "foxglove.SceneUpdate")
        subscribe = {"id": 7, "channelId": gaze["id"]}
        ws.send(json.dumps({"op": "subscribe", "subscriptions": [subscribe]}))
        frame = ws.recv(timeout=10)
        while not isinstance(frame, bytes):
            frame = ws.recv(timeout=10)
    thread.join(timeout=20)
    opcode, subscription, log_ns = struct.unpack_from("<BIQ", frame)
    assert (opcode, subscription) == (1, 7)  # message data, our subscription
    files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(str(gaze["schema"])))
    pool = descriptor_pool.DescriptorPool()
    for file in files.file:
        pool.Add(file)
    scene_update = message_factory.GetMessageClass(
        pool.FindMessageTypeByName("foxglove.SceneUpdate")
    )
    update = scene_update.FromString(frame[13:])
    (entity,) = update.entities
    assert entity.id == "gaze" and entity.frame_id == "table"
    assert entity.timestamp.seconds * 10**9 + entity.timestamp.nanos == log_ns
    assert entity.spheres and entity.lines
    assert served and not thread.is_alive()  # it played the demonstration to its end


def test_the_shipped_layout_opens_the_views_topics(view: Path, tmp_path: Path) -> None:
    from glide_plan.export.foxglove_view import LAYOUT_FILE, TOPICS

    out = tmp_path / "layout.json"
    done = run_glide("view", ROOT / "examples" / "tower-5" / "missing.json", "--layout", out)
    assert done.returncode == 1 and not out.exists()  # nothing written when the view fails
    grounded = view.parent / "grounded.json"
    done = run_glide("view", grounded, "--out", tmp_path / "v.mcap", "--layout", out)
    assert done.returncode == 0, done.stderr
    assert out.read_bytes() == LAYOUT_FILE.read_bytes()
    alone = tmp_path / "alone.json"
    done = run_glide("view", grounded, "--layout", alone)  # the layout only
    assert done.returncode == 0 and alone.read_bytes() == LAYOUT_FILE.read_bytes()
    layout = json.loads(out.read_text())
    panels = layout["configById"]
    scene = panels["3D!glide-view"]
    assert scene["followTf"] == "table" and scene["layers"]["grid"]["frameId"] == "table"
    shown = set(scene["topics"]) | {panels["Image!glide-view"]["imageMode"]["imageTopic"]}
    assert shown == set(TOPICS) - {"/tf"}  # every topic the view writes; /tf is read always
    assert panels["RawMessages!glide-view"]["topicPath"].startswith("/glide/step.")

    def leaves(node: object) -> set[str]:
        if isinstance(node, str):
            return {node}
        assert isinstance(node, dict)
        return leaves(node["first"]) | leaves(node["second"])

    assert leaves(layout["layout"]) == set(panels)


def test_known_places_are_drawn_where_the_grounding_had_them(
    grounded_tower5: Path, tmp_path: Path
) -> None:
    pytest.importorskip("foxglove", reason="glide view needs foxglove-sdk (the view extra)")
    data = json.loads(grounded_tower5.read_text())
    assert data["parameters"]["known_places"] is None  # tower-5 has none: add two
    data["parameters"]["known_places"] = {
        "table": {"xy_m": [0.1, -0.2], "sigma_m": 0.01},
        "slot": {"xy_m": [-0.3, 0.05], "cov_m2": [[0.0004, 0.0], [0.0, 0.0001]]},
    }
    grounded = tmp_path / "grounded.json"
    grounded.write_text(json.dumps(data))
    out = tmp_path / "view.mcap"
    done = run_glide("view", grounded, "--out", out)
    assert done.returncode == 0, done.stderr
    updates: list[tuple[int, Any]] = _decode(out)["/glide/places"]
    places = {u.entities[0].id: u.entities[0] for _, u in updates}
    assert set(places) == {"place/table", "place/slot"}
    ring = places["place/table"].cylinders[0]
    assert (ring.pose.position.x, ring.pose.position.y) == pytest.approx((0.1, -0.2))
    assert (ring.size.x, ring.size.y) == pytest.approx((0.02, 0.02))  # 1-sigma diameters
    ring = places["place/slot"].cylinders[0]
    assert (ring.size.x, ring.size.y) == pytest.approx((0.04, 0.02))
    assert places["place/slot"].texts[0].text == "known: slot"
