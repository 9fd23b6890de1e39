"""One command's outputs, staged and committed together, and the files it read.

Inside :func:`output_transaction` (the CLI runs every command in one) writes are
staged and committed together when the block succeeds, or all removed when it fails,
so a failed run writes nothing and a figure and its JSON appear together; an output
path that names a file the command read is refused.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from perception.errors import OutputFileError
from perception.io.commit_journal import commit_outputs


@dataclass
class Transaction:
    """Writes staged by one command, and the files it read.

    Attributes:
        inputs: ``(device, inode)`` -> path of each file the command read.
        staged: ``(temporary, target)`` of each file written, in order.
        folders: ``(temporary, target)`` of each folder written.
        made_dirs: folders made for the outputs (removed if the command fails).
        locks: descriptors locking the temporaries until they are in place.
    """

    inputs: dict[tuple[int, int], Path] = field(default_factory=dict)
    staged: list[tuple[Path, Path]] = field(default_factory=list)
    folders: list[tuple[Path, Path]] = field(default_factory=list)
    made_dirs: list[Path] = field(default_factory=list)
    locks: list[int] = field(default_factory=list)


_current: Transaction | None = None


def current() -> Transaction | None:
    """The running transaction, if any."""
    return _current


def note_input(path: Path, st: os.stat_result | None = None) -> None:
    """Record ``path`` as an input of the running transaction (no output may be it)."""
    if _current is None:
        return
    try:
        st = st or path.stat()
    except OSError:
        return
    _current.inputs[(st.st_dev, st.st_ino)] = path


def refuse_input(target: Path) -> None:
    """Raise :class:`OutputFileError` if ``target`` is a file the running command read."""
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


def load_journal_model() -> None:
    """Load the commit journal's model before a staged output's temporary exists.

    A commit of several outputs writes a journal; its model (pydantic) loads on
    first use, and loading it there would widen the window in which a kill leaves
    temporaries with no journal yet.
    """
    if _current is not None:
        import perception.io.journal_model  # noqa: F401


@contextlib.contextmanager
def output_transaction() -> Iterator[None]:
    """Stage every output written inside the block; commit them together at its end.

    If the block raises, every staged file and folder (and every folder made for
    them) is removed: a failed command writes nothing. Files read through
    :func:`~perception.io.input_files.read_input_bytes` inside the block cannot be
    outputs of it. Several outputs are committed through a journal
    (:func:`~perception.io.commit_journal.commit_outputs`).

    Raises:
        OutputFileError: an output is an input, or a rename fails.
    """
    global _current
    if _current is not None:  # nested: the outer transaction commits
        yield
        return
    _current = txn = Transaction()
    committed = False
    try:
        yield
        for _tmp, target in txn.staged:
            refuse_input(target)
        commit_outputs(txn.staged, txn.folders, txn.locks)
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
