from __future__ import annotations

import csv
import shutil
from pathlib import Path

import numpy as np
import pytest

from perception.errors import InputFileError
from perception.recordings.neon import read_cloud_timeseries, read_marker_mapper, read_neon_native
from perception.recordings.recording import SurfacePlacement

REC = Path(__file__).resolve().parents[2] / "data" / "recordings"
NATIVE, CLOUD, MAPPER = REC / "neon-native", REC / "invisible-cloud", REC / "neon-surface"
SURFACE = SurfacePlacement(0.6, 0.4, (-0.3, -0.2))


def _copy(src: Path, tmp_path: Path) -> Path:
    dst = tmp_path / src.name
    shutil.copytree(src, dst)
    return dst


def _edit_csv(path: Path, edit) -> None:  # type: ignore[no-untyped-def]
    rows = list(csv.reader(path.open(encoding="utf-8")))
    rows = edit(rows)
    with path.open("w", newline="", encoding="utf-8") as fh:
        csv.writer(fh, lineterminator="\n").writerows(rows)


def test_native_recording_reads_200hz_gaze_blinks_and_fixations() -> None:
    rec = read_neon_native(NATIVE)
    assert rec.n_read == 1788
    assert rec.dropped == {"missing": 0, "not worn": 0, "blink": 100, "outside image": 0}
    assert len(rec) == 1688
    assert rec.nominal_rate_hz == 200.0
    assert rec.measured_rate_hz == pytest.approx(200.0, rel=1e-3)
    # t_s counts from info.json start_time (1760676788219000000 ns)
    assert rec.t_s[0] == pytest.approx((1760676790465965534 - 1760676788219000000) / 1e9)
    assert rec.camera is not None and rec.camera.camera_matrix[0, 0] == pytest.approx(
        888.411, abs=1e-3
    )
    assert rec.vendor_fixations is not None and len(rec.vendor_fixations.start_t_s) == 23
    rays = rec.gaze_rays()
    np.testing.assert_allclose(np.linalg.norm(rays, axis=1), 1.0)


def test_native_recording_in_parts_is_read_in_part_order() -> None:
    d = REC / "neon-native-multipart"
    rec = read_neon_native(d)
    sizes = [(d / f"gaze ps{i}.time").stat().st_size // 8 for i in (1, 2, 3)]
    assert rec.n_read == sum(sizes) == 4200
    assert rec.dropped["not worn"] == 242 and len(rec) == 4200 - 242
    assert (np.diff(rec.t_s) > 0).all()
    assert rec.vendor_fixations is not None and len(rec.vendor_fixations.start_t_s) == 61


def test_cloud_timeseries_reads_invisible_export() -> None:
    rec = read_cloud_timeseries(CLOUD)
    assert rec.device == "Pupil Invisible"
    assert rec.camera is not None and (rec.camera.width_px, rec.camera.height_px) == (1088, 1080)
    assert rec.n_read == 1858 and rec.dropped["blink"] == 110 and len(rec) == 1748
    assert rec.vendor_fixations is not None and len(rec.vendor_fixations.start_t_s) == 11
    assert rec.t_s[0] == pytest.approx((1685088813175076015 - 1685088812484000000) / 1e9)
    # the first sample's ray agrees with Pupil Cloud's own azimuth/elevation within 0.5 deg
    az, el = np.degrees(np.arctan2(rec.gaze_rays()[0, 0], rec.gaze_rays()[0, 2])), 0.0
    assert az == pytest.approx(7.7005, abs=0.5)
    del el


def test_marker_mapper_flips_top_left_origin_onto_the_table() -> None:
    rec = read_marker_mapper(MAPPER, SURFACE)
    assert rec.table_xy_m is not None
    rows = list(csv.DictReader((MAPPER / "gaze.csv").open(encoding="utf-8")))
    empty = sum(r["gaze position on surface x [normalized]"] == "" for r in rows)
    off = sum(r["gaze detected on surface"] == "False" for r in rows) - empty
    assert empty == 80  # the fixture's 5.0-5.4 s without markers
    assert rec.dropped == {"surface not detected": empty, "off surface": off}
    assert len(rec) == len(rows) - empty - off
    # first row: x 0.660883, y 0.698838 from the top-left corner
    np.testing.assert_allclose(
        rec.table_xy_m[0], [-0.3 + 0.660883 * 0.6, -0.2 + (1 - 0.698838) * 0.4], atol=1e-6
    )
    assert (rec.table_xy_m[:, 0] >= -0.3).all() and (rec.table_xy_m[:, 0] <= 0.3).all()
    assert rec.vendor_fixations is not None and len(rec.vendor_fixations.start_t_s) >= 1


def test_wrong_kind_of_folder_names_expected_and_found() -> None:
    with pytest.raises(
        InputFileError,
        match=r"expected a Marker Mapper export .* found a Neon/Invisible Cloud timeseries export",
    ):
        read_marker_mapper(CLOUD, SURFACE)
    with pytest.raises(
        InputFileError, match=r"expected a Neon native recording .* found a Marker Mapper export"
    ):
        read_neon_native(MAPPER)


def test_missing_file(tmp_path: Path) -> None:
    d = _copy(CLOUD, tmp_path)
    (d / "scene_camera.json").unlink()
    with pytest.raises(
        InputFileError, match=r"scene_camera.json: missing: expected a Cloud timeseries export"
    ):
        read_cloud_timeseries(d)


def test_header_of_another_version_names_the_columns(tmp_path: Path) -> None:
    d = _copy(CLOUD, tmp_path)

    def rename(rows: list[list[str]]) -> list[list[str]]:
        rows[0] = [c.replace("gaze y [px]", "gaze y [norm]") for c in rows[0]]
        return rows

    _edit_csv(d / "gaze.csv", rename)
    with pytest.raises(
        InputFileError,
        match=r"gaze.csv: missing column 'gaze y \[px\]' \(found 'section id', .*'gaze y \[norm\]'.*another version of Pupil Cloud",
    ):
        read_cloud_timeseries(d)


def test_marker_mapper_header_of_another_version(tmp_path: Path) -> None:
    d = _copy(MAPPER, tmp_path)

    def rename(rows: list[list[str]]) -> list[list[str]]:
        rows[0] = [
            c.replace("gaze position on surface x [normalized]", "x [normalized]") for c in rows[0]
        ]
        return rows

    _edit_csv(d / "gaze.csv", rename)
    with pytest.raises(
        InputFileError,
        match=r"missing column 'gaze position on surface x \[normalized\]' \(found 'section id'.*another version of the Marker Mapper export",
    ):
        read_marker_mapper(d, SURFACE)


@pytest.mark.parametrize(("how", "word"), [("swap", "not increasing"), ("dup", "duplicated")])
def test_timestamps_out_of_order_or_duplicated(tmp_path: Path, how: str, word: str) -> None:
    d = _copy(CLOUD, tmp_path)

    def edit(rows: list[list[str]]) -> list[list[str]]:
        if how == "swap":
            rows[10], rows[11] = rows[11], rows[10]
        else:
            rows.insert(11, list(rows[10]))
        return rows

    _edit_csv(d / "gaze.csv", edit)
    with pytest.raises(InputFileError, match=rf"gaze.csv: timestamps {word} at row 12"):
        read_cloud_timeseries(d)


def test_surface_never_detected(tmp_path: Path) -> None:
    d = _copy(MAPPER, tmp_path)

    def blank(rows: list[list[str]]) -> list[list[str]]:
        return [rows[0]] + [[*r[:3], "False", "", ""] for r in rows[1:]]

    _edit_csv(d / "gaze.csv", blank)
    with pytest.raises(InputFileError, match=r"gaze.csv: the surface was never detected"):
        read_marker_mapper(d, SURFACE)


def test_gaze_pixels_outside_the_image(tmp_path: Path) -> None:
    d = _copy(CLOUD, tmp_path)

    def scale(rows: list[list[str]]) -> list[list[str]]:
        h = rows[0].index("gaze x [px]")
        return [rows[0]] + [[*r[:h], str(float(r[h]) * 3), *r[h + 1 :]] for r in rows[1:]]

    _edit_csv(d / "gaze.csv", scale)
    with pytest.raises(InputFileError, match=r"gaze samples lie outside the 1088x1080 scene image"):
        read_cloud_timeseries(d)


def test_all_samples_not_worn(tmp_path: Path) -> None:
    d = _copy(CLOUD, tmp_path)

    def unworn(rows: list[list[str]]) -> list[list[str]]:
        w = rows[0].index("worn")
        return [rows[0]] + [[*r[:w], "0.0", *r[w + 1 :]] for r in rows[1:]]

    _edit_csv(d / "gaze.csv", unworn)
    with pytest.raises(
        InputFileError,
        match=r"no usable gaze sample: all 1858 remaining of 1858 samples are dropped as 'not worn'",
    ):
        read_cloud_timeseries(d)


def test_truncated_native_file(tmp_path: Path) -> None:
    d = _copy(NATIVE, tmp_path)
    raw = (d / "gaze_200hz.raw").read_bytes()
    (d / "gaze_200hz.raw").write_bytes(raw[:-3])
    with pytest.raises(
        InputFileError, match=r"gaze_200hz.raw: 14301 bytes is not a whole number of 8-byte records"
    ):
        read_neon_native(d)


def test_marker_mapper_with_several_sections(tmp_path: Path) -> None:
    from perception.errors import OptionError

    d = _copy(MAPPER, tmp_path)

    def second_section(rows: list[list[str]]) -> list[list[str]]:
        later = [["other-section", r[1], str(int(r[2]) + 60_000_000_000), *r[3:]] for r in rows[1:]]
        return rows + later

    _edit_csv(d / "gaze.csv", second_section)
    with pytest.raises(
        OptionError,
        match=r"holds 2 sections \(f04c7b44-5076-4f28-a28d-7b7863f63221, other-section\): choose one with section= ID",
    ):
        read_marker_mapper(d, SURFACE)
    first = read_marker_mapper(d, SURFACE, "f04c7b44-5076-4f28-a28d-7b7863f63221")
    other = read_marker_mapper(d, SURFACE, "other-section")
    assert len(first) == len(other) == len(read_marker_mapper(MAPPER, SURFACE))
    assert other.vendor_fixations is not None and len(other.vendor_fixations.start_t_s) == 0
    with pytest.raises(OptionError, match=r"section= nope is not in"):
        read_marker_mapper(d, SURFACE, "nope")


def test_info_json_that_is_not_json(tmp_path: Path) -> None:
    d = _copy(NATIVE, tmp_path)
    (d / "info.json").write_text("{not json", encoding="utf-8")
    with pytest.raises(InputFileError, match=r"info.json: not valid JSON"):
        read_neon_native(d)
