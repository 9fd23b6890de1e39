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
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from perception.errors import GlideError, InputFileError
from perception.io.json_toml import load_toml

ROLES_FILENAME = "roles.toml"


class RolesError(GlideError):
    """A roles file that is missing, malformed, or does not match its domain."""


@dataclass(frozen=True)
class ActionRoles:
    """The roles of one action's parameters.

    Attributes:
        object: the parameter naming the object the action handles.
        location: the parameter naming the location the action uses.
        looks_at: which of the two the person looks at.
        label: how the step is shown (no spaces or parentheses; ``None``: the action name).
        moves: the action changes where the object is.
    """

    object: str
    location: str
    looks_at: Literal["object", "location"]
    label: str | None = None
    moves: bool = True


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

    Accepts only what :class:`glide_plan.task.roles_file.ActionRolesFile` accepts with the
    same values (strings, one of the two ``looks-at`` words, an ASCII label, a
    boolean ``moves``; ``tests/glide_plan/test_roles.py`` compares the two), so the
    file model, and its messages, decide every other entry.
    """
    if not (set(entry) <= _KEYS and {"object", "location", "looks-at"} <= set(entry)):
        return None
    obj, loc, looks = entry["object"], entry["location"], entry["looks-at"]
    label, moves = entry.get("label"), entry.get("moves", True)
    if type(obj) is not str or type(loc) is not str or looks not in ("object", "location"):
        return None
    if type(looks) is not str or type(moves) is not bool:
        return None
    if label is not None and not (type(label) is str and _PLAIN_LABEL.fullmatch(label)):
        return None
    return ActionRoles(obj, loc, "object" if looks == "object" else "location", label, moves)


def action_roles(entry: dict[str, Any]) -> ActionRoles:
    """One action's table of a roles file as its roles.

    Raises:
        ValueError: not valid: ``field: problem`` (one line, from the file model).
    """
    plain = _plain_entry(entry)
    if plain is not None:
        return plain
    from glide_plan.task.roles_file import validate_action_roles  # pydantic: only here

    return validate_action_roles(entry)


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
            "object, the location and the one looked at; see the README)",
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
        fixed: dict[str, str] = {}
        for role in ("object", "location"):
            given = getattr(roles, role)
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
                raise RolesError(
                    f"action '{action}': {role} parameter '?{param}' is not a parameter "
                    f"of the action (parameters: {' '.join('?' + p for p in params)})",
                    path,
                )
            fixed[role] = param
        if fixed["object"] == fixed["location"]:
            raise RolesError(
                f"action '{action}': object and location are the same parameter "
                f"'?{fixed['object']}'",
                path,
            )
        entries[name] = dataclasses.replace(
            roles, object=fixed["object"], location=fixed["location"]
        )
    missing = [name for name in action_parameters if name not in entries]
    if missing:
        raise RolesError(f"no entry for action '{missing[0]}'", path)
    return Roles(actions=entries, parameters=action_parameters)
