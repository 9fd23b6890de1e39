"""File helpers: checked input reads, atomic output, and outputs committed as one unit.

Inputs: :func:`read_input_bytes` (and the text, JSON and TOML readers on it) accept a
regular file only (a folder, FIFO, socket or device is named as such and refused
before it is opened), within a size limit, and JSON/TOML within a nesting limit and
with finite numbers only; every refusal is one :class:`InputFileError` line naming
the file.

Outputs: :func:`atomic_write_bytes` writes through a temporary file and a rename, so a
reader never sees a half-written file. Inside :func:`output_transaction` (the CLI
runs every command in one) writes are staged and committed together when the command
succeeds, or all removed when it fails, so a failed run writes nothing and a figure
and its JSON appear together; an output path that names a file the command read is
refused. :func:`staged_folder` writes a folder as a unit (a temporary sibling folder
renamed into place): a kill leaves the old folder or the new one, never a mix.
Temporary files and folders left by a killed run are removed by the next write
beside them.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import logging
import math
import os
import re
import shutil
import stat
import tempfile
import tomllib
from collections.abc import Collection, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from perception.errors import InputFileError, OutputFileError

logger = logging.getLogger(__name__)

M = TypeVar("M", bound=BaseModel)

#: Size limits of input files (bytes): far above any real file of the kind, low
#: enough that reading one cannot exhaust memory.
MAX_JSON_BYTES = 64 * 1024**2
MAX_TOML_BYTES = 1024**2
MAX_PDDL_BYTES = 16 * 1024**2
MAX_CSV_BYTES = 64 * 1024**2
#: Deepest nesting of arrays/objects accepted in a JSON or TOML file.
MAX_NESTING = 32

_TMP_SUFFIX = ".tmp"
_TMP_NAME = re.compile(r"^\.(?P<name>.+)\.glide-(?P<pid>\d+)-[^.]+\.tmp$")


def _new_file_mode() -> int:
    """The permission bits ``open()`` would give a new file (0666 less the umask)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _kind_of(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "not a regular file"


# ------------------------------------------------------------------ inputs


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
        raise InputFileError(f"{what} is {_kind_of(st.st_mode)}, expected a file", p)
    return p


def read_input_bytes(path: str | Path, what: str, max_bytes: int) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``.

    The file is recorded as an input of the running :func:`output_transaction`, so
    no output of the same command can overwrite it.

    Raises:
        InputFileError: see :func:`check_input_file`; larger than ``max_bytes``; or
            unreadable (permissions).
    """
    p = check_input_file(path, what)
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
        InputFileError: see :func:`read_input_text`; not valid JSON; ``NaN`` or
            ``Infinity`` (or a number that overflows to it); an integer of more than
            4,300 digits; nested too deeply.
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
        InputFileError: see :func:`read_input_text`; a TOML syntax error; ``nan`` or
            ``inf``; nested too deeply.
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


def validation_message(err: ValidationError) -> str:
    """The first problem of a pydantic error as ``field: problem`` (one line)."""
    first = err.errors()[0]
    loc = ".".join(str(x) for x in first["loc"])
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
    raw = load_json(path, what)
    try:
        return model.model_validate(raw)
    except ValidationError as err:
        raise InputFileError(f"not a {what}: {validation_message(err)}", path) from err


# ------------------------------------------------------------------ outputs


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


@dataclass
class _Transaction:
    """Writes staged by one command, and the files it read."""

    inputs: dict[tuple[int, int], Path] = field(default_factory=dict)
    staged: list[tuple[Path, Path]] = field(default_factory=list)  # (temporary, target)
    folders: list[tuple[Path, Path]] = field(default_factory=list)  # (temporary, target)
    made_dirs: list[Path] = field(default_factory=list)


_current: _Transaction | None = None


def note_input(path: Path, st: os.stat_result | None = None) -> None:
    """Record ``path`` as an input of the running transaction (no output may be it)."""
    if _current is None:
        return
    try:
        st = st or path.stat()
    except OSError:
        return
    _current.inputs[(st.st_dev, st.st_ino)] = path


def _refuse_input(target: Path) -> None:
    if _current is None:
        return
    try:
        st = target.stat()
    except OSError:
        return
    read = _current.inputs.get((st.st_dev, st.st_ino))
    if read is not None:
        raise OutputFileError(
            f"output path is also an input ({read}); refusing to overwrite it", target
        )


def _check_output_path(target: Path, raw: str | Path) -> None:
    if str(raw) == "":
        raise OutputFileError("output path is empty")
    try:
        st = target.lstat()
    except FileNotFoundError:
        st = None
    except OSError as err:
        raise OutputFileError(f"cannot write ({err.strerror})", target) from err
    if st is not None:
        if stat.S_ISLNK(st.st_mode):
            try:
                st = target.stat()
            except OSError:
                st = None  # a dangling link: replaced by the file
        if st is not None and not stat.S_ISREG(st.st_mode):
            raise OutputFileError(
                f"output path is {_kind_of(st.st_mode)}; give a file path", target
            )
    _refuse_input(target)


def _content_kind(head: bytes) -> str:
    """What a file's first bytes look like: PNG, JSON, PDDL, TOML or text."""
    if head.startswith(b"\x89PNG"):
        return "a PNG image"
    text = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    if not text:
        return "empty"
    if text[:1] in (b"{", b"["):
        return "JSON"
    if text[:1] in (b"(", b";"):
        return "PDDL"
    return "text (CSV, TOML or other)"


def _refuse_other_kind(target: Path, data: bytes) -> None:
    """Refuse to replace an existing file whose content is of another kind.

    ``--out`` naming a CSV, a PDDL file or a figure by mistake would destroy it; a
    file of the kind being written (an older result) is replaced.
    """
    try:
        with target.open("rb") as handle:
            head = handle.read(64)
    except OSError:
        return
    old, new = _content_kind(head), _content_kind(data[:64])
    if old not in ("empty", new):
        raise OutputFileError(
            f"output path holds {old}; refusing to replace it with {new} (another --out?)",
            target,
        )


def _make_parent(folder: Path, target: Path) -> None:
    missing = []
    p = folder
    while not p.exists() and p != p.parent:
        missing.append(p)
        p = p.parent
    if p.exists() and not p.is_dir():
        raise OutputFileError(f"cannot write: {p} is not a folder", target)
    for d in reversed(missing):
        try:
            d.mkdir()
        except FileExistsError:
            continue
        except OSError as err:
            raise OutputFileError(f"cannot create the folder {d} ({err.strerror})", target) from err
        if _current is not None:
            _current.made_dirs.append(d)


def _same(a: Path, b: Path) -> bool:
    return os.path.abspath(a) == os.path.abspath(b)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_stale_temporaries(folder: str | Path) -> int:
    """Remove temporary files and folders a killed GLIDE run left in ``folder``.

    Only names this module makes (``.<name>.glide-<pid>-<random>.tmp``) whose process
    is no longer running are removed.

    Returns:
        How many were removed.
    """
    removed = 0
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return 0
    for entry in entries:
        found = _TMP_NAME.match(entry.name)
        if not found or _pid_alive(int(found.group("pid"))):
            continue
        with contextlib.suppress(OSError):
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(entry.path)
            else:
                os.unlink(entry.path)
            removed += 1
            logger.info("removed %s, left by a killed run", entry.path)
    return removed


def _temp_name(target: Path) -> str:
    return f".{target.name}.glide-{os.getpid()}-"


def _write_error(err: OSError, target: Path) -> OutputFileError:
    return OutputFileError(f"cannot write ({err.strerror or err})", target)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename.

    Inside :func:`output_transaction` the rename waits for the transaction to commit.

    Args:
        path: destination; its folder is created if missing.
        data: the whole content.

    Raises:
        OutputFileError: an empty path, a path naming a folder, a device, an input of
            the command, a file of another kind (a CSV where JSON is written) or a file
            the command already wrote; a parent that is a file; or a failed write
            (permissions, a full disk, a file-size limit).
    """
    target = Path(path)
    _check_output_path(target, path)
    if target.is_file():
        _refuse_other_kind(target, data)
    if _current is not None and any(_same(target, t) for _, t in _current.staged):
        raise OutputFileError("two outputs of the command name the same file", target)
    _make_parent(target.parent, target)
    clean_stale_temporaries(target.parent)
    # a replaced file keeps its permissions; a new one gets the usual ones (0666 less
    # the umask), not the temporary file's private 0600
    mode = stat.S_IMODE(target.stat().st_mode) if target.is_file() else _new_file_mode()
    try:
        fd, tmp_name = tempfile.mkstemp(
            prefix=_temp_name(target), suffix=_TMP_SUFFIX, dir=target.parent
        )
    except OSError as err:
        raise _write_error(err, target) from err
    try:
        os.fchmod(fd, mode)
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        # a file inside a hidden folder (a folder being written as a unit, ours or
        # another writer's, which renames it into place itself) is renamed now
        if _current is not None and not target.parent.name.startswith("."):
            _current.staged.append((Path(tmp_name), target))
            return
        os.replace(tmp_name, target)
    except OSError as err:
        Path(tmp_name).unlink(missing_ok=True)
        raise _write_error(err, target) from err
    except BaseException:
        Path(tmp_name).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically (see :func:`atomic_write_bytes`)."""
    atomic_write_bytes(path, text.encode("utf-8"))


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one step (Linux ``renameat2``); False where unsupported."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p]
    renameat2.argtypes += [ctypes.c_uint]
    result = renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    return bool(result == 0)


def _replace_folder(tmp: Path, target: Path) -> None:
    """Put the folder ``tmp`` at ``target``, replacing a folder there as a unit."""
    if not target.exists():
        os.rename(tmp, target)
        return
    if _exchange(tmp, target):
        shutil.rmtree(tmp)  # now the old folder
        return
    old = target.with_name(f"{_temp_name(target)}old{_TMP_SUFFIX}")
    os.rename(target, old)
    os.rename(tmp, target)
    shutil.rmtree(old)


@contextlib.contextmanager
def staged_folder(path: str | Path, replaces: Collection[str] = ()) -> Iterator[Path]:
    """Write a folder as a unit: yield a temporary sibling folder, then rename it.

    The files written into the yielded folder appear at ``path`` together when the
    block ends (at the commit of the running :func:`output_transaction`, if any),
    replacing a folder already there; if the block raises, nothing changes.

    Args:
        path: the folder to write.
        replaces: names an existing folder at ``path`` may hold to be replaced (the
            files this writer makes); a folder holding anything else is refused, so
            a user's other files are never deleted.

    Raises:
        OutputFileError: ``path`` is a file, an input, a folder holding other files,
            or cannot be written.
    """
    target = Path(path)
    if str(path) == "":
        raise OutputFileError("output folder path is empty")
    if target.exists() and not target.is_dir():
        raise OutputFileError("output path is a file, expected a folder", target)
    if target.is_dir():
        others = sorted(p.name for p in target.iterdir() if p.name not in set(replaces))
        if others:
            raise OutputFileError(
                f"output folder holds other files ({', '.join(others[:3])}); give a new or "
                "empty folder, or one this command wrote",
                target,
            )
    _refuse_input(target)
    _make_parent(target.parent, target)
    clean_stale_temporaries(target.parent)
    try:
        made = tempfile.mkdtemp(prefix=_temp_name(target), suffix=_TMP_SUFFIX, dir=target.parent)
        tmp = Path(made)
    except OSError as err:
        raise _write_error(err, target) from err
    try:
        yield tmp
        if _current is not None:
            _current.folders.append((tmp, target))
            return
        _replace_folder(tmp, target)
    except OSError as err:
        shutil.rmtree(tmp, ignore_errors=True)
        raise _write_error(err, target) from err
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


@contextlib.contextmanager
def output_transaction() -> Iterator[None]:
    """Stage every output written inside the block; commit them together at its end.

    If the block raises, every staged file and folder (and every folder made for
    them) is removed: a failed command writes nothing. Files read through
    :func:`read_input_bytes` inside the block cannot be outputs of it.

    Raises:
        OutputFileError: an output is an input, or a rename fails.
    """
    global _current
    if _current is not None:  # nested: the outer transaction commits
        yield
        return
    _current = txn = _Transaction()
    committed = False
    try:
        yield
        for _tmp, target in txn.staged:
            _refuse_input(target)
        for tmp, target in txn.staged:
            os.replace(tmp, target)
        for tmp, target in txn.folders:
            _replace_folder(tmp, target)
        committed = True
    except OSError as err:
        raise OutputFileError(f"cannot write ({err.strerror or err})") from err
    finally:
        _current = None
        if not committed:
            for tmp, _ in txn.staged:
                tmp.unlink(missing_ok=True)
            for tmp, _ in txn.folders:
                shutil.rmtree(tmp, ignore_errors=True)
            for d in reversed(txn.made_dirs):
                with contextlib.suppress(OSError):
                    d.rmdir()
