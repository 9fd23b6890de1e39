"""The bulk CSV parse gives what the row-by-row reader gives, and declines what needs it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.paths import ROOT

import perception.fixations.program as fixations
from perception.errors import InputFileError
from perception.fixations.program import FixationProgram, read_labelled_fixations
from perception.geometry.table import CircleTable

TABLE = CircleTable(0.6)


Read = tuple[FixationProgram, np.ndarray | None]


def both(path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[Read, Read]:
    fast = read_labelled_fixations(path, TABLE)
    with monkeypatch.context() as m:
        m.setattr(fixations, "_parse_bulk", lambda *_: None)
        slow = read_labelled_fixations(path, TABLE)
    return fast, slow


def assert_same(a: Read, b: Read) -> None:
    (pa, la), (pb, lb) = a, b
    np.testing.assert_array_equal(pa.t_s, pb.t_s)
    np.testing.assert_array_equal(pa.table_xy_m, pb.table_xy_m)
    assert (pa.n_rows, pa.n_missing, pa.n_off_table, pa.start_s) == (
        pb.n_rows,
        pb.n_missing,
        pb.n_off_table,
        pb.start_s,
    )
    if la is None:
        assert lb is None
    else:
        np.testing.assert_array_equal(la, lb)


@pytest.mark.parametrize("demo", ["tower-5", "sort-6"])
def test_bulk_parse_matches_row_by_row_on_examples(
    demo: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = ROOT / "examples" / demo / "fixations.csv"
    assert (
        fixations._parse_bulk(path.read_text().partition("\n")[2].rstrip("\n"), 4, [0, 1, 2], 3)
        is not None
    )
    assert_same(*both(path, monkeypatch))


def test_bulk_parse_labels_nan_tokens_spacing_and_extra_columns(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "f.csv"
    path.write_text(
        "conf,t,x,y,label\n0.9,0.0,0.1,0.2,3\n0.8, 0.1 ,NaN,0.2,-1.0\n"
        "1,0.2,\t0.15,-0.05,2\n1,0.3,5.0,5.0,-2\n1,3.5e-1,0.1,0.1,0\n"
    )
    fast, slow = both(path, monkeypatch)
    assert_same(fast, slow)
    program, labels = fast
    assert program.n_missing == 1 and program.n_off_table == 1
    assert labels is not None and labels.tolist() == [3, 2, 0]


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("0.0,0.1,0.1\n0.1,,0.1\n0.2,0.1,oops\n", r"row 4: 'oops' is not a number"),
        ('0.0,0.1,0.1\n"0.1",0.1,0.1\n0.2,0x10,0.1\n', r"row 4: '0x10' is not a number"),
        ("0.0,0.1,0.1\n0.1,0.1\n0.2,0.1,1..0\n", r"row 4: '1\.\.0' is not a number"),
        ("0.0,0.1,0.1\n0.1,0.1,0.1\u00b5\n", r"row 3: '0\.1\u00b5' is not a number"),
    ],
)
def test_files_the_bulk_parse_declines_keep_row_numbered_errors(
    tmp_path: Path, body: str, message: str
) -> None:
    path = tmp_path / "f.csv"
    path.write_text("t,x,y\n" + body)
    assert fixations._parse_bulk(body.rstrip("\n"), 3, [0, 1, 2], None) is None
    with pytest.raises(InputFileError, match=message):
        read_labelled_fixations(path, TABLE)


def test_cells_float_reads_but_the_bulk_parse_does_not_go_row_by_row(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    body = "0.0,0.1,0.1\n0.1,inf,0.1\n0.2,0.1,0.1_0\n"
    path = tmp_path / "f.csv"
    path.write_text("t,x,y\n" + body)
    assert fixations._parse_bulk(body.rstrip("\n"), 3, [0, 1, 2], None) is None
    fast, slow = both(path, monkeypatch)
    assert_same(fast, slow)
    assert fast[0].n_missing == 1 and fast[0].table_xy_m[-1].tolist() == [0.1, 0.1]


@pytest.mark.parametrize("cell", [" ", "\t", "  \t"])
def test_a_cell_of_spaces_is_a_missing_sample_not_minus_one(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, cell: str
) -> None:
    # numpy's bulk parse reads such a cell as -1.0; it must decline it
    body = f"0.0,0.1,0.1\n0.1,{cell},0.1\n0.2,0.1, 0.1\n"
    path = tmp_path / "f.csv"
    path.write_text("t,x,y\n" + body)
    assert fixations._parse_bulk(body.rstrip("\n"), 3, [0, 1, 2], None) is None
    fast, slow = both(path, monkeypatch)
    assert_same(fast, slow)
    assert fast[0].n_missing == 1 and -1.0 not in fast[0].table_xy_m


@pytest.mark.parametrize(
    "text",
    [
        "t,x,y\r\n0.0,0.1,0.1\r\n0.1,0.1,0.1\r\n",  # Windows line ends
        "t,x,y\n0.0,0.1,0.1\n\n0.1,0.1,0.1\n  \n0.2,0.1,0.1\n",  # blank lines
    ],
)
def test_line_ends_and_blank_lines_read_as_row_by_row(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, text: str
) -> None:
    path = tmp_path / "f.csv"
    path.write_bytes(text.encode())
    fast, slow = both(path, monkeypatch)
    assert_same(fast, slow)
    assert fast[0].n_rows == text.count("0.1,0.1")


def test_non_integer_label_declined_by_bulk_and_named(tmp_path: Path) -> None:
    path = tmp_path / "f.csv"
    path.write_text("t,x,y,label\n0.0,0.1,0.1,1\n0.1,0.1,0.1,nan\n")
    with pytest.raises(InputFileError, match=r"row 3: label 'nan' is not an integer"):
        read_labelled_fixations(path, TABLE)


def test_ragged_rows_do_not_shift_cells_between_rows(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # one extra cell then one missing: the cell count adds up, the rows do not
    path = tmp_path / "ragged.csv"
    path.write_text("t,x,y\n0.0,0.10,0.10,0.12\n0.2,0.11\n0.3,0.12,0.12\n")
    assert (
        fixations._parse_bulk("0.0,0.10,0.10,0.12\n0.2,0.11\n0.3,0.12,0.12", 3, [0, 1, 2], None)
        is None
    )
    fast, slow = both(path, monkeypatch)
    assert_same(fast, slow)
    np.testing.assert_array_equal(fast[0].t_s, [0.0, 0.3])  # the short row has no y: missing


def test_a_fractional_label_is_refused_as_row_by_row(tmp_path: Path) -> None:
    path = tmp_path / "labels.csv"
    path.write_text("t,x,y,label\n0.0,0.1,0.1,0\n0.1,0.1,0.1,1.5\n")
    with pytest.raises(InputFileError, match=r"labels\.csv: row 3: label '1\.5' is not an integer"):
        read_labelled_fixations(path, TABLE)
