"""The table top: its outline in the table frame, as a circle or a rectangle.

Both outlines answer the same questions (:class:`Table`): which points lie on the
table, D_max (the largest distance between two of its points, the paper's
normaliser of transition distances), the area, the centre and the bounding box.
Every part of GLIDE that needs the table takes one of these values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from perception.errors import OptionError


class Table(Protocol):
    """A table outline in the table frame (metres)."""

    @property
    def d_max_m(self) -> float:
        """D_max: the largest distance between two points of the table (metres)."""
        ...

    @property
    def area_m2(self) -> float:
        """The table's area (square metres)."""
        ...

    @property
    def centre_m(self) -> tuple[float, float]:
        """The outline's centre (metres)."""
        ...

    @property
    def bounds_m(self) -> tuple[float, float, float, float]:
        """The bounding box ``(xmin, ymin, xmax, ymax)`` (metres)."""
        ...

    def contains(self, table_xy_m: np.ndarray) -> np.ndarray:
        """Which points lie on the table: shape ``(N, 2)`` -> boolean ``(N,)``."""
        ...

    def describe(self) -> str:
        """The outline as the CLI option that makes it."""
        ...


@dataclass(frozen=True)
class CircleTable:
    """A round table centred on the origin of the table frame.

    Attributes:
        radius_m: the radius (metres).
    """

    radius_m: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius_m) and self.radius_m > 0):
            raise ValueError(f"a table radius must be a positive number, got {self.radius_m}")

    @property
    def d_max_m(self) -> float:
        """D_max: the diameter (metres)."""
        return 2.0 * self.radius_m

    @property
    def area_m2(self) -> float:
        """The area (square metres)."""
        return math.pi * self.radius_m**2

    @property
    def centre_m(self) -> tuple[float, float]:
        """The centre: the origin."""
        return (0.0, 0.0)

    @property
    def bounds_m(self) -> tuple[float, float, float, float]:
        """The bounding box (metres)."""
        r = self.radius_m
        return (-r, -r, r, r)

    def contains(self, table_xy_m: np.ndarray) -> np.ndarray:
        """Which points lie on the table.

        Args:
            table_xy_m: points, shape ``(N, 2)``, metres.

        Returns:
            Boolean mask, shape ``(N,)`` (NaN points are off the table).
        """
        x, y = table_xy_m[:, 0], table_xy_m[:, 1]
        with np.errstate(invalid="ignore", over="ignore"):  # inf: off the table
            return np.asarray(x * x + y * y <= self.radius_m**2)

    def describe(self) -> str:
        """``--table-radius R``."""
        return f"--table-radius {self.radius_m:g}"


@dataclass(frozen=True)
class RectTable:
    """A rectangular table, axis-aligned in the table frame.

    Attributes:
        rect_m: ``(xmin, ymin, xmax, ymax)`` (metres).
    """

    rect_m: tuple[float, float, float, float]

    def __post_init__(self) -> None:
        xmin, ymin, xmax, ymax = self.rect_m
        if not all(math.isfinite(v) for v in self.rect_m) or xmax <= xmin or ymax <= ymin:
            raise ValueError(f"a table rectangle needs xmin < xmax, ymin < ymax: {self.rect_m}")

    @property
    def d_max_m(self) -> float:
        """D_max: the diagonal (metres)."""
        xmin, ymin, xmax, ymax = self.rect_m
        return math.hypot(xmax - xmin, ymax - ymin)

    @property
    def area_m2(self) -> float:
        """The area (square metres)."""
        xmin, ymin, xmax, ymax = self.rect_m
        return (xmax - xmin) * (ymax - ymin)

    @property
    def centre_m(self) -> tuple[float, float]:
        """The centre (metres)."""
        xmin, ymin, xmax, ymax = self.rect_m
        return ((xmin + xmax) / 2, (ymin + ymax) / 2)

    @property
    def bounds_m(self) -> tuple[float, float, float, float]:
        """The rectangle itself (metres)."""
        return self.rect_m

    def contains(self, table_xy_m: np.ndarray) -> np.ndarray:
        """Which points lie on the table.

        Args:
            table_xy_m: points, shape ``(N, 2)``, metres.

        Returns:
            Boolean mask, shape ``(N,)`` (NaN points are off the table).
        """
        x, y = table_xy_m[:, 0], table_xy_m[:, 1]
        xmin, ymin, xmax, ymax = self.rect_m
        with np.errstate(invalid="ignore"):
            return np.asarray((x >= xmin) & (x <= xmax) & (y >= ymin) & (y <= ymax))

    def describe(self) -> str:
        """``--table-rect XMIN,YMIN,XMAX,YMAX``."""
        return "--table-rect " + ",".join(f"{v:g}" for v in self.rect_m)


#: A table outline: a circle or a rectangle.
TableOutline = CircleTable | RectTable


def parse_table(radius_m: float | None, rect: str | None) -> TableOutline:
    """The table outline from ``--table-radius R`` or ``--table-rect XMIN,YMIN,XMAX,YMAX``.

    Raises:
        OptionError: neither or both given, or a malformed or empty outline.
    """
    if radius_m is None and rect is None:
        raise OptionError(
            "no table outline: give --table-radius R (metres) or --table-rect XMIN,YMIN,XMAX,YMAX"
        )
    if radius_m is not None and rect is not None:
        raise OptionError("give either --table-radius or --table-rect, not both")
    if radius_m is not None:
        if not math.isfinite(radius_m) or radius_m <= 0:
            raise OptionError(f"--table-radius must be a positive number of metres, got {radius_m}")
        return CircleTable(float(radius_m))
    assert rect is not None
    parts = rect.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 4 or not all(math.isfinite(v) for v in values):
        raise OptionError(f"--table-rect must be four numbers XMIN,YMIN,XMAX,YMAX, got '{rect}'")
    xmin, ymin, xmax, ymax = values
    if xmax <= xmin or ymax <= ymin:
        raise OptionError(f"--table-rect needs XMIN < XMAX and YMIN < YMAX, got '{rect}'")
    return RectTable((xmin, ymin, xmax, ymax))
