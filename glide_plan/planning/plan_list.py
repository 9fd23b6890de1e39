"""The machine-readable plan list written by ``glide plans --json``."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict

from grounding.model.plan_protocol import Step


class StepModel(BaseModel):
    """One step ``(action object location)``, with the symbol looked at."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    action: str
    object: str
    location: str
    item: str
    pddl: str

    @classmethod
    def of(cls, step: Step) -> StepModel:
        """The model of a plan step."""
        return cls(
            action=step.action,
            object=step.object,
            location=step.location,
            item=step.item,
            pddl=step.pddl,
        )


class PlanListModel(BaseModel):
    """Plans of a task, possibly a truncated list or a uniform sample."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    domain: str
    problem: str
    count: int
    shortest_length: int
    slack: int
    selection: Literal["all", "first", "sample"]
    status: Literal["complete", "truncated"]
    seed: int | None = None
    plans: list[list[StepModel]]
