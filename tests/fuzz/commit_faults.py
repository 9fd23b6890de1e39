"""Run ``glide`` and SIGKILL it at one step of a commit of several outputs.

    python tests/fuzz/commit_faults.py STEP [glide arguments...]

runs ``python -m glide_plan [glide arguments...]`` in this process with the commit
journal's steps (:mod:`perception.io.commit_journal`) wrapped, so that the process
kills itself with SIGKILL right at ``STEP``, one of :data:`COMMIT_STEPS` (or
``folder-<k>``: after the k-th folder swap). The product code holds no such hook:
the fault comes from here, as a real kill would.
"""

from __future__ import annotations

import os
import runpy
import signal
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = Path(__file__).resolve()

#: The steps of a commit of several outputs (two files) a kill can hit: before its
#: journal is written, once every copy is written, after the k-th file's rename, and
#: after the first copy of the journal is removed.
COMMIT_STEPS = ("before-journal", "journal-written", "file-0", "file-1", "journal-removed")


def _die() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def arm(step: str) -> None:
    """Wrap the commit journal's steps so that this process dies at ``step``."""
    from perception.io import commit_journal
    from perception.io.commit_journal import JOURNAL_NAME
    from perception.io.temp_locks import TMP_NAME

    real_write, real_swap = commit_journal.write_journal, commit_journal.replace_folder
    real_replace, real_unlink = os.replace, os.unlink
    done = {"journal": False, "file": 0, "folder": 0}

    def write_journal(journal: Any, locks: list[int]) -> None:
        if step == "before-journal":
            _die()
        real_write(journal, locks)
        done["journal"] = True
        if step == "journal-written":
            _die()

    def replace(src: Any, dst: Any, *args: Any, **kwargs: Any) -> None:
        real_replace(src, dst, *args, **kwargs)
        if done["journal"] and TMP_NAME.match(os.path.basename(os.fsdecode(src))):
            if step == f"file-{done['file']}":
                _die()
            done["file"] += 1

    def replace_folder(tmp: Path, target: Path) -> None:
        real_swap(tmp, target)
        if done["journal"]:
            if step == f"folder-{done['folder']}":
                _die()
            done["folder"] += 1

    def unlink(path: Any, *args: Any, **kwargs: Any) -> None:
        real_unlink(path, *args, **kwargs)
        name = os.path.basename(os.fsdecode(path))
        if done["journal"] and step == "journal-removed" and JOURNAL_NAME.match(name):
            _die()

    commit_journal.write_journal = write_journal
    commit_journal.replace_folder = replace_folder
    os.replace = replace
    os.unlink = unlink


def main(argv: list[str]) -> None:
    """``STEP [glide arguments...]``: run the command line, killed at ``STEP``."""
    if not argv:
        raise SystemExit("usage: commit_faults.py STEP [glide arguments...]")
    step, *args = argv
    sys.path.insert(0, str(ROOT))
    arm(step)
    sys.argv = ["glide", *args]
    runpy.run_module("glide_plan", run_name="__main__")


if __name__ == "__main__":
    main(sys.argv[1:])
