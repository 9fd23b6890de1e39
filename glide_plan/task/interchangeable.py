"""A task's symmetry: which of its objects the task cannot tell apart.

:func:`problem_facts` reads a problem's objects, initial facts and goal facts (from
pyperplan's parse when the fast reader took the files, else unified-planning's).
:func:`task_symmetry` groups the interchangeable objects
(:func:`grounding.posterior.symmetry.interchangeable_groups`): same type, same declared
attributes (colours from an attributes file, sizes from ``geometry.toml``, known
places), and swapping them maps the initial state and the goal onto themselves.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass

from glide_plan.task.loading import Task
from grounding.posterior.symmetry import Fact, ObjectSymmetry, interchangeable_groups

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ProblemFacts:
    """A PDDL problem as names and ground facts.

    Attributes:
        objects: object name -> its type (the domain's constants included).
        constants: the domain's constants (never renamed: actions name them).
        init: facts of the initial state.
        goal: the goal's facts; ``None`` when the goal is not a conjunction of facts.
    """

    objects: dict[str, str]
    constants: frozenset[str]
    init: tuple[Fact, ...]
    goal: tuple[Fact, ...] | None


def _fast_facts(task: Task) -> ProblemFacts | None:
    fast = task.pddl.fast
    if fast is None:
        return None

    def fact(pred: object) -> Fact:
        return (str(pred.name), tuple(str(a) for a, _ in pred.signature))  # type: ignore[attr-defined]

    constants = {str(n): str(t) for n, t in fast.domain.constants.items()}
    objects = {**constants, **{str(n): str(t) for n, t in fast.problem.objects.items()}}
    return ProblemFacts(
        objects,
        frozenset(constants),
        tuple(fact(p) for p in fast.problem.initial_state),
        tuple(fact(p) for p in fast.problem.goal),
    )


def _up_facts(task: Task) -> ProblemFacts:
    up = task.pddl.up_problem
    objects = {o.name: o.type.name for o in up.all_objects}  # type: ignore[attr-defined]
    init = []
    for node, value in up.explicit_initial_values.items():  # type: ignore[attr-defined]
        if node.is_fluent_exp() and value.is_true():
            init.append((node.fluent().name, tuple(str(a) for a in node.args)))
    goal: list[Fact] | None = []
    stack = list(up.goals)  # type: ignore[attr-defined]
    while stack and goal is not None:
        node = stack.pop()
        if node.is_and():
            stack.extend(node.args)
        elif node.is_fluent_exp():
            goal.append((node.fluent().name, tuple(str(a) for a in node.args)))
        else:
            goal = None  # a negation or disjunction: not a plain conjunction
    # unified-planning lists the domain's constants among the objects; it does not
    # mark them, so every object stays a candidate unless pyperplan read the files
    return ProblemFacts(objects, frozenset(), tuple(init), None if goal is None else tuple(goal))


def problem_facts(task: Task) -> ProblemFacts:
    """The task's objects, initial facts and goal facts."""
    return _fast_facts(task) or _up_facts(task)


def task_symmetry(
    task: Task,
    declared: Mapping[str, str] | None = None,
    places: Mapping[str, tuple[float, float]] | None = None,
) -> ObjectSymmetry:
    """The task's groups of interchangeable objects.

    Args:
        task: the task.
        declared: symbol -> declared colour (an attributes file's; the problem's own
            colour facts are facts already).
        places: symbol -> its known place (metres): a known place is an attribute.

    Returns:
        The groups (none when the goal is not a conjunction of facts).
    """
    facts = problem_facts(task)
    if facts.goal is None:
        logger.info("the goal is not a conjunction of facts: no object symmetry is used")
        return ObjectSymmetry()
    attributes: dict[str, dict[str, object]] = {}
    for name in facts.objects:
        a: dict[str, object] = {"size_m": task.geometry.size_of(name)}
        if declared and name in declared:
            a["colour"] = declared[name]
        if places and name in places:
            a["place"] = tuple(places[name])
        attributes[name] = a
    sym = interchangeable_groups(
        facts.objects, facts.init, facts.goal, attributes, fixed=facts.constants
    )
    logger.info("interchangeable objects of %s: %s", task.name, sym.describe())
    return sym
