"""Fixation programs: where the person looked on the table, over time.

A fixation program is read from a CSV file with the header ``t,x,y``: ``t`` in
seconds, ``x`` and ``y`` in metres in the table frame (extra columns are ignored;
an empty or ``nan`` cell is a missing sample). Fixations off the table outline are
removed, as the paper does.
"""

from __future__ import annotations

import csv
import math
import re
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.errors import InputFileError
from perception.geometry.table import TableOutline

REQUIRED_COLUMNS = ("t", "x", "y")


@dataclass(frozen=True)
class FixationProgram:
    """Time-ordered fixations on the table plane.

    Attributes:
        t_s: sample times, shape ``(T,)``, seconds, strictly increasing.
        table_xy_m: fixation points, shape ``(T, 2)``, metres, table frame.
        table: the outline they were filtered with.
        source: where they came from (a file path).
        n_rows: rows in the file.
        n_missing: rows dropped as missing (NaN).
        n_off_table: rows dropped as off the table.
        start_s: time of the recording's first sample, seconds, missing and off-table
            samples included (None: the first fixation's).
    """

    t_s: np.ndarray
    table_xy_m: np.ndarray
    table: TableOutline
    source: str
    n_rows: int
    n_missing: int
    n_off_table: int
    start_s: float | None = None

    @property
    def t0_s(self) -> float:
        """When the recording started (``start_s``, else the first fixation's time), s."""
        return float(self.t_s[0]) if self.start_s is None else self.start_s

    def __len__(self) -> int:
        return int(self.t_s.shape[0])


def _parse_float(text: str) -> float:
    text = text.strip()
    if text == "" or text.lower() in ("nan", "na", "null", "none"):
        return math.nan
    return float(text)


def _refuse_camera_import(path: Path) -> None:
    """A scene-camera import has no table-frame fixations: say what is missing and how.

    Raises:
        InputFileError: ``path`` (or the folder it names) is missing and its folder is a
            demo folder of gaze in scene-camera pixels (``gaze_camera.csv``).
    """
    folder = path if path.is_dir() else path.parent
    if (path.is_dir() or not path.exists()) and (folder / "gaze_camera.csv").is_file():
        raise InputFileError(
            "fixation file not found: this demo folder holds gaze in scene-camera pixels "
            "only (gaze_camera.csv); import the recording again with {param} MARKERS.toml "
            "(the tags on the table) to map it onto the table, or import the vendor's "
            "surface export (the neon-surface or pupil-surface importer)",
            path,
            parameter="markers",
        )


def read_fixations(path: str | Path, table: TableOutline) -> FixationProgram:
    """Read a fixation program (see :func:`read_labelled_fixations`)."""
    return read_labelled_fixations(path, table, label_column=None)[0]


def read_labelled_fixations(
    path: str | Path, table: TableOutline, label_column: str | None = "label"
) -> tuple[FixationProgram, np.ndarray | None]:
    """Read a fixation program from a ``t,x,y`` CSV file and keep the on-table samples.

    Timestamps must increase strictly: samples are not reordered (a file out of
    order is rejected, naming the row), because a reordering would hide a
    recording fault.

    Args:
        path: the CSV file, or a demo folder (its ``fixations.csv``, as the importers
            and ``glide simulate`` write it).
        table: the table outline; samples outside it are removed.
        label_column: an optional integer column returned alongside (``label``);
            None: labels are not read.

    Returns:
        The :class:`FixationProgram`, and the integer ``label`` column of the kept
        rows (``None`` if the file has none).

    Raises:
        InputFileError: missing or empty file, missing columns, a value that is not a
            number, no usable sample, timestamps not increasing, or coordinates that
            look like the wrong unit (pixels, centimetres).
    """
    from perception.io.input_files import MAX_CSV_BYTES, read_input_text

    path = Path(path)
    _refuse_camera_import(path)
    if path.is_dir():  # a demo folder
        if not (path / DEMO_FIXATIONS).is_file():
            raise InputFileError(
                f"a folder without {DEMO_FIXATIONS}: give the fixation file (t,x,y) or a "
                "demo folder holding one",
                path,
            )
        path = path / DEMO_FIXATIONS
    text = read_input_text(path, "fixation file", MAX_CSV_BYTES)
    first, _, body = text.partition("\n")
    body = body.rstrip("\n")
    # the bulk parse declines \r line ends and blank lines itself (a character it does
    # not read, a row without cells)
    bulk_ok = first.strip() != ""
    lines = [first] if bulk_ok else [ln for ln in text.splitlines() if ln.strip()]
    if not lines:
        raise InputFileError("fixation file is empty", path)
    reader = csv.reader(lines)
    try:
        header = [h.strip().lower() for h in next(reader)]
    except csv.Error as err:
        raise InputFileError(f"not a readable CSV file ({err})", path) from err
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise InputFileError(
            f"missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)} "
            f"(header is '{','.join(header)}'; expected t,x,y: seconds, metres)",
            path,
        )
    cols = [header.index(c) for c in REQUIRED_COLUMNS]
    if DURATION_COLUMN in header:  # one row per fixation, or per sample with 0
        cols.append(header.index(DURATION_COLUMN))
    label_col = header.index(label_column) if label_column in header else None
    bulk = _parse_bulk(body, len(header), cols, label_col) if bulk_ok else None
    if bulk is None and bulk_ok:  # the rows one by one after all
        lines = [ln for ln in text.splitlines() if ln.strip()]
        reader = csv.reader(lines)
        next(reader)
    # row by row when the bulk parse declines: blank cells, quotes, bad values (named
    # by their row), ragged rows
    try:
        data, labels_all = bulk if bulk is not None else _parse_rows(reader, cols, label_col, path)
    except csv.Error as err:  # a field over the csv module's limit, a stray quote
        raise InputFileError(f"not a readable CSV file ({err})", path) from err
    n_rows = data.shape[0]
    if n_rows == 0:
        raise InputFileError("fixation file has a header but no samples", path)
    durations = data[:, 3] if data.shape[1] > 3 else None
    program, on = _program(data[:, 0], data[:, 1:3], table, str(path), 2, durations)
    labels = labels_all[on] if labels_all is not None else None
    return program, labels


def fixations_from_arrays(
    t_s: np.ndarray, table_xy_m: np.ndarray, table: TableOutline, source: str = "<array>"
) -> FixationProgram:
    """A fixation program from arrays, checked as a file is.

    Args:
        t_s: sample times, shape ``(T,)``, seconds, strictly increasing.
        table_xy_m: points, shape ``(T, 2)``, metres, table frame (NaN: missing).
        table: the table outline; samples outside it are removed.
        source: a name for messages.

    Raises:
        InputFileError: wrong shapes, no usable sample, timestamps not increasing, or
            values that look like the wrong unit.
    """
    t = np.asarray(t_s, dtype=float)
    xy = np.asarray(table_xy_m, dtype=float)
    if t.ndim != 1 or xy.ndim != 2 or xy.shape != (t.shape[0], 2):
        raise InputFileError(
            f"expected t of shape (T,) and x,y of shape (T, 2), got {t.shape} and {xy.shape}",
            source,
        )
    if t.shape[0] == 0:
        raise InputFileError("no samples", source)
    return _program(t, xy, table, source, first_row=0)[0]


def _program(
    t_s: np.ndarray,
    xy: np.ndarray,
    table: TableOutline,
    source: str,
    first_row: int,
    durations: np.ndarray | None = None,
) -> tuple[FixationProgram, np.ndarray]:
    """Check samples and keep those on the table; ``first_row``: the number of sample 0.

    ``durations``: the file's ``duration`` column, shape ``(T,)``, if it has one.
    Returns the program and the mask of kept samples, shape ``(T,)``.
    """
    path = source
    valid = np.isfinite(t_s) & np.isfinite(xy).all(axis=1)
    n_missing = int((~valid).sum())
    if not valid.any():
        raise InputFileError(f"all {t_s.shape[0]} samples are missing (NaN)", path)
    t_valid = t_s[valid]
    steps = np.diff(t_valid)
    if not (steps > 0).all():
        rows_valid = np.flatnonzero(valid) + first_row  # row numbers (the header is row 1)
    if (steps == 0).any():
        i = int(np.argmax(steps == 0))
        raise InputFileError(
            f"duplicate timestamp t={t_valid[i]:g} at rows {rows_valid[i]} and "
            f"{rows_valid[i + 1]}; each sample needs its own time",
            path,
        )
    if (steps < 0).any():
        i = int(np.argmax(steps < 0))
        raise InputFileError(
            f"timestamps not increasing at row {rows_valid[i + 1]} (t={t_valid[i + 1]:g} after "
            f"{t_valid[i]:g} at row {rows_valid[i]}); samples are not reordered: sort the "
            "file by t",
            path,
        )
    median_step = float(np.median(steps)) if steps.size else 0.0
    fixation_s = _median_fixation(durations, valid)
    if fixation_s is not None:  # one row per fixation
        if fixation_s > MAX_MEDIAN_FIXATION:
            raise InputFileError(
                f"fixation durations look like milliseconds (median {fixation_s:g}); "
                "duration and t must be in seconds",
                path,
            )
        # rows a fixation apart (0.1-10 s): a hundred samples' steps and more
        unit = _time_unit(median_step / 100.0, float(np.max(np.abs(t_valid))))
    else:
        unit = _time_unit(median_step, float(np.max(np.abs(t_valid))))
    if unit is not None:
        raise InputFileError(
            f"timestamps look like {unit} (median step {median_step:g}); t must be in seconds",
            path,
        )
    on = table.contains(xy) & valid
    n_off = int((valid & ~on).sum())
    if not on.any() or on.sum() < 0.5 * valid.sum():
        spread = float(np.median(np.linalg.norm(xy[valid] - np.asarray(table.centre_m), axis=1)))
        if spread > 5 * table.d_max_m:
            raise InputFileError(
                f"coordinates look like the wrong unit: median distance from the table "
                f"centre is {spread:g} but the table ({table.describe()}) spans "
                f"{table.d_max_m:g} m; x,y must be metres (pixels or centimetres?)",
                path,
                parameter=table.parameter,
            )
        if not on.any():
            raise InputFileError(
                f"none of the {int(valid.sum())} samples lies on the table ({table.describe()})",
                path,
                parameter=table.parameter,
            )
    program = FixationProgram(
        t_s=t_s[on],  # boolean indexing copies: the program owns its arrays
        table_xy_m=xy[on],
        table=table,
        source=str(path),
        n_rows=int(t_s.shape[0]),
        n_missing=n_missing,
        n_off_table=n_off,
        start_s=float(np.min(t_s[np.isfinite(t_s)])),
    )
    return program, on


def _median_fixation(durations: np.ndarray | None, valid: np.ndarray) -> float | None:
    """The median ``duration`` of rows that are fixations (> 0), if most rows are.

    ``durations``: shape ``(T,)``; ``valid``: the rows with a time and a position.
    ``None``: no duration column, or rows of samples (duration 0 or empty).
    """
    if durations is None:
        return None
    d = durations[valid]
    positive = d[np.isfinite(d) & (d > 0)]
    if positive.size < 0.5 * d.size or positive.size == 0:
        return None
    return float(np.median(positive))


def _time_unit(median_step: float, largest: float) -> str | None:
    """The unit timestamps seem to be in, if not seconds (``None``: seconds).

    Trackers sample at 30-1,000 Hz: a median step of 1-50 ms. In milliseconds it
    reads 1-50; in microseconds 1e3-5e4; in nanoseconds 1e6-5e7 (and nanosecond
    clocks, such as Neon's, count from 1970: values near 1e18).
    """
    if median_step >= 1e5 or largest >= 1e14:
        return "nanoseconds"
    if median_step >= 200.0:
        return "microseconds"
    if median_step > 1.0:
        return "milliseconds"
    return None


#: A demo folder's fixation file.
DEMO_FIXATIONS = "fixations.csv"

#: The column of a fixation's duration (s) in files of one row per fixation.
DURATION_COLUMN = "duration"

#: The longest plausible median fixation (s): a median of 20 is milliseconds.
MAX_MEDIAN_FIXATION = 20.0

#: The characters the bulk parser reads (digits, signs, exponents, nan); a file with
#: any other goes row by row.
_BULK_BYTES = b"0123456789.eE+-, \tnaN\n"

#: A cell of spaces or tabs only.
_BLANK_CELL = re.compile(r"(?:^|[,\n])[ \t]+(?=[,\n]|$)")


def _parse_bulk(
    body: str, n_cols: int, cols: list[int], label_col: int | None
) -> tuple[np.ndarray, np.ndarray | None] | None:
    """All rows at once in numpy's C number parser, or ``None`` if the file needs care.

    ``body``: the file after its header line, one row per line. Only files
    whose every row has ``n_cols`` plain numeric cells are read here (the values are
    those ``float`` gives cell by cell); anything else (a blank cell, a quote, a word,
    a ragged row, a label that is not a whole number) returns ``None`` and the
    row-by-row reader reads the file and names the faulty row.
    """
    if not body:
        return None
    try:  # deleting the allowed bytes leaves nothing: 10x faster than a regex search
        encoded = body.encode("ascii")
    except UnicodeEncodeError:
        return None
    if encoded.translate(None, _BULK_BYTES):
        return None
    # every row exactly n_cols cells: a long row before a short one must not shift cells
    raw_bytes = np.frombuffer(encoded, dtype=np.uint8)
    commas = np.flatnonzero(raw_bytes == ord(","))
    line_ends = np.flatnonzero(raw_bytes == ord("\n"))
    per_row = np.diff(np.concatenate(([0], np.searchsorted(commas, line_ends), [commas.size])))
    if (per_row != n_cols - 1).any():
        return None
    # numpy reads a cell of spaces as -1.0 (the row-by-row reader: a missing sample)
    if (" " in body or "\t" in body) and _BLANK_CELL.search(body):
        return None
    n_rows = body.count("\n") + 1
    flat_text = body.replace("\n", ",")
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)  # a partial read: refuse
        try:
            flat = np.fromstring(flat_text, dtype=float, sep=",")
        except (ValueError, DeprecationWarning):
            return None
    if flat.size != n_rows * n_cols:
        return None
    table = flat.reshape(n_rows, n_cols)
    data = table if cols == list(range(n_cols)) else np.ascontiguousarray(table[:, cols])
    labels = None
    if label_col is not None:
        raw = table[:, label_col]
        if not (np.isfinite(raw).all() and (np.abs(raw) <= 2**31).all()):
            return None  # the row-by-row parse names the bad label
        if (raw != np.trunc(raw)).any():
            return None  # a label of 1.5: the row-by-row parse refuses it
        labels = raw.astype(np.int64)  # whole numbers, as int(float(cell))
    return data, labels


def _parse_rows(
    reader: Iterator[list[str]], cols: list[int], label_col: int | None, path: Path
) -> tuple[np.ndarray, np.ndarray | None]:
    """Rows one by one with the csv module; a bad cell is an error naming its row."""
    labels_raw: list[int] = []
    rows: list[tuple[float, ...]] = []
    for row_no, row in enumerate(reader, start=2):
        try:
            values = tuple(_parse_float(row[c]) if c < len(row) else math.nan for c in cols)
        except ValueError:
            bad = next(row[c] for c in cols if c < len(row) and not _is_number(row[c]))
            raise InputFileError(f"row {row_no}: '{bad}' is not a number", path) from None
        rows.append(values)
        if label_col is not None:
            try:
                label = float(row[label_col])
                if label != int(label) or abs(label) > 2**31:
                    raise ValueError(label)
                labels_raw.append(int(label))
            except (ValueError, IndexError, OverflowError):
                raise InputFileError(
                    f"row {row_no}: label '{row[label_col] if label_col < len(row) else ''}' "
                    "is not an integer",
                    path,
                ) from None
    data = np.asarray(rows, dtype=float).reshape(len(rows), len(cols))
    labels = np.asarray(labels_raw, dtype=np.int64) if label_col is not None else None
    return data, labels


def _is_number(text: str) -> bool:
    try:
        _parse_float(text)
    except ValueError:
        return False
    return True


def write_fixations_csv(
    path: str | Path, t_s: np.ndarray, table_xy_m: np.ndarray, labels: np.ndarray | None = None
) -> None:
    """Write a ``t,x,y[,label]`` fixation file atomically (NaN rows stay as ``nan``).

    Args:
        path: destination.
        t_s: times, shape ``(T,)``, seconds.
        table_xy_m: points, shape ``(T, 2)``, metres.
        labels: optional integer label per row, shape ``(T,)``.
    """
    from perception.io.output_files import atomic_write_text

    lines = ["t,x,y" + (",label" if labels is not None else "")]
    lab = labels.tolist() if labels is not None else None
    for i, (t, (x, y)) in enumerate(zip(t_s.tolist(), table_xy_m.tolist(), strict=True)):
        line = f"{t:.4f},{x:.5f},{y:.5f}"
        if lab is not None:
            line += f",{lab[i]}"
        lines.append(line)
    atomic_write_text(path, "\n".join(lines) + "\n")
