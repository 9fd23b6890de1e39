"""Colours a simulated object is drawn in: named, and far apart for a camera.

Each name is one of instance learning's colour classes
(:data:`perception.appearance.instance_learning.COLOUR_CLASSES`), its RGBA a saturated colour
in the middle of the class's hue range, so that the simulator's camera (and the
learner) tells every two of them apart (:mod:`perception.appearance.colour_names`). An object
whose name starts with a colour (``red-1``) is drawn in it; others (``plate-1``) get
the palette's colours in turn, skipping the ones the named objects already show.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable

from perception.appearance.colour_names import NAMED_RGBA, colour_in_name

__all__ = ["PALETTE", "assign_colours", "colour_in_name"]

logger = logging.getLogger(__name__)

#: Colour name -> RGBA (0-1), in the order unnamed objects get them.
PALETTE = NAMED_RGBA


def assign_colours(names: Iterable[str]) -> dict[str, str]:
    """A palette colour for every object: its name's, else the next one not shown.

    Args:
        names: the objects' symbols.

    Returns:
        name -> colour name (a key of :data:`PALETTE`). With more unnamed objects than
        free colours, the palette is reused in order.
    """
    names = list(names)
    out = {n: c for n in names if (c := colour_in_name(n)) is not None}
    free = [c for c in PALETTE if c not in set(out.values())] or list(PALETTE)
    k = 0
    for n in names:
        if n not in out:
            out[n] = free[k % len(free)]
            k += 1
    if k > len(free):
        logger.info("%d objects without a colour in their name share %d colours", k, len(free))
    return out
