"""Several outputs of one command renamed into place as a unit, through a journal.

Before the first rename, a journal naming every rename (:class:`CommitJournal`) is
written and synced into each target's folder; it is removed after the last. A kill at
any point leaves either no journal (the old outputs, or all the new ones) or a journal
the next run in any of those folders rolls forward
(:func:`perception.io.leftovers.recover_commits`) before it reads or writes there.
"""

from __future__ import annotations

import contextlib
import os
import re
import secrets
from pathlib import Path
from typing import TYPE_CHECKING

from perception.io.folder_swap import replace_folder
from perception.io.temp_locks import lock

if TYPE_CHECKING:  # pydantic loads only when a journal is written or read
    from perception.io.journal_model import CommitJournal

#: A journal's file name (in each target's folder).
JOURNAL_NAME = re.compile(r"^\.glide-commit-[0-9a-f]+\.journal$")


def fsync_folder(folder: Path) -> None:
    """Sync a folder's entries to disk (a rename or a new file in it); errors are ignored."""
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def write_journal(journal: CommitJournal, locks: list[int]) -> None:
    """Write every copy of ``journal``, each locked by this process and synced to disk.

    Args:
        journal: the commit's record.
        locks: the descriptors holding the commit's locks; each copy's is added.

    Raises:
        OSError: a copy exists already or cannot be written.
    """
    data = journal.model_dump_json().encode("utf-8")
    for name in journal.journals:
        fd = os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        lock(fd)
        locks.append(fd)
        os.write(fd, data)
        os.fsync(fd)
        fsync_folder(Path(name).parent)


def commit_outputs(
    staged: list[tuple[Path, Path]], folders: list[tuple[Path, Path]], locks: list[int]
) -> None:
    """Rename outputs into place; several as one unit, through a journal (see the module).

    Args:
        staged: ``(temporary, target)`` of each file, in the order written.
        folders: ``(temporary, target)`` of each folder.
        locks: the descriptors locking the temporaries (the journal's are added).

    Raises:
        OSError: a journal or a rename fails.
    """
    if len(staged) + len(folders) < 2:
        for tmp, target in staged:
            os.replace(tmp, target)
        for tmp, target in folders:
            replace_folder(tmp, target)
        return
    from perception.io.journal_model import CommitJournal

    token = secrets.token_hex(8)
    parents = sorted({str(t.parent.resolve()) for _, t in [*staged, *folders]})
    journal = CommitJournal(
        files=[(str(tmp.resolve()), str(t.resolve())) for tmp, t in staged],
        folders=[(str(tmp.resolve()), str(t.resolve()), tmp.stat().st_ino) for tmp, t in folders],
        journals=[os.path.join(p, f".glide-commit-{token}.journal") for p in parents],
        complete=True,
    )
    try:
        write_journal(journal, locks)
    except OSError:
        for name in journal.journals:  # nothing was renamed yet: no journal either
            with contextlib.suppress(OSError):
                os.unlink(name)
        raise
    for tmp, target in staged:
        os.replace(tmp, target)
    for tmp, target in folders:
        replace_folder(tmp, target)
    for name in journal.journals:
        os.unlink(name)
