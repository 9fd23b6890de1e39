"""``glide view``: tower-5 on its own clock, decoded with the ``mcap`` reader (protobuf schemas
embedded in the file): scene updates spanning the whole demonstration.
"""

from __future__ import annotations

import shutil
from pathlib import Path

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
        "/tf", "/glide/table", "/glide/gaze", "/glide/step", "/glide/instances", "/glide/targets",
    }  # fmt: skip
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
