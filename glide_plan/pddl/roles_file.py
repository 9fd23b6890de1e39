"""The roles file's model (pydantic): it decides every entry that is not plainly valid.

:func:`glide_plan.pddl.roles.action_roles` takes a plainly valid entry as it is, without
loading pydantic; any other entry comes here, to be accepted as pydantic reads it
or refused with pydantic's one-line message.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from perception.io.files import validation_message
from perception.io.validation import FILE_MODEL


class ActionRolesFile(BaseModel):
    """One action's table of a roles file."""

    model_config = ConfigDict(**FILE_MODEL, populate_by_name=True)

    object: str = Field(description="parameter naming the object the action handles")
    location: str | None = Field(
        default=None, description="parameter naming the location the action uses (none: none)"
    )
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

    @model_validator(mode="after")
    def _looks_at_a_role_it_has(self) -> ActionRolesFile:
        if self.location is None and self.looks_at == "location":
            raise ValueError("looks-at: 'location' needs a location (this entry has none)")
        return self


def validate_action_roles(entry: dict[str, Any]) -> ActionRolesFile:
    """One action's table, validated by :class:`ActionRolesFile`.

    Raises:
        ValueError: not valid: ``field: problem``.
    """
    try:
        return ActionRolesFile.model_validate(entry)
    except ValidationError as err:
        raise ValueError(validation_message(err)) from None
