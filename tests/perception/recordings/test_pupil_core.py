from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from perception.errors import InputFileError
from perception.recordings.pupil_core import read_player_export, read_surface_export
from perception.recordings.recording import SurfacePlacement

REC = Path(__file__).resolve().parents[2] / "data" / "recordings"
PLAYER, SURF = REC / "pupil-player", REC / "pupil-surface"
SURFACE = SurfacePlacement(0.5, 0.5, (0.1, 0.2), 90.0)
SURF_CSV = SURF / "surfaces" / "gaze_positions_on_surface_Table.csv"


def _copy(src: Path, tmp_path: Path) -> Path:
    dst = tmp_path / src.name
    shutil.copytree(src, dst)
    return dst


def _edit_csv(path: Path, column: str, value: str) -> None:
    rows = list(csv.reader(path.open(encoding="utf-8")))
    i = rows[0].index(column)
    for r in rows[1:]:
        r[i] = value
    with path.open("w", newline="", encoding="utf-8") as fh:
        csv.writer(fh, lineterminator="\n").writerows(rows)


def test_player_export_reads_gaze_camera_and_fixations() -> None:
    rec = read_player_export(PLAYER)
    assert len(rec) == 145 and rec.dropped == {
        "missing": 0,
        "low confidence": 0,
        "outside image": 0,
    }
    assert rec.camera is not None and (rec.camera.width_px, rec.camera.height_px) == (1088, 1080)
    # no info.player.json: t_s counts from the first scene frame (65.300018 s Pupil time)
    assert rec.t_s[0] == pytest.approx(65.305218199 - 65.300018)
    assert rec.clock == "Pupil time - first scene frame"
    # norm_pos y is up: 0.5405930978280526 -> pixel row (1 - y) * 1080
    assert rec.gaze_px is not None
    np.testing.assert_allclose(
        rec.gaze_px[0], [0.5661120134241441 * 1088, (1 - 0.5405930978280526) * 1080]
    )
    fix = rec.vendor_fixations
    assert fix is not None and len(fix.start_t_s) == 10
    assert fix.end_t_s[0] - fix.start_t_s[0] == pytest.approx(0.18404, abs=1e-5)


def test_player_time_offset_from_info_player_json(tmp_path: Path) -> None:
    d = _copy(PLAYER, tmp_path)
    (d / "info.player.json").write_text(
        json.dumps({"start_time_synced_s": 65.0, "start_time_system_s": 1600000000.5}),
        encoding="utf-8",
    )
    rec = read_player_export(d)
    assert rec.t_s[0] == pytest.approx(0.305218199)
    assert rec.start_unix_ns == 1600000000500000000


def test_surface_export_places_the_surface_on_the_table() -> None:
    rec = read_surface_export(SURF, SURFACE)
    rows = list(csv.DictReader(SURF_CSV.open(encoding="utf-8")))
    off = sum(r["on_surf"] == "False" for r in rows)
    assert rec.dropped == {"low confidence": 0, "off surface": off} and len(rec) == len(rows) - off
    first = next(r for r in rows if r["on_surf"] == "True")
    x, y = float(first["x_norm"]) * 0.5, float(first["y_norm"]) * 0.5
    # rotated 90 deg: surface x runs along table y
    assert rec.table_xy_m is not None
    np.testing.assert_allclose(rec.table_xy_m[0], [0.1 - y, 0.2 + x], atol=1e-9)


def test_surface_export_reads_player_fixations_on_the_surface() -> None:
    rec = read_surface_export(SURF, SURFACE)
    player = read_player_export(PLAYER).vendor_fixations
    assert rec.vendor_fixations is not None and player is not None
    assert rec.vendor_fixations.detector == "Pupil Player"
    # same fixations, counted from the first sample instead of the first scene frame
    shift = 65.305218199 - 65.300018
    np.testing.assert_allclose(rec.vendor_fixations.start_t_s, player.start_t_s - shift, atol=1e-9)


def test_surface_export_by_file_and_by_name(tmp_path: Path) -> None:
    assert len(read_surface_export(SURF_CSV, SURFACE)) == len(
        read_surface_export(SURF, SURFACE, "Table")
    )
    with pytest.raises(InputFileError, match=r"no surface 'Desk' \(surfaces: Table\)"):
        read_surface_export(SURF, SURFACE, "Desk")


def test_surface_reader_on_a_raw_export_names_both() -> None:
    with pytest.raises(
        InputFileError,
        match=r"expected a Pupil Player surface export .* found a Pupil Player raw export",
    ):
        read_surface_export(PLAYER, SURFACE)


def test_all_samples_below_confidence(tmp_path: Path) -> None:
    d = _copy(SURF, tmp_path)
    _edit_csv(d / "surfaces" / SURF_CSV.name, "confidence", "0.3")
    with pytest.raises(
        InputFileError,
        match=r"no usable gaze sample: all 145 remaining of 145 samples are dropped as 'low confidence'",
    ):
        read_surface_export(d, SURFACE)


def test_surface_never_detected(tmp_path: Path) -> None:
    d = _copy(SURF, tmp_path)
    _edit_csv(d / "surfaces" / SURF_CSV.name, "on_surf", "False")
    with pytest.raises(InputFileError, match=r"the surface was never detected under the gaze"):
        read_surface_export(d, SURFACE)


def test_surface_header_of_another_version(tmp_path: Path) -> None:
    d = _copy(SURF, tmp_path)
    path = d / "surfaces" / SURF_CSV.name
    path.write_text(
        path.read_text(encoding="utf-8").replace("x_norm", "norm_x", 1), encoding="utf-8"
    )
    with pytest.raises(
        InputFileError,
        match=r"missing column 'x_norm' \(found 'world_timestamp', .*'norm_x'.*another version of Pupil Player",
    ):
        read_surface_export(d, SURFACE)


def test_missing_intrinsics(tmp_path: Path) -> None:
    d = _copy(PLAYER, tmp_path)
    (d / "world.intrinsics").unlink()
    with pytest.raises(InputFileError, match=r"no world.intrinsics here .*intrinsics= PATH"):
        read_player_export(d)


def test_norm_pos_outside_the_image(tmp_path: Path) -> None:
    d = _copy(PLAYER, tmp_path)
    _edit_csv(d / "gaze_positions.csv", "norm_pos_x", "540.0")  # pixels, not normalised
    with pytest.raises(
        InputFileError,
        match=r"145 of 145 gaze samples lie outside the scene image \(norm_pos_x from 540",
    ):
        read_player_export(d)


def test_missing_gaze_file(tmp_path: Path) -> None:
    with pytest.raises(
        InputFileError,
        match=r"gaze_positions.csv: missing: expected a Pupil Player raw data export .* found an empty folder",
    ):
        read_player_export(tmp_path)


def test_surface_export_duplicated_timestamp(tmp_path: Path) -> None:
    d = _copy(SURF, tmp_path)
    path = d / "surfaces" / SURF_CSV.name
    lines = path.read_text(encoding="utf-8").splitlines()
    lines.insert(6, lines[5])
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(InputFileError, match=r"timestamps duplicated at row 7"):
        read_surface_export(d, SURFACE)
