"""A log written one line at a time while a command runs (JSON Lines), each line whole.

Unlike the atomic outputs (:mod:`perception.io.output_files`), a log is there to be
read while it grows: a consumer follows it. Each line is written in one piece and
flushed, so a reader sees whole lines only; a run that fails leaves the lines it
wrote, never a part of one.
"""

from __future__ import annotations

from pathlib import Path
from types import TracebackType
from typing import TextIO

from perception.errors import OutputFileError
from perception.io.output_files import _check_output_path, _make_parent


class LineLog:
    """Lines to a file, one at a time, flushed as written.

    Args:
        path: the file (created or emptied; its folder is made if missing).

    Raises:
        OutputFileError: an empty path, a folder, a device or an input of the command,
            or a file that cannot be opened.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        _check_output_path(self.path, path)
        _make_parent(self.path.parent, self.path)
        try:
            self._file: TextIO = self.path.open("w", encoding="utf-8", newline="\n")
        except OSError as err:
            raise OutputFileError(f"cannot write ({err.strerror or err})", self.path) from err
        self.lines = 0

    def write(self, line: str) -> None:
        """Append one line (without its newline) and flush it."""
        try:
            self._file.write(line + "\n")
            self._file.flush()
        except OSError as err:
            raise OutputFileError(f"cannot write ({err.strerror or err})", self.path) from err
        self.lines += 1

    def close(self) -> None:
        """Close the file."""
        self._file.close()

    def __enter__(self) -> LineLog:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()
