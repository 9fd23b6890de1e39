"""The machine-readable plan list written by ``glide plans --json``."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict

from grounding.model.plan_protocol import Step


class StepModel(BaseModel):
    """One step ``(action object location)``, with the symbol looked at.

    Listed without a roles file, ``object``, ``location`` and ``item`` are ``null``
    and ``pddl`` is the step.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    action: str
    object: str | None
    location: str | None
    item: str | None
    pddl: str
    cost: float | None = None

    @classmethod
    def of(cls, step: Step, roles: bool = True, cost: float | None = None) -> StepModel:
        """The model of a plan step.

        ``roles``: the task has a roles file; ``cost``: the action's cost, when the
        domain has ``:action-costs``.
        """
        costed = {} if cost is None else {"cost": cost}  # no key without costs
        if not roles:
            return cls(
                action=step.action, object=None, location=None, item=None, pddl=step.pddl, **costed
            )
        return cls(
            action=step.action,
            object=step.object,
            location=step.location or None,
            item=step.item or None,
            pddl=step.pddl,
            **costed,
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
    #: Each plan's cost (the sum of its actions' costs), when the domain has
    #: ``:action-costs``; the plan set itself is the shortest plans in steps (plus slack).
    costs: list[float] | None = None
