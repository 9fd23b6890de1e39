"""The one error root of GLIDE, and the errors of the bottom layer.

Every failure a user can cause (a bad file, an option out of range, an unsolvable
task) raises a subclass of :class:`GlideError`. The CLI turns it into one line on
stderr and exit code 1; anything else is a bug and keeps its traceback.

The root lives in the bottom package (``perception``) so that every layer can raise
it without importing a layer above it. Each layer adds its own errors below it
(``grounding.errors``, ``glide_plan.errors``)::

    GlideError
    ├── InputFileError     a data file that is missing, empty, malformed, in wrong units
    ├── OptionError        a parameter that is missing or out of range
    └── OutputFileError    an output path that cannot be written

A message that is about a parameter names it by its Python name, as ``{param}`` in the
text and ``parameter="table"`` beside it: ``str(err)`` reads ``table= ...`` (what a
notebook user passes), and the command line shows the option instead (``--table-radius
R or --table-rect ...``, :meth:`GlideError.render`). The layers below the CLI never name
a command-line option.
"""

from __future__ import annotations

from pathlib import Path


class GlideError(Exception):
    """A failure caused by the user's input, reported as one line.

    Args:
        message: the problem, one line; ``{param}`` stands for the parameter's name.
        path: the file the problem is in, if any (shown first).
        parameter: the Python name of the parameter the problem is about, if any.
    """

    def __init__(
        self, message: str, path: str | Path | None = None, *, parameter: str | None = None
    ) -> None:
        self.path = None if path is None else str(path)
        self.parameter = parameter
        self.template = message
        self.message = self._fill(f"{parameter}=" if parameter else "")
        super().__init__(self.render())

    def _fill(self, name: str) -> str:
        return self.template.replace("{param}", name) if self.parameter else self.template

    def render(self, option: str | None = None) -> str:
        """The one line, with the parameter shown as ``option`` (default: ``name=``).

        Args:
            option: how the parameter is spelled where the error is shown (the CLI
                passes its option, e.g. ``--table-radius R or --table-rect ...``).
        """
        text = self._fill(option) if option is not None else self.message
        return f"{self.path}: {text}" if self.path else text


class InputFileError(GlideError):
    """A data file that is missing, empty, malformed or in the wrong units."""


class OptionError(GlideError):
    """A parameter (a command-line option, an API argument) missing or out of range."""


class OutputFileError(GlideError):
    """An output path that cannot be written: a folder, an input, a full disk."""
