"""Plan symbols: which parameter of each action is its object, location and item of interest.

The roles file is a small TOML file a person writes beside ``domain.pddl``
(``roles.toml``), one table per PDDL action::

    [pick]
    object = "c"            # the parameter naming the thing handled (with or without '?')
    location = "t"          # the parameter naming where it happens
    looks-at = "object"     # the person looks at the object while picking it

    [stack]
    label = "place"         # optional: how the step is shown (default: the action name)
    object = "c"
    location = "a"
    looks-at = "location"   # ... and at the destination while placing it
    moves = true            # optional: the action changes where the object is (default)

    [put-down]              # an action with one parameter
    object = "x"
    location = { constant = "table" }        # a fixed symbol, not a parameter
    looks-at = "location"

    [pick]
    object = "b"
    location = { precondition = "at-robby" } # the argument of its precondition (at-robby ?r)
    looks-at = "object"

A role is a parameter name, a ``{ constant = NAME }`` table or a ``{ precondition =
PREDICATE }`` table; ``location`` may be left out (the step has no location, and the
person looks at the object).
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from glide_plan.errors import RolesError
from grounding.model.plan_protocol import Step
from perception.errors import InputFileError
from perception.io.files import load_toml

ROLES_FILENAME = "roles.toml"
#: Where a role's symbol comes from: a parameter, a fixed symbol, a precondition fact.
RoleKind = Literal["parameter", "constant", "precondition"]
_REF_KEYS = ("constant", "precondition")
_PDDL_NAME = re.compile(r"[A-Za-z][-\w]*\Z")


@dataclass(frozen=True)
class ActionRoles:
    """The roles of one action's parameters.

    Attributes:
        object: the parameter naming the object the action handles (or, with
            ``object_kind``, a fixed symbol or a precondition's predicate).
        location: the parameter naming the location the action uses, likewise;
            ``None``: the action has no location.
        looks_at: which of the two the person looks at.
        label: how the step is shown (no spaces or parentheses; ``None``: the action name).
        moves: the action changes where the object is.
        object_kind: what ``object`` names: a ``"parameter"``, a ``"constant"`` symbol,
            or a ``"precondition"`` predicate whose fact in the step's precondition
            gives the symbol (its first argument that is not the object).
        location_kind: what ``location`` names, likewise.
    """

    object: str
    location: str | None
    looks_at: Literal["object", "location"]
    label: str | None = None
    moves: bool = True
    object_kind: RoleKind = "parameter"
    location_kind: RoleKind = "parameter"


@dataclass(frozen=True)
class Roles:
    """The roles of every action of a domain, keyed by PDDL action name.

    Attributes:
        actions: each action's roles.
        parameters: each action's parameter names.
    """

    actions: dict[str, ActionRoles]
    parameters: dict[str, list[str]]

    def label(self, action: str) -> str:
        """The label a step of ``action`` is shown with."""
        return self.actions[action].label or action


_KEYS = {"object", "location", "looks-at", "label", "moves"}
#: Labels taken without the file model: printable ASCII but space and parentheses.
_PLAIN_LABEL = re.compile(r"[!-'*-~]{1,64}")


def _plain_entry(entry: dict[str, Any]) -> ActionRoles | None:
    """An entry that is plainly valid as its roles, or ``None`` (the file model decides).

    Accepts only what :class:`glide_plan.pddl.roles_file.ActionRolesFile` accepts with the
    same values (strings, one of the two ``looks-at`` words, an ASCII label, a
    boolean ``moves``; ``tests/glide_plan/test_roles.py`` compares the two), so the
    file model, and its messages, decide every other entry.
    """
    if not (set(entry) <= _KEYS and {"object", "looks-at"} <= set(entry)):
        return None
    obj, loc, looks = entry["object"], entry.get("location"), entry["looks-at"]
    label, moves = entry.get("label"), entry.get("moves", True)
    if type(obj) is not str or looks not in ("object", "location"):
        return None
    if (loc is not None and type(loc) is not str) or (loc is None and looks == "location"):
        return None
    if type(looks) is not str or type(moves) is not bool:
        return None
    if label is not None and not (type(label) is str and _PLAIN_LABEL.fullmatch(label)):
        return None
    return ActionRoles(obj, loc, "object" if looks == "object" else "location", label, moves)


def _role_ref(role: str, value: dict[str, Any]) -> tuple[RoleKind, str]:
    """A ``{ constant = NAME }`` or ``{ precondition = PREDICATE }`` table as its kind and name.

    Raises:
        ValueError: not one of the two, or not a PDDL name.
    """
    if len(value) != 1 or next(iter(value)) not in _REF_KEYS:
        raise ValueError(
            f"{role}: a table names one of constant = NAME or precondition = PREDICATE"
        )
    key, name = next(iter(value.items()))
    if type(name) is not str or not _PDDL_NAME.match(name):
        raise ValueError(f"{role}.{key}: {name!r} is not a PDDL name")
    return ("constant" if key == "constant" else "precondition"), name.lower()


def action_roles(entry: dict[str, Any]) -> ActionRoles:
    """One action's table of a roles file as its roles.

    Raises:
        ValueError: not valid: ``field: problem`` (one line, from the file model).
    """
    kinds: dict[str, RoleKind] = {}
    names: dict[str, str] = {}
    for role in ("object", "location"):
        value = entry.get(role)
        if isinstance(value, dict):
            kinds[role], names[role] = _role_ref(role, value)
            entry = {**entry, role: names[role]}
    plain = _plain_entry(entry)
    if plain is None:
        from glide_plan.pddl.roles_file import validate_action_roles  # pydantic: only here

        model = validate_action_roles(entry)
        plain = ActionRoles(model.object, model.location, model.looks_at, model.label, model.moves)
    return dataclasses.replace(
        plain,
        object_kind=kinds.get("object", "parameter"),
        location_kind=kinds.get("location", "parameter"),
    )


def default_roles_path(domain_path: str | Path) -> Path:
    """``roles.toml`` beside the domain file."""
    return Path(domain_path).with_name(ROLES_FILENAME)


def read_roles(path: str | Path, action_parameters: dict[str, list[str]]) -> Roles:
    """Read a roles file and check it against the domain's actions.

    Args:
        path: the roles file.
        action_parameters: each domain action's parameter names (no ``?``).

    Returns:
        The checked :class:`Roles`.

    Raises:
        RolesError: missing file, TOML syntax error, an action without an entry, an
            entry for an unknown action, a missing or unknown parameter, or a bad
            ``looks-at``.

    """
    path = Path(path)
    if not path.exists():
        raise RolesError(
            "roles file not found (it says which parameter of each action is the "
            "object, the location and the one looked at; see docs/guide/tasks.md)",
            path,
        )
    try:
        raw = load_toml(path, "roles file")
    except InputFileError as err:
        raise RolesError(err.message, path) from err
    known = {name.lower(): name for name in action_parameters}
    entries: dict[str, ActionRoles] = {}
    seen: dict[str, str] = {}
    for action, entry in raw.items():
        if action.lower() in seen:
            raise RolesError(
                f"actions '{seen[action.lower()]}' and '{action}' are the same action "
                "(PDDL names ignore case)",
                path,
            )
        seen[action.lower()] = action
        if action.lower() not in known:
            raise RolesError(
                f"action '{action}' is not in the domain (actions: {', '.join(sorted(known))})",
                path,
            )
        name = known[action.lower()]
        if not isinstance(entry, dict):
            raise RolesError(f"action '{action}': expected a table [{action}]", path)
        try:
            roles = action_roles(entry)
        except ValueError as err:
            raise RolesError(f"action '{action}': {err}", path) from err
        params = action_parameters[name]
        fixed: dict[str, str | None] = {}
        for role in ("object", "location"):
            given = getattr(roles, role)
            kind = getattr(roles, f"{role}_kind")
            if given is None or kind != "parameter":
                fixed[role] = given
                continue
            param = given.removeprefix("?").lower()
            if not param or param.startswith("?"):
                raise RolesError(
                    f"action '{action}': {role} '{given}' is not a parameter name "
                    "(write it with one '?' or none)",
                    path,
                )
            params_lower = {p.lower(): p for p in params}
            param = params_lower.get(param, param)
            if param not in params:
                where = " ".join("?" + p for p in params) or "none"
                raise RolesError(
                    f"action '{action}': {role} parameter '?{param}' is not a parameter "
                    f"of the action (parameters: {where})",
                    path,
                )
            fixed[role] = param
        if (
            roles.object_kind == roles.location_kind == "parameter"
            and fixed["object"] == fixed["location"]
        ):
            raise RolesError(
                f"action '{action}': object and location are the same parameter "
                f"'?{fixed['object']}' (leave location out, or write "
                "location = { constant = NAME } or { precondition = PREDICATE })",
                path,
            )
        entries[name] = dataclasses.replace(
            roles, object=fixed["object"] or roles.object, location=fixed["location"]
        )
    missing = [name for name in action_parameters if name not in entries]
    if missing:
        raise RolesError(f"no entry for action '{missing[0]}'", path)
    return Roles(actions=entries, parameters=action_parameters)


def _fact_args(fact: str) -> tuple[str, list[str]]:
    name, *args = fact.strip("()").split()
    return name.lower(), args


def step_of(
    name: str,
    roles: Roles | None,
    precondition: Iterable[str] = (),
    add: Iterable[str] = (),
    delete: Iterable[str] = (),
) -> Step:
    """The plan step a grounded action shows as.

    Args:
        name: the grounded PDDL action, ``(pick blue-1 table)``.
        roles: the domain's roles; ``None``: the step is the action itself (its first
            argument the object, its second the location), for listing plans only.
        precondition: the ground action's precondition facts (``(at-robby rooma)``),
            for a role read from a precondition.
        add: the facts it always makes true, for the step's source (:attr:`Step.source`).
        delete: the facts it always makes false, likewise.

    Raises:
        RolesError: a role read from a precondition that has no fact of that predicate.
    """
    action, args = _fact_args(name)
    if roles is None:
        return Step(
            action=action,
            object=args[0] if args else "",
            location=args[1] if len(args) > 1 else "",
            looks_at="object",
            moves=False,
            pddl=name,
        )
    action = next(a for a in roles.actions if a.lower() == action)
    entry = roles.actions[action]
    binding = dict(zip(roles.parameters[action], args, strict=True))

    def symbol(value: str | None, kind: RoleKind, other: str = "") -> str:
        if value is None:
            return ""
        if kind == "parameter":
            return binding[value]
        if kind == "constant":
            return value
        facts = [_fact_args(f)[1] for f in precondition if _fact_args(f)[0] == value]
        for fact_args in facts:
            for arg in fact_args:
                if arg != other:
                    return arg
        raise RolesError(
            f"action '{action}': the step {name} has no precondition fact ({value} ...) "
            "with an argument to take as its symbol (a role's precondition names a "
            "predicate some action changes)",
            None,
        )

    obj = symbol(entry.object, entry.object_kind)
    location = symbol(entry.location, entry.location_kind, obj)
    return Step(
        action=roles.label(action),
        object=obj,
        location=location,
        looks_at=entry.looks_at,
        moves=entry.moves,
        pddl=name,
        source=source_of(obj, location, add, delete) if entry.moves and location else "",
    )


def source_of(obj: str, location: str, add: Iterable[str], delete: Iterable[str]) -> str:
    """Where a moving step takes ``obj`` from: ``""`` when its effects do not say.

    The step adds a fact naming both ``obj`` and ``location`` (``(at cup-1 seat-1)``);
    the fact of that predicate it deletes with ``obj`` in the same place names the
    source in the place of ``location`` (``(at cup-1 tray)``: ``tray``).
    """
    deleted = [_fact_args(f) for f in delete]
    for fact in add:
        predicate, args = _fact_args(fact)
        if obj not in args or location not in args:
            continue
        i_obj, i_loc = args.index(obj), args.index(location)
        for other, other_args in deleted:
            if (
                other == predicate
                and len(other_args) == len(args)
                and other_args[i_obj] == obj
                and other_args[i_loc] != location
            ):
                return other_args[i_loc]
    return ""
