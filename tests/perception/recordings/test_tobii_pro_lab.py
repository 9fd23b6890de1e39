"""The Tobii Pro Lab data-export reader on a real export, and its one-line errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from perception.errors import InputFileError
from perception.fixations.agreement import agreement
from perception.fixations.detection import angle_deg, detect_ivt
from perception.recordings.import_demo import IVT_PARAMETERS
from perception.recordings.tobii_pro_lab import read_pro_lab_tsv

FIXTURE = Path(__file__).resolve().parents[2] / "data" / "recordings" / "tobii-pro-lab"
TSV = FIXTURE / "Data Export.tsv"


def _lines() -> list[str]:
    return TSV.read_text(encoding="utf-8").splitlines()


def _write(tmp_path: Path, lines: list[str]) -> Path:
    out = tmp_path / "export.tsv"
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return out


def _column(lines: list[str], name: str) -> int:
    return lines[0].split("\t").index(name)


def test_reads_the_real_export() -> None:
    rec = read_pro_lab_tsv(FIXTURE)
    assert rec.source_format == "tobii-pro-lab"
    # 2193 eye-tracker rows; mouse and event rows are not samples
    assert rec.n_read == 2193
    assert rec.dropped == {"invalid": 33}
    assert len(rec) == 2160
    assert rec.nominal_rate_hz == 300.0
    assert rec.t_s[0] == pytest.approx(0.203)  # the first sample's Recording timestamp
    assert np.all(np.diff(rec.t_s) > 0)
    assert rec.rays is not None
    assert np.allclose(np.linalg.norm(rec.rays, axis=1), 1.0)
    assert (rec.rays[:, 2] < 0).all()  # from the viewer towards the display (DACS z)
    vendor = rec.vendor_fixations
    assert vendor is not None
    assert vendor.detector == "Tobii Pro Lab: Tobii I-VT (Fixation)"
    assert len(vendor.start_t_s) == 21
    assert np.all(vendor.end_t_s > vendor.start_t_s)


def test_decimal_comma_is_a_decimal_point(tmp_path: Path) -> None:
    lines = _lines()
    dotted = [lines[0]] + [line.replace(",", ".") for line in lines[1:]]
    a = read_pro_lab_tsv(TSV)
    b = read_pro_lab_tsv(_write(tmp_path, dotted))
    assert a.rays is not None and b.rays is not None
    assert np.array_equal(a.rays, b.rays)


def test_a_header_with_the_micro_sign_names_the_same_columns(tmp_path: Path) -> None:
    lines = _lines()
    assert "\u03bcs]" in lines[0]  # Pro Lab writes the Greek mu
    micro = [lines[0].replace("\u03bc", "\u00b5"), *lines[1:]]
    a = read_pro_lab_tsv(TSV)
    b = read_pro_lab_tsv(_write(tmp_path, micro))
    assert np.array_equal(a.t_s, b.t_s) and len(b) == len(a)


def test_rays_are_visual_angles() -> None:
    """A fixation's samples lie within a degree of each other; saccades move further."""
    rec = read_pro_lab_tsv(TSV)
    assert rec.rays is not None and rec.vendor_fixations is not None
    step = angle_deg(rec.rays[:-1], rec.rays[1:])
    assert np.median(step) < 0.2  # 300 Hz samples during fixations: tenths of a degree
    assert step.max() > 2.0  # saccades


def test_our_ivt_agrees_with_tobii_ivt() -> None:
    """Tobii's I-VT defaults, nothing fitted: F1 >= 0.9 and kappa >= 0.8 on this export."""
    rec = read_pro_lab_tsv(TSV)
    assert rec.rays is not None and rec.vendor_fixations is not None
    ev = detect_ivt(rec.t_s, rec.rays, **IVT_PARAMETERS)
    v = rec.vendor_fixations
    a = agreement(rec.t_s, ev.start_t_s, ev.end_t_s, v.start_t_s, v.end_t_s)
    assert a.f1 >= 0.9
    assert a.kappa >= 0.8


def test_empty_file(tmp_path: Path) -> None:
    empty = tmp_path / "export.tsv"
    empty.write_text("", encoding="utf-8")
    with pytest.raises(InputFileError, match=r"export\.tsv: file is empty"):
        read_pro_lab_tsv(empty)


def test_header_only(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match="has a header but no rows"):
        read_pro_lab_tsv(_write(tmp_path, _lines()[:1]))


def test_missing_columns_are_named(tmp_path: Path) -> None:
    lines = _lines()
    drop = {_column(lines, "Eye position left Z [DACS mm]"), _column(lines, "Validity right")}
    cut = ["\t".join(c for i, c in enumerate(line.split("\t")) if i not in drop) for line in lines]
    with pytest.raises(
        InputFileError,
        match=r"missing columns 'Eye position left Z \[DACS mm\]', 'Validity right' "
        r"\(found 'Recording timestamp \[ms\]', .*\); is it from another version of Tobii Pro Lab",
    ):
        read_pro_lab_tsv(_write(tmp_path, cut))


def test_a_csv_is_not_a_tsv(tmp_path: Path) -> None:
    lines = [line.replace("\t", ";") for line in _lines()]
    with pytest.raises(InputFileError, match="missing columns 'Recording timestamp"):
        read_pro_lab_tsv(_write(tmp_path, lines))


def test_timestamps_not_increasing(tmp_path: Path) -> None:
    lines = _lines()
    k = _column(lines, "Eyetracker timestamp [μs]")
    cells = [line.split("\t") for line in lines]
    samples = [i for i, c in enumerate(cells) if i > 0 and c[k]]
    a, b = samples[10], samples[11]
    cells[a][k], cells[b][k] = cells[b][k], cells[a][k]
    with pytest.raises(
        InputFileError,
        match=rf"timestamps not increasing at row {b + 1} \(.*\); samples are not reordered",
    ):
        read_pro_lab_tsv(_write(tmp_path, ["\t".join(c) for c in cells]))


def test_duplicated_timestamps(tmp_path: Path) -> None:
    lines = _lines()
    k = _column(lines, "Eyetracker timestamp [μs]")
    cells = [line.split("\t") for line in lines]
    samples = [i for i, c in enumerate(cells) if i > 0 and c[k]]
    cells[samples[6]][k] = cells[samples[5]][k]
    with pytest.raises(InputFileError, match=rf"timestamps duplicated at row {samples[6] + 1} "):
        read_pro_lab_tsv(_write(tmp_path, ["\t".join(c) for c in cells]))


def test_a_cell_that_is_not_a_number(tmp_path: Path) -> None:
    lines = _lines()
    k = _column(lines, "Eye position right Z [DACS mm]")
    cells = [line.split("\t") for line in lines]
    cells[3][k] = "near"
    with pytest.raises(
        InputFileError,
        match=r"row 4, column 'Eye position right Z \[DACS mm\]': 'near' is not a number",
    ):
        read_pro_lab_tsv(_write(tmp_path, ["\t".join(c) for c in cells]))


def test_no_valid_eye(tmp_path: Path) -> None:
    lines = _lines()
    cells = [line.split("\t") for line in lines]
    for name in ("Validity left", "Validity right"):
        k = _column(lines, name)
        for row in cells[1:]:
            row[k] = "Invalid" if row[k] else ""
    with pytest.raises(
        InputFileError, match="no usable gaze sample: all 2193 remaining of 2193 samples"
    ):
        read_pro_lab_tsv(_write(tmp_path, ["\t".join(c) for c in cells]))


def test_no_eye_tracker_rows(tmp_path: Path) -> None:
    lines = _lines()
    k = _column(lines, "Sensor")
    kept = [lines[0]] + [line for line in lines[1:] if line.split("\t")[k] == "Mouse"]
    with pytest.raises(InputFileError, match=r"no eye-tracker rows \(no 'Eyetracker timestamp"):
        read_pro_lab_tsv(_write(tmp_path, kept))


def test_folder_without_one_export(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match=r"expected one Tobii Pro Lab data export \(\.tsv\)"):
        read_pro_lab_tsv(tmp_path)


def test_without_the_classification_there_is_no_reference(tmp_path: Path) -> None:
    lines = _lines()
    k = _column(lines, "Eye movement type")
    cut = ["\t".join(c for i, c in enumerate(line.split("\t")) if i != k) for line in lines]
    assert read_pro_lab_tsv(_write(tmp_path, cut)).vendor_fixations is None


def test_an_importer_given_the_export_names_what_it_found() -> None:
    from perception.recordings.neon import read_cloud_timeseries

    with pytest.raises(
        InputFileError, match=r"found a Tobii Pro Lab data export \(\.tsv, screen-based"
    ):
        read_cloud_timeseries(FIXTURE)
