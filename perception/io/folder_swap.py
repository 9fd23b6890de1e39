"""A folder put in place of another as a unit: one atomic exchange, or two renames.

Where Linux ``renameat2(RENAME_EXCHANGE)`` is at hand the new folder and the old one
swap in one step; elsewhere the old one is set aside under a temporary name
(``...-old.tmp``) first, which a run killed in between leaves for the next to put back.
"""

from __future__ import annotations

import ctypes
import os
import secrets
import shutil
from pathlib import Path

from perception.io.temp_locks import OLD_SUFFIX, temp_prefix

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


def replace_folder(tmp: Path, target: Path) -> None:
    """Put the folder ``tmp`` at ``target``, replacing a folder there as a unit.

    Raises:
        OSError: a rename fails.
    """
    if not target.exists():
        os.rename(tmp, target)
        return
    if _exchange(tmp, target):
        shutil.rmtree(tmp)  # now the old folder
        return
    old = target.with_name(f"{temp_prefix(target)}{secrets.token_hex(4)}{OLD_SUFFIX}")
    os.rename(target, old)
    os.rename(tmp, target)
    shutil.rmtree(old)
