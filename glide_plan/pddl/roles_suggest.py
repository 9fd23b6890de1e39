"""A draft roles file guessed from a domain's actions (``glide roles suggest``).

For each action the guess reads its effects and precondition:

* the *object* is the parameter that a predicate both loses and gains a fact about
  (``(at ?d ?from)`` deleted, ``(at ?d ?to)`` added: ``?d`` moves), else the parameter
  in most effect facts;
* the *location* is the other parameter of the fact the object gains (where it goes),
  else of the fact it loses (where it comes from), else of a precondition fact about
  the object; an action with no such parameter takes its location from a
  precondition fact of a quantified variable (``{ precondition = "at-robby" }``), or has
  none;
* the person *looks at* the location when the action puts the object somewhere (it
  gains a fact with the location), else at the object;
* the action *moves* its object when some effect is about it.

Every guess is written with a TOML comment saying why, for a person to check.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from glide_plan.pddl.reader import read_domain


@dataclass(frozen=True)
class RoleGuess:
    """The guessed roles of one action, and why.

    Attributes:
        action: the action's name.
        object: the object's parameter (no ``?``), or ``None`` (no parameter fits).
        location: the location: a parameter, or a precondition predicate when
            ``location_from_precondition``; ``None``: no location.
        location_from_precondition: the location is read from a precondition fact.
        looks_at: ``"object"`` or ``"location"``.
        moves: the action changes where the object is.
        why: one comment line per guess.
    """

    action: str
    object: str | None
    location: str | None
    location_from_precondition: bool
    looks_at: str
    moves: bool
    why: tuple[str, ...]


def _facts(node: Any) -> list[tuple[str, list[str]]]:
    """The fluent facts in an expression as (predicate, argument names); variables too."""
    out = []
    stack = [node]
    while stack:
        n = stack.pop()
        if n.is_fluent_exp():
            args = []
            for a in n.args:
                if a.is_parameter_exp():
                    args.append(a.parameter().name)
                elif a.is_variable_exp():
                    args.append("$" + a.variable().name)
                else:
                    args.append("=" + str(a))
            out.append((n.fluent().name, args))
        stack.extend(reversed(n.args))
    return out


def guess_action(action: Any) -> RoleGuess:
    """The roles of one unified-planning action, guessed (see the module).

    Args:
        action: a ``unified_planning.model.InstantaneousAction``.
    """
    params = [p.name for p in action.parameters]
    added: list[tuple[str, list[str]]] = []
    deleted: list[tuple[str, list[str]]] = []
    for effect in action.effects:
        (added if effect.value.is_true() else deleted).extend(_facts(effect.fluent))
    pre = [f for c in action.preconditions for f in _facts(c)]
    why: list[str] = []
    obj = None
    for pred, args in added:
        for d_pred, d_args in deleted:
            if pred == d_pred:
                same = [a for a, b in zip(args, d_args, strict=False) if a == b and a in params]
                if same:
                    obj = same[0]
                    why.append(f"object ?{obj}: ({pred} ...) about it is deleted and added")
                    break
        if obj:
            break
    counts = Counter(a for _, args in added + deleted for a in args if a in params)
    if obj is None and counts:
        obj = counts.most_common(1)[0][0]
        why.append(f"object ?{obj}: the parameter in most effect facts")
    if obj is None and params:
        obj = params[0]
        why.append(f"object ?{obj}: the first parameter (no effect names one)")
    location = None
    from_pre = False
    looks_at = "object"
    for facts, verb in ((added, "gains"), (deleted, "loses"), (pre, "needs")):
        for pred, args in facts:
            if obj in args:
                others = [a for a in args if a in params and a != obj]
                if others:
                    location = others[0]
                    why.append(f"location ?{location}: the object {verb} ({pred} ...) with it")
                    if verb == "gains":
                        looks_at = "location"
                    break
        if location:
            break
    if location is None:
        for pred, args in pre:
            if any(a.startswith("$") for a in args) and obj not in args:
                location, from_pre = pred, True
                why.append(f"location: the argument of the precondition fact ({pred} ...)")
                break
    if location is None:
        why.append("location: none found (the step shows its object only)")
    moves = obj is not None and obj in counts
    why.append(
        f"looks-at {looks_at}: "
        + ("the object is put at the location" if looks_at == "location" else "the default")
    )
    return RoleGuess(action.name, obj, location, from_pre, looks_at, moves, tuple(why))


def suggest_roles(domain: str | Path) -> str:
    """A draft roles file for a domain, as TOML text with a comment per guess.

    Args:
        domain: the domain file.

    Returns:
        The text of a roles file that :func:`glide_plan.pddl.roles.read_roles` accepts.

    Raises:
        PDDLError: the domain cannot be read.
    """
    problem: Any = read_domain(domain)
    lines = [
        f"# Roles of {Path(domain).name}: a draft written by 'glide roles suggest'.",
        "# Check every guess (format: docs/guide/tasks.md#rolestoml).",
    ]
    for action in problem.actions:
        guess = guess_action(action)
        lines.append("")
        lines += [f"# {w}" for w in guess.why]
        lines.append(f"[{guess.action}]")
        if guess.object is None:
            lines.append('object = { constant = "robot" }   # no parameter: a fixed symbol')
        else:
            lines.append(f'object = "{guess.object}"')
        if guess.location is not None:
            if guess.location_from_precondition:
                lines.append(f'location = {{ precondition = "{guess.location}" }}')
            else:
                lines.append(f'location = "{guess.location}"')
        lines.append(f'looks-at = "{guess.looks_at}"')
        if not guess.moves:
            lines.append("moves = false")
    return "\n".join(lines) + "\n"
