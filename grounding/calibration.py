"""A per-demonstration gaze offset, measured against known places.

Head-mounted gaze is often off by a few centimetres for a whole recording (a
calibration that slipped), the same way for every look. Where the task knows some
places (:mod:`grounding.known_places`), the looks the grounding bound to them
measure that offset: the median, over those looks, of where the look fell minus
where the place is. Subtracting it from every fixation moves the other looks (the
picks) by the same amount.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np

from grounding.known_places import KnownPlaces
from grounding.method import Grounding
from perception.fixations import FixationProgram

logger = logging.getLogger(__name__)

#: Fewest looks at known places needed to measure an offset.
MIN_LOOKS = 3


@dataclass(frozen=True)
class GazeOffset:
    """A measured gaze offset.

    Attributes:
        offset_m: shape ``(2,)``: median of look minus place, metres, table frame.
        spread_m: median distance of the looks' offsets from it (m).
        n_looks: how many looks at known places measured it.
    """

    offset_m: np.ndarray
    spread_m: float
    n_looks: int


def place_offset(
    grounding: Grounding, places: KnownPlaces, min_looks: int = MIN_LOOKS
) -> GazeOffset | None:
    """The gaze offset the grounding's looks at known places show (None: too few looks).

    Args:
        grounding: a grounding whose plan looks at some known places.
        places: the known places.
        min_looks: fewest looks at known places to measure from.
    """
    diffs = []
    for j, step in enumerate(grounding.plan):
        place = places.get(step.item)
        if place is None or grounding.summary.n_eff[j] <= 0:
            continue
        diffs.append(grounding.summary.mean_m[j] - np.asarray(place.xy_m))
    if len(diffs) < min_looks:
        return None
    d = np.asarray(diffs)
    offset = np.median(d, axis=0)
    spread = float(np.median(np.linalg.norm(d - offset, axis=1)))
    return GazeOffset(offset, spread, len(diffs))


def shifted(program: FixationProgram, offset_m: np.ndarray) -> FixationProgram:
    """The program with ``offset_m`` (shape ``(2,)``, m) subtracted from every fixation."""
    return replace(program, table_xy_m=program.table_xy_m - offset_m)
