"""A plainly valid geometry file is read without pydantic, exactly as the file model reads it."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from glide_plan.task.object_geometry import (
    DEFAULT_OBJECT_SIZE_M,
    Geometry,
    _plain_geometry,
    read_geometry,
)
from glide_plan.task.object_geometry_file import validate_geometry

SIZES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e-4, 10.0, 10.000001, 9.99e-5, 0.065, 0, -1, 1, 10, 11]),
    st.integers(-3, 20),
    st.booleans(),
    st.text(max_size=4),
)


def _model(raw: dict[str, Any]) -> Any:
    try:
        model = validate_geometry(raw, DEFAULT_OBJECT_SIZE_M)
    except ValueError as err:
        return ("error", str(err))
    return Geometry(model.default_size_m, dict(model.sizes_m), "g.toml")


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, Geometry) and isinstance(b, Geometry):
        return a == b and all(type(v) is float for v in (a.default_size_m, *a.sizes_m.values()))
    return bool(a == b)


@given(
    default=st.one_of(st.none(), SIZES),
    sizes=st.one_of(st.dictionaries(st.sampled_from(["blue-1", "red-1"]), SIZES), SIZES),
)
def test_plain_files_read_as_the_file_model_reads_them(default: Any, sizes: Any) -> None:
    raw: dict[str, Any] = {"sizes": sizes}
    if default is not None:
        raw["default-size-m"] = default
    plain = _plain_geometry(raw, "g.toml")
    if plain is not None:
        assert _same(plain, _model(raw)), raw


def test_what_pydantic_also_accepts_goes_to_the_file_model(tmp_path: Path) -> None:
    path = tmp_path / "geometry.toml"
    path.write_text('default-size-m = true\n[sizes]\nblue-1 = "0.1"\n')  # lax pydantic reads
    assert _plain_geometry({"default-size-m": True}, "g") is None
    assert read_geometry(path) == Geometry(1.0, {"blue-1": 0.1}, str(path))


def test_every_valid_size_is_taken_plainly() -> None:
    for size in (1e-4, 0.065, 1, 10, 10.0):
        assert _plain_geometry({"default-size-m": size, "sizes": {"a": size}}, "g") is not None


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("default-size-m = 0.0\n", r"default_size_m: Input should be greater than or equal to"),
        ("default-size-m = [1]\n", r"default_size_m: Input should be a valid number"),
        ('[sizes]\nblue-1 = "big"\n', r"sizes_m\.blue-1: Input should be a valid number"),
        ("[sizes]\nblue-1 = 11\n", r"sizes_m\.blue-1: Input should be less than or equal to 10"),
    ],
)
def test_other_files_get_the_file_models_message(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "geometry.toml"
    path.write_text(text)
    with pytest.raises(Exception, match=r"geometry\.toml: not a geometry file: " + message):
        read_geometry(path)


def test_the_bundled_geometry_files() -> None:
    root = Path(__file__).parents[3] / "domains"
    for path in sorted(root.glob("*/geometry.toml")):
        geometry = read_geometry(path)
        assert math.isclose(geometry.size_of("no-such-object"), geometry.default_size_m)
        assert geometry.source == str(path)
