"""Named colours: the classes instance learning tells apart, as colours to draw.

The names are :data:`perception.appearance.instance_learning.COLOUR_CLASSES` (without the
achromatic ones); each RGBA is a saturated colour in the middle of its hue range,
far from the others for a camera. A symbol whose name starts with one of them
(``red-1``, ``blue_bin``) is taken to be that colour.
"""

from __future__ import annotations

#: Colour name -> RGBA (0-1).
NAMED_RGBA: dict[str, tuple[float, float, float, float]] = {
    "blue": (0.1, 0.2, 0.9, 1.0),
    "red": (0.9, 0.1, 0.1, 1.0),
    "green": (0.1, 0.7, 0.2, 1.0),
    "yellow": (0.95, 0.85, 0.1, 1.0),
    "purple": (0.55, 0.15, 0.9, 1.0),
    "orange": (0.95, 0.5, 0.1, 1.0),
    "cyan": (0.1, 0.8, 0.85, 1.0),
    "magenta": (0.9, 0.1, 0.65, 1.0),
}


def colour_in_name(name: str) -> str | None:
    """The colour a symbol's name starts with (``red-1`` -> ``red``), if any."""
    head = name.split("-")[0].split("_")[0].lower()
    return head if head in NAMED_RGBA else None
