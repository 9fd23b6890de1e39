"""Reading GAIPAT recordings (Grand, Pellier, Jambon, arXiv 2503.11186; LGPL-2.1).

A trial is one participant's ``<figure>/table`` folder: ``gazepoints.csv``
(``timestamp`` ms since the Unix epoch; ``x, y`` normalised on the 76 x 38 cm plate,
origin at its top-left corner; NaN where no data), ``pupil_info.csv`` (per-sample
confidence of each eye), ``events.csv`` (``start``, ``grasp``, ``release``, ``end`` with
the block id) and ``states.csv``. The setup folder holds ``blocks.csv``,
``instructions_<figure>.csv`` and ``participants.csv``. This module only reads them
into arrays; turning a trial into a task and a demonstration is ``glide_plan.jobs.gaipat_trials``.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.errors import InputFileError
from perception.io.input_files import MAX_CSV_BYTES, read_input_text

PLATE_M = (0.76, 0.38)
TRIAL_FILES = ("gazepoints.csv", "pupil_info.csv", "events.csv")
CUBE_M = 0.032
BRICK_M = (0.064, 0.032)


@dataclass(frozen=True)
class Footprint:
    """A block's footprint on the plate: its four corners (metres) and stack level."""

    corners_m: np.ndarray  # shape (4, 2)
    level: int

    @property
    def centre_m(self) -> tuple[float, float]:
        """The footprint's centre (metres)."""
        c = self.corners_m.mean(axis=0)
        return (float(c[0]), float(c[1]))

    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` (metres)."""
        lo, hi = self.corners_m.min(axis=0), self.corners_m.max(axis=0)
        return (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))

    def overlap_m2(self, other: Footprint) -> float:
        """Overlap of the two axis-aligned footprints (square metres)."""
        a, b = self.bounds(), other.bounds()
        w = min(a[2], b[2]) - max(a[0], b[0])
        h = min(a[3], b[3]) - max(a[1], b[1])
        return max(w, 0.0) * max(h, 0.0)


@dataclass(frozen=True)
class Step:
    """One instructed step: a block moved from ``origin`` to ``destination``."""

    index: int
    block: int
    origin: Footprint
    destination: Footprint


@dataclass(frozen=True)
class Trial:
    """One GAIPAT trial, in seconds and metres.

    Attributes:
        folder: the trial folder.
        participant: the participant id.
        figure: the figure's name (``car``, ``house``, ...).
        t_s: shape ``(T,)``: sample times since the ``start`` event.
        table_xy_m: shape ``(T, 2)``: gaze on the plate (NaN where missing).
        confidence: shape ``(T,)``: the better eye's confidence (NaN if none).
        events: ``(t_s, event, block)`` in time order.
    """

    folder: Path
    participant: str
    figure: str
    t_s: np.ndarray
    table_xy_m: np.ndarray
    confidence: np.ndarray
    events: list[tuple[float, str, int | None]]


def _rows(path: Path, required: tuple[str, ...]) -> list[dict[str, str]]:
    if not path.exists() and not path.is_symlink():
        raise InputFileError(f"missing {path.name}", path.parent)
    text = read_input_text(path, "GAIPAT file", MAX_CSV_BYTES)
    try:
        reader = csv.DictReader(io.StringIO(text, newline=""))
        header = reader.fieldnames or []
        missing = [c for c in required if c not in header]
        if missing:
            raise InputFileError(
                f"missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)}", path
            )
        rows = []
        for row in reader:
            if None in row or None in row.values():  # fields missing or extra
                found = sum(v is not None for k, v in row.items() if k is not None)
                found += len(row.get(None) or [])
                raise InputFileError(
                    f"line {reader.line_num}: {found} fields, the header has {len(header)}",
                    path,
                )
            rows.append(row)
    except csv.Error as err:
        raise InputFileError(f"not a readable CSV file ({err})", path) from err
    if not rows:
        raise InputFileError("no rows", path)
    return rows


def _num(text: str | None) -> float:
    if text is None or text.strip() == "" or text.strip().lower() in ("nan", "na"):
        return math.nan
    value = float(text)
    if math.isinf(value):
        raise ValueError(f"'{text.strip()}' is not finite")
    return value


def _int(text: str, what: str) -> int:
    """An integer cell (``7`` or ``7.0``)."""
    value = float(text)
    if not math.isfinite(value) or value != int(value) or abs(value) > 2**31:
        raise ValueError(f"{what} '{text.strip()}' is not an integer")
    return int(value)


def read_trial(folder: str | Path) -> Trial:
    """Read one trial folder (``.../<participant>/<figure>/table``).

    Raises:
        InputFileError: a missing file or column, or a file that is not numbers.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputFileError("trial folder not found", folder)
    for name in TRIAL_FILES:
        if not (folder / name).exists():
            raise InputFileError(f"trial folder lacks {name}", folder)
    gaze = _rows(folder / "gazepoints.csv", ("timestamp", "x", "y"))
    pupil = _rows(folder / "pupil_info.csv", ("timestamp", "confidence_right", "confidence_left"))
    events = _rows(folder / "events.csv", ("timestamp", "event", "block_id"))
    try:
        ts = np.array([_num(r["timestamp"]) for r in gaze])
        xy = np.array([[_num(r["x"]), _num(r["y"])] for r in gaze]) * np.array(PLATE_M)
        conf_by_t = {
            _num(r["timestamp"]): np.nanmax(
                [_num(r["confidence_right"]), _num(r["confidence_left"]), -1.0]
            )
            for r in pupil
        }
        ev = [
            (
                _num(r["timestamp"]),
                r["event"].strip(),
                None
                if r["block_id"].strip().lower() in ("", "nan")
                else _int(r["block_id"], "block_id"),
            )
            for r in events
        ]
    except ValueError as err:
        raise InputFileError(f"a value is not a number ({err})", folder) from err
    finite_conf = [c for c in conf_by_t.values() if math.isfinite(c) and c >= 0]
    if any(c > 1 for c in finite_conf):
        raise InputFileError(
            f"a pupil confidence is {max(finite_conf):g}; confidences lie in 0..1",
            folder / "pupil_info.csv",
        )
    finite_xy = xy[np.isfinite(xy).all(axis=1)] / np.array(PLATE_M)
    if finite_xy.size and not (np.abs(np.median(finite_xy, axis=0) - 0.5) <= 1.0).all():
        raise InputFileError(
            "gaze x,y look like pixels or another unit: GAIPAT writes them normalised "
            "to 0..1 on the plate",
            folder / "gazepoints.csv",
        )
    finite_t = ts[np.isfinite(ts)]
    if finite_t.size == 0:
        raise InputFileError("no gaze sample has a timestamp", folder / "gazepoints.csv")
    lo, hi = float(np.min(finite_t)), float(np.max(finite_t))
    margin_ms = 3_600_000.0  # an event may fall an hour outside the gaze samples at most
    for t, e, _ in ev:
        if not (math.isfinite(t) and lo - margin_ms <= t <= hi + margin_ms):
            raise InputFileError(
                f"event '{e}' at timestamp {t:g} lies outside the recording "
                f"({lo:.0f}..{hi:.0f} ms)",
                folder / "events.csv",
            )
    starts = [t for t, e, _ in ev if e == "start"]
    t0 = starts[0] if starts and math.isfinite(starts[0]) else float(np.min(finite_t))
    conf = np.array([conf_by_t.get(t, math.nan) for t in ts])
    conf[conf < 0] = math.nan
    parsed = [((t - t0) / 1000.0, e, b) for t, e, b in ev]
    return Trial(
        folder=folder,
        participant=folder.parent.parent.name,
        figure=folder.parent.name,
        t_s=(ts - t0) / 1000.0,
        table_xy_m=xy,
        confidence=conf,
        events=sorted(parsed, key=lambda x: x[0]),
    )


def read_blocks(setup: str | Path) -> dict[int, tuple[str, str]]:
    """Block id -> (shape, colour) from ``blocks.csv``."""
    path = Path(setup) / "blocks.csv"
    rows = _rows(path, ("id", "shape", "color"))
    try:
        return {_int(r["id"], "id"): (r["shape"], r["color"]) for r in rows}
    except ValueError as err:
        raise InputFileError(f"a block id is not a number ({err})", path) from err


def read_instructions(setup: str | Path, figure: str) -> list[Step]:
    """The instructed steps of a figure (step 0 is the experimenter's).

    Raises:
        InputFileError: no instructions file for the figure.
    """
    path = Path(setup) / f"instructions_{figure}.csv"
    if not path.exists() and not path.is_symlink():
        raise InputFileError(
            f"no instructions for figure '{figure}' (instructions_{figure}.csv)", setup
        )
    cols = ["id", "block", "origin_level", "destin_level"]
    cols += [f"{w}_{a}{i}" for w in ("origin", "destin") for a in "xy" for i in range(4)]
    steps = []
    try:
        for r in _rows(path, tuple(cols)):
            origin = _footprint(r, "origin", "origin_level")
            destination = _footprint(r, "destin", "destin_level")
            steps.append(Step(_int(r["id"], "id"), _int(r["block"], "block"), origin, destination))
    except ValueError as err:
        raise InputFileError(f"a value is not a number ({err})", path) from err
    steps = sorted(steps, key=lambda s: s.index)
    ids = [s.index for s in steps]
    if ids != list(range(len(ids))):
        twice = sorted({i for i in ids if ids.count(i) > 1})
        problem = f"id {twice[0]} appears twice" if twice else "ids are not 0, 1, 2, ..."
        raise InputFileError(f"instruction {problem} (expected steps 0..n)", path)
    if len(steps) < 2:
        raise InputFileError(
            "instructions hold only step 0 (the experimenter's); no step for the participant",
            path,
        )
    blocks = [s.block for s in steps]
    twice_b = sorted({b for b in blocks if blocks.count(b) > 1})
    if twice_b:
        raise InputFileError(f"block {twice_b[0]} is moved by two instructed steps", path)
    return steps


def _footprint(row: dict[str, str], which: str, level: str) -> Footprint:
    corners = np.array([[_num(row[f"{which}_x{i}"]), _num(row[f"{which}_y{i}"])] for i in range(4)])
    if not np.isfinite(corners).all():
        raise ValueError(f"a {which} corner is missing")
    level_value = _int(row[level], level)
    if level_value < 0:
        raise ValueError(f"{level} {level_value} is negative")
    return Footprint(corners * np.array(PLATE_M), level_value)


def participant_quality(setup: str | Path) -> dict[str, str]:
    """Participant id -> calibration quality (``no_issue`` ... ``impossible``)."""
    rows = _rows(Path(setup) / "participants.csv", ("id", "setup", "pupil"))
    return {r["id"]: r["pupil"] for r in rows if r["setup"] == "head_mounted"}
