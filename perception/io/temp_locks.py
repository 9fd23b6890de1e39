"""Temporary files and folders of a writer, named ``.<name>.glide-<random>.tmp`` and locked.

A writer locks (``flock``) what it makes from the moment it exists until it is in
place; the lock dies with the process, so the next write beside them removes exactly
those left by a run that is gone, whatever became of its process id.
"""

from __future__ import annotations

import fcntl
import os
import re
import time
from pathlib import Path

#: Suffix of every temporary; a folder's old copy, set aside during a swap, ends in
#: :data:`OLD_SUFFIX`.
TMP_SUFFIX = ".tmp"
OLD_SUFFIX = "-old.tmp"
#: A temporary's name; ``name`` is its target's.
TMP_NAME = re.compile(r"^\.(?P<name>.+)\.glide-[^.]+\.tmp$")
#: A temporary file or folder younger than this (seconds) and empty may be one a
#: live writer has just made and not locked yet: it is not removed.
FRESH_S = 2.0


def temp_prefix(target: Path) -> str:
    """The name prefix of ``target``'s temporaries (``.<name>.glide-``)."""
    return f".{target.name}.glide-"


def lock(fd: int) -> bool:
    """Take an exclusive ``flock`` on ``fd`` without waiting; False if another holds it."""
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    except OSError:
        return True  # no locks on this file system: treat it as free
    return True


def abandoned(path: str, is_dir: bool) -> bool:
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
        if not lock(fd):
            return False
        st = os.fstat(fd)
        empty = not os.listdir(path) if is_dir else st.st_size == 0
        return not (empty and time.time() - st.st_mtime < FRESH_S)
    finally:
        os.close(fd)  # drops our lock


def locked_fd(path: str | Path, is_dir: bool = False) -> int:
    """A descriptor holding the writer's lock on what it just made (see :func:`abandoned`)."""
    fd = os.open(path, os.O_RDONLY | (os.O_DIRECTORY if is_dir else 0))
    lock(fd)
    return fd
