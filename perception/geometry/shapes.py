"""Object shapes on the table: boxes, cylinders, plates, spheres, and bins that hold them.

An :class:`ObjectShape` is what a robot and a simulator need of an object: its kind,
its extents along its own axes (``size_m``: x, y, z; a cylinder's or plate's x and y
are its diameter, a sphere's three its diameter) and how a parallel gripper takes it
(:attr:`ObjectShape.grasp_axis`: the object axis the fingers close along, from above).
A ``bin`` is a container location: ``size_m`` is its inside footprint and wall height,
and objects put into it stand side by side where there is room
(:func:`slots_in`). All lengths are metres; an object's frame has its origin at its
geometric centre, z up, standing on its base.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, model_validator

from perception.io.validation import FILE_MODEL, ObjectSizeM

__all__ = ["BIN_FLOOR_M", "SHAPE_KINDS", "ObjectShape", "slots_in"]

ShapeKind = Literal["box", "cylinder", "plate", "sphere", "bin"]
#: The shapes a geometry file may declare.
SHAPE_KINDS: tuple[str, ...] = ("box", "cylinder", "plate", "sphere", "bin")


class ObjectShape(BaseModel):
    """An object's shape and grasp (metres).

    Attributes:
        kind: ``box``, ``cylinder``, ``plate`` (a flat cylinder: a disc, a saucer),
            ``sphere``, or ``bin`` (a container location: its inside and wall height).
        size_m: extents along the object's x, y, z (a box's three sides; a cylinder's
            or plate's diameter, diameter and height; a sphere's diameter three times).
        grasp_axis: the object axis the fingers close along, from above: ``x``, ``y``
            or ``any`` (the narrower of the two, turned to keep clear of neighbours).
    """

    model_config = FILE_MODEL

    kind: ShapeKind = "box"
    size_m: tuple[ObjectSizeM, ObjectSizeM, ObjectSizeM]
    grasp_axis: Literal["x", "y", "any"] = "any"

    @model_validator(mode="after")
    def _round_is_round(self) -> ObjectShape:
        x, y, z = self.size_m
        if self.kind in ("cylinder", "plate") and not math.isclose(x, y, rel_tol=1e-9):
            raise ValueError(f"a {self.kind}'s size_m is diameter, diameter, height")
        if self.kind == "sphere" and not (math.isclose(x, y) and math.isclose(x, z)):
            raise ValueError("a sphere's size_m is its diameter three times")
        return self

    @classmethod
    def cube(cls, size_m: float) -> ObjectShape:
        """A cube of edge ``size_m``."""
        return cls(kind="box", size_m=(size_m, size_m, size_m))

    @property
    def height_m(self) -> float:
        """Its height standing on its base."""
        return float(self.size_m[2])

    @property
    def footprint_m(self) -> tuple[float, float]:
        """Its extents on the table plane, along its x and y."""
        return (float(self.size_m[0]), float(self.size_m[1]))

    @property
    def radius_m(self) -> float:
        """The radius of the smallest circle about its centre holding its footprint."""
        x, y = self.footprint_m
        if self.kind in ("cylinder", "plate", "sphere"):
            return x / 2
        return math.hypot(x, y) / 2

    @property
    def is_round(self) -> bool:
        """A cylinder, plate or sphere: the same width whichever way it is turned."""
        return self.kind in ("cylinder", "plate", "sphere")

    def grasp_width_m(self) -> float:
        """The opening between the fingers on it, closing along :attr:`grasp_axis`."""
        x, y = self.footprint_m
        if self.grasp_axis == "x":
            return x
        if self.grasp_axis == "y":
            return y
        return min(x, y)

    def describe(self) -> str:
        """The shape in words: ``cylinder 6.0 x 8.0 cm``."""
        x, y, z = (v * 100 for v in self.size_m)
        if self.is_round and self.kind != "sphere":
            return f"{self.kind} {x:.1f} cm across, {z:.1f} cm high"
        if self.kind == "sphere":
            return f"sphere {x:.1f} cm across"
        return f"{self.kind} {x:.1f} x {y:.1f} x {z:.1f} cm"


#: Thickness of a bin's floor (m): what it holds stands this much above the table top.
BIN_FLOOR_M = 0.004
#: Room left between neighbours in a bin (m): a finger and its travel as it opens.
BIN_GAP_M = 0.03
#: Room left between an object and a bin's wall (m).
BIN_WALL_GAP_M = 0.01


def slots_in(
    bin_shape: ObjectShape, item_footprint_m: tuple[float, float], count: int
) -> list[tuple[float, float]]:
    """Where ``count`` objects of one footprint stand side by side in a bin.

    The objects stand on a grid centred in the bin, :data:`BIN_GAP_M` apart and at
    least :data:`BIN_WALL_GAP_M` from the walls; the slots nearest the centre are used
    first.

    Args:
        bin_shape: the bin (``size_m``: inside x, inside y, wall height).
        item_footprint_m: the objects' extents on the table plane (the larger is used
            along both axes, so any turn fits).
        count: how many objects.

    Returns:
        Up to ``count`` slot centres in the bin's frame (metres): as many as fit (an
        object that finds no slot is stacked on one of them).
    """
    side = max(item_footprint_m) + BIN_GAP_M
    inside_x, inside_y = bin_shape.footprint_m
    nx = max(int((inside_x - 2 * BIN_WALL_GAP_M + BIN_GAP_M) // side), 0)
    ny = max(int((inside_y - 2 * BIN_WALL_GAP_M + BIN_GAP_M) // side), 0)
    slots: list[tuple[float, float]] = []
    for j in range(ny):
        for i in range(nx):
            slots.append(((i - (nx - 1) / 2) * side, (j - (ny - 1) / 2) * side))
    # the fewest rows for count objects: fill the bin from its centre outwards
    slots.sort(key=lambda s: (math.hypot(*s), s))
    return slots[:count]
