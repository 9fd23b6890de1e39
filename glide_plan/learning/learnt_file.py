"""The learnt-appearances file (``appearances.json``) and the job record it is written from.

:class:`LearntAppearances` is the file's model (its JSON schema is written beside it);
:func:`read_learnt` reads it back, :func:`read_declared_colours` reads an attributes
file's ``[colour]`` table. The job that produces them is
:mod:`glide_plan.learning.appearance_job`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from grounding.report.grounded_plan import GroundedPlan
from perception.appearance.instance_learning import COLOUR_CLASSES, InstanceAppearance, View
from perception.errors import InputFileError

SCHEMA_VERSION = "1"
APPEARANCES_FILENAME = "appearances.json"


class ImageInfo(BaseModel):
    """One image learnt from."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    image: str
    camera: str


class LearntInstance(BaseModel):
    """What one grounded instance looks like."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    symbol: str
    version: int
    status: Literal["learnt", "no-object"] = Field(
        description="no-object: the crops show only background (an empty place)"
    )
    colour: str | None = Field(description="most probable colour class")
    colour_probabilities: dict[str, float] = Field(
        description=f"share of its pixels in each class ({', '.join(COLOUR_CLASSES)})"
    )
    mean_bgr: tuple[float, float, float] = Field(description="mean colour, 0-255, B G R")
    size_m: float | None = Field(description="side of the cube its silhouette fits (metres)")
    size_std_m: float | None = Field(description="spread of the size over the images (metres)")
    table_xy_m: tuple[float, float] = Field(description="grounded mean position (table frame)")
    n_fixations: int
    n_crops: int
    n_crops_used: int = Field(description="crops that agreed on its object")
    mean_crop: str | None = Field(description="mean appearance image, relative to this file")
    crops: list[str] = Field(description="crop images used, relative to this file")


class GoalObject(BaseModel):
    """Where an object ends up in the plan's goal arrangement."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    symbol: str
    table_xy_m: tuple[float, float]
    level: int = Field(description="stack level (0: on the table)")


class LearntAppearances(BaseModel):
    """The appearance of every grounded instance (``glide learn``)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    schema_version: str = SCHEMA_VERSION
    grounded_plan: str
    fixations: str
    images: list[ImageInfo]
    background: list[tuple[float, float, float, float]] = Field(
        description="background colours: chromaticity r, g and brightness range lo, hi (0-255)"
    )
    instances: dict[str, LearntInstance]
    goal: list[GoalObject]
    figure: str


@dataclass(frozen=True)
class LearnJob:
    """A finished learning job, before it is written.

    Attributes:
        model: the JSON model.
        appearances: instance key -> its appearance (arrays).
        views: the images learnt from.
        grounded: the grounded plan.
    """

    model: LearntAppearances
    appearances: dict[str, InstanceAppearance]
    views: list[View]
    grounded: GroundedPlan


def read_declared_colours(path: str | Path) -> dict[str, str]:
    """Read an attributes file's declared colours: ``[colour]`` ``symbol = "red"`` (TOML).

    Raises:
        InputFileError: missing, not TOML, or a colour that is not a string.
    """
    from perception.io.files import load_toml

    p = Path(path)
    raw = load_toml(p, "attributes file")  # a regular file, size and nesting limits
    unknown = sorted(set(raw) - {"colour"})
    if unknown:
        raise InputFileError(
            f"attributes file: unknown key '{unknown[0][:40]}' (it holds a [colour] table)", p
        )
    colours = raw.get("colour", {})
    if not isinstance(colours, dict) or not all(isinstance(v, str) for v in colours.values()):
        raise InputFileError('attributes file: [colour] must map symbols to names ("red")', p)
    for symbol, colour in colours.items():
        if not re.fullmatch(r"[A-Za-z][\w\-@]*", symbol):
            raise InputFileError(f"attributes file: '{symbol[:40]}' is not a plan symbol", p)
        if colour not in COLOUR_CLASSES:
            raise InputFileError(
                f"attributes file: '{symbol}' is declared '{colour[:40]}', not a colour class "
                f"({', '.join(COLOUR_CLASSES)})",
                p,
            )
    return {str(k): str(v) for k, v in colours.items()}


def read_learnt(path: str | Path) -> LearntAppearances:
    """Read the output of ``glide learn``: its folder, or the ``appearances.json`` in it.

    Raises:
        InputFileError: missing, not JSON, or not learnt appearances.
    """
    from perception.io.files import read_json_model

    p = Path(path)
    if p.is_dir():
        p = p / APPEARANCES_FILENAME
    return read_json_model(p, LearntAppearances, "learnt appearances file")
