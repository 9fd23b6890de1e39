"""Ground a PDDL task to STRIPS (through pyperplan) with bitmask states.

States are Python integers: bit ``i`` set means fact ``facts[i]`` holds. Each
operator keeps the :class:`~grounding.model.plan_protocol.Step` it shows as, from the roles file.
"""

from __future__ import annotations

import contextlib
import io
import logging
from dataclasses import dataclass

from glide_plan.errors import PDDLError
from glide_plan.pddl.prune import prune_objects
from glide_plan.pddl.reader import PddlTask
from glide_plan.pddl.roles import Roles
from grounding.model.plan_protocol import Step

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Operator:
    """A ground action as bitmasks over the task's facts.

    Attributes:
        name: the grounded PDDL action, e.g. ``(pick blue-1 table)``.
        pre: facts that must hold.
        add: facts it makes true.
        delete: facts it makes false.
        step: how it shows as a plan step.

    """

    name: str
    pre: int
    add: int
    delete: int
    step: Step

    def applicable(self, state: int) -> bool:
        """Whether the operator can be applied in ``state``."""
        return state & self.pre == self.pre

    def apply(self, state: int) -> int:
        """The state after applying the operator (a new integer)."""
        return (state & ~self.delete) | self.add


@dataclass(frozen=True)
class StripsTask:
    """A grounded STRIPS task.

    Attributes:
        facts: fact names; bit ``i`` of a state is ``facts[i]``.
        initial: the initial state.
        goal: the facts the goal requires.
        operators: ground operators, sorted by name.

    """

    facts: tuple[str, ...]
    initial: int
    goal: int
    operators: tuple[Operator, ...]

    def is_goal(self, state: int) -> bool:
        """Whether ``state`` satisfies the goal."""
        return state & self.goal == self.goal

    def relevant_mask(self) -> int:
        """Facts that some precondition or the goal tests."""
        mask = self.goal
        for op in self.operators:
            mask |= op.pre
        return mask

    def projected(self) -> StripsTask:
        """The task with facts that nothing tests removed from states.

        Such a fact cannot change which operators apply or whether the goal holds, so
        every operator sequence keeps its validity; states that differ only in those
        facts become one. An operator that only changes them can be in no shortest
        plan (dropping it gives a shorter one), so the shortest plans are the same.
        """
        keep = self.relevant_mask()
        if keep == (1 << len(self.facts)) - 1:
            return self
        ops = tuple(
            Operator(op.name, op.pre, op.add & keep, op.delete & keep, op.step)
            for op in self.operators
        )
        return StripsTask(self.facts, self.initial & keep, self.goal, ops)


def _step(name: str, roles: Roles) -> Step:
    parts = name.strip("()").split()
    action, args = parts[0], parts[1:]
    entry = roles.actions[action]
    params = roles.parameters[action]
    binding = dict(zip(params, args, strict=True))
    return Step(
        action=roles.label(action),
        object=binding[entry.object],
        location=binding[entry.location],
        looks_at=entry.looks_at,
        moves=entry.moves,
        pddl=name,
    )


def ground(task: PddlTask, roles: Roles) -> StripsTask:
    """Ground ``task`` with pyperplan and attach each operator's plan step.

    Args:
        task: a task read by :func:`glide_plan.pddl.reader.read_task`.
        roles: the domain's roles.

    Returns:
        The :class:`StripsTask`.

    """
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
            step=_step(op.name, roles),
        )
        for op in sorted(pp_task.operators, key=lambda o: o.name)
    )
    logger.info("grounded %d facts, %d operators", len(facts), len(operators))
    return StripsTask(facts, mask(pp_task.initial_state), mask(pp_task.goals), operators)
