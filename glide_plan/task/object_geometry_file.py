"""The geometry file's model (pydantic): it decides every file that is not plainly valid.

:func:`glide_plan.task.object_geometry.read_geometry` takes a plainly valid ``geometry.toml`` as
it is; any other comes here, to be read as pydantic reads it or refused with
pydantic's one-line message.
"""

from __future__ import annotations

import math
from typing import Any

from pydantic import BaseModel, Field, ValidationError, field_validator

from perception.io.files import validation_message
from perception.io.validation import FILE_MODEL, ObjectSizeM


class GeometryFile(BaseModel):
    """Object sizes of a task (metres): a default and optional sizes per object."""

    model_config = FILE_MODEL

    default_size_m: ObjectSizeM
    sizes_m: dict[str, ObjectSizeM] = Field(default_factory=dict)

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
        )
    except ValidationError as err:
        raise ValueError(validation_message(err)) from None
