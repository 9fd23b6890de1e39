"""Demonstrations with ground truth: the files ``glide simulate`` (and importers) write.

A demonstration folder holds:

* ``fixations.csv``: ``t,x,y,label`` (seconds, metres); ``label`` is the step index
  of an item dwell, or a negative code (:class:`~perception.fixations.labels.FixationLabel`).
  The grounding reader ignores the label column.
* ``truth.json``: :class:`DemoTruth`: the task, the table, the executed plan, where
  every symbol was, and the labelled item segments.
* ``scene.json``: :class:`Scene`: the objects on the table with their sizes, for a
  robot or a simulator.
"""

from __future__ import annotations

import os
from pathlib import Path

from pydantic import BaseModel, Field, model_validator

from perception.geometry.robot_base import RobotPose
from perception.geometry.shapes import ObjectShape
from perception.geometry.table import CircleTable, RectTable, TableOutline
from perception.io.files import atomic_write_text, read_json_model
from perception.io.validation import (
    FILE_MODEL,
    CoordM,
    LengthM,
    ObjectSizeM,
    PathText,
    TimeS,
)

#: A point on the table (metres).
XY = tuple[CoordM, CoordM]
#: Most steps a demonstration's plan may have.
MAX_STEPS = 10_000


class TableModel(BaseModel):
    """The table outline, as in the CLI options: a radius or a rectangle, not both."""

    model_config = FILE_MODEL

    radius_m: LengthM | None = None
    rect_m: tuple[CoordM, CoordM, CoordM, CoordM] | None = None

    @model_validator(mode="after")
    def _one_outline(self) -> TableModel:
        if (self.radius_m is None) == (self.rect_m is None):
            raise ValueError("give radius_m or rect_m (one of them)")
        if self.rect_m is not None:
            xmin, ymin, xmax, ymax = self.rect_m
            if not (xmin < xmax and ymin < ymax):
                raise ValueError(
                    "rect_m must be xmin, ymin, xmax, ymax with xmin < xmax, ymin < ymax"
                )
        return self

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

    model_config = FILE_MODEL

    step: int = Field(ge=0, le=MAX_STEPS)
    item: str = Field(min_length=1, max_length=200)
    t_start_s: TimeS
    t_end_s: TimeS

    @model_validator(mode="after")
    def _ordered(self) -> TruthSegment:
        if self.t_end_s < self.t_start_s:
            raise ValueError("t_end_s is before t_start_s")
        return self


class DemoTruth(BaseModel):
    """Ground truth of a demonstration.

    Its lists agree: one ``steps``, ``items`` and ``targets_m`` entry per ``plan``
    step, at least one step, and ``segments`` naming steps of the plan.
    """

    model_config = FILE_MODEL

    domain: PathText = Field(description="domain file, relative to the demo folder")
    problem: PathText = Field(description="problem file, relative to the demo folder")
    table: TableModel
    plan: list[str] = Field(
        min_length=1, max_length=MAX_STEPS, description="executed plan, grounded PDDL actions"
    )
    steps: list[tuple[str, str, str]] = Field(description="(action, object, location) per step")
    items: list[str] = Field(description="the symbol looked at in each step")
    positions_m: dict[str, XY] = Field(
        description="where each symbol was at the start (metres, table frame)"
    )
    targets_m: list[XY] = Field(description="true position of the item each step looks at (metres)")
    segments: list[TruthSegment]
    distractors_m: dict[str, XY] = Field(default_factory=dict)
    person_xy_m: XY | None = None
    rate_hz: float | None = Field(None, gt=0, le=10_000)
    seed: int | None = None
    source: str = "glide simulate"
    instructed_plan: list[str] | None = Field(
        None, description="the plan the person was told to follow, if it differs in order"
    )

    @model_validator(mode="after")
    def _consistent(self) -> DemoTruth:
        n = len(self.plan)
        for name in ("steps", "items", "targets_m"):
            if len(getattr(self, name)) != n:
                raise ValueError(
                    f"{name} has {len(getattr(self, name))} entries but the plan has {n} steps"
                )
        for seg in self.segments:
            if seg.step >= n:
                raise ValueError(f"a segment names step {seg.step}; the plan has {n} steps")
        for i, (step, item) in enumerate(zip(self.steps, self.items, strict=True)):
            if item not in step[1:]:
                raise ValueError(
                    f"items[{i}] '{item}' is neither the object nor the location of step {i}"
                )
        return self


class SceneObject(BaseModel):
    """An object on the table."""

    model_config = FILE_MODEL

    xy_m: XY
    size_m: ObjectSizeM = Field(
        description="edge length of the cube (metres); with a shape, its largest extent"
    )
    colour: str | None = Field(None, max_length=64)
    shape: ObjectShape | None = Field(None, description="its shape (default: a cube of size_m)")

    def shape_or_cube(self) -> ObjectShape:
        """Its shape: the one given, or a cube of ``size_m``."""
        return self.shape if self.shape is not None else ObjectShape.cube(self.size_m)


class Scene(BaseModel):
    """What lies on the table at the start: objects and marked locations."""

    model_config = FILE_MODEL

    table: TableModel
    objects: dict[str, SceneObject]
    locations: dict[str, XY]
    containers: dict[str, ObjectShape] = Field(
        default_factory=dict,
        description="locations that are bins, with their shape (centred on the location)",
    )
    robot: RobotPose | None = Field(
        None,
        description="the robot's base pose in the table frame (absent: at the table's "
        "centre facing +x, as scenes written before robots had a pose)",
    )

    def robot_pose(self) -> RobotPose:
        """Where the robot stands: ``robot``, or the table's centre when absent."""
        return self.robot if self.robot is not None else RobotPose.at_centre()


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
