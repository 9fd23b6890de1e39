"""The grounded-plan file: a pydantic model with a published JSON schema.

``glide ground`` writes it; ``glide execute`` (the robot side) reads it with
:func:`read_grounded` (its task paths resolved against the file's folder). Lengths are
metres and times seconds in the table frame of the fixation program.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, Field, model_validator

from grounding.demos.demo_folder import resolve
from grounding.model.instances import key_name
from grounding.posterior.grounding_result import Grounding
from grounding.report.recording_fit import DWELL_MIN_S, NEAR_RADIUS_M, recording_fit
from perception.geometry.shapes import ObjectShape
from perception.geometry.table import CircleTable
from perception.io.files import read_json_model
from perception.io.validation import (
    FILE_MODEL,
    MAX_COORD_M,
    CoordM,
    ObjectSizeM,
    PathText,
    Probability,
    TimeS,
)

#: The file format's version: 3 adds the optional ``fit`` (files of version 2 still read).
SCHEMA_VERSION = "3"


class GroundedStep(BaseModel):
    """One plan step with the segment the person spent on it."""

    model_config = FILE_MODEL

    index: int
    action: str
    object: str
    location: str
    kind: Literal["pick", "place"] = Field(
        description="pick: the person looks at the object; place: at the location"
    )
    moves: bool = Field(description="the step changes where the object is")
    source: str = Field(
        "",
        description="where the object is before a moving step, when the action says so "
        "(the symbol in its deleted fact, e.g. 'tray' for (move cup-1 tray seat-1)); '': "
        "the action does not say",
    )
    item: str = Field(description="the symbol looked at during the step")
    instance: str = Field(description="key of the item's instance in `instances`")
    pddl: str
    t_start_s: TimeS = Field(description="start of the step's item segment (s)")
    t_end_s: TimeS = Field(description="end of the step's item segment (s)")
    n_fixations: float = Field(ge=0, description="fixations supporting the step's item")


class Plan(BaseModel):
    """The chosen (MAP) plan."""

    model_config = FILE_MODEL

    steps: list[GroundedStep] = Field(min_length=1)


class Instance(BaseModel):
    """Belief about where one instance is.

    Keyed by symbol in ``GroundedPlan.instances``: ``blue-1`` is where ``blue-1`` was at
    the start; ``blue-1@2`` is where it was after its second move.
    """

    model_config = FILE_MODEL

    symbol: str
    version: int
    mean: tuple[CoordM, CoordM] = Field(description="[x, y] in metres, table frame")
    cov: tuple[tuple[float, float], tuple[float, float]] = Field(
        description="2x2 covariance in m² (diagonal, as in the paper)"
    )
    n_fixations: float = Field(ge=0, description="effective number of supporting fixations")
    steps: list[int] = Field(description="indices of the plan steps that look at it")
    segments_s: list[tuple[TimeS, TimeS]] = Field(description="[start, end] of each segment (s)")

    @model_validator(mode="after")
    def _covariance(self) -> Instance:
        (a, b), (c, d) = self.cov
        if a < 0 or d < 0 or abs(b - c) > 1e-9 * max(1.0, abs(b)) or a * d - b * c < -1e-18:
            raise ValueError(
                "cov is not a covariance (symmetric, non-negative variances, det >= 0)"
            )
        if max(a, d) > MAX_COORD_M**2:
            raise ValueError(f"cov: a variance over {MAX_COORD_M:g}² m²")
        return self


class RankedPlan(BaseModel):
    """A plan of the posterior summary."""

    model_config = FILE_MODEL

    probability: Probability
    steps: list[str] = Field(description="(action object location) steps")


class Posterior(BaseModel):
    """The posterior over the plan set P_T."""

    model_config = FILE_MODEL

    num_plans: int = Field(description="size of P_T")
    log_evidence: float = Field(allow_inf_nan=True)
    top: list[RankedPlan]
    map_class_size: int | None = Field(
        None,
        description="plans that group the steps into instances as the MAP plan does "
        "(gaze cannot tell them apart: same-colour cubes or bins that swap names)",
    )
    map_class_probability: float | None = Field(
        None, description="posterior probability of that class"
    )
    map_ties: int | None = Field(
        None,
        description="plans whose score equals the MAP plan's (itself included): nothing "
        "observed (gaze, declared and learnt appearance, known places) tells them apart",
    )
    map_orbits: int | None = Field(
        None,
        description="classes of those tied plans up to renaming interchangeable objects "
        "(`interchangeable`): 1 means the MAP plan is unique up to names that the task "
        "itself cannot tell apart",
    )
    map_ties_complete: bool | None = Field(
        None,
        description="false: the class was too large to list, map_ties and map_orbits are "
        "lower bounds",
    )
    interchangeable: list[list[str]] | None = Field(
        None,
        description="groups of objects the task cannot tell apart (same type and declared "
        "attributes, and swapping them maps the initial state and the goal onto themselves)",
    )
    beam: int | None = Field(
        None, description="partial plans kept per plan-graph node (None: exact posterior)"
    )
    approximate: bool = Field(
        False,
        description="the beam dropped partial plans: probabilities are relative to the plans "
        "kept, and a better plan may have been missed",
    )


class Fit(BaseModel):
    """Whether the recording fits the task (:mod:`grounding.report.recording_fit`)."""

    model_config = FILE_MODEL

    dwells: int = Field(
        ge=0, description=f"looks in the recording (dwells of at least {DWELL_MIN_S:g} s)"
    )
    steps: int = Field(ge=0, description="steps of the MAP plan")
    near_share: Probability = Field(
        description=f"share of the fixations within {NEAR_RADIUS_M * 100:g} cm of an "
        "instance's mean"
    )
    off_line_m: float | None = Field(
        None,
        ge=0.0,
        le=MAX_COORD_M,
        description="largest distance of a look at an instance of three or more place "
        "steps from the line its looks drift along (m; null: no such instance)",
    )
    off_line_instance: str = Field("", description="that instance's key in `instances` ('': none)")
    warning: str = Field("", description="why the recording may not show this task ('': it fits)")


class FixationsInfo(BaseModel):
    """Which fixations were used."""

    model_config = FILE_MODEL

    source: str
    n_rows: int
    n_used: int
    n_missing: int
    n_off_table: int
    n_outliers_removed: int
    t_start_s: float
    t_end_s: float


class TaskRecord(BaseModel):
    """The files of the task a plan was grounded against.

    Paths are relative to the grounded-plan file's folder where it has one (so the
    pair can be moved together), absolute otherwise.
    """

    model_config = FILE_MODEL

    domain: PathText
    problem: PathText
    roles: PathText
    geometry: PathText | None = Field(None, description="geometry.toml, if the task has one")
    params: PathText | None = Field(None, description="the task's shipped params.json, if used")


class GeometryRecord(BaseModel):
    """The object sizes (metres) the grounding used, for the robot that acts on it."""

    model_config = FILE_MODEL

    default_size_m: ObjectSizeM
    sizes_m: dict[str, ObjectSizeM] = Field(default_factory=dict)
    shapes: dict[str, ObjectShape] = Field(
        default_factory=dict,
        description="the shape of each object or location geometry.toml gives one (by "
        "name or PDDL type); kind 'bin': a container location",
    )


class GroundedPlan(BaseModel):
    """A plan whose symbols are bound to instances on the table."""

    model_config = FILE_MODEL

    schema_version: str = SCHEMA_VERSION
    task: TaskRecord
    geometry: GeometryRecord
    table: dict[str, Any] = Field(description="the table outline: radius_m or rect_m, d_max_m")
    method: str
    parameters: dict[str, Any]
    fixations: FixationsInfo
    plan: Plan
    instances: dict[str, Instance]
    posterior: Posterior
    fit: Fit | None = Field(
        None,
        description="dwells against steps, gaze near the instances and looks off a "
        "tower's line, with a warning when the recording may not show this task (null: "
        "files of schema version 2)",
    )

    @model_validator(mode="after")
    def _steps_name_instances(self) -> GroundedPlan:
        for i, step in enumerate(self.plan.steps):
            if step.index != i:
                raise ValueError(f"plan.steps[{i}] has index {step.index}")
            if step.instance not in self.instances:
                raise ValueError(f"plan.steps[{i}]: instance '{step.instance}' is not in instances")
        return self


def to_model(
    grounding: Grounding,
    task: TaskRecord,
    geometry: GeometryRecord,
    original_rows: int,
    n_missing: int,
    n_off_table: int,
    n_before_despike: int,
    options: dict[str, Any] | None = None,
) -> GroundedPlan:
    """The file model of a :class:`Grounding`."""
    program = grounding.program
    t = program.t_s
    steps = []
    for j, step in enumerate(grounding.plan):
        a, b = (int(v) for v in grounding.step_bounds[j])
        steps.append(
            GroundedStep(
                index=j,
                action=step.action,
                object=step.object,
                location=step.location,
                kind="pick" if step.looks_at == "object" else "place",
                moves=step.moves,
                source=step.source,
                item=step.item,
                instance=key_name(grounding.step_keys[j]),
                pddl=step.pddl,
                t_start_s=float(t[a]),
                t_end_s=float(t[b]),
                n_fixations=float(grounding.summary.n_eff[j]),
            )
        )
    instances = {}
    for key, belief in grounding.instances.items():
        cov = belief.cov_m2
        instances[key_name(key)] = Instance(
            symbol=key[0],
            version=key[1],
            mean=(float(belief.mean_m[0]), float(belief.mean_m[1])),
            cov=((float(cov[0, 0]), float(cov[0, 1])), (float(cov[1, 0]), float(cov[1, 1]))),
            n_fixations=belief.n_fixations,
            steps=list(belief.steps),
            segments_s=[
                (
                    float(t[int(grounding.step_bounds[j][0])]),
                    float(t[int(grounding.step_bounds[j][1])]),
                )
                for j in belief.steps
            ],
        )
    table = program.table
    table_info: dict[str, Any] = {"d_max_m": table.d_max_m}
    if isinstance(table, CircleTable):
        table_info["radius_m"] = table.radius_m
    else:
        table_info["rect_m"] = list(table.bounds_m)
    fit = recording_fit(grounding)
    top = [
        RankedPlan(probability=float(math.exp(p.log_prob)), steps=[str(s) for s in p.steps])
        for p in grounding.top
    ]
    return GroundedPlan(
        task=task,
        geometry=geometry,
        table=table_info,
        method=grounding.method,
        parameters={
            **grounding.params.model_dump(),
            **(options or {}),
            **_jsonable(grounding.details),
        },
        fixations=FixationsInfo(
            source=program.source,
            n_rows=original_rows,
            n_used=len(program),
            n_missing=n_missing,
            n_off_table=n_off_table,
            n_outliers_removed=n_before_despike - len(program),
            t_start_s=float(t[0]),
            t_end_s=float(t[-1]),
        ),
        plan=Plan(steps=steps),
        instances=instances,
        posterior=Posterior(
            num_plans=grounding.num_plans,
            log_evidence=grounding.log_evidence,
            top=top,
            map_class_size=grounding.details.get("map_class_size"),
            map_class_probability=grounding.details.get("map_class_probability"),
            map_ties=grounding.details.get("map_ties"),
            map_orbits=grounding.details.get("map_orbits"),
            map_ties_complete=grounding.details.get("map_ties_complete"),
            interchangeable=grounding.details.get("interchangeable"),
            beam=grounding.details.get("beam"),
            approximate=bool(grounding.details.get("pruned", False)),
        ),
        fit=Fit(
            dwells=fit.dwells,
            steps=fit.steps,
            near_share=fit.near_share,
            off_line_m=fit.off_line_m,
            off_line_instance=fit.off_line_instance,
            warning=fit.warning,
        ),
    )


def _jsonable(details: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in details.items():
        out[k] = v.tolist() if isinstance(v, np.ndarray) else v
    return out


def read_grounded(path: str | Path) -> GroundedPlan:
    """Read a grounded-plan file, its task paths resolved against the file's folder.

    Raises:
        InputFileError: missing, not JSON, or not a grounded plan.
    """
    model = read_json_model(path, GroundedPlan, "grounded plan")
    folder = Path(path).resolve().parent
    t = model.task

    def absolute(p: str | None) -> str | None:
        return None if p is None else str(resolve(p, folder))

    record = TaskRecord(
        domain=str(resolve(t.domain, folder)),
        problem=str(resolve(t.problem, folder)),
        roles=str(resolve(t.roles, folder)),
        geometry=absolute(t.geometry),
        params=absolute(t.params),
    )
    return model.model_copy(update={"task": record})
