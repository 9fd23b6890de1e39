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

Several outputs of one command (a grounded plan and its figure) are committed as a
unit through a journal (:func:`recover_commits`): a kill between their renames
leaves a journal that the next run reading or writing beside any of them rolls
forward first, so what a command sees is all old or all new.

Temporary files and folders (``.<name>.glide-<random>.tmp``) are locked
(``flock``) by their writer from the moment they exist until they are in place; the
lock dies with the process, so the next write beside them removes exactly those
left by a run that is gone, whatever became of its process id.
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import json
import logging
import math
import os
import re
import secrets
import shutil
import signal
import stat
import tempfile
import time
import tomllib
from collections.abc import Collection, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from perception.errors import InputFileError, OutputFileError

logger = logging.getLogger(__name__)

if TYPE_CHECKING:  # pydantic loads only where a model is validated (not to read a PDDL file)
    from pydantic import BaseModel, ValidationError

    from perception.io.journal_model import _Journal

M = TypeVar("M", bound="BaseModel")

#: Size limits of input files (bytes): far above any real file of the kind, low
#: enough that reading one cannot exhaust memory.
MAX_JSON_BYTES = 64 * 1024**2
MAX_TOML_BYTES = 1024**2
MAX_PDDL_BYTES = 16 * 1024**2
MAX_CSV_BYTES = 64 * 1024**2
#: Deepest nesting of arrays/objects accepted in a JSON or TOML file.
MAX_NESTING = 32

_TMP_SUFFIX = ".tmp"
_OLD_SUFFIX = "-old.tmp"
_TMP_NAME = re.compile(r"^\.(?P<name>.+)\.glide-[^.]+\.tmp$")
_JOURNAL_NAME = re.compile(r"^\.glide-commit-[0-9a-f]+\.journal$")
#: A temporary file or folder younger than this (seconds) and empty may be one a
#: live writer has just made and not locked yet: it is not removed.
FRESH_S = 2.0
#: The environment variable naming a commit step to be killed at (tests only).
KILL_AT_VARIABLE = "GLIDE_TEST_KILL_AT"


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
    locks: list[int] = field(default_factory=list)  # descriptors locking the temporaries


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


def _lock(fd: int) -> bool:
    """Take an exclusive ``flock`` on ``fd`` without waiting; False if another holds it."""
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    except OSError:
        return True  # no locks on this file system: treat it as free
    return True


def _abandoned(path: str, is_dir: bool) -> bool:
    """Whether no live writer holds the temporary file or folder ``path`` (see the module).

    A writer locks what it makes as soon as it exists, for as long as it may still
    use it; the lock dies with its process, however it ends. A file or folder made
    in the last :data:`FRESH_S` seconds and still empty may not be locked yet, and
    is left alone.
    """
    flags = os.O_RDONLY | os.O_NOFOLLOW | (os.O_DIRECTORY if is_dir else 0)
    try:
        fd = os.open(path, flags)
    except OSError:
        return False
    try:
        if not _lock(fd):
            return False
        st = os.fstat(fd)
        empty = not os.listdir(path) if is_dir else st.st_size == 0
        return not (empty and time.time() - st.st_mtime < FRESH_S)
    finally:
        os.close(fd)  # drops our lock


def _locked_fd(path: str | Path, is_dir: bool = False) -> int:
    """A descriptor holding the writer's lock on what it just made (see :func:`_abandoned`)."""
    fd = os.open(path, os.O_RDONLY | (os.O_DIRECTORY if is_dir else 0))
    _lock(fd)
    return fd


def clean_stale_temporaries(folder: str | Path) -> int:
    """Finish or undo what a killed GLIDE run left in ``folder``.

    First the commits a killed run had journaled are rolled forward
    (:func:`recover_commits`); then the temporary files and folders this module
    makes (``.<name>.glide-<random>.tmp``) that no live writer holds are removed,
    except the old copy of a folder whose replacement did not reach its place, which
    is put back.

    Returns:
        How many were removed or put back.
    """
    recover_commits(folder)
    removed = 0
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return 0
    for entry in entries:
        found = _TMP_NAME.match(entry.name)
        if not found:
            continue
        is_dir = entry.is_dir(follow_symlinks=False)
        if not _abandoned(entry.path, is_dir):
            continue
        with contextlib.suppress(OSError):
            target = Path(folder) / found.group("name")
            if is_dir and entry.name.endswith(_OLD_SUFFIX) and not target.exists():
                os.rename(entry.path, target)  # killed between the two renames
                logger.info("put %s back at %s, left by a killed run", entry.path, target)
            elif is_dir:
                shutil.rmtree(entry.path)
            else:
                os.unlink(entry.path)
            removed += 1
            logger.info("removed %s, left by a killed run", entry.path)
    return removed


def _temp_name(target: Path) -> str:
    return f".{target.name}.glide-"


def _kill_point(step: str) -> None:
    """Kill this process at ``step`` of a commit when the tests ask (``GLIDE_TEST_KILL_AT``).

    The tests of :mod:`tests.fuzz.test_kill` run a real command with the variable set
    to each step in turn and check what a SIGKILL there leaves.
    """
    if os.environ.get(KILL_AT_VARIABLE) == step:
        os.kill(os.getpid(), signal.SIGKILL)


# ------------------------------------------------------------------ commit journal


def _write_journal(journal: _Journal, locks: list[int]) -> None:
    """Write every copy of ``journal``, each locked by this process and synced to disk."""
    data = journal.model_dump_json().encode("utf-8")
    for name in journal.journals:
        fd = os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        _lock(fd)
        locks.append(fd)
        os.write(fd, data)
        os.fsync(fd)
        _fsync_folder(Path(name).parent)


def _fsync_folder(folder: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _roll_forward(journal: _Journal) -> None:
    """Do what ``journal`` says is left to do (each step can be repeated)."""
    for tmp, target in journal.files:
        if os.path.lexists(tmp):
            os.replace(tmp, target)
    for tmp, target, inode in journal.folders:
        try:
            st = os.lstat(tmp)
        except FileNotFoundError:
            continue
        if st.st_ino == inode:
            _replace_folder(Path(tmp), Path(target))
        else:  # swapped already: this is the old folder
            shutil.rmtree(tmp)
    for name in journal.journals:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(name)


def recover_commits(folder: str | Path) -> int:
    """Roll forward the commits a killed run journaled in ``folder``.

    A commit of several outputs (a grounded plan and its figure) writes a journal
    into each target's folder before its first rename and removes it after its
    last; a journal that no live process holds is a commit cut short by a kill. If
    it is complete, every temporary file it names holds a finished output, and the
    renames are done now (roll forward); if the kill came while it was written, no
    rename had been done, and it is removed (the outputs stay the old ones).

    Returns:
        How many commits were rolled forward.
    """
    try:
        names = [e.path for e in os.scandir(folder) if _JOURNAL_NAME.match(e.name)]
    except OSError:
        return 0
    done = 0
    for name in names:
        if not _abandoned(name, is_dir=False):
            continue
        from pydantic import ValidationError

        from perception.io.journal_model import _Journal

        try:
            journal = _Journal.model_validate_json(Path(name).read_bytes())
        except (OSError, ValidationError):
            with contextlib.suppress(OSError):
                os.unlink(name)  # cut short while written: nothing was renamed
            continue
        try:
            _roll_forward(journal)
        except OSError as err:
            raise OutputFileError(
                f"cannot finish the outputs of a killed run ({err.strerror or err})", name
            ) from err
        logger.info("finished the outputs a killed run left half-renamed (%s)", name)
        done += 1
    return done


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
    _load_journal_model()
    try:
        fd, tmp_name = tempfile.mkstemp(
            prefix=_temp_name(target), suffix=_TMP_SUFFIX, dir=target.parent
        )
    except OSError as err:
        raise _write_error(err, target) from err
    _lock(fd)  # held until the file is in place: no other run takes it for stale
    keep = False
    try:
        os.fchmod(fd, mode)
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view) :]
        os.fsync(fd)
        # a file inside a hidden folder (a folder being written as a unit, ours or
        # another writer's, which renames it into place itself) is renamed now
        if _current is not None and not target.parent.name.startswith("."):
            _current.staged.append((Path(tmp_name), target))
            _current.locks.append(fd)
            keep = True
            return
        os.replace(tmp_name, target)
    except OSError as err:
        Path(tmp_name).unlink(missing_ok=True)
        raise _write_error(err, target) from err
    except BaseException:
        Path(tmp_name).unlink(missing_ok=True)
        raise
    finally:
        if not keep:
            os.close(fd)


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
    old = target.with_name(f"{_temp_name(target)}{secrets.token_hex(4)}{_OLD_SUFFIX}")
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
        _load_journal_model()
        made = tempfile.mkdtemp(prefix=_temp_name(target), suffix=_TMP_SUFFIX, dir=target.parent)
        tmp = Path(made)
        fd = _locked_fd(tmp, is_dir=True)  # held until the folder is in place
    except OSError as err:
        raise _write_error(err, target) from err
    keep = False
    try:
        yield tmp
        if _current is not None:
            _current.folders.append((tmp, target))
            _current.locks.append(fd)
            keep = True
            return
        _replace_folder(tmp, target)
    except OSError as err:
        shutil.rmtree(tmp, ignore_errors=True)
        raise _write_error(err, target) from err
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        if not keep:
            os.close(fd)


def _load_journal_model() -> None:
    """Load the commit journal's model before a staged output's temporary exists.

    A commit of several outputs writes a journal; its model (pydantic) loads on
    first use, and loading it there would widen the window in which a kill leaves
    temporaries with no journal yet.
    """
    if _current is not None:
        import perception.io.journal_model  # noqa: F401


def _commit(txn: _Transaction) -> None:
    """Rename a transaction's outputs into place; several as one unit, through a journal.

    With more than one output, a journal naming every rename is written (and synced)
    into each target's folder first and removed after the last rename, so a kill at
    any point leaves either no journal (the old outputs, or all the new ones) or a
    journal the next run in any of those folders rolls forward
    (:func:`recover_commits`) before it reads or writes there.
    """
    if len(txn.staged) + len(txn.folders) < 2:
        for tmp, target in txn.staged:
            os.replace(tmp, target)
        for tmp, target in txn.folders:
            _replace_folder(tmp, target)
        return
    from perception.io.journal_model import _Journal

    token = secrets.token_hex(8)
    parents = sorted({str(t.parent.resolve()) for _, t in [*txn.staged, *txn.folders]})
    journal = _Journal(
        files=[(str(tmp.resolve()), str(t.resolve())) for tmp, t in txn.staged],
        folders=[
            (str(tmp.resolve()), str(t.resolve()), tmp.stat().st_ino) for tmp, t in txn.folders
        ],
        journals=[os.path.join(p, f".glide-commit-{token}.journal") for p in parents],
        complete=True,
    )
    _kill_point("before-journal")
    try:
        _write_journal(journal, txn.locks)
    except OSError:
        for name in journal.journals:  # nothing was renamed yet: no journal either
            with contextlib.suppress(OSError):
                os.unlink(name)
        raise
    _kill_point("journal-written")
    for k, (tmp, target) in enumerate(txn.staged):
        os.replace(tmp, target)
        _kill_point(f"file-{k}")
    for k, (tmp, target) in enumerate(txn.folders):
        _replace_folder(tmp, target)
        _kill_point(f"folder-{k}")
    for name in journal.journals:
        os.unlink(name)
        _kill_point("journal-removed")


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
        _commit(txn)
        committed = True
    except OSError as err:
        raise OutputFileError(f"cannot write ({err.strerror or err})") from err
    finally:
        _current = None
        for fd in txn.locks:
            with contextlib.suppress(OSError):
                os.close(fd)
        if not committed:
            for tmp, _ in txn.staged:
                tmp.unlink(missing_ok=True)
            for tmp, _ in txn.folders:
                shutil.rmtree(tmp, ignore_errors=True)
            for d in reversed(txn.made_dirs):
                with contextlib.suppress(OSError):
                    d.rmdir()


def __getattr__(name: str) -> Any:
    """``_Journal`` from :mod:`perception.io.journal_model` (pydantic), imported on use."""
    if name == "_Journal":
        from perception.io.journal_model import _Journal

        return _Journal
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
