"""The commit journal's file model (pydantic), apart so reading an input needs no pydantic.

:mod:`perception.io.commit_journal` writes one journal per multi-output commit and
:mod:`perception.io.leftovers` reads it back only when a killed run left one behind.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class CommitJournal(BaseModel):
    """What a commit of several outputs is about to do (the roll-forward record).

    Attributes:
        files: ``(temporary, target)`` paths of the files to rename into place.
        folders: ``(temporary, target, inode)`` of the folders to put into place (the
            inode tells the new folder from the old one once they were swapped).
        journals: every copy of this journal (one in each target's folder).
        complete: always True; a journal cut short by a kill does not parse.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    files: list[tuple[str, str]]
    folders: list[tuple[str, str, int]]
    journals: list[str]
    complete: bool
