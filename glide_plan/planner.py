"""From PDDL files to the plan set P_T in one call."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from glide_plan.enumerate import DEFAULT_MAX_STATES, PlanningStatus, build_plan_graph
from glide_plan.pddl import Task, read_task
from glide_plan.plan_set import PlanGraph
from glide_plan.roles import Roles, default_roles_path, read_roles
from glide_plan.strips import StripsTask, ground
from perception.errors import GlideError


class UnsolvableError(GlideError):
    """The goal cannot be reached, or the plan set could not be completed."""


@dataclass(frozen=True)
class PlanProblem:
    """A task read, grounded and planned.

    Attributes:
        task: the validated PDDL task.
        roles: the domain's plan-symbol roles.
        strips: the grounded STRIPS task.
        graph: the plan set P_T.

    """

    task: Task
    roles: Roles
    strips: StripsTask
    graph: PlanGraph


def load_plan_set(
    domain_path: str | Path,
    problem_path: str | Path,
    roles_path: str | Path | None = None,
    slack: int = 0,
    max_states: int = DEFAULT_MAX_STATES,
) -> PlanProblem:
    """Read, ground and plan a task.

    Args:
        domain_path: the domain file.
        problem_path: the problem file.
        roles_path: the roles file (default: ``roles.toml`` beside the domain).
        slack: admit plans up to this many steps longer than the shortest.
        max_states: give up after this many distinct states.

    Raises:
        PDDLError, RolesError: bad input files.
        UnsolvableError: the goal is unreachable, or the state bound was hit.

    """
    task = read_task(domain_path, problem_path)
    roles = read_roles(roles_path or default_roles_path(domain_path), task.action_parameters())
    strips = ground(task, roles)
    result = build_plan_graph(strips, slack=slack, max_states=max_states)
    if result.status is not PlanningStatus.SOLVED or result.graph is None:
        raise UnsolvableError(result.message, problem_path)
    return PlanProblem(task, roles, strips, result.graph)
