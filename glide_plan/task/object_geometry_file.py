"""The geometry file's model (pydantic): it decides every file that is not plainly valid.

:func:`glide_plan.task.object_geometry.read_geometry` takes a plainly valid ``geometry.toml`` as
it is; any other comes here, to be read as pydantic reads it or refused with
pydantic's one-line message.
"""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from perception.geometry.shapes import ObjectShape
from perception.io.files import validation_message
from perception.io.validation import FILE_MODEL, ObjectSizeM


class ShapeEntry(BaseModel):
    """One ``[shapes.NAME]`` table: a shape for an object or a PDDL type (metres)."""

    model_config = ConfigDict(
        frozen=True, extra="forbid", allow_inf_nan=False, populate_by_name=True
    )

    kind: Literal["box", "cylinder", "plate", "sphere", "bin"]
    size_m: tuple[ObjectSizeM, ObjectSizeM, ObjectSizeM] | None = Field(None, alias="size-m")
    diameter_m: ObjectSizeM | None = Field(None, alias="diameter-m")
    height_m: ObjectSizeM | None = Field(None, alias="height-m")
    grasp_axis: Literal["x", "y", "any"] = Field("any", alias="grasp-axis")

    def shape(self) -> ObjectShape:
        """The :class:`ObjectShape`.

        Raises:
            ValueError: the sizes do not fit the kind.
        """
        if self.kind in ("box", "bin"):
            if self.size_m is None or self.diameter_m is not None:
                raise ValueError(f"a {self.kind} takes size-m = [x, y, z]")
            size = self.size_m
        elif self.kind == "sphere":
            if self.diameter_m is None or self.size_m is not None or self.height_m is not None:
                raise ValueError("a sphere takes diameter-m")
            size = (self.diameter_m,) * 3
        else:
            if self.diameter_m is None or self.height_m is None or self.size_m is not None:
                raise ValueError(f"a {self.kind} takes diameter-m and height-m")
            size = (self.diameter_m, self.diameter_m, self.height_m)
        return ObjectShape(kind=self.kind, size_m=size, grasp_axis=self.grasp_axis)


class GeometryFile(BaseModel):
    """Object sizes of a task (metres): a default and optional sizes per object."""

    model_config = FILE_MODEL

    default_size_m: ObjectSizeM
    sizes_m: dict[str, ObjectSizeM] = Field(default_factory=dict)
    shapes: dict[str, ShapeEntry] = Field(default_factory=dict)

    @field_validator("sizes_m")
    @classmethod
    def _positive(cls, sizes: dict[str, float]) -> dict[str, float]:
        for name, size in sizes.items():
            if not (math.isfinite(size) and size > 0):
                raise ValueError(f"the size of '{name}' must be a positive number of metres")
        return sizes


def validate_geometry(raw: dict[str, Any], default_size_m: float) -> GeometryFile:
    """A geometry file's table, validated by :class:`GeometryFile`.

    Args:
        raw: the file's table.
        default_size_m: the default size (metres) when the file gives none.

    Raises:
        ValueError: not valid: ``field: problem``.
    """
    try:
        return GeometryFile(
            default_size_m=raw.get("default-size-m", default_size_m),
            sizes_m=raw.get("sizes", {}),
            shapes=raw.get("shapes", {}),
        )
    except ValidationError as err:
        raise ValueError(validation_message(err)) from None


def validate_shapes(raw: dict[str, Any]) -> dict[str, ObjectShape]:
    """A geometry file's ``[shapes]`` tables, as shapes by object or type name.

    Raises:
        ValueError: not valid: ``shapes.NAME: problem``.
    """
    model = validate_geometry(raw, 0.065)
    out: dict[str, ObjectShape] = {}
    for name, entry in model.shapes.items():
        try:
            out[name] = entry.shape()
        except (ValueError, ValidationError) as err:
            text = validation_message(err) if isinstance(err, ValidationError) else str(err)
            raise ValueError(f"shapes.{name}: {text}") from None
    return out
