"""Parameters of the fixation-program model, with the paper's values as defaults.

The paper calls lambda_m and lambda_s the *mean* distances between consecutive
fixations (0.81 cm on an item, 6.29 cm in a transition) yet writes the density as
``lambda * exp(-lambda * d)``. GLIDE reads them as means: the density is
``exp(-d / lambda) / lambda`` (rate ``1 / lambda``).
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

Likelihood = Literal["paper", "step"]


class ModelParams(BaseModel):
    """Parameters of the likelihood and the instance model (lengths in metres).

    ``likelihood="paper"`` is eqs. 3-5 of the paper: an exponential of the distance
    between consecutive fixations inside an item segment, of ``D_max - d`` inside a
    transition, and a factor 1 for pairs that straddle a segment boundary.
    ``likelihood="step"`` reads lambda_s literally, as the mean step inside a
    transition (an exponential of ``d``), and lets the segment a pair enters emit it,
    so every pair has a likelihood.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    lambda_m_m: float = Field(0.0081, gt=0, description="mean step on an item (m)")
    lambda_s_m: float = Field(0.0629, gt=0, description="mean step in a transition (m)")
    likelihood: Likelihood = Field("paper", description="'paper' (eqs. 3-5) or 'step'")
    outlier_weight: float = Field(
        0.0, ge=0, lt=1, description="weight of a uniform outlier component in item steps"
    )
    glance_weight: float = Field(
        0.0, ge=0, lt=1, description="weight of short item-like glances inside transitions"
    )
    min_item_s: float = Field(
        0.0, ge=0, description="shortest look that counts as a step's item (s)"
    )
    free_ends: bool = Field(
        False, description="allow looking around before the first and after the last item"
    )
    despike: bool = Field(
        False, description="drop short far bursts between agreeing fixations before inference"
    )
    trim_items: bool = Field(
        False, description="estimate an instance from the longest dwell of its segment"
    )
    tower_drift: bool = Field(
        False, description="fit the building area with a drift per tower level"
    )
    gap_s: float = Field(
        0.0, ge=0, description="a time gap longer than this rarely falls inside an item look (s)"
    )
    gap_log_penalty: float = Field(
        -3.0, le=0, description="log-likelihood added to an item pair across such a gap"
    )
    revisit_sigma_m: float = Field(
        0.02, gt=0, description="spread of cluster means between looks at one instance (m)"
    )


#: The paper's model, as Algorithm 1 uses it.
PAPER = ModelParams()
#: GLIDE's robust model: literal step likelihood, outliers, glances, tower drift.
ROBUST = ModelParams(
    likelihood="step",
    outlier_weight=0.005,
    glance_weight=0.05,
    min_item_s=0.3,
    free_ends=True,
    despike=True,
    trim_items=True,
    tower_drift=True,
)
