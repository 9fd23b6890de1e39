"""What every segmentation of one program shares: its ends, minimum durations and bonuses.

The plain chain (:func:`~grounding.segmentation.segment_chain.segment`), the chain with
glances inside transitions (:func:`~grounding.segmentation.glances.segment_with_glances`)
and the chain with a step-duration prior (:mod:`grounding.priors.durations`) take the same
constraints and per-fixation priors: one :class:`SegmentationOptions`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np


@dataclass(frozen=True, eq=False)
class SegmentationOptions:
    """The constraints and per-fixation priors of a segmentation into ``2L - 1`` segments.

    The default is the paper's chain: the first item starts at the first fixation, the
    last ends at the last one, no minimum durations, no bonuses.

    Attributes:
        free_ends: allow a look-around before the first and after the last item (two
            optional, possibly empty, transition-like segments at the ends).
        min_item_s: an item segment (its main look, with glances) lasts at least this
            long, seconds (first to last fixation; needs the sample times); shorter
            looks can only be glances inside a transition.
        item_bonus: per-fixation log-likelihood added inside each step's item segment:
            L arrays of shape ``(T,)`` (a role prior, looks at known places), or ``None``.
        trans_bonus: the same inside transitions (and glances), shape ``(T,)``, or ``None``.
        min_head_s: with ``free_ends``, the first item starts at least this long after
            ``t0_s``, seconds (needs the sample times).
        t0_s: when the recording started, seconds (``None``: at the first fixation).
    """

    free_ends: bool = False
    min_item_s: float = 0.0
    item_bonus: Sequence[np.ndarray] | None = None
    trans_bonus: np.ndarray | None = None
    min_head_s: float = 0.0
    t0_s: float | None = None
