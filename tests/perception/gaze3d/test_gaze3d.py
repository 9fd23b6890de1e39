"""A small rendered Neon export through ``glide import neon --markers``, and its bad inputs."""

from __future__ import annotations

import csv
import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from glide_plan.cli.app import app

sys.path.insert(0, str(Path(__file__).resolve().parent))
import render_neon


@pytest.fixture(scope="module")
def export(tmp_path_factory: pytest.TempPathFactory) -> render_neon.RenderedExport:
    return render_neon.render_export(
        tmp_path_factory.mktemp("render") / "export",
        duration_s=2.0,
        size_px=(480, 360),
        seed=2,
        away_at_s=(0.9,),
        supersample=1,
    )


@pytest.fixture()
def markers(tmp_path: Path) -> Path:
    path = tmp_path / "markers.toml"
    path.write_text(render_neon.markers_toml())
    return path


def _import(src: Path, out: Path, markers: Path, *extra: str) -> tuple[int, str]:
    args = ["import", "neon", str(src), "--markers", str(markers), "--out", str(out), *extra]
    result = CliRunner().invoke(app, args)
    return result.exit_code, result.output


def test_rendered_export_lands_on_the_table(
    export: render_neon.RenderedExport, markers: Path, tmp_path: Path
) -> None:
    out = tmp_path / "demo"
    code, output = _import(export.folder, out, markers, "--no-figure")  # every sample
    assert code == 0, output
    assert sorted(p.name for p in out.iterdir()) == [
        "fixations.csv",
        "gaze_camera.csv",
        "gaze_table_diagnostics.csv",
        "recording.json",
    ]
    with (out / "gaze_table_diagnostics.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    written = np.all(np.isfinite(export.gaze_px), axis=1)
    assert len(rows) == int(written.sum())
    placed = np.array([r["status"] == "placed" for r in rows])
    xy = np.array([[float(r["x"] or "nan"), float(r["y"] or "nan")] for r in rows])
    truth = export.true_xy_m[written]
    counted = export.on_table[written] & export.in_view[written]
    assert placed[counted].mean() >= 0.95
    err = np.linalg.norm(xy[placed & counted] - truth[placed & counted], axis=1)
    assert np.median(err) < 0.004
    # looking away: no sample placed, and the frames without a tag are counted
    assert not np.any(placed & ~export.on_table[written])
    statuses = {r["status"] for r in rows}
    assert "no head pose" in statuses or "ray misses the table" in statuses
    info = json.loads((out / "recording.json").read_text())
    assert info["gaze_frame"] == "table" and "gaze_table_diagnostics.csv" in info["files"]
    assert info["n_samples_kept"] == int(placed.sum())
    fix = np.loadtxt(out / "fixations.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(fix[:, 1:3], xy[placed], atol=1e-5)
    assert "placed" in output and "head pose in" in output


@pytest.mark.slow  # matplotlib's import alone takes seconds
def test_figure_of_the_gaze_on_the_table(
    export: render_neon.RenderedExport, markers: Path, tmp_path: Path
) -> None:
    out = tmp_path / "demo"
    code, output = _import(export.folder, out, markers, "--fixations", "none")
    assert code == 0, output
    png = (out / "gaze_table.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 10_000
    assert "gaze_table.png" in json.loads((out / "recording.json").read_text())["files"]


def test_fixations_are_detected_on_the_table(
    export: render_neon.RenderedExport, markers: Path, tmp_path: Path
) -> None:
    out = tmp_path / "demo"
    code, output = _import(export.folder, out, markers, "--no-figure", "--fixations", "idt")
    assert code == 0, output
    fix = np.loadtxt(out / "fixations.csv", delimiter=",", skiprows=1, ndmin=2)
    assert fix.shape[0] >= 2 and np.all(fix[:, 3] > 0.05)
    assert np.all((fix[:, 1] > 0) & (fix[:, 1] < 1.2) & (fix[:, 2] > 0) & (fix[:, 2] < 0.8))
    assert not (out / "gaze_table.png").exists()


def _copy(export: render_neon.RenderedExport, tmp_path: Path) -> Path:
    dest = tmp_path / "broken"
    shutil.copytree(export.folder, dest)
    return dest


def _video(folder: Path) -> Path:
    return next(folder.glob("*.mp4"))


def _bad_video(folder: Path) -> str:
    _video(folder).write_bytes(b"\x00" * 2000)
    return "cannot open the scene video"


def _short_timestamps(folder: Path) -> str:
    path = folder / "world_timestamps.csv"
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:-1]) + "\n")
    return r"the video has 60 frames but .*world_timestamps\.csv lists 59 timestamps"


def _bad_camera(folder: Path) -> str:
    path = folder / "scene_camera.json"
    data = json.loads(path.read_text())
    data["camera_matrix"] = [[1.0, 0.0], [0.0, 1.0]]
    path.write_text(json.dumps(data))
    return r"scene_camera\.json: camera matrix must be 3x3"


BROKEN = {"video": _bad_video, "frame count": _short_timestamps, "camera": _bad_camera}


@pytest.mark.parametrize("what", list(BROKEN))
def test_broken_exports_fail_with_one_line(
    export: render_neon.RenderedExport, markers: Path, tmp_path: Path, what: str
) -> None:
    src = _copy(export, tmp_path)
    message = BROKEN[what](src)
    out = tmp_path / "demo"
    code, output = _import(src, out, markers)
    assert code == 1
    assert output.startswith("glide: ") and output.count("\n") == 1, output
    assert pytest.importorskip("re").search(message, output), output
    assert not out.exists()


MARKERS = {
    "duplicate": (render_neon.markers_toml() + "3 = [0.1, 0.1, 0.0]\n", "duplicate tag id 3"),
    "size": (
        render_neon.markers_toml().replace("size_m = 0.06", "size_m = -1"),
        "size_m must be a positive",
    ),
    "family": (
        render_neon.markers_toml().replace("tag36h11", "aruco4x4"),
        "unknown tag family 'aruco4x4'",
    ),
    "no tag seen": (
        'family = "tag36h11"\nsize_m = 0.06\n[tags]\n20 = [0.5, 0.5, 0.0]\n21 = [0.7, 0.5, 0.0]\n',
        r"\.mp4: no tag of the markers file \(tag36h11 ids 20, 21\) is seen in any of the 60 frames",
    ),
}


@pytest.mark.parametrize("what", list(MARKERS))
def test_bad_markers_fail_with_one_line(
    export: render_neon.RenderedExport, tmp_path: Path, what: str
) -> None:
    text, message = MARKERS[what]
    path = tmp_path / "markers.toml"
    path.write_text(text)
    out = tmp_path / "demo"
    code, output = _import(export.folder, out, path)
    assert code == 1 and output.startswith("glide: ") and output.count("\n") == 1, output
    assert pytest.importorskip("re").search(message, output), output
    assert not out.exists()


def test_pose_file_in_neither_format(
    export: render_neon.RenderedExport, markers: Path, tmp_path: Path
) -> None:
    poses = tmp_path / "trajectory.txt"
    poses.write_text("frame,x,y\n1,2,3\n")
    out = tmp_path / "demo"
    code, output = _import(export.folder, out, markers, "--poses", str(poses))
    assert code == 1 and output.count("\n") == 1, output
    assert "trajectory.txt: neither a TUM trajectory" in output
    assert not out.exists()


def test_negative_gap_is_refused(
    export: render_neon.RenderedExport, markers: Path, tmp_path: Path
) -> None:
    code, output = _import(export.folder, tmp_path / "demo", markers, "--max-gap-frames", "-1")
    assert code == 1 and "--max-gap-frames must be 0 or more" in output


def test_api_errors_name_the_parameter_not_the_option(markers: Path, tmp_path: Path) -> None:
    from perception.errors import OptionError
    from perception.gaze3d.gaze_on_table import GazeOnTableOptions
    from perception.gaze3d.import_on_table import import_on_table
    from perception.recordings.tobii import read_tobii

    src = REC / "tobii-glasses3"
    recording = read_tobii(src)
    bad_gap = GazeOnTableOptions(max_gap_frames=-1)
    with pytest.raises(OptionError) as caught:
        import_on_table(recording, src, tmp_path / "demo", markers, options=bad_gap)
    assert caught.value.parameter == "max_gap_frames"
    assert str(caught.value) == "max_gap_frames= must be 0 or more, got -1"
    with pytest.raises(OptionError) as caught:
        import_on_table(recording, src, tmp_path / "demo", markers)
    assert caught.value.parameter == "markers"
    assert str(caught.value).startswith("markers= needs gaze in scene-camera pixels")
    assert not (tmp_path / "demo").exists()


REC = Path(__file__).resolve().parents[2] / "data" / "recordings"


def _blank_video(path: Path, n_frames: int, size: tuple[int, int] = (320, 240)) -> None:
    import cv2

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), 30.0, size)
    for _ in range(n_frames):
        writer.write(np.full((size[1], size[0], 3), 128, np.uint8))
    writer.release()


def test_pupil_player_export_finds_its_world_video(markers: Path, tmp_path: Path) -> None:
    src = tmp_path / "export"
    shutil.copytree(REC / "pupil-player", src)
    n = len((src / "world_timestamps.csv").read_text().splitlines()) - 1
    _blank_video(src / "world.mp4", n, (320, 240))
    out = tmp_path / "demo"
    result = CliRunner().invoke(
        app, ["import", "pupil-player", str(src), "--markers", str(markers), "--out", str(out)]
    )
    assert result.exit_code == 1
    assert (
        "world.intrinsics: the camera model is for 1088x1080 images but the scene video "
        "world.mp4 is 320x240, so it is not this recording's camera" in result.output
    )
    _blank_video(src / "world.mp4", n, (544, 540))  # half size: the model is scaled
    result = CliRunner().invoke(
        app, ["import", "pupil-player", str(src), "--markers", str(markers), "--out", str(out)]
    )
    assert result.exit_code == 1
    assert "world.mp4: no tag of the markers file (tag36h11 ids 0, 1, 2" in result.output
    assert f"in any of the {n} frames" in result.output and not out.exists()
    _blank_video(src / "world.mp4", n - 3, (544, 540))
    result = CliRunner().invoke(
        app, ["import", "pupil-player", str(src), "--markers", str(markers), "--out", str(out)]
    )
    assert result.exit_code == 1 and result.output.count("\n") == 1
    assert (
        f"the video has {n - 3} frames but {src / 'world_timestamps.csv'} lists {n}"
        in result.output
    )


def test_tobii_glasses3_without_scene_video_or_camera(markers: Path, tmp_path: Path) -> None:
    src = tmp_path / "rec"
    shutil.copytree(REC / "tobii-glasses3", src)
    out = tmp_path / "demo"
    args = ["import", "tobii", str(src), "--markers", str(markers), "--out", str(out)]
    result = CliRunner().invoke(app, args)
    # the fixture has no recording.g3: no camera model, so no rays to cast
    assert result.exit_code == 1 and "--markers needs gaze in scene-camera pixels" in result.output
    calib = {
        "focal-length": [912.3, 911.8],
        "skew": 0.0,
        "principal-point": [959.1, 540.6],
        "radial-distortion": [0.08, -0.15, 0.09],
        "tangential-distortion": [0.0003, -0.0002],
        "resolution": [1920, 1080],
    }
    (src / "recording.g3").write_text(
        json.dumps({"scenecamera": {"file": "scenevideo.mp4", "camera-calibration": calib}})
    )
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 1 and "no scene video (.mp4) in the folder" in result.output
    _blank_video(src / "scenevideo.mp4", 12, (192, 108))
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 1 and "scenevideo.mp4: no tag of the markers file" in result.output
    assert "in any of the 12 frames" in result.output and not out.exists()


def test_slam_poses_fill_the_frames_without_tags(
    export: render_neon.RenderedExport, markers: Path, tmp_path: Path
) -> None:
    from scipy.spatial.transform import Rotation

    # a SLAM trajectory of the true frame poses, in a world of its own at 0.4x scale
    true = export.frame_table_from_camera
    rot = Rotation.from_rotvec([0.2, 0.9, -0.3]).as_matrix()
    pos = ((true[:, :3, 3] - [0.3, 0.1, 0.2]) @ rot) / 0.4
    quat = Rotation.from_matrix(rot.T @ true[:, :3, :3]).as_quat()
    lines = [
        " ".join(f"{v:.9f}" for v in [t, *p, *q])
        for t, p, q in zip(export.frame_t_s, pos, quat, strict=True)
    ]
    poses = tmp_path / "orbslam.txt"
    poses.write_text("\n".join(lines) + "\n")
    out = tmp_path / "demo"
    code, output = _import(export.folder, out, markers, "--no-figure", "--poses", str(poses))
    assert code == 0, output
    with (out / "gaze_table_diagnostics.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    source = np.array([r["pose"] for r in rows])
    assert "slam" in set(source) and "none" not in set(source)
    written = np.all(np.isfinite(export.gaze_px), axis=1)
    placed = np.array([r["status"] == "placed" for r in rows])
    xy = np.array([[float(r["x"] or "nan"), float(r["y"] or "nan")] for r in rows])
    slam_placed = placed & (source == "slam")
    err = np.linalg.norm(xy - export.true_xy_m[written], axis=1)
    assert not np.any(placed & ~export.on_table[written])
    # the look-away's edges: on-table gaze in frames without a tag, placed by SLAM alone
    assert slam_placed.sum() >= 3
    assert np.median(err[slam_placed]) < 0.01


@pytest.mark.slow  # renders a second export: seconds
def test_covered_tags_are_bridged_by_tracking_and_the_diagnostics_say_so(
    markers: Path, tmp_path: Path
) -> None:
    export = render_neon.render_export(
        tmp_path / "export",
        duration_s=2.0,
        size_px=(480, 360),
        seed=2,
        away_at_s=(),
        supersample=1,
        cover_tags_after_s=0.6,
    )
    written = np.all(np.isfinite(export.gaze_px), axis=1)
    on = export.on_table[written]
    placed = {}
    for flag in ("--tracking", "--no-tracking"):
        out = tmp_path / flag.strip("-")
        code, output = _import(export.folder, out, markers, "--no-figure", flag)
        assert code == 0, output
        with (out / "gaze_table_diagnostics.csv").open() as handle:
            rows = list(csv.DictReader(handle))
        placed[flag] = np.array([r["status"] == "placed" for r in rows])
        how = {r["frame_pose"] for r in rows}
        if flag == "--tracking":
            assert "tracked" in how and "tracked" in {r["pose"] for r in rows}
            xy = np.array([[float(r["x"] or "nan"), float(r["y"] or "nan")] for r in rows])
            ok = placed[flag] & on
            err = np.linalg.norm(xy[ok] - export.true_xy_m[written][ok], axis=1)
            assert np.median(err) < 0.004
            assert all(int(r["inliers"]) >= 40 for r in rows if r["frame_pose"] == "tracked")
            assert "tracked on the table" in output
        else:
            assert how <= {"tags", "dropped"}
    assert placed["--tracking"][on].mean() >= 0.9
    assert placed["--no-tracking"][on].mean() < 0.5


@pytest.mark.slow  # decodes and tracks the rendered video: seconds
def test_a_pro_lab_glasses_export_lands_on_the_table(
    export: render_neon.RenderedExport, markers: Path, tmp_path: Path
) -> None:
    tsv, video, camera = render_neon.write_pro_lab_export(export, tmp_path / "pro-lab")
    out = tmp_path / "demo"
    args = ["import", "tobii-pro-lab", str(tsv), "--camera", str(camera), "--video", str(video)]
    result = CliRunner().invoke(
        app, [*args, "--markers", str(markers), "--out", str(out), "--no-figure"]
    )
    assert result.exit_code == 0, result.output
    with (out / "gaze_table_diagnostics.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    written = np.all(np.isfinite(export.gaze_px), axis=1)
    assert len(rows) == int(written.sum())
    placed = np.array([r["status"] == "placed" for r in rows])
    xy = np.array([[float(r["x"] or "nan"), float(r["y"] or "nan")] for r in rows])
    counted = export.on_table[written] & export.in_view[written]
    assert placed[counted].mean() >= 0.95
    err = np.linalg.norm(xy[placed & counted] - export.true_xy_m[written][placed & counted], axis=1)
    assert np.median(err) < 0.004
    assert not np.any(placed & ~export.on_table[written])
    info = json.loads((out / "recording.json").read_text())
    assert info["source_format"] == "tobii-pro-lab-glasses" and info["gaze_frame"] == "table"
    # the scene video beside the export is found without --video
    from perception.recordings.tobii_pro_lab import glasses_sources

    assert glasses_sources(tsv.parent).video == video
