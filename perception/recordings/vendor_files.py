"""Reading eye-tracker vendors' files: their CSV tables, and which export a folder is.

Shared by the vendor readers (:mod:`perception.recordings.pupil_core`,
:mod:`perception.recordings.neon`,
:mod:`perception.recordings.tobii`) so that every bad file is reported the same way: one line
naming the file and the problem.
"""

from __future__ import annotations

import csv
import math
import unicodedata
from pathlib import Path

import numpy as np

from perception.errors import InputFileError


def describe_folder(path: Path) -> str:
    """What kind of eye-tracker export a folder looks like, in words (for messages).

    Args:
        path: a folder.

    Returns:
        e.g. ``"a Neon/Invisible Cloud timeseries export (gaze.csv in scene pixels)"``.
    """
    if not path.is_dir():
        return "a file" if path.exists() else "nothing"
    names = {p.name for p in path.iterdir()}
    gaze_header = csv_header(path / "gaze.csv") if "gaze.csv" in names else []
    if "gaze detected on surface" in gaze_header:
        return "a Marker Mapper export (gaze.csv on a surface)"
    if "gaze x [px]" in gaze_header:
        return "a Neon/Invisible Cloud timeseries export (gaze.csv in scene pixels)"
    if "gaze_positions.csv" in names:
        return "a Pupil Player raw export (gaze_positions.csv)"
    if any(n.startswith("gaze_positions_on_surface_") for n in names) or (
        (path / "surfaces").is_dir()
        and any(
            p.name.startswith("gaze_positions_on_surface_") for p in (path / "surfaces").iterdir()
        )
    ):
        return "a Pupil Player surface export (gaze_positions_on_surface_<name>.csv)"
    if "info.json" in names and any(n.startswith("gaze") and n.endswith(".raw") for n in names):
        return "a Neon native recording (gaze ps1.raw)"
    if "gazedata.gz" in names:
        return "a Tobii Pro Glasses 3 recording (gazedata.gz)"
    if "livedata.json.gz" in names or (path / "segments").is_dir():
        return "a Tobii Pro Glasses 2 recording (livedata.json.gz)"
    headers = [tsv_header(path / n) for n in sorted(names) if n.endswith(".tsv")]
    if any(all(c in h for c in ("Gaze point X [MCS px]", "Gaze point Y [MCS px]"))
           and "Eye position left X [DACS mm]" not in h for h in headers):  # fmt: skip
        return "a Tobii Pro Lab data export of a Glasses recording (.tsv)"
    if any("Eyetracker timestamp [μs]" in h for h in headers):
        return "a Tobii Pro Lab data export (.tsv, screen-based: not importable)"
    if "info.player.json" in names:
        return "a Pupil Capture recording folder (not exported; export it in Pupil Player)"
    if not names:
        return "an empty folder"
    shown = ", ".join(sorted(names)[:4])
    return f"a folder holding {shown}{', ...' if len(names) > 4 else ''}"


def require_folder(path: Path, expected: str) -> None:
    """Refuse a path that is not a folder.

    Raises:
        InputFileError: ``path`` is missing or a file.
    """
    if not path.exists():
        raise InputFileError(f"not found (expected {expected})", path)
    if not path.is_dir():
        raise InputFileError(f"is a file; expected {expected} (a folder)", path)


def export_folder(path: str | Path, expected: str) -> Path:
    """The export folder a path names: the folder itself, or the folder of a file in it.

    A file of the export (``gaze.csv``, ``info.json``, ...) stands for its folder, so
    every importer takes the folder or any of its files.

    Raises:
        InputFileError: ``path`` does not exist.
    """
    p = Path(path)
    if p.is_file():
        return p.parent
    require_folder(p, expected)
    return p


def require_file(path: Path, folder_expected: str) -> None:
    """Refuse a missing file, saying what the folder looks like instead.

    Raises:
        InputFileError: ``path`` does not exist (naming what its folder holds).
    """
    if not path.is_file():
        found = describe_folder(path.parent)
        raise InputFileError(f"missing: expected {folder_expected}, found {found}", path)


def tsv_header(path: Path) -> list[str]:
    """The header cells of a tab-separated file ([] if unreadable or not a file)."""
    if not path.is_file():
        return []
    try:
        with path.open(encoding="utf-8-sig", newline="") as handle:
            first = next(csv.reader(handle, delimiter="\t"), [])
    except (OSError, UnicodeDecodeError, csv.Error):
        return []
    return [unicodedata.normalize("NFKC", h.strip()) for h in first]


def csv_header(path: Path) -> list[str]:
    """The stripped header cells of a CSV file ([] if unreadable, empty or not a file)."""
    if not path.is_file():  # a folder, or a FIFO that would block the open
        return []
    try:
        with path.open(encoding="utf-8-sig", newline="") as handle:
            first = next(csv.reader(handle), [])
    except (OSError, UnicodeDecodeError):
        return []
    return [h.strip() for h in first]


def read_csv_table(
    path: Path, required: list[str], software: str, delimiter: str = ","
) -> dict[str, list[str]]:
    """Read a CSV file with a header into columns of strings.

    Args:
        path: the file.
        required: columns that must be present.
        software: the software that writes the file, for the message on a wrong header.
        delimiter: the cell separator (a tab for a TSV file).

    Returns:
        column name -> cells (all columns of the file).

    Raises:
        InputFileError: missing, not UTF-8, empty, missing columns (naming them and
            the ones found), or no data rows.
    """
    if not path.is_file():
        raise InputFileError("file not found", path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as err:
        raise InputFileError("not UTF-8 text (is it a CSV file?)", path) from err
    rows = list(
        csv.reader((line for line in text.splitlines() if line.strip()), delimiter=delimiter)
    )
    if not rows:
        raise InputFileError("file is empty", path)
    # NFKC: a header written with the micro sign (U+00B5) names the same column as one
    # with the Greek mu (U+03BC) that Tobii Pro Lab writes in "[μs]"
    header = [unicodedata.normalize("NFKC", h.strip()) for h in rows[0]]
    missing = [c for c in required if c not in header]
    if missing:
        found = ", ".join(f"'{h}'" for h in header[:8]) + (", ..." if len(header) > 8 else "")
        raise InputFileError(
            f"missing column{'s' if len(missing) > 1 else ''} "
            f"{', '.join(repr(m) for m in missing)} (found {found}); "
            f"is it from another version of {software}?",
            path,
        )
    body = rows[1:]
    if not body:
        raise InputFileError("has a header but no rows", path)
    width = len(header)
    # one transposition of the padded rows (short rows end in empty cells), not a pass per cell
    padded = [row[:width] + [""] * (width - len(row)) for row in body]
    columns: dict[str, list[str]] = {h: [] for h in header}
    for h, cells in zip(header, zip(*padded, strict=True), strict=True):
        columns[h].extend(c.strip() for c in cells)
    return columns


def float_column(cells: list[str], name: str, path: Path, first_row: int = 2) -> np.ndarray:
    """A column of numbers (empty, ``nan`` and ``None`` cells are NaN).

    Raises:
        InputFileError: a cell that is not a number, naming its row and column.
    """
    out = np.empty(len(cells))
    for i, cell in enumerate(cells):
        if cell == "" or cell.lower() in ("nan", "none", "null", "na"):
            out[i] = math.nan
            continue
        try:
            out[i] = float(cell)
        except ValueError:
            raise InputFileError(
                f"row {i + first_row}, column '{name}': '{cell}' is not a number", path
            ) from None
    return out


def int_column(cells: list[str], name: str, path: Path, first_row: int = 2) -> np.ndarray:
    """A column of integers (nanosecond timestamps: kept exact, not through float).

    Raises:
        InputFileError: an empty cell or one that is not an integer, naming its row.
    """
    out = np.empty(len(cells), dtype=np.int64)
    for i, cell in enumerate(cells):
        try:
            out[i] = int(cell)
        except ValueError:
            raise InputFileError(
                f"row {i + first_row}, column '{name}': '{cell}' is not an integer", path
            ) from None
    return out


def bool_column(cells: list[str], name: str, path: Path, first_row: int = 2) -> np.ndarray:
    """A column of booleans (``True``/``False``, ``1``/``0``; empty is False).

    Raises:
        InputFileError: a cell that is not a boolean, naming its row.
    """
    out = np.zeros(len(cells), dtype=bool)
    for i, cell in enumerate(cells):
        low = cell.lower()
        if low in ("true", "1", "1.0", "yes"):
            out[i] = True
        elif low not in ("false", "0", "0.0", "no", ""):
            raise InputFileError(
                f"row {i + first_row}, column '{name}': '{cell}' is not True or False", path
            )
    return out
