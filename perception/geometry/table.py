"""The table top: its outline in the table frame, as a circle or a rectangle.

Both outlines answer the same questions (:class:`Table`): which points lie on the
table, D_max (the largest distance between two of its points, the paper's
normaliser of transition distances), the area, the centre and the bounding box.
Every part of GLIDE that needs the table takes one of these values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Protocol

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

    def nearest(self, table_xy_m: np.ndarray) -> np.ndarray:
        """The nearest point on the table to each point: shape ``(N, 2)`` -> ``(N, 2)`` (m)."""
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

    def nearest(self, table_xy_m: np.ndarray) -> np.ndarray:
        """The nearest point on the table to each point (itself if on it).

        Args:
            table_xy_m: finite points, shape ``(N, 2)``, metres.

        Returns:
            Points on the table, shape ``(N, 2)``, metres.
        """
        xy = np.asarray(table_xy_m, dtype=float)
        r = np.linalg.norm(xy, axis=1, keepdims=True)
        scale = np.minimum(1.0, self.radius_m / np.maximum(r, 1e-300))
        return np.asarray(xy * scale)

    #: The parameter a message about this outline names (``{param}``, see :meth:`describe`).
    parameter: ClassVar[str] = "table_radius_m"

    def describe(self) -> str:
        """The outline as given, ``{param} R``.

        For a message with ``parameter=self.parameter``.
        """
        return f"{{param}} {self.radius_m:g}"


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

    def nearest(self, table_xy_m: np.ndarray) -> np.ndarray:
        """The nearest point on the table to each point (itself if on it).

        Args:
            table_xy_m: finite points, shape ``(N, 2)``, metres.

        Returns:
            Points on the table, shape ``(N, 2)``, metres.
        """
        xmin, ymin, xmax, ymax = self.rect_m
        xy = np.asarray(table_xy_m, dtype=float)
        return np.stack([np.clip(xy[:, 0], xmin, xmax), np.clip(xy[:, 1], ymin, ymax)], axis=1)

    #: The parameter a message about this outline names (``{param}``, see :meth:`describe`).
    parameter: ClassVar[str] = "table_rect"

    def describe(self) -> str:
        """The outline as given, ``{param} XMIN,YMIN,XMAX,YMAX``.

        For a message with ``parameter=self.parameter``.
        """
        return "{param} " + ",".join(f"{v:g}" for v in self.rect_m)


#: A table outline: a circle or a rectangle.
TableOutline = CircleTable | RectTable


def parse_table(table_radius_m: float | None, table_rect: str | None) -> TableOutline:
    """The table outline from a radius or a rectangle ``"XMIN,YMIN,XMAX,YMAX"``.

    Args:
        table_radius_m: a round table's radius (metres), or None.
        table_rect: a rectangular table's corners ``"XMIN,YMIN,XMAX,YMAX"`` (metres), or None.

    Raises:
        OptionError: neither or both given (``parameter="table"``), or a malformed or
            empty outline (``parameter`` the one that is).
    """
    if table_radius_m is None and table_rect is None:
        raise OptionError("no table outline: give {param}", parameter="table")
    if table_radius_m is not None and table_rect is not None:
        raise OptionError("two table outlines: give only one, {param}", parameter="table")
    if table_radius_m is not None:
        if not math.isfinite(table_radius_m) or table_radius_m <= 0:
            raise OptionError(
                f"{{param}} must be a positive number of metres, got {table_radius_m}",
                parameter="table_radius_m",
            )
        return CircleTable(float(table_radius_m))
    assert table_rect is not None
    rect = table_rect
    parts = rect.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 4 or not all(math.isfinite(v) for v in values):
        raise OptionError(
            f"{{param}} must be four numbers XMIN,YMIN,XMAX,YMAX, got '{rect}'",
            parameter="table_rect",
        )
    xmin, ymin, xmax, ymax = values
    if xmax <= xmin or ymax <= ymin:
        raise OptionError(
            f"{{param}} needs XMIN < XMAX and YMIN < YMAX, got '{rect}'", parameter="table_rect"
        )
    return RectTable((xmin, ymin, xmax, ymax))
