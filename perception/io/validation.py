"""The one validation layer of GLIDE's file models: strict configs and bounded types.

Every pydantic model of a file GLIDE reads uses :data:`FILE_MODEL` (frozen, unknown
keys refused, NaN and infinity refused) and, for its numbers, the bounded types
below, so an absurd value in any input file is refused at the boundary, in one
line naming the field, before any computation.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import AfterValidator, ConfigDict, Field

#: The config of every file model: immutable, no unknown keys, finite numbers only.
FILE_MODEL = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

#: Largest coordinate or distance accepted on a table (metres): far beyond any room,
#: small enough that squares and sums stay finite.
MAX_COORD_M = 1000.0
#: Longest recording accepted (seconds): about four months.
MAX_TIME_S = 1e7

#: A position coordinate in a table or world frame (metres).
CoordM = Annotated[float, Field(ge=-MAX_COORD_M, le=MAX_COORD_M, allow_inf_nan=False)]
#: A positive length (metres): a radius, a spread, a mean step.
LengthM = Annotated[float, Field(gt=0, le=MAX_COORD_M, allow_inf_nan=False)]
#: An object's edge length (metres): 0.1 mm to 10 m.
ObjectSizeM = Annotated[float, Field(ge=1e-4, le=10.0, allow_inf_nan=False)]
#: A time in a recording (seconds).
TimeS = Annotated[float, Field(ge=-MAX_TIME_S, le=MAX_TIME_S, allow_inf_nan=False)]
#: A probability or weight.
Probability = Annotated[float, Field(ge=0, le=1 + 1e-6, allow_inf_nan=False)]  # rounding


def _path_text(text: str) -> str:
    if "\x00" in text:
        raise ValueError("a path holds a NUL character")
    return text


#: A file path stored in a file: non-empty, at most 4,096 characters, no NUL.
PathText = Annotated[str, Field(min_length=1, max_length=4096), AfterValidator(_path_text)]
#: A PDDL name (an object, an action): what the planner can read back.
PddlName = Annotated[str, Field(min_length=1, max_length=200, pattern=r"^[A-Za-z][\w\-@]*$")]
