"""Tobii Pro Lab data exports of Glasses recordings (gaze in scene-video pixels)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from glide_plan.cli.app import app
from perception.errors import InputFileError
from perception.recordings.tobii import read_glasses2
from perception.recordings.tobii_pro_lab import glasses_sources, read_pro_lab_glasses_tsv
from perception.recordings.vendor_files import describe_folder

REC = Path(__file__).resolve().parents[2] / "data" / "recordings"
EXPORT = REC / "tobii-pro-lab-glasses"
TSV = EXPORT / "Data Export.tsv"
CALIBRATION = {
    "focal-length": [912.3, 911.8],
    "skew": 0.0,
    "principal-point": [959.1, 540.6],
    "radial-distortion": [0.08, -0.15, 0.09],
    "tangential-distortion": [0.0003, -0.0002],
    "resolution": [1920, 1080],
}


def _glasses3(folder: Path, resolution: tuple[int, int] = (1920, 1080)) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    calib = {**CALIBRATION, "resolution": list(resolution)}
    (folder / "recording.g3").write_text(
        json.dumps({"scenecamera": {"file": "scenevideo.mp4", "camera-calibration": calib}}),
        encoding="utf-8",
    )
    (folder / "gazedata.gz").write_bytes(b"")
    return folder


def _invoke(*args: str | Path) -> tuple[int, str]:
    result = CliRunner().invoke(app, ["import", "tobii-pro-lab", *map(str, args)])
    return result.exit_code, result.output


def test_the_export_holds_the_glasses2_recordings_gaze() -> None:
    rec = read_pro_lab_glasses_tsv(glasses_sources(TSV))
    g2 = read_glasses2(REC / "tobii-glasses2")
    # the same 940 samples the Glasses 2 reader keeps, on the same clock (ms-rounded)
    assert rec.n_read == 943 and len(rec) == len(g2) == 940
    assert rec.dropped == {"missing": 3, "invalid": 0, "outside image": 0}
    np.testing.assert_allclose(rec.t_s, g2.t_s, atol=0.0006)
    assert rec.rays is not None and g2.rays is not None and rec.camera is None
    np.testing.assert_allclose(rec.rays, g2.rays, atol=1e-4)
    assert rec.gaze_px is not None and g2.gaze_px is not None
    np.testing.assert_allclose(rec.gaze_px, g2.gaze_px, atol=0.51)  # Pro Lab writes whole pixels
    assert rec.nominal_rate_hz == 50.0 and rec.source_format == "tobii-pro-lab-glasses"
    assert rec.clock == "Pro Lab 'Recording timestamp [ms]' (from the recording's start)"
    assert describe_folder(EXPORT) == "a Tobii Pro Lab data export of a Glasses recording (.tsv)"


def test_microsecond_timestamps_and_decimal_commas(tmp_path: Path) -> None:
    lines = TSV.read_text(encoding="utf-8").splitlines()
    header = lines[0].replace("Recording timestamp [ms]", "Recording timestamp [μs]").split("\t")
    rows = [header]
    for line in lines[1:]:
        cells = line.split("\t")
        cells[0] = str(int(cells[0]) * 1000)
        rows.append([c.replace(".", ",") for c in cells])
    path = tmp_path / "export.tsv"
    path.write_text("\n".join("\t".join(r) for r in rows) + "\n", encoding="utf-8")
    ours = read_pro_lab_glasses_tsv(glasses_sources(path))
    theirs = read_pro_lab_glasses_tsv(glasses_sources(TSV))
    np.testing.assert_allclose(ours.t_s, theirs.t_s, rtol=1e-12)
    assert ours.rays is not None and theirs.rays is not None
    np.testing.assert_array_equal(ours.rays, theirs.rays)


def test_a_glasses2_recording_gives_no_camera_model() -> None:
    sources = glasses_sources(EXPORT, recording=REC / "tobii-glasses2")
    assert sources.camera_path is None and sources.video is None
    rec = read_pro_lab_glasses_tsv(sources)
    assert rec.device == "Tobii Pro Glasses 2 (Pro Lab export)" and rec.rays is not None
    with pytest.raises(
        InputFileError,
        match=r"pupil-player: recording= expects a Tobii Pro Glasses 3 or 2 .* found a Pupil Player raw export",
    ):
        glasses_sources(EXPORT, recording=REC / "pupil-player")


def test_a_glasses3_recording_gives_the_camera_model(tmp_path: Path) -> None:
    recording = _glasses3(tmp_path / "g3")
    rec = read_pro_lab_glasses_tsv(glasses_sources(TSV, recording=recording))
    assert rec.camera is not None and rec.rays is None
    assert (rec.camera.width_px, rec.camera.height_px) == (1920, 1080)
    assert rec.device == "Tobii Pro Glasses 3 (Pro Lab export)"
    out = tmp_path / "demo"
    code, output = _invoke(TSV, "--recording", recording, "--out", out, "--fixations", "none")
    assert code == 0, output
    rows = (out / "gaze_camera.csv").read_text(encoding="utf-8").splitlines()
    assert len(rows) == 941 and "nan" not in rows[1]  # undistorted pixels from the model


def test_a_camera_model_of_another_shape_than_the_media_is_refused(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    recording = _glasses3(tmp_path / "g3", (1600, 1200))
    out = tmp_path / "demo"
    args = (TSV, "--recording", recording, "--out", out)
    code, output = _invoke(*args)
    assert code == 1 and not out.exists()
    assert output.strip() == (
        f"glide: {recording / 'recording.g3'}: the camera model is for 1600x1200 images but "
        "the export's scene video size ('Recording media width/height') is 1920x1080, so it "
        "is not this recording's camera; give the recording's own recording.g3 (or its "
        "Glasses 3 recording), or --any-intrinsics to use it anyway"
    )
    code, output = _invoke(*args, "--any-intrinsics")
    assert code == 0, output
    assert "not this recording's camera; used anyway" in caplog.text


def test_without_camera_or_3d_gaze_the_import_says_what_to_give(tmp_path: Path) -> None:
    lines = TSV.read_text(encoding="utf-8").splitlines()
    header = lines[0].split("\t")
    drop = [i for i, h in enumerate(header) if h.startswith("Gaze point 3D")]
    kept = ["\t".join(c for i, c in enumerate(line.split("\t")) if i not in drop) for line in lines]
    path = tmp_path / "export.tsv"
    path.write_text("\n".join(kept) + "\n", encoding="utf-8")
    code, output = _invoke(path, "--out", tmp_path / "demo")
    assert code == 1 and output.count("\n") == 1
    assert output.startswith(
        f"glide: {path}: no scene camera model and no 'Gaze point 3D X/Y/Z [HUCS mm]' "
        "columns: give --camera (a recording.g3, scene_camera.json or world.intrinsics)"
    )


def test_a_screen_based_export_is_named_as_such(tmp_path: Path) -> None:
    screen = REC / "tobii-pro-lab" / "Data Export.tsv"
    code, output = _invoke(screen, "--out", tmp_path / "demo")
    assert code == 1 and not (tmp_path / "demo").exists()
    assert output.strip() == (
        f"glide: {screen}: missing columns 'Gaze point X [MCS px]', 'Gaze point Y [MCS px]' "
        "(found 'Recording timestamp [ms]', 'Sensor', 'Recording Fixation filter name', "
        "'Recording software version', 'Recording resolution height [px]', "
        "'Recording resolution width [px]', 'Eyetracker timestamp [μs]', 'Event', ...); is it "
        "from another version of Tobii Pro Lab (Data export of a Glasses recording, .tsv)?"
    )
    both = tmp_path / "both.tsv"
    text = screen.read_text(encoding="utf-8").splitlines()
    text[0] += "\tGaze point X [MCS px]\tGaze point Y [MCS px]"
    both.write_text("\n".join(text) + "\n", encoding="utf-8")
    with pytest.raises(InputFileError, match=r"a screen-based recording's export"):
        read_pro_lab_glasses_tsv(glasses_sources(both))


def test_gaze_mostly_outside_the_media_is_refused(tmp_path: Path) -> None:
    text = TSV.read_text(encoding="utf-8").replace("\t1920\t1080\t", "\t192\t108\t")
    path = tmp_path / "export.tsv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(
        InputFileError, match=r"export.tsv: \d+ of 940 gaze samples lie outside the 192x108"
    ):
        read_pro_lab_glasses_tsv(glasses_sources(path))


@pytest.mark.parametrize(
    ("given", "message"),
    [
        (
            "recording",
            "--recording expects a Tobii Pro Glasses 3 or 2 recording folder, found nothing",
        ),
        ("camera", "not found (given with --camera)"),
        ("video", "not found (given with --video)"),
    ],
)
def test_a_missing_source_names_its_option(tmp_path: Path, given: str, message: str) -> None:
    missing = tmp_path / "nowhere"
    code, output = _invoke(TSV, f"--{given}", missing, "--out", tmp_path / "demo")
    assert code == 1 and output.strip() == f"glide: {missing}: {message}"


def test_markers_without_a_video_say_how_to_give_one(tmp_path: Path) -> None:
    recording = _glasses3(tmp_path / "g3")
    markers = tmp_path / "markers.toml"
    markers.write_text('family = "tag36h11"\nsize_m = 0.06\n[tags]\n0 = [0.1, 0.1, 0.0]\n')
    export = tmp_path / "export"
    shutil.copytree(EXPORT, export)
    args = (export, "--recording", recording, "--markers", markers, "--out", tmp_path / "d")
    code, output = _invoke(*args)
    assert code == 1 and output.strip() == (
        f"glide: {export / 'Data Export.tsv'}: no scene video for the Pro Lab export: give it "
        "with --video, or the Glasses recording it was exported from"
    )


def test_pixels_follow_a_camera_model_of_the_same_shape_at_another_size(tmp_path: Path) -> None:
    full = read_pro_lab_glasses_tsv(glasses_sources(TSV))
    half = read_pro_lab_glasses_tsv(
        glasses_sources(TSV, recording=_glasses3(tmp_path / "g3", (960, 540)))
    )
    assert half.camera is not None and half.gaze_px is not None and full.gaze_px is not None
    np.testing.assert_allclose(half.gaze_px, (full.gaze_px + 0.5) * 0.5 - 0.5)
