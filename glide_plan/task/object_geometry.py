"""A task's object sizes: ``geometry.toml`` beside the domain.

``default-size-m = 0.065`` and an optional ``[sizes]`` table per object (metres).
Without the file the size is the paper's 6.5 cm cube. A plainly valid file (sizes
that are numbers from 0.1 mm to 10 m) is read as it is; any other goes to the file
model (:mod:`glide_plan.task.object_geometry_file`, pydantic) for its value or its message, so
that loading a task needs no pydantic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from perception.errors import InputFileError
from perception.io.json_toml import load_toml

if TYPE_CHECKING:
    from perception.geometry.shapes import ObjectShape

__all__ = ["DEFAULT_OBJECT_SIZE_M", "GEOMETRY_FILENAME", "Geometry", "read_geometry"]

GEOMETRY_FILENAME = "geometry.toml"
#: The paper's cubes (metres): the size of an object no geometry file names.
DEFAULT_OBJECT_SIZE_M = 0.065

#: Object sizes accepted (metres), as ``perception.io.validation.ObjectSizeM``.
SIZE_RANGE_M = (1e-4, 10.0)


@dataclass(frozen=True)
class Geometry:
    """Object sizes of a task (metres): a default and optional sizes per object.

    Attributes:
        default_size_m: the size of an object not in ``sizes``.
        sizes_m: sizes of named objects.
        source: the file they were read from (``None``: the stated default).
    """

    default_size_m: float = DEFAULT_OBJECT_SIZE_M
    sizes_m: dict[str, float] = field(default_factory=dict)
    source: str | None = None
    shapes: dict[str, ObjectShape] = field(default_factory=dict)

    def size_of(self, obj: str) -> float:
        """The size of ``obj`` (metres)."""
        return self.sizes_m.get(obj, self.default_size_m)

    def shape_of(self, obj: str, types: tuple[str, ...] = ()) -> ObjectShape | None:
        """The shape declared for ``obj``, or else for its nearest type (``None``: none).

        Args:
            obj: the object's name.
            types: its PDDL type, then that type's ancestors.
        """
        for key in (obj, *types):
            if key in self.shapes:
                return self.shapes[key]
        return None


def _plain_size(value: Any) -> float | None:
    """A size that is plainly valid, as a float, or ``None`` (the file model decides)."""
    if type(value) not in (int, float):  # not bool, not a string
        return None
    if not (math.isfinite(value) and SIZE_RANGE_M[0] <= value <= SIZE_RANGE_M[1]):
        return None
    return float(value)


def _plain_geometry(raw: dict[str, Any], source: str) -> Geometry | None:
    """The geometry a plainly valid file holds, or ``None`` (the file model decides)."""
    default = _plain_size(raw.get("default-size-m", DEFAULT_OBJECT_SIZE_M))
    sizes = raw.get("sizes", {})
    if default is None or not isinstance(sizes, dict):
        return None
    plain = {name: _plain_size(size) for name, size in sizes.items()}
    if any(size is None for size in plain.values()):
        return None
    return Geometry(default, {n: s for n, s in plain.items() if s is not None}, source)


def read_geometry(path: str | Path | None) -> Geometry:
    """Object sizes from a ``geometry.toml`` file (``None``: the 6.5 cm default).

    Raises:
        InputFileError: not TOML, not UTF-8, an unknown key, or a size that is not a
            positive number.
    """
    if path is None:
        return Geometry()
    path = Path(path)
    raw = load_toml(path, "geometry file")
    unknown = sorted(set(raw) - {"default-size-m", "sizes", "shapes"})
    if unknown:
        raise InputFileError(
            f"unknown key '{unknown[0]}' (a geometry file holds default-size-m, [sizes] "
            "and [shapes])",
            path,
        )
    plain = _plain_geometry(raw, str(path)) if "shapes" not in raw else None
    if plain is not None:
        return plain
    from glide_plan.task.object_geometry_file import (  # pydantic: only here
        validate_geometry,
        validate_shapes,
    )

    if "shapes" in raw:
        try:
            shapes = validate_shapes(raw)
        except ValueError as err:
            raise InputFileError(f"not a geometry file: {err}", path) from err
        model = validate_geometry(raw, DEFAULT_OBJECT_SIZE_M)
        return Geometry(model.default_size_m, dict(model.sizes_m), str(path), shapes)

    try:
        model = validate_geometry(raw, DEFAULT_OBJECT_SIZE_M)
    except ValueError as err:
        raise InputFileError(f"not a geometry file: {err}", path) from err
    return Geometry(model.default_size_m, dict(model.sizes_m), str(path))
