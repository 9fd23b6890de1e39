"""Atomic outputs: a file through a locked temporary and a rename, a folder as a unit.

:func:`atomic_write_bytes` writes through a temporary file and a rename, so a reader
never sees a half-written file (:func:`atomic_output_file` the same for a file written
as it is made); :func:`staged_folder` writes a folder as a unit (a
temporary sibling folder renamed into place): a kill leaves the old folder or the new
one, never a mix. Inside :func:`~perception.io.transaction.output_transaction` the
renames wait for the command to succeed. Before writing beside them, what a killed
run left there is finished or removed (:mod:`perception.io.leftovers`).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import tempfile
from collections.abc import Collection, Iterator
from pathlib import Path
from typing import BinaryIO

from perception.errors import OutputFileError
from perception.io.folder_swap import replace_folder
from perception.io.input_files import kind_of
from perception.io.leftovers import clean_stale_temporaries
from perception.io.temp_locks import TMP_SUFFIX, lock, locked_fd, temp_prefix
from perception.io.transaction import current, load_journal_model, refuse_input


def _new_file_mode() -> int:
    """The permission bits ``open()`` would give a new file (0666 less the umask)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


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
            raise OutputFileError(f"output path is {kind_of(st.st_mode)}; give a file path", target)
    refuse_input(target)


def _content_kind(head: bytes) -> str:
    """What a file's first bytes look like: PNG, MCAP, JSON, PDDL, TOML or text."""
    if head.startswith(b"\x89PNG"):
        return "a PNG image"
    if head.startswith(b"\x89MCAP"):
        return "an MCAP file"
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

    An output path naming a CSV, a PDDL file or a figure by mistake would destroy it; a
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
            f"output path holds {old}; refusing to replace it with {new} (the wrong output?)",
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
    txn = current()
    for d in reversed(missing):
        try:
            d.mkdir()
        except FileExistsError:
            continue
        except OSError as err:
            raise OutputFileError(f"cannot create the folder {d} ({err.strerror})", target) from err
        if txn is not None:
            txn.made_dirs.append(d)


def _same(a: Path, b: Path) -> bool:
    return os.path.abspath(a) == os.path.abspath(b)


def _write_error(err: OSError, target: Path) -> OutputFileError:
    return OutputFileError(f"cannot write ({err.strerror or err})", target)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename.

    Inside :func:`~perception.io.transaction.output_transaction` the rename waits for
    the transaction to commit.

    Args:
        path: destination; its folder is created if missing.
        data: the whole content.

    Raises:
        OutputFileError: an empty path, a path naming a folder, a device, an input of
            the command, a file of another kind (a CSV where JSON is written) or a file
            the command already wrote; a parent that is a file; or a failed write
            (permissions, a full disk, a file-size limit).
    """
    with atomic_output_file(path, data[:64]) as handle:
        view = memoryview(data)
        while view:
            view = view[handle.write(view) :]


@contextlib.contextmanager
def atomic_output_file(path: str | Path, head: bytes) -> Iterator[BinaryIO]:
    """Write a file as it is made: yield a temporary file beside ``path``, then rename it.

    For outputs too large to hold in memory: the caller writes (and may seek) in the
    yielded binary file; when the block ends the file is flushed, synced and renamed
    to ``path`` (at the commit of the running
    :func:`~perception.io.transaction.output_transaction`, if any). If the block
    raises, the temporary file is removed and ``path`` is unchanged.

    Args:
        path: destination; its folder is created if missing.
        head: the first bytes the file will hold (its format's magic), to refuse
            replacing a file of another kind before anything is written.

    Raises:
        OutputFileError: as :func:`atomic_write_bytes`.
    """
    target = Path(path)
    _check_output_path(target, path)
    if target.is_file():
        _refuse_other_kind(target, head)
    txn = current()
    if txn is not None and any(_same(target, t) for _, t in txn.staged):
        raise OutputFileError("two outputs of the command name the same file", target)
    _make_parent(target.parent, target)
    clean_stale_temporaries(target.parent)
    # a replaced file keeps its permissions; a new one gets the usual ones (0666 less
    # the umask), not the temporary file's private 0600
    mode = stat.S_IMODE(target.stat().st_mode) if target.is_file() else _new_file_mode()
    load_journal_model()
    try:
        fd, tmp_name = tempfile.mkstemp(
            prefix=temp_prefix(target), suffix=TMP_SUFFIX, dir=target.parent
        )
    except OSError as err:
        raise _write_error(err, target) from err
    lock(fd)  # held until the file is in place: no other run takes it for stale
    keep = False
    try:
        os.fchmod(fd, mode)
        with os.fdopen(os.dup(fd), "w+b") as handle:
            yield handle
            handle.flush()
        os.fsync(fd)
        # a file inside a hidden folder (a folder being written as a unit, ours or
        # another writer's, which renames it into place itself) is renamed now
        if txn is not None and not target.parent.name.startswith("."):
            txn.staged.append((Path(tmp_name), target))
            txn.locks.append(fd)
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


@contextlib.contextmanager
def staged_folder(path: str | Path, replaces: Collection[str] = ()) -> Iterator[Path]:
    """Write a folder as a unit: yield a temporary sibling folder, then rename it.

    The files written into the yielded folder appear at ``path`` together when the
    block ends (at the commit of the running
    :func:`~perception.io.transaction.output_transaction`, if any), replacing a folder
    already there; if the block raises, nothing changes.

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
    refuse_input(target)
    _make_parent(target.parent, target)
    clean_stale_temporaries(target.parent)
    try:
        load_journal_model()
        made = tempfile.mkdtemp(prefix=temp_prefix(target), suffix=TMP_SUFFIX, dir=target.parent)
        tmp = Path(made)
        fd = locked_fd(tmp, is_dir=True)  # held until the folder is in place
    except OSError as err:
        raise _write_error(err, target) from err
    keep = False
    try:
        yield tmp
        txn = current()
        if txn is not None:
            txn.folders.append((tmp, target))
            txn.locks.append(fd)
            keep = True
            return
        replace_folder(tmp, target)
    except OSError as err:
        shutil.rmtree(tmp, ignore_errors=True)
        raise _write_error(err, target) from err
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        if not keep:
            os.close(fd)
