"""Reader of a Tobii Pro Lab "Data export" TSV (screen-based trackers), with Tobii's fixations.

Tobii Pro Lab's *Data export* (Analyze > Data export, "Single standard file (.tsv)") writes
one tab-separated row per sample of each sensor and per event, with the columns the user
ticked. Column names carry their unit or coordinate system in brackets (Pro Lab 1.1xx
and later): ``Recording timestamp [ms]``, ``Eyetracker timestamp [μs]``, ``Sensor``
(``Eye Tracker``, ``Mouse``, ... ; event rows have none), ``Validity left/right``
(``Valid``/``Invalid``), ``Eye position left X [DACS mm]`` (and Y, Z, right), ``Gaze point
left X [DACS mm]`` (and Y, right), ``Gaze point X [DACS px]``, and the fixation filter's
classification of every sample: ``Eye movement type`` (``Fixation``, ``Saccade``,
``Unclassified``, ``EyesNotFound``), ``Eye movement type index`` (numbered per type),
``Eye movement event duration [ms]``, with the filter's name in ``Recording Fixation
filter name`` (``Tobii I-VT (Fixation)`` for the default). Numbers are written in the
exporting computer's locale: a decimal comma (``559,9``) is read as a decimal point.

DACS, the display area coordinate system: origin at the display area's top-left corner,
x right, y down, z towards the viewer, millimetres. A gaze ray goes from the eye position
to the gaze point on the display (z = 0), which is how Tobii's I-VT measures the visual
angle between samples. Eyes are combined as the filter's default eye selection
("Average"): the mean of both eyes where both are valid, else the valid one. Samples
with neither eye valid are dropped as ``"invalid"``.

This is a screen-based recording: its gaze is on a display, not in a scene camera or on
a table, so it is read for the fixation detectors and their agreement with Tobii's own
classification (``benchmarks/bench_fixation_detection.py``), not imported into a demo
folder.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from perception.errors import InputFileError
from perception.io.input_files import check_input_file
from perception.recordings.recording import (
    Recording,
    VendorFixations,
    check_timestamps,
    keep_samples,
)
from perception.recordings.vendor_files import read_csv_table

logger = logging.getLogger(__name__)

SOFTWARE = "Tobii Pro Lab (Data export, .tsv)"
T_MS = "Recording timestamp [ms]"
T_US = "Eyetracker timestamp [μs]"
MOVEMENT = "Eye movement type"
MOVEMENT_INDEX = "Eye movement type index"
FILTER = "Recording Fixation filter name"
#: The latest first-sample time accepted (ms; 10^10 ms is about 116 days).
MAX_START_MS = 1e10


def _eye_columns(eye: str) -> list[str]:
    return [
        f"Validity {eye}",
        *(f"Eye position {eye} {c} [DACS mm]" for c in "XYZ"),
        *(f"Gaze point {eye} {c} [DACS mm]" for c in "XY"),
    ]


REQUIRED = [
    T_MS,
    T_US,
    "Gaze point X [DACS px]",
    "Gaze point Y [DACS px]",
    *_eye_columns("left"),
    *_eye_columns("right"),
]


def _numbers(cells: list[str], name: str, path: Path, rows: np.ndarray) -> np.ndarray:
    """A column of decimal numbers in either locale (``559,9`` or ``559.9``; empty: NaN).

    Raises:
        InputFileError: a cell that is not a number, naming its row (``rows``) and column.
    """
    out = np.full(len(cells), np.nan)
    for i, cell in enumerate(cells):
        if cell:
            try:
                out[i] = float(cell.replace(",", "."))
            except ValueError:
                raise InputFileError(
                    f"row {int(rows[i])}, column '{name}': '{cell}' is not a number", path
                ) from None
    return out


def _integers(cells: list[str], name: str, path: Path, rows: np.ndarray) -> np.ndarray:
    """A column of integers (microsecond timestamps, kept exact).

    Raises:
        InputFileError: a cell that is not an integer, naming its row and column.
    """
    out = np.empty(len(cells), dtype=np.int64)
    for i, cell in enumerate(cells):
        try:
            out[i] = int(cell)
        except (ValueError, OverflowError):
            raise InputFileError(
                f"row {int(rows[i])}, column '{name}': '{cell}' is not an integer", path
            ) from None
    return out


def _eye(
    columns: dict[str, list[str]], eye: str, path: Path, rows: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """One eye's validity and its unit gaze ray in DACS, shape ``(N,)`` and ``(N, 3)``."""
    validity = columns[f"Validity {eye}"]
    bad = sorted({v for v in validity if v not in ("Valid", "Invalid", "")})
    if bad:
        raise InputFileError(
            f"column 'Validity {eye}' holds {bad[0]!r} (expected Valid or Invalid)", path
        )
    valid = np.array([v == "Valid" for v in validity])
    eye_names = [f"Eye position {eye} {c} [DACS mm]" for c in "XYZ"]
    gaze_names = [f"Gaze point {eye} {c} [DACS mm]" for c in "XY"]
    eye_mm = np.column_stack([_numbers(columns[k], k, path, rows) for k in eye_names])
    gaze_xy = np.column_stack([_numbers(columns[k], k, path, rows) for k in gaze_names])
    gaze_mm = np.column_stack([gaze_xy, np.zeros(len(gaze_xy))])
    ray = gaze_mm - eye_mm
    with np.errstate(over="ignore", invalid="ignore"):
        length = np.linalg.norm(ray, axis=1)
    valid &= np.isfinite(length) & (length > 0)
    return valid, ray


def _vendor_fixations(
    columns: dict[str, list[str]], t_s: np.ndarray, path: Path, rows: np.ndarray
) -> VendorFixations | None:
    """Tobii's fixations: first to last sample of each ``Fixation`` index."""
    if MOVEMENT not in columns or MOVEMENT_INDEX not in columns:
        return None
    kinds = columns[MOVEMENT]
    is_fix = np.array([k == "Fixation" for k in kinds])
    if not is_fix.any():
        return VendorFixations(np.zeros(0), np.zeros(0), _filter_name(columns))
    cells = [c for c, f in zip(columns[MOVEMENT_INDEX], is_fix, strict=True) if f]
    index = _integers(cells, MOVEMENT_INDEX, path, rows[is_fix])
    t_fix = t_s[is_fix]
    # per fixation index its first and last sample time, in one sort (not a pass per index)
    _, group = np.unique(index, return_inverse=True)
    by_index = np.lexsort((t_fix, group))
    first = np.flatnonzero(np.diff(group[by_index], prepend=-1))
    last = np.append(first[1:] - 1, by_index.size - 1)
    start = t_fix[by_index[first]]
    end = t_fix[by_index[last]]
    if (np.diff(start) <= 0).any():
        raise InputFileError(f"column '{MOVEMENT_INDEX}': fixations not numbered in time", path)
    return VendorFixations(start, end, _filter_name(columns))


def _filter_name(columns: dict[str, list[str]]) -> str:
    names = {n for n in columns.get(FILTER, []) if n}
    return "Tobii Pro Lab: " + (", ".join(sorted(names)) if names else "filter not exported")


def read_pro_lab_tsv(path: str | Path) -> Recording:
    """Read the eye-tracker samples and Tobii's classification of a Pro Lab data export.

    Args:
        path: the ``.tsv`` file, or a folder holding exactly one.

    Returns:
        A recording with ``gaze_px`` in display pixels (``Gaze point X/Y [DACS px]``; NaN
        where the export has none),
        ``rays`` from the (averaged) eye position to the gaze point in DACS (x right, y
        down, z towards the viewer), times in seconds on Pro Lab's recording clock, and
        ``vendor_fixations`` from ``Eye movement type`` (None if not exported). Rows of
        other sensors and events are skipped; eye-tracker samples without a valid eye
        are dropped as ``"invalid"``.

    Raises:
        InputFileError: not a file, empty, missing columns (naming them and the ones
            found), a cell that is not a number, eye-tracker timestamps not increasing,
            or no valid sample.
    """
    p = Path(path)
    if p.is_dir():
        found = sorted(p.glob("*.tsv"))
        if len(found) != 1:
            raise InputFileError(
                f"expected one Tobii Pro Lab data export (.tsv), found {len(found)}", p
            )
        p = found[0]
    file = check_input_file(p, "Tobii Pro Lab data export")
    all_columns = read_csv_table(file, REQUIRED, SOFTWARE, delimiter="\t")
    stamps = all_columns[T_US]
    is_sample = np.array([s != "" for s in stamps])
    if "Sensor" in all_columns:
        is_sample &= np.array([s == "Eye Tracker" for s in all_columns["Sensor"]])
    if not is_sample.any():
        raise InputFileError(f"no eye-tracker rows (no '{T_US}' values)", file)
    rows = np.flatnonzero(is_sample) + 2
    columns = {
        k: [c for c, s in zip(v, is_sample, strict=True) if s] for k, v in all_columns.items()
    }
    t_us = _integers(columns[T_US], T_US, file, rows)
    check_timestamps(t_us, file, row_numbers=rows)
    t0_ms = _numbers(columns[T_MS][:1], T_MS, file, rows[:1])[0]
    if not np.isfinite(t0_ms):
        t0_ms = 0.0
    if not 0.0 <= t0_ms <= MAX_START_MS:
        raise InputFileError(
            f"row {int(rows[0])}, column '{T_MS}': {t0_ms!r} ms is not a time in a recording", file
        )
    t_s = (t_us - t_us[0]) / 1e6 + t0_ms / 1e3
    check_timestamps(t_s, file, row_numbers=rows)  # ints too far apart to stay distinct as s
    valid_l, ray_l = _eye(columns, "left", file, rows)
    valid_r, ray_r = _eye(columns, "right", file, rows)
    n = len(t_s)
    keep, dropped = keep_samples({"invalid": valid_l | valid_r}, n, file)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        # rows without a valid eye become NaN here and are not kept
        unit_l = ray_l / np.linalg.norm(ray_l, axis=1, keepdims=True)
        unit_r = ray_r / np.linalg.norm(ray_r, axis=1, keepdims=True)
    both = valid_l & valid_r
    rays = np.where(valid_l[:, None], unit_l, unit_r)
    rays[both] = unit_l[both] + unit_r[both]
    rays = rays[keep] / np.linalg.norm(rays[keep], axis=1, keepdims=True)
    px_names = [f"Gaze point {c} [DACS px]" for c in "XY"]
    gaze_px = np.column_stack([_numbers(columns[k], k, file, rows) for k in px_names])[keep]
    gaze_px[~np.isfinite(gaze_px)] = np.nan
    vendor = _vendor_fixations(columns, t_s, file, rows)
    logger.info(
        "%s: %d eye-tracker samples, %d kept, %s Tobii fixations",
        file, n, int(keep.sum()), "no" if vendor is None else len(vendor.start_t_s),
    )  # fmt: skip
    steps = np.diff(t_us) / 1e6
    return Recording(
        t_s=t_s[keep],
        confidence=np.ones(int(keep.sum())),
        source=str(file),
        source_format="tobii-pro-lab",
        device="Tobii screen-based tracker (Pro Lab export)",
        nominal_rate_hz=float(round(1.0 / np.median(steps))) if steps.size else None,
        n_read=n,
        dropped=dropped,
        gaze_px=gaze_px,
        rays=rays,
        vendor_fixations=vendor,
        clock=f"Pro Lab '{T_US}' from the first sample's '{T_MS}'",
    )
