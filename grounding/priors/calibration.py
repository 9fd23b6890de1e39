"""A per-demonstration gaze offset, measured against known places.

Head-mounted gaze is often off by a few centimetres for a whole recording (a
calibration that slipped), the same way for every look. Where the task knows some
places (:mod:`grounding.priors.known_places`), the looks the grounding bound to them
measure that offset: the median, over those looks, of where the look fell minus
where the place is. Subtracting it from every fixation moves the other looks (the
picks) by the same amount.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from grounding.posterior.grounding_result import Grounding
from grounding.priors.known_places import KnownPlaces
from perception.fixations.program import FixationProgram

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


def calibrated(
    program: FixationProgram,
    places: KnownPlaces,
    run: Callable[[FixationProgram, KnownPlaces, bool], Grounding],
    min_looks: int = MIN_LOOKS,
) -> Grounding:
    """Ground, measure the gaze offset on the known places, ground the shifted program.

    Args:
        program: the fixation program.
        places: the known places (where gaze sees them).
        run: grounds a program given known places; its flag is ``False`` for the
            pass that measures the offset (it may leave its evidence NaN).
        min_looks: fewest looks at known places to measure from (fewer: the first
            grounding is returned, grounded again if it has no evidence).

    Returns:
        The grounding of the program with the offset removed (its program and
        instances are in the corrected frame; ``details["gaze_offset_m"]`` holds the
        offset), or the first grounding when it cannot be measured.
    """
    first = run(program, places, False)
    offset = place_offset(first, places, min_looks)
    if offset is None:
        logger.info("gaze offset: fewer than %d looks at known places; not removed", min_looks)
        return first if not math.isnan(first.log_evidence) else run(program, places, True)
    logger.info(
        "gaze offset %.1f, %.1f cm from %d looks at known places",
        100 * offset.offset_m[0],
        100 * offset.offset_m[1],
        offset.n_looks,
    )
    second = run(shifted(program, offset.offset_m), places, True)
    return replace(second, details={**second.details, "gaze_offset_m": offset.offset_m.tolist()})
