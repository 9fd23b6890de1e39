from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import perception.recordings.recording as recording_mod
from perception.errors import InputFileError, OptionError
from perception.fixations.program import read_fixations
from perception.geometry.table import parse_table
from perception.recordings.import_demo import import_recording
from perception.recordings.neon import read_marker_mapper, read_neon_native
from perception.recordings.recording import RecordingInfo, SurfacePlacement, parse_surface_placement

REC = Path(__file__).resolve().parents[2] / "data" / "recordings"
SURFACE = SurfacePlacement(0.6, 0.4, (-0.3, -0.2))


def test_surface_import_writes_a_fixation_program_glide_ground_reads(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    result = import_recording(
        read_marker_mapper(REC / "neon-surface", SURFACE), out, "ivt", SURFACE
    )
    assert result.files == ["fixations.csv", "recording.json"]
    program = read_fixations(out / "fixations.csv", parse_table(None, "-0.3,-0.2,0.3,0.2"))
    assert len(program) == result.n_fixations and program.n_off_table == 0
    info = RecordingInfo.model_validate_json((out / "recording.json").read_text(encoding="utf-8"))
    assert info.gaze_frame == "table" and info.fixation_detector.name == "ivt"
    assert info.dropped["surface not detected"] == 80
    assert info.surface == {
        "width_m": 0.6,
        "height_m": 0.4,
        "origin_x_m": -0.3,
        "origin_y_m": -0.2,
        "angle_deg": 0.0,
    }
    assert not list(tmp_path.glob(".*"))  # no temporary folder left behind


def test_scene_camera_import_writes_undistorted_pixels_and_rays(tmp_path: Path) -> None:
    rec = read_neon_native(REC / "neon-native")
    out = tmp_path / "demo"
    import_recording(rec, out, "vendor")
    assert sorted(p.name for p in out.iterdir()) == [
        "fixations_camera.csv",
        "gaze_camera.csv",
        "recording.json",
    ]
    rows = np.loadtxt(out / "gaze_camera.csv", delimiter=",", skiprows=1)
    assert rows.shape == (len(rec), 7)
    assert rec.camera is not None and rec.gaze_px is not None
    np.testing.assert_allclose(rows[:, 1:3], rec.camera.undistort_px(rec.gaze_px), atol=0.01)
    np.testing.assert_allclose(np.linalg.norm(rows[:, 3:6], axis=1), 1.0, atol=1e-5)
    info = json.loads((out / "recording.json").read_text(encoding="utf-8"))
    assert info["fixation_detector"] == {
        "name": "vendor",
        "parameters": {"vendor_detector": "Neon Companion"},
        "n_fixations": 23,
    }


def test_an_earlier_import_is_replaced_as_a_unit(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "demo"
    rec = read_marker_mapper(REC / "neon-surface", SURFACE)
    import_recording(rec, out, "none", SURFACE)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    calls = {"n": 0}
    real = recording_mod.atomic_write_text

    def failing(path: str | Path, text: str) -> None:
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt  # killed half-way through the new folder
        real(path, text)

    monkeypatch.setattr(recording_mod, "atomic_write_text", failing)
    with pytest.raises(KeyboardInterrupt):
        import_recording(rec, out, "idt", SURFACE)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo"]
    monkeypatch.undo()
    import_recording(rec, out, "idt", SURFACE)
    assert (
        json.loads((out / "recording.json").read_text(encoding="utf-8"))["fixation_detector"][
            "name"
        ]
        == "idt"
    )


def test_a_folder_that_is_not_a_demo_folder_is_not_replaced(tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("mine", encoding="utf-8")
    rec = read_marker_mapper(REC / "neon-surface", SURFACE)
    with pytest.raises(
        OptionError, match=r"exists and holds files an imported demo folder does not \(notes.txt\)"
    ):
        import_recording(rec, tmp_path, "idt", SURFACE)
    assert (tmp_path / "notes.txt").read_text(encoding="utf-8") == "mine"


def test_vendor_fixations_required_for_vendor(tmp_path: Path) -> None:
    from perception.recordings.tobii import read_tobii

    with pytest.raises(
        OptionError, match=r"fixations= vendor: this tobii export holds no fixations"
    ):
        import_recording(read_tobii(REC / "tobii-glasses2"), tmp_path / "d", "vendor")
    assert not (tmp_path / "d").exists()


def test_no_fixation_found_is_an_error(tmp_path: Path) -> None:
    rec = read_marker_mapper(REC / "neon-surface", SURFACE)
    assert rec.table_xy_m is not None
    short = replace(
        rec, t_s=rec.t_s[:5], confidence=rec.confidence[:5], table_xy_m=rec.table_xy_m[:5]
    )
    with pytest.raises(InputFileError, match=r"no fixation found in 5 samples by fixations= idt"):
        import_recording(short, tmp_path / "d", "idt", SURFACE)
    assert not (tmp_path / "d").exists()


@pytest.mark.parametrize(
    ("size", "origin", "message"),
    [
        ("0.5", "0,0", r"surface_size= must be two numbers"),
        ("0.5,-1", "0,0", r"surface_size= must be positive"),
        ("0.5,0.5", "a,b", r"surface_origin= must be two numbers"),
    ],
)
def test_surface_options(size: str, origin: str, message: str) -> None:
    with pytest.raises(OptionError, match=message):
        parse_surface_placement(size, origin)
