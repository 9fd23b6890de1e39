"""A pydantic error from a user's file is one line, whatever the keys it holds."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from pydantic import BaseModel, ConfigDict

from perception.errors import InputFileError
from perception.io.json_toml import read_json_model


class _Table(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")
    radius_m: float


class _Scene(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")
    table: _Table


def test_a_key_holding_a_newline_is_escaped_in_one_line(tmp_path: Path) -> None:
    # found by Hypothesis in the fuzz suite: the key "\n" under "table"
    path = tmp_path / "scene.json"
    path.write_text(json.dumps({"table": {"radius_m": 0.6, "\n": 1}}), encoding="utf-8")
    with pytest.raises(InputFileError) as info:
        read_json_model(path, _Scene, "scene file")
    assert str(info.value) == (
        f"{path}: not a scene file: table.\\n: Extra inputs are not permitted"
    )


def test_a_long_key_is_cut_short(tmp_path: Path) -> None:
    path = tmp_path / "scene.json"
    path.write_text(json.dumps({"table": {"radius_m": 0.6}, "k" * 5000: 1}), encoding="utf-8")
    with pytest.raises(InputFileError) as info:
        read_json_model(path, _Scene, "scene file")
    assert str(info.value) == (
        f"{path}: not a scene file: {'k' * 57}...: Extra inputs are not permitted"
    )
