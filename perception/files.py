"""File helpers: atomic output (a reader never sees a half-written file) and JSON models."""

from __future__ import annotations

import json
import os
import stat
import tempfile
from pathlib import Path
from typing import TypeVar

from pydantic import BaseModel, ValidationError

from perception.errors import InputFileError

M = TypeVar("M", bound=BaseModel)


def _new_file_mode() -> int:
    """The permission bits ``open()`` would give a new file (0666 less the umask)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename.

    Args:
        path: destination; its folder is created if missing.
        data: the whole content.

    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    # a replaced file keeps its permissions; a new one gets the usual ones (0666 less
    # the umask), not the temporary file's private 0600
    mode = stat.S_IMODE(target.stat().st_mode) if target.exists() else _new_file_mode()
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        os.fchmod(fd, mode)
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp_name, target)
    except BaseException:
        Path(tmp_name).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically (see :func:`atomic_write_bytes`)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def read_json_model(path: str | Path, model: type[M], what: str) -> M:
    """Read a JSON file into a pydantic model.

    Args:
        path: the file.
        model: the model class.
        what: how the file is named in messages (``"grounded plan"``).

    Raises:
        InputFileError: ``<what> not found``, not valid JSON, or ``not a <what>: field:
            problem``.
    """
    p = Path(path)
    if not p.exists():
        raise InputFileError(f"{what} not found", p)
    try:
        raw = json.loads(p.read_text(encoding="utf-8-sig"))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputFileError(f"{what} is not valid JSON ({err})", p) from err
    try:
        return model.model_validate(raw)
    except ValidationError as err:
        first = err.errors()[0]
        loc = ".".join(str(x) for x in first["loc"])
        msg = str(first["msg"]).removeprefix("Value error, ")  # our validators' own words
        raise InputFileError(f"not a {what}: {loc}: {msg}", p) from err
