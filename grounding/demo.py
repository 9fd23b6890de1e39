"""Demonstrations with ground truth: the files ``glide simulate`` (and importers) write.

A demonstration folder holds:

* ``fixations.csv``: ``t,x,y,label`` (seconds, metres); ``label`` is the step index
  of an item dwell, or a negative code (:class:`~perception.labels.FixationLabel`).
  The grounding reader ignores the label column.
* ``truth.json``: :class:`DemoTruth`: the task, the table, the executed plan, where
  every symbol was, and the labelled item segments.
* ``scene.json``: :class:`Scene`: the objects on the table with their sizes, for a
  robot or a simulator.
"""

from __future__ import annotations

import os
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field

from perception.files import atomic_write_text, read_json_model
from perception.table import CircleTable, RectTable, TableOutline


class TableModel(BaseModel):
    """The table outline, as in the CLI options."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    radius_m: float | None = None
    rect_m: tuple[float, float, float, float] | None = None

    def outline(self) -> TableOutline:
        """The :class:`TableOutline`."""
        if self.radius_m is not None:
            return CircleTable(self.radius_m)
        assert self.rect_m is not None
        return RectTable(self.rect_m)

    @classmethod
    def of(cls, table: TableOutline) -> TableModel:
        """The model of an outline."""
        if isinstance(table, CircleTable):
            return cls(radius_m=table.radius_m)
        return cls(rect_m=table.rect_m)


class TruthSegment(BaseModel):
    """A labelled item segment: when the person looked at a step's item."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    step: int
    item: str
    t_start_s: float
    t_end_s: float


class DemoTruth(BaseModel):
    """Ground truth of a demonstration."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    domain: str = Field(description="domain file, relative to the demo folder")
    problem: str = Field(description="problem file, relative to the demo folder")
    table: TableModel
    plan: list[str] = Field(description="executed plan, grounded PDDL actions")
    steps: list[tuple[str, str, str]] = Field(description="(action, object, location) per step")
    items: list[str] = Field(description="the symbol looked at in each step")
    positions_m: dict[str, tuple[float, float]] = Field(
        description="where each symbol was at the start (metres, table frame)"
    )
    targets_m: list[tuple[float, float]] = Field(
        description="true position of the item each step looks at (metres)"
    )
    segments: list[TruthSegment]
    distractors_m: dict[str, tuple[float, float]] = Field(default_factory=dict)
    person_xy_m: tuple[float, float] | None = None
    rate_hz: float | None = None
    seed: int | None = None
    source: str = "glide simulate"
    instructed_plan: list[str] | None = Field(
        None, description="the plan the person was told to follow, if it differs in order"
    )


class SceneObject(BaseModel):
    """An object on the table."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    xy_m: tuple[float, float]
    size_m: float = Field(description="edge length of the cube (metres)")
    colour: str | None = None


class Scene(BaseModel):
    """What lies on the table at the start: objects and marked locations."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    table: TableModel
    objects: dict[str, SceneObject]
    locations: dict[str, tuple[float, float]]


def relative_to(path: str | Path, folder: str | Path) -> str:
    """``path`` relative to ``folder`` (for files that move with the folder)."""
    return os.path.relpath(Path(path).resolve(), Path(folder).resolve())


def resolve(path: str, folder: str | Path) -> Path:
    """A path stored relative to ``folder``, made usable from here."""
    p = Path(path)
    return p if p.is_absolute() else (Path(folder) / p).resolve()


def write_model(path: str | Path, model: BaseModel) -> None:
    """Write a pydantic model as indented JSON, atomically."""
    atomic_write_text(path, model.model_dump_json(indent=2) + "\n")


def read_truth(path: str | Path) -> DemoTruth:
    """Read ``truth.json``.

    Raises:
        InputFileError: missing, not JSON, or not a demo truth file.
    """
    return read_json_model(path, DemoTruth, "truth file")


def read_scene(path: str | Path) -> Scene:
    """Read ``scene.json``.

    Raises:
        InputFileError: missing, not JSON, or not a scene file.
    """
    return read_json_model(path, Scene, "scene file")
