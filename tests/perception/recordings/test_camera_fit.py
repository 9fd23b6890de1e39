"""A camera model that cannot belong to the recording is refused in one line, per importer.

Each importer that reads a camera model checks its image shape against the scene
video's (and a size the recording declares) and its serial number against the
recording's where both are known; ``--any-intrinsics`` uses it with a warning.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import msgpack
import numpy as np
import pytest
from typer.testing import CliRunner

from glide_plan.cli.app import app
from perception.errors import InputFileError
from perception.geometry.camera import CameraModel, read_camera_file
from perception.recordings.camera_fit import SceneSize, check_camera_fits, same_shape

REC = Path(__file__).resolve().parents[2] / "data" / "recordings"
SUFFIX = ", so it is not this recording's camera; give the recording's own {own}, or "
SUFFIX += "--any-intrinsics to use it anyway"


def _video(path: Path, size: tuple[int, int], n_frames: int = 2) -> None:
    import cv2

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), 30.0, size)
    for _ in range(n_frames):
        writer.write(np.zeros((size[1], size[0], 3), dtype=np.uint8))
    writer.release()


def _import(command: str, src: Path, out: Path, *extra: str) -> tuple[int, str]:
    result = CliRunner().invoke(app, ["import", command, str(src), "--out", str(out), *extra])
    return result.exit_code, result.output


def _refused_then_insisted(
    command: str,
    src: Path,
    tmp_path: Path,
    caplog: pytest.LogCaptureFixture,
    expected: str,
    *extra: str,
) -> None:
    out = tmp_path / "demo"
    code, output = _import(command, src, out, *extra)
    assert code == 1 and not out.exists(), output
    assert output.strip() == f"glide: {expected}"
    code, output = _import(command, src, out, *extra, "--any-intrinsics")
    assert code == 0, output
    assert "not this recording's camera; used anyway (the gaze rays will be wrong)" in caplog.text


def test_neon_cloud_scene_camera_of_another_serial(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    src = tmp_path / "export"
    shutil.copytree(REC / "invisible-cloud", src)
    path = src / "scene_camera.json"
    data = json.loads(path.read_text(encoding="utf-8"))
    path.write_text(json.dumps({**data, "serial_number": "ab12c"}), encoding="utf-8")
    expected = (
        f"{path}: the camera model is of scene camera 'ab12c' (serial_number) but the "
        "recording's is 'rx7vp' (info.json scene_camera_serial_number)"
        + SUFFIX.format(own="scene_camera.json")
    )
    _refused_then_insisted("neon", src, tmp_path, caplog, expected)


def test_neon_cloud_scene_camera_of_another_shape_than_the_video(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    src = tmp_path / "export"
    shutil.copytree(REC / "invisible-cloud", src)
    _video(src / "scene.mp4", (160, 120))  # 4:3, Neon's; the export is an Invisible's
    expected = (
        f"{src / 'scene_camera.json'}: the camera model is for 1088x1080 images but the "
        "scene video scene.mp4 is 160x120" + SUFFIX.format(own="scene_camera.json")
    )
    _refused_then_insisted("neon", src, tmp_path, caplog, expected)
    _video(src / "scene.mp4", (272, 270))  # the same camera at a quarter of its size
    assert _import("neon", src, tmp_path / "again")[0] == 0


def test_neon_native_calibration_of_another_module(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    src = tmp_path / "rec"
    shutil.copytree(REC / "neon-native", src)
    info = json.loads((src / "info.json").read_text(encoding="utf-8"))
    (src / "info.json").write_text(json.dumps({**info, "module_serial_number": "123456"}))
    expected = (
        f"{src / 'calibration.bin'}: the camera model is of scene camera '578846' (its "
        "serial) but the recording's is '123456' (info.json module_serial_number)"
        + SUFFIX.format(own="calibration.bin")
    )
    _refused_then_insisted("neon-native", src, tmp_path, caplog, expected)


def test_tobii_glasses3_calibration_of_another_shape_than_the_scene_video(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    src = tmp_path / "rec"
    shutil.copytree(REC / "tobii-glasses3", src)
    calib = {
        "focal-length": [912.3, 911.8],
        "principal-point": [959.1, 540.6],
        "radial-distortion": [0.08, -0.15, 0.09],
        "tangential-distortion": [0.0003, -0.0002],
        "resolution": [1920, 1080],
    }
    (src / "recording.g3").write_text(json.dumps({"scenecamera": {"camera-calibration": calib}}))
    _video(src / "scenevideo.mp4", (160, 120))
    expected = (
        f"{src / 'recording.g3'}: the camera model is for 1920x1080 images but the scene "
        "video scenevideo.mp4 is 160x120" + SUFFIX.format(own="recording.g3")
    )
    _refused_then_insisted("tobii", src, tmp_path, caplog, expected)


def _intrinsics(path: Path, size: tuple[int, int]) -> None:
    w, h = size
    entry = {
        "camera_matrix": [[0.8 * w, 0.0, w / 2], [0.0, 0.8 * w, h / 2], [0.0, 0.0, 1.0]],
        "dist_coefs": [[0.0, 0.0, 0.0, 0.0, 0.0]],
        "resolution": [w, h],
        "cam_type": "radial",
    }
    path.write_bytes(msgpack.packb({"version": 1, str(size): entry}))


def test_pupil_player_intrinsics_of_another_camera_than_the_recordings_own(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    src = tmp_path / "export"
    shutil.copytree(REC / "pupil-player", src)
    other = tmp_path / "core.intrinsics"
    _intrinsics(other, (1280, 720))
    expected = (
        f"{other}: the camera model is for 1280x720 images but the recording's own "
        f"{src / 'world.intrinsics'} is 1088x1080" + SUFFIX.format(own="world.intrinsics")
    )
    _refused_then_insisted(
        "pupil-player", src, tmp_path, caplog, expected, "--intrinsics", str(other)
    )


def test_pro_lab_camera_file_of_another_shape_than_the_media(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    other = tmp_path / "world.intrinsics"
    _intrinsics(other, (1088, 1080))
    expected = (
        f"{other}: the camera model is for 1088x1080 images but the export's scene video "
        "size ('Recording media width/height') is 1920x1080"
        + SUFFIX.format(own="recording.g3 (or its Glasses 3 recording)")
    )
    src = REC / "tobii-pro-lab-glasses"
    _refused_then_insisted("tobii-pro-lab", src, tmp_path, caplog, expected, "--camera", str(other))


def test_the_same_shape_at_another_size_is_the_same_camera() -> None:
    camera = CameraModel(1600, 1200, np.eye(3), np.zeros(5))
    assert same_shape(camera, SceneSize(480, 360, "v")) and same_shape(
        camera, SceneSize(1603, 1200, "v")
    )
    assert not same_shape(camera, SceneSize(1920, 1080, "v"))
    check_camera_fits(camera, Path("c"), "c", [None, SceneSize(800, 600, "v")])
    with pytest.raises(InputFileError, match=r"^c: the camera model is for 1600x1200 images"):
        check_camera_fits(camera, Path("c"), "c", [SceneSize(1920, 1080, "the video")])


def test_camera_files_are_told_apart_by_content(tmp_path: Path) -> None:
    neon = REC / "invisible-cloud" / "scene_camera.json"
    assert read_camera_file(neon, (1088, 1080)).width_px == 1088
    with pytest.raises(InputFileError, match=r"states no image size"):
        read_camera_file(neon)
    assert read_camera_file(REC / "pupil-player" / "world.intrinsics").height_px == 1080
    (tmp_path / "other.json").write_text('{"a": 1}')
    with pytest.raises(InputFileError, match=r"is neither a Glasses 3 recording.g3"):
        read_camera_file(tmp_path / "other.json")
    with pytest.raises(InputFileError, match=r"is a folder without recording.g3"):
        read_camera_file(tmp_path)


def test_pro_lab_camera_of_other_glasses_than_the_recording(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    calib = {
        "focal-length": [912.3, 911.8],
        "principal-point": [959.1, 540.6],
        "radial-distortion": [0.08, -0.15, 0.09],
        "tangential-distortion": [0.0003, -0.0002],
        "resolution": [1920, 1080],
    }
    folders = {}
    for name, serial in (("ours", "TG03B-080200004381"), ("theirs", "TG03B-080200001234")):
        folder = tmp_path / name
        (folder / "meta").mkdir(parents=True)
        g3 = {"meta-folder": "meta", "scenecamera": {"camera-calibration": calib}}
        (folder / "recording.g3").write_text(json.dumps(g3))
        (folder / "gazedata.gz").write_bytes(b"")
        (folder / "meta" / "HuSerial").write_text(serial)
        folders[name] = folder
    camera = folders["theirs"] / "recording.g3"
    expected = (
        f"{camera}: the camera model is of scene camera 'TG03B-080200001234' "
        f"({folders['theirs'] / 'meta' / 'HuSerial'}) but the recording's is "
        f"'TG03B-080200004381' ({folders['ours'] / 'meta' / 'HuSerial'})"
        + SUFFIX.format(own="recording.g3 (or its Glasses 3 recording)")
    )
    src = REC / "tobii-pro-lab-glasses"
    extra = ("--recording", str(folders["ours"]), "--camera", str(camera))
    _refused_then_insisted("tobii-pro-lab", src, tmp_path, caplog, expected, *extra)
