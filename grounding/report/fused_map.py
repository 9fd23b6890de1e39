"""``fused.json``: the instances several demonstrations of one scene place together."""

from __future__ import annotations

from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field

from perception.io.files import read_json_model
from perception.io.validation import CoordM

#: The fused map's name in the folder ``glide ground A B ... --out DIR`` writes.
FUSED_FILENAME = "fused.json"


class FusedInstance(BaseModel):
    """One instance as the demonstrations together place it (table frame, metres)."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    mean_m: tuple[CoordM, CoordM]
    sigma_m: float = Field(ge=0, le=100, description="standard deviation per axis (m)")


class FusedInstancesFile(BaseModel):
    """``fused.json``: which demonstrations were fused and the instances they share."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    problem: str
    demos: list[str] = Field(description="the fixation files, in order (demo-<i>.json)")
    rounds: int = Field(description="1: each demo grounded again given the others")
    instances: dict[str, FusedInstance] = Field(
        description="start-of-task instances: the densest agreement of the demonstrations"
    )


def read_fused(path: str | Path) -> FusedInstancesFile:
    """Read a ``fused.json``.

    Raises:
        InputFileError: missing, not JSON, or not a fused map (one line naming it).
    """
    return read_json_model(path, FusedInstancesFile, "fused map")
