"""The one error root of GLIDE.

Every failure a user can cause (a bad file, an option out of range, an unsolvable
task) raises a subclass of :class:`GlideError`. The CLI turns it into one line on
stderr and exit code 1; anything else is a bug and keeps its traceback.

The root lives in the bottom package (``perception``) so that every layer can raise
it without importing a layer above it.
"""

from __future__ import annotations

from pathlib import Path


class GlideError(Exception):
    """A failure caused by the user's input, reported as one line."""

    def __init__(self, message: str, path: str | Path | None = None) -> None:
        self.path = None if path is None else str(path)
        self.message = message
        super().__init__(f"{self.path}: {message}" if self.path else message)


class InputFileError(GlideError):
    """A data file that is missing, empty, malformed or in the wrong units."""


class OptionError(GlideError):
    """A command-line option or parameter that is missing or out of range."""


class OutputFileError(GlideError):
    """An output path that cannot be written: a folder, an input, a full disk."""
