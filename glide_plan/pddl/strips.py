"""Ground a PDDL task to STRIPS with bitmask states.

States are Python integers: bit ``i`` set means fact ``facts[i]`` holds. Each
operator keeps the :class:`~grounding.model.plan_protocol.Step` it shows as, from the
roles file (or, without one, the grounded action itself).

A plain STRIPS task, read by pyperplan's reader, is grounded by relaxed reachability
(:mod:`glide_plan.pddl.instantiate`). Any other task (negative or disjunctive
preconditions, equality, quantifiers, conditional effects, action costs) is grounded
from unified-planning's reading by :mod:`glide_plan.pddl.adl`: its operators may also
require facts to be false (``neg``), carry conditional effects evaluated in the state
they apply to (``effects``), and a ground action whose precondition is a disjunction is
one operator per disjunct, of the same name; the planner takes at most one operator of a
name per state, so each ground action is one edge whatever disjuncts hold.
"""

from __future__ import annotations

import logging

from glide_plan.pddl.ground_budget import GroundingBudget, Progress
from glide_plan.pddl.instantiate import ground_reachable
from glide_plan.pddl.operators import CondEffect, Operator, StripsTask
from glide_plan.pddl.prune import prune_objects
from glide_plan.pddl.reader import PddlTask
from glide_plan.pddl.roles import Roles, step_of

__all__ = ["CondEffect", "Operator", "StripsTask", "ground"]

logger = logging.getLogger(__name__)


def ground(
    task: PddlTask,
    roles: Roles | None,
    time_limit_s: float | None = None,
    progress: Progress | None = None,
    started_s: float | None = None,
) -> StripsTask:
    """Ground ``task`` and attach each operator's plan step.

    A plain STRIPS task (read by pyperplan's reader) is grounded by relaxed
    reachability (:func:`glide_plan.pddl.instantiate.ground_reachable`); any other by
    :func:`glide_plan.pddl.adl.ground_adl` from unified-planning's reading.

    Args:
        task: a task read by :func:`glide_plan.pddl.reader.read_task`.
        roles: the domain's roles; ``None``: each step is its grounded action (for
            listing and counting plans).
        time_limit_s: CPU seconds grounding may take (default
            :data:`~glide_plan.pddl.ground_budget.DEFAULT_GROUNDING_LIMIT_S`).
        progress: called with ``(done, total)`` work units while grounding takes
            longer than a second (:class:`~glide_plan.pddl.ground_budget.GroundingBudget`).
        started_s: when the work began on this process's CPU clock (seconds), so
            that time spent before grounding counts against ``time_limit_s``.

    Returns:
        The :class:`StripsTask`.

    Raises:
        PDDLError: the task cannot be grounded.
        RolesError: a role read from a precondition finds no fact.
        UnsolvableError: grounding passed the time limit.

    """
    budget = GroundingBudget(time_limit_s, progress, task.problem_path, started_s=started_s)
    if task.fast is None:
        from glide_plan.pddl.adl import ground_adl

        return ground_adl(task, roles, budget)
    domain, problem = task.fast.domain, task.fast.problem
    prune_objects(domain, problem)
    grounded = ground_reachable(domain, problem, budget)
    facts = tuple(sorted(grounded.facts))
    index = {fact: i for i, fact in enumerate(facts)}

    def mask(fs: frozenset[str] | set[str]) -> int:
        out = 0
        for fact in fs:
            out |= 1 << index[fact]
        return out

    operators = []
    for op in sorted(grounded.actions, key=lambda o: o.name):
        operators.append(
            Operator(
                name=op.name,
                pre=mask(op.pre),
                add=mask(op.add),
                delete=mask(op.delete),
                step=step_of(op.name, roles, op.pre, op.add, op.delete),
            )
        )
        budget.tick(len(operators), len(grounded.actions))
    logger.info("grounded %d facts, %d operators", len(facts), len(operators))
    return StripsTask(facts, mask(grounded.initial), mask(grounded.goal), tuple(operators))
