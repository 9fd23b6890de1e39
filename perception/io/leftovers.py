"""What a killed run left beside its outputs: journaled commits and temporaries.

A commit journal no live process holds is rolled forward (:func:`recover_commits`);
a temporary no live writer holds is removed, or, for a folder's old copy whose
replacement did not reach its place, put back (:func:`clean_stale_temporaries`).
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
from pathlib import Path
from typing import TYPE_CHECKING

from perception.errors import OutputFileError
from perception.io.commit_journal import JOURNAL_NAME
from perception.io.folder_swap import replace_folder
from perception.io.temp_locks import OLD_SUFFIX, TMP_NAME, abandoned

if TYPE_CHECKING:
    from perception.io.journal_model import CommitJournal

logger = logging.getLogger(__name__)


def _roll_forward(journal: CommitJournal) -> None:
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
            replace_folder(Path(tmp), Path(target))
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

    Raises:
        OutputFileError: a rename of the roll-forward fails.
    """
    try:
        names = [e.path for e in os.scandir(folder) if JOURNAL_NAME.match(e.name)]
    except OSError:
        return 0
    done = 0
    for name in names:
        if not abandoned(name, is_dir=False):
            continue
        from pydantic import ValidationError

        from perception.io.journal_model import CommitJournal

        try:
            journal = CommitJournal.model_validate_json(Path(name).read_bytes())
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


def clean_stale_temporaries(folder: str | Path) -> int:
    """Finish or undo what a killed GLIDE run left in ``folder``.

    First the commits a killed run had journaled are rolled forward
    (:func:`recover_commits`); then the temporary files and folders GLIDE's writers
    make (``.<name>.glide-<random>.tmp``) that no live writer holds are removed,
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
        found = TMP_NAME.match(entry.name)
        if not found:
            continue
        is_dir = entry.is_dir(follow_symlinks=False)
        if not abandoned(entry.path, is_dir):
            continue
        with contextlib.suppress(OSError):
            target = Path(folder) / found.group("name")
            if is_dir and entry.name.endswith(OLD_SUFFIX) and not target.exists():
                os.rename(entry.path, target)  # killed between the two renames
                logger.info("put %s back at %s, left by a killed run", entry.path, target)
            elif is_dir:
                shutil.rmtree(entry.path)
            else:
                os.unlink(entry.path)
            removed += 1
            logger.info("removed %s, left by a killed run", entry.path)
    return removed
