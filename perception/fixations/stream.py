"""Gaze samples as they come: a replayed file, a file another program appends to, stdin.

Each source yields ``(t_s, x_m, y_m)`` rows (seconds, metres, table frame) in the
order they arrive; a missing value (an empty cell, ``nan``) is NaN, as in a fixation
file (:func:`~perception.fixations.program.read_fixations`), and the grounding drops
it. A row that is not numbers stops the stream with an
:class:`~perception.errors.InputFileError` naming the file and the line.

- :func:`replay_rows`: a ``t,x,y`` CSV file, as fast as possible or at a multiple of
  the recording's speed (the sample times are waited for).
- :func:`follow_rows`: a ``t,x,y`` CSV file another program is appending to; it stops
  at a line ``end`` or when no new complete line has come for ``idle_timeout_s``.
- :func:`line_rows`: ``t,x,y`` lines from a text stream (stdin), a header optional;
  it stops at a line ``end`` or at the end of the stream.
"""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import TextIO

from perception.errors import InputFileError

#: One sample: time (s), x and y on the table (m).
Row = tuple[float, float, float]

#: The line that ends a followed file or a stream of lines.
END_MARKER = "end"

_COLUMNS = ("t", "x", "y")


def _number(text: str) -> float:
    text = text.strip()
    if text == "" or text.lower() in ("nan", "na", "null", "none"):
        return math.nan
    return float(text)


class _Lines:
    """Parses ``t,x,y`` CSV lines; the first may be a header naming the columns."""

    def __init__(self, source: str, header_required: bool) -> None:
        self.source = source
        self.header_required = header_required
        self.columns: list[int] | None = None if header_required else [0, 1, 2]
        self.line_no = 0
        self.first = True  # the first non-blank line is next

    def parse(self, line: str) -> Row | None:
        """The row of one line (``None``: a header or a blank line)."""
        self.line_no += 1
        text = line.strip()
        if not text:
            return None
        try:
            cells = next(csv.reader([text]))
        except csv.Error as err:
            raise InputFileError(
                f"line {self.line_no}: not a CSV row ({err})", self.source
            ) from err
        if self.first:
            self.first = False
            header = [c.strip().lower() for c in cells]
            if all(c in header for c in _COLUMNS):
                self.columns = [header.index(c) for c in _COLUMNS]
                return None
            if self.header_required:
                raise InputFileError(
                    f"line {self.line_no}: the header must name the columns t,x,y (seconds, "
                    f"metres), got '{text[:80]}'",
                    self.source,
                )
        assert self.columns is not None
        if len(cells) <= max(self.columns):
            raise InputFileError(
                f"line {self.line_no}: {len(cells)} values, expected t,x,y", self.source
            )
        try:
            t, x, y = (_number(cells[i]) for i in self.columns)
        except ValueError:
            raise InputFileError(
                f"line {self.line_no}: not numbers: '{text[:80]}' (t,x,y: seconds, metres)",
                self.source,
            ) from None
        return t, x, y


def replay_rows(
    path: str | Path,
    speed: float | None = None,
    sleep: Callable[[float], None] = time.sleep,
    clock: Callable[[], float] = time.monotonic,
) -> Iterator[Row]:
    """The rows of a ``t,x,y`` CSV file, at ``speed`` times the recording's pace.

    Args:
        path: the file (a header naming ``t``, ``x`` and ``y``; other columns ignored).
        speed: ``None``: as fast as possible; ``1.0``: the recording's own pace
            (each row when its time has come, counted from the first row's).
        sleep: waits this many seconds (for tests).
        clock: a monotonic clock in seconds (for tests).

    Raises:
        InputFileError: a missing file, a header without the columns, a bad row.
    """
    from perception.io.input_files import MAX_CSV_BYTES, read_input_text

    path = Path(path)
    text = read_input_text(path, "fixation file", MAX_CSV_BYTES)
    lines = _Lines(str(path), header_required=True)
    start: tuple[float, float] | None = None
    any_row = False
    for line in text.splitlines():
        row = lines.parse(line)
        if row is None:
            continue
        any_row = True
        if speed is not None and math.isfinite(row[0]):
            if start is None:
                start = (row[0], clock())
            wait = start[1] + (row[0] - start[0]) / speed - clock()
            if wait > 0:
                sleep(wait)
        yield row
    if not any_row:
        raise InputFileError("fixation file has no samples", path)


def follow_rows(
    path: str | Path,
    idle_timeout_s: float = 5.0,
    poll_s: float = 0.02,
    sleep: Callable[[float], None] = time.sleep,
    clock: Callable[[], float] = time.monotonic,
) -> Iterator[Row]:
    """The rows of a ``t,x,y`` CSV file as another program appends them.

    Complete lines only (a line is read once its newline is written). Stops at a line
    ``end`` (:data:`END_MARKER`), or when nothing new has come for ``idle_timeout_s``
    (the file need not exist at first: it is waited for as long).

    Args:
        path: the file.
        idle_timeout_s: stop after this long without a new line (s).
        poll_s: how often to look for new lines (s).
        sleep: waits this many seconds (for tests).
        clock: a monotonic clock in seconds (for tests).

    Raises:
        InputFileError: the file never came, a header without the columns, a bad row.
    """
    path = Path(path)
    last = clock()
    while not path.is_file():
        if clock() - last > idle_timeout_s:
            raise InputFileError(f"no such file after waiting {idle_timeout_s:g} s", path)
        sleep(poll_s)
    lines = _Lines(str(path), header_required=True)
    pending = ""
    with path.open("r", encoding="utf-8", newline="") as f:
        while True:
            chunk = f.read()
            if chunk:
                last = clock()
                pending += chunk
                *complete, pending = pending.split("\n")
                for line in complete:
                    if line.strip().lower() == END_MARKER:
                        return
                    row = lines.parse(line)
                    if row is not None:
                        yield row
                continue
            if clock() - last > idle_timeout_s:
                return
            sleep(poll_s)


def line_rows(stream: TextIO | Iterable[str], source: str = "<stdin>") -> Iterator[Row]:
    """The rows of ``t,x,y`` lines (a header optional), up to ``end`` or the stream's end.

    Raises:
        InputFileError: a bad line (named by its number).
    """
    lines = _Lines(source, header_required=False)
    for line in stream:
        if line.strip().lower() == END_MARKER:
            return
        row = lines.parse(line)
        if row is not None:
            yield row
