"""Checked input reads: a regular file only, within a size limit, as bytes or UTF-8 text.

A folder, FIFO, socket or device is named as such and refused before it is opened;
every refusal is one :class:`~perception.errors.InputFileError` line naming the file.
A file read here is an input of the running output transaction (no output may be it).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from perception.errors import InputFileError
from perception.io.leftovers import recover_commits
from perception.io.transaction import note_input

#: Size limits of input files (bytes): far above any real file of the kind, low
#: enough that reading one cannot exhaust memory.
MAX_JSON_BYTES = 64 * 1024**2
MAX_TOML_BYTES = 1024**2
MAX_PDDL_BYTES = 16 * 1024**2
MAX_CSV_BYTES = 64 * 1024**2


def kind_of(mode: int) -> str:
    """What a file that is not a regular one is, from its ``st_mode``: ``"a folder"``..."""
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "not a regular file"


def check_input_file(path: str | Path, what: str) -> Path:
    """Check that ``path`` names an existing regular file (links are followed).

    Args:
        path: the file.
        what: how the file is named in messages (``"fixation file"``).

    Returns:
        The path.

    Raises:
        InputFileError: ``<what> not found``, or ``<what> is a folder`` (a FIFO, a
            socket, a device), without opening it.
    """
    p = Path(path)
    if str(path) == "":
        raise InputFileError(f"{what}: the path is empty")
    try:
        st = p.stat()
    except FileNotFoundError:
        raise InputFileError(f"{what} not found", p) from None
    except OSError as err:
        raise InputFileError(f"{what} cannot be read ({err.strerror})", p) from err
    if not stat.S_ISREG(st.st_mode):
        raise InputFileError(f"{what} is {kind_of(st.st_mode)}, expected a file", p)
    return p


def read_input_bytes(path: str | Path, what: str, max_bytes: int) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``.

    The file is recorded as an input of the running
    :func:`~perception.io.transaction.output_transaction`, so no output of the same
    command can overwrite it.

    Raises:
        InputFileError: see :func:`check_input_file`; larger than ``max_bytes``; or
            unreadable (permissions).
    """
    p = check_input_file(path, what)
    recover_commits(p.parent)  # a figure and its JSON cut apart by a kill: finish first
    try:
        with p.open("rb") as handle:
            data = handle.read(max_bytes + 1)
            st = os.fstat(handle.fileno())
    except OSError as err:
        raise InputFileError(f"{what} cannot be read ({err.strerror})", p) from err
    if len(data) > max_bytes:
        raise InputFileError(f"{what} is larger than the limit of {max_bytes / 1024**2:g} MB", p)
    note_input(p, st)
    return data


def read_input_text(path: str | Path, what: str, max_bytes: int) -> str:
    """A UTF-8 text file (a byte-order mark is dropped), see :func:`read_input_bytes`.

    Raises:
        InputFileError: as :func:`read_input_bytes`, or not UTF-8 text, or a NUL byte.
    """
    data = read_input_bytes(path, what, max_bytes)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise InputFileError(
            f"{what} is not UTF-8 text (byte {err.start}: {err.reason})", path
        ) from err
    if "\x00" in text:
        line = text[: text.index("\x00")].count("\n") + 1
        raise InputFileError(f"{what} holds a NUL byte at line {line} (not a text file)", path)
    return text
