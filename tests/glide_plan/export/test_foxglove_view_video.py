"""``glide view`` of a rendered Neon recording: its scene video's frames, the gaze on them.

A short Neon Cloud export is rendered (``tests/perception/gaze3d/render_neon.py``: the
table seen through Neon's lens, the true gaze in scene pixels), imported with ``glide
import neon`` (its ``recording.json`` names the export), and viewed with tower-5's
grounded plan; the frames are read back with the ``mcap`` reader and decoded with
OpenCV.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.cli import run_glide
from support.paths import ROOT

sys.path.insert(0, str(ROOT / "tests" / "perception" / "gaze3d"))
import render_neon

cv2 = pytest.importorskip("cv2")


@pytest.fixture(scope="module")
def demo(
    grounded_tower5: Path, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, render_neon.RenderedExport]:
    """A demo folder imported from a rendered export, with tower-5's plan; the export."""
    pytest.importorskip("foxglove", reason="glide view needs foxglove-sdk (the view extra)")
    tmp = tmp_path_factory.mktemp("video")
    export = render_neon.render_export(
        tmp / "export", duration_s=0.5, size_px=(320, 240), seed=2, away_at_s=(), supersample=1
    )
    folder = tmp / "demo"
    done = run_glide("import", "neon", export.folder, "--out", folder)
    assert done.returncode == 0, done.stderr
    shutil.copy(grounded_tower5, folder / "grounded.json")
    shutil.copy(ROOT / "examples" / "tower-5" / "fixations.csv", folder / "fixations.csv")
    return folder, export


def _frames(path: Path) -> list[tuple[int, Any]]:
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [
            (message.log_time, decoded)
            for _, _, message, decoded in reader.iter_decoded_messages(topics=["/glide/video"])
        ]


def test_the_scene_video_is_in_the_view_with_the_gaze_drawn(
    demo: tuple[Path, render_neon.RenderedExport], tmp_path: Path
) -> None:
    folder, export = demo
    out = tmp_path / "view.mcap"
    done = run_glide("view", folder, "--out", out, "--video-fps", "10", "--video-width", "160")
    assert done.returncode == 0, done.stderr
    frames = _frames(out)
    # 0.5 s of 30 Hz video kept at 10 frames per second: the first frame of each 0.1 s,
    # at its time on the recording's clock
    frame_t_s = export.frame_t_s
    bins = np.floor((frame_t_s - frame_t_s[0]) * 10)
    expected_s = [t for i, t in enumerate(frame_t_s) if i == 0 or bins[i] != bins[i - 1]]
    times_s = np.array([t for t, _ in frames]) / 1e9
    assert len(frames) == 5 and np.allclose(times_s, expected_s, atol=1e-6)
    ok = np.isfinite(export.gaze_px).all(axis=1)
    gaze_t_s, gaze_px = export.gaze_t_s[ok], export.gaze_px[ok]
    radius_px = max(4, round(0.03 * 320)) / 2  # the ring, in the half-size frame
    angles = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    for log_ns, image in frames:
        assert image.timestamp.seconds * 10**9 + image.timestamp.nanos == log_ns
        assert image.format == "jpeg" and image.frame_id == "scene_camera"
        bgr = cv2.imdecode(np.frombuffer(image.data, np.uint8), cv2.IMREAD_COLOR)
        assert bgr.shape == (120, 160, 3)  # scaled to --video-width, aspect kept
        u, v = gaze_px[np.argmin(np.abs(gaze_t_s - log_ns / 1e9))] / 2
        ring = [
            bgr[round(v + radius_px * np.sin(a)), round(u + radius_px * np.cos(a))]
            for a in angles
            if 0 <= u + radius_px * np.cos(a) < 159 and 0 <= v + radius_px * np.sin(a) < 119
        ]
        b, g, r = np.median(np.array(ring, float), axis=0)
        assert b > 150 and r > 150 and g < 150, (b, g, r)  # the gaze's magenta ring


def test_no_video_and_a_moved_recording(
    demo: tuple[Path, render_neon.RenderedExport], tmp_path: Path
) -> None:
    folder, _ = demo
    out = tmp_path / "view.mcap"
    done = run_glide("view", folder, "--out", out, "--no-video")
    assert done.returncode == 0 and "/glide/video" not in done.stderr
    moved = tmp_path / "moved"
    done = run_glide("view", folder, "--out", tmp_path / "v2.mcap", "--recording", moved)
    assert done.returncode == 1 and done.stderr.count("\n") == 1, done.stderr
    assert done.stderr.startswith(f"glide: {moved}"), done.stderr
    assert not (tmp_path / "v2.mcap").exists()
