"""The geometry file's model (pydantic): it decides every file that is not plainly valid.

:func:`glide_plan.task.object_geometry.read_geometry` takes a plainly valid ``geometry.toml`` as
it is; any other comes here, to be read as pydantic reads it or refused with
pydantic's one-line message.
"""

from __future__ import annotations

import math
from typing import Any

from pydantic import BaseModel, Field, ValidationError, field_validator

from glide_plan.task.loading import DEFAULT_OBJECT_SIZE_M
from glide_plan.task.object_geometry import Geometry
from perception.io.json_toml import validation_message
from perception.io.validation import FILE_MODEL, ObjectSizeM


class GeometryFile(BaseModel):
    """Object sizes of a task (metres): a default and optional sizes per object."""

    model_config = FILE_MODEL

    default_size_m: ObjectSizeM = Field(DEFAULT_OBJECT_SIZE_M)
    sizes_m: dict[str, ObjectSizeM] = Field(default_factory=dict)

    @field_validator("sizes_m")
    @classmethod
    def _positive(cls, sizes: dict[str, float]) -> dict[str, float]:
        for name, size in sizes.items():
            if not (math.isfinite(size) and size > 0):
                raise ValueError(f"the size of '{name}' must be a positive number of metres")
        return sizes


def validate_geometry(raw: dict[str, Any], source: str) -> Geometry:
    """A geometry file's table, validated by :class:`GeometryFile`.

    Raises:
        ValueError: not valid: ``field: problem``.
    """
    try:
        model = GeometryFile(
            default_size_m=raw.get("default-size-m", DEFAULT_OBJECT_SIZE_M),
            sizes_m=raw.get("sizes", {}),
        )
    except ValidationError as err:
        raise ValueError(validation_message(err)) from None
    return Geometry(model.default_size_m, dict(model.sizes_m), source)
