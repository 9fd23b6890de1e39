"""What each sample of a labelled fixation program is, as written in its ``label`` column.

A label ``k >= 0`` says the sample belongs to the item dwell of plan step ``k``; the
negative codes are :class:`FixationLabel`. Simulated demonstrations
(``glide simulate``) and imported ones with ground truth (``glide import gaipat``)
write labels; ``glide fit`` and ``glide evaluate`` read them; ``glide ground``
ignores them.
"""

from __future__ import annotations

import enum


class FixationLabel(enum.IntEnum):
    """The negative label codes: samples that belong to no step's item dwell."""

    TRANSITION = -1
    GLANCE = -2
    OUTLIER = -3
    OFF_TABLE = -4
    MISSING = -5

    @property
    def description(self) -> str:
        """The code's name as the docs write it (``off-table``)."""
        return self.name.lower().replace("_", "-")
