"""JSON and TOML files: parsed with limits and finite numbers only; JSON written valid.

A JSON or TOML input is read through :mod:`perception.io.input_files` (a regular file
within its size limit), nested at most :data:`MAX_NESTING` deep, NaN and infinity
refused; a pydantic model's first problem is one line ``field: problem``.
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from perception.errors import InputFileError
from perception.io.input_files import (
    MAX_JSON_BYTES,
    MAX_TOML_BYTES,
    check_input_file,
    read_input_text,
)

if TYPE_CHECKING:  # pydantic loads only where a model is validated (not to read a PDDL file)
    from pydantic import BaseModel, ValidationError

M = TypeVar("M", bound="BaseModel")

#: Deepest nesting of arrays/objects accepted in a JSON or TOML file.
MAX_NESTING = 32


def _nesting(value: object, depth: int = 0) -> int:
    """The nesting depth of a parsed JSON/TOML value (stops past :data:`MAX_NESTING`)."""
    if depth > MAX_NESTING:
        return depth
    if isinstance(value, dict):
        return max([_nesting(v, depth + 1) for v in value.values()], default=depth + 1)
    if isinstance(value, list):
        return max([_nesting(v, depth + 1) for v in value], default=depth + 1)
    return depth


def _raw_nesting(text: str) -> int:
    """The deepest bracket nesting of JSON text, strings skipped (before parsing it)."""
    depth = deepest = 0
    for token in re.finditer(r'"(?:[^"\\]|\\.)*"|[\[\]{}]', text):
        c = token.group()
        if c in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif c in "]}":
            depth -= 1
    return deepest


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"the number {text[:20]} is out of range (not finite)")
    return value


def _no_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number JSON allows (write a finite number)")


def load_json(path: str | Path, what: str, max_bytes: int = MAX_JSON_BYTES) -> Any:
    """Parse a JSON file: finite numbers only, nesting at most :data:`MAX_NESTING`.

    Raises:
        InputFileError: see :func:`~perception.io.input_files.read_input_text`; not
            valid JSON; ``NaN`` or ``Infinity`` (or a number that overflows to it); an
            integer of more than 4,300 digits; nested too deeply.
    """
    text = read_input_text(path, what, max_bytes)
    if _raw_nesting(text) > MAX_NESTING:
        raise InputFileError(f"{what} is nested more than {MAX_NESTING} levels deep", path)
    try:
        return json.loads(text, parse_float=_finite_float, parse_constant=_no_constant)
    except json.JSONDecodeError as err:
        raise InputFileError(f"{what} is not valid JSON ({err})", path) from err
    except ValueError as err:  # our hooks, or an integer over Python's digit limit
        message = str(err).splitlines()[0]
        if "digits" in message:
            message = "an integer has too many digits"
        raise InputFileError(f"{what} is not valid JSON: {message}", path) from err


def load_toml(path: str | Path, what: str, max_bytes: int = MAX_TOML_BYTES) -> dict[str, Any]:
    """Parse a TOML file: finite numbers only, nesting at most :data:`MAX_NESTING`.

    Raises:
        InputFileError: see :func:`~perception.io.input_files.read_input_text`; a TOML
            syntax error; ``nan`` or ``inf``; nested too deeply.
    """
    text = read_input_text(path, what, max_bytes)
    if _raw_nesting(re.sub(r"#[^\n]*", "", text)) > MAX_NESTING:
        raise InputFileError(f"{what} is nested more than {MAX_NESTING} levels deep", path)
    try:
        raw = tomllib.loads(text, parse_float=_finite_float)
    except tomllib.TOMLDecodeError as err:
        raise InputFileError(f"TOML syntax error: {err}", path) from err
    except ValueError as err:
        raise InputFileError(f"{what}: {str(err).splitlines()[0]}", path) from err
    except RecursionError as err:
        raise InputFileError(f"{what} is nested too deeply", path) from err
    if _nesting(raw) > MAX_NESTING:
        raise InputFileError(f"{what} is nested more than {MAX_NESTING} levels deep", path)
    return raw


def read_json_object(path: Path) -> dict[str, Any]:
    """A small JSON file holding an object (a vendor's ``info.json``, a camera file).

    Read without :func:`load_json`'s size and nesting limits, for the files of
    vendors and calibration tools, which name their problems their own way.

    Raises:
        InputFileError: missing, unreadable, not JSON, or not an object.
    """
    check_input_file(path, "file")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as err:
        raise InputFileError("file not found", path) from err
    except (OSError, UnicodeDecodeError) as err:
        raise InputFileError(f"cannot read ({err})", path) from err
    except json.JSONDecodeError as err:
        raise InputFileError(f"not valid JSON ({err.msg}, line {err.lineno})", path) from err
    if not isinstance(data, dict):
        raise InputFileError("expected a JSON object", path)
    return data


def _loc_part(part: object, max_chars: int = 60) -> str:
    """A field name from a file as message text: control characters escaped, cut short.

    Keys come from the user's data, so a key holding a newline must not break the
    one-line message, and a 5,000-character key must not flood it.
    """
    text = str(part)
    if not text.isprintable():
        text = text.encode("unicode_escape").decode("ascii")
    return text if len(text) <= max_chars else text[: max_chars - 3] + "..."


def validation_message(err: ValidationError) -> str:
    """The first problem of a pydantic error as ``field: problem`` (one line)."""
    first = err.errors()[0]
    loc = ".".join(_loc_part(x) for x in first["loc"])
    msg = str(first["msg"]).removeprefix("Value error, ")  # our validators' own words
    msg = msg.splitlines()[0] if msg else "invalid"
    return f"{loc}: {msg}" if loc else msg


def read_json_model(path: str | Path, model: type[M], what: str) -> M:
    """Read a JSON file into a pydantic model.

    Args:
        path: the file.
        model: the model class.
        what: how the file is named in messages (``"grounded plan"``).

    Raises:
        InputFileError: see :func:`load_json`, or ``not a <what>: field: problem``.
    """
    from pydantic import ValidationError

    raw = load_json(path, what)
    try:
        return model.model_validate(raw)
    except ValidationError as err:
        raise InputFileError(f"not a {what}: {validation_message(err)}", path) from err


def _finite_or_none(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite_or_none(v) for v in value]
    return value


def dumps_json(data: Any) -> str:
    """Indented JSON that is valid JSON: a NaN or infinite number is written as null."""
    return json.dumps(_finite_or_none(data), indent=2, allow_nan=False)
