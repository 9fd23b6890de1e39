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

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from perception.errors import GlideError, InputFileError
from perception.files import load_toml, validation_message
from perception.validation import FILE_MODEL

ROLES_FILENAME = "roles.toml"


class RolesError(GlideError):
    """A roles file that is missing, malformed, or does not match its domain."""


class ActionRoles(BaseModel):
    """The roles of one action's parameters."""

    model_config = ConfigDict(**FILE_MODEL, populate_by_name=True)

    object: str = Field(description="parameter naming the object the action handles")
    location: str = Field(description="parameter naming the location the action uses")
    looks_at: Literal["object", "location"] = Field(
        alias="looks-at", description="which of the two the person looks at"
    )
    label: str | None = Field(
        default=None,
        min_length=1,
        max_length=64,
        pattern=r"^[^\s()]+$",
        description="how the step is shown (no spaces or parentheses)",
    )
    moves: bool = Field(default=True, description="the action changes where the object is")


class Roles(BaseModel):
    """The roles of every action of a domain, keyed by PDDL action name."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    actions: dict[str, ActionRoles]
    parameters: dict[str, list[str]] = Field(description="each action's parameter names")

    def label(self, action: str) -> str:
        """The label a step of ``action`` is shown with."""
        return self.actions[action].label or action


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
            roles = ActionRoles.model_validate(entry)
        except ValidationError as err:
            raise RolesError(f"action '{action}': {validation_message(err)}", path) from err
        params = action_parameters[name]
        fixed = {}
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
        entries[name] = roles.model_copy(update=fixed)
    missing = [name for name in action_parameters if name not in entries]
    if missing:
        raise RolesError(f"no entry for action '{missing[0]}'", path)
    return Roles(actions=entries, parameters=action_parameters)
