"""Unused objects: removed before grounding, when no plan can ever use them.

pyperplan grounds every action for every tuple of objects of its parameters' types,
so a problem listing many objects that no fact mentions (1,000 spare cubes) grounds
millions of operators that can never apply. An object can be removed soundly when

* no initial fact and no goal fact mentions it, it is not a domain constant, and
* every action parameter its type can fill appears in a precondition atom.

Then no action can ever take it: an action binding it needs a precondition fact
that mentions it, and no fact mentioning it exists at the start or can be added
(adding one needs an action that binds it first).
"""

from __future__ import annotations

import logging
from typing import Any

logger = logging.getLogger(__name__)


def _ancestors(t: Any) -> set[str]:
    out = set()
    seen = 0
    while t is not None and seen < 1000:  # the reader refuses cyclic types; bounded anyway
        out.add(str(t.name))
        t = getattr(t, "parent", None)
        seen += 1
    return out


def prunable_objects(domain: Any, problem: Any) -> set[str]:
    """Names of the objects of a pyperplan problem no plan can use (see the module).

    Args:
        domain: a ``pyperplan.pddl.pddl.Domain``.
        problem: a ``pyperplan.pddl.pddl.Problem`` of it.

    Returns:
        The removable object names.
    """
    mentioned: set[str] = set(getattr(domain, "constants", {}) or {})
    for atom in [*problem.initial_state, *problem.goal]:
        mentioned.update(name for name, _ in atom.signature)
    # the types a parameter that no precondition atom mentions can take
    uncovered: list[set[str]] = []
    for action in domain.actions.values():
        in_pre = {name for atom in action.precondition for name, _ in atom.signature}
        for name, types in action.signature:
            if name not in in_pre:
                uncovered.append({str(t.name) for t in types})
    out = set()
    takes: dict[int, bool] = {}  # by type: whether a parameter no precondition covers takes it
    for obj, obj_type in problem.objects.items():
        if obj in mentioned:
            continue
        key = id(obj_type)
        if key not in takes:
            kinds = _ancestors(obj_type)
            takes[key] = any(kinds & types for types in uncovered)
        if not takes[key]:
            out.add(obj)
    return out


def prune_objects(domain: Any, problem: Any) -> int:
    """Remove :func:`prunable_objects` from ``problem.objects`` (in place); how many."""
    unused = prunable_objects(domain, problem)
    if unused:
        problem.objects = {k: v for k, v in problem.objects.items() if k not in unused}
        logger.info("removed %d objects no plan can use before grounding", len(unused))
    return len(unused)
