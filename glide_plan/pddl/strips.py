"""Ground a PDDL task to STRIPS with bitmask states.

States are Python integers: bit ``i`` set means fact ``facts[i]`` holds. Each
operator keeps the :class:`~grounding.model.plan_protocol.Step` it shows as, from the
roles file (or, without one, the grounded action itself).

A plain STRIPS task is grounded by pyperplan. Any other task (negative or disjunctive
preconditions, equality, quantifiers, conditional effects, action costs) is grounded
from unified-planning's reading by :mod:`glide_plan.pddl.adl`: its operators may also
require facts to be false (``neg``), carry conditional effects evaluated in the state
they apply to (``effects``), and a ground action whose precondition is a disjunction is
one operator per disjunct, of the same name; the planner takes at most one operator of a
name per state, so each ground action is one edge whatever disjuncts hold.
"""

from __future__ import annotations

import contextlib
import io
import logging

from glide_plan.errors import PDDLError
from glide_plan.pddl.operators import CondEffect, Operator, StripsTask
from glide_plan.pddl.prune import prune_objects
from glide_plan.pddl.reader import PddlTask
from glide_plan.pddl.roles import Roles, step_of

__all__ = ["CondEffect", "Operator", "StripsTask", "ground"]

logger = logging.getLogger(__name__)


def ground(task: PddlTask, roles: Roles | None) -> StripsTask:
    """Ground ``task`` and attach each operator's plan step.

    A plain STRIPS task (read by pyperplan's reader) is grounded by pyperplan; any
    other by :func:`glide_plan.pddl.adl.ground_adl` from unified-planning's reading.

    Args:
        task: a task read by :func:`glide_plan.pddl.reader.read_task`.
        roles: the domain's roles; ``None``: each step is its grounded action (for
            listing and counting plans).

    Returns:
        The :class:`StripsTask`.

    Raises:
        PDDLError: the task cannot be grounded.
        RolesError: a role read from a precondition finds no fact.

    """
    if task.fast is None:
        from glide_plan.pddl.adl import ground_adl

        return ground_adl(task, roles)
    from pyperplan import grounding as pp_grounding
    from pyperplan.pddl.errors import ParseError
    from pyperplan.pddl.parser import Parser
    from pyperplan.pddl.tree_visitor import SemanticError

    parser = Parser(str(task.domain_path), str(task.problem_path))
    # pyperplan reads the text unified-planning read (a UTF-8 byte-order mark, which
    # some editors write, removed: pyperplan takes it for a token)
    parser.domInput = task.domain_path.read_text(encoding="utf-8-sig")
    parser.probInput = task.problem_path.read_text(encoding="utf-8-sig")
    # pyperplan prints and exits on some errors; unified-planning has validated the
    # files already, so anything raised here is reported as a grounding failure.
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            if task.fast is not None:  # read by pyperplan already
                domain, problem = task.fast.domain, task.fast.problem
            else:
                domain = parser.parse_domain(read_from_file=False)
                problem = parser.parse_problem(domain, read_from_file=False)
            prune_objects(domain, problem)
            pp_task = pp_grounding.ground(
                problem, remove_statics_from_initial_state=True, remove_irrelevant_operators=False
            )
    except (ValueError, KeyError, SystemExit, ParseError, SemanticError, AttributeError) as err:
        first = (str(err).strip("'\"").splitlines() or [type(err).__name__])[0]
        raise PDDLError(f"pyperplan could not ground the task: {first}", task.problem_path) from err
    facts = tuple(sorted(pp_task.facts))
    index = {fact: i for i, fact in enumerate(facts)}

    def mask(fs: frozenset[str] | set[str]) -> int:
        out = 0
        for fact in fs:
            out |= 1 << index[fact]
        return out

    operators = tuple(
        Operator(
            name=op.name,
            pre=mask(op.preconditions),
            add=mask(op.add_effects),
            delete=mask(op.del_effects - op.add_effects),
            step=step_of(op.name, roles, op.preconditions, op.add_effects, op.del_effects),
        )
        for op in sorted(pp_task.operators, key=lambda o: o.name)
    )
    logger.info("grounded %d facts, %d operators", len(facts), len(operators))
    return StripsTask(facts, mask(pp_task.initial_state), mask(pp_task.goals), operators)
