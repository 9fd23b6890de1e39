"""Parameters of the fixation-program model, with the paper's values as defaults.

The paper calls lambda_m and lambda_s the *mean* distances between consecutive
fixations (0.81 cm on an item, 6.29 cm in a transition) yet writes the density as
``lambda * exp(-lambda * d)``. GLIDE reads them as means: the density is
``exp(-d / lambda) / lambda`` (rate ``1 / lambda``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Literal

from pydantic import BaseModel, Field, model_validator

from perception.io.validation import FILE_MODEL, CoordM

if TYPE_CHECKING:  # numpy is imported where it is used: loading a task does not need it
    import numpy as np

Likelihood = Literal["paper", "step"]
#: A log density over the table (1/m²): beyond +-1000 no grid learnt from gaze goes (the
#: shipped ones stay within +-5), and sums of such values over a recording overflow.
LogDensity = Annotated[float, Field(ge=-1000.0, le=1000.0, allow_inf_nan=False)]
#: A spread of gaze about a place (m): below 0.1 mm no eye tracker sees, and the
#: Gaussians built from it become singular.
SpreadM = Annotated[float, Field(ge=1e-4, le=10.0, allow_inf_nan=False)]
#: The narrowest role-prior grid (m): a grid of one cell per gaze sample is far wider.
MIN_EXTENT_M = 1e-3
#: A drift per stack level (m): a level is a few cm high.
DriftM = Annotated[float, Field(ge=-1.0, le=1.0, allow_inf_nan=False)]


class RolePrior(BaseModel):
    """Where people look, by role, as log densities on a grid over the table (1/m²).

    Learnt by ``glide fit --role-prior`` from labelled demonstrations of tasks whose
    layout repeats (GAIPAT's plate: blocks in storage at the sides, the figure in the
    middle). ``object``: fixations of steps that look at their object (a pick);
    ``location``: of steps that look at their location (a place); ``transition``: the
    rest. Rows run along y, columns along x.
    """

    model_config = FILE_MODEL

    extent_m: tuple[CoordM, CoordM, CoordM, CoordM] = Field(description="xmin, ymin, xmax, ymax")
    object: list[list[LogDensity]]
    location: list[list[LogDensity]]
    transition: list[list[LogDensity]]

    @model_validator(mode="after")
    def _grids_agree(self) -> RolePrior:
        xmin, ymin, xmax, ymax = self.extent_m
        if not (xmax - xmin >= MIN_EXTENT_M and ymax - ymin >= MIN_EXTENT_M):
            raise ValueError(
                "extent_m must be xmin, ymin, xmax, ymax with xmin < xmax, ymin < ymax "
                "(at least 1 mm apart)"
            )
        import numpy as np

        shapes = set()
        for role in ("object", "location", "transition"):
            grid = getattr(self, role)
            widths = {len(row) for row in grid}
            if not grid or len(widths) != 1 or 0 in widths:
                raise ValueError(f"the {role} grid must be a non-empty table of equal rows")
            if not np.isfinite(np.asarray(grid)).all():
                raise ValueError(f"the {role} grid holds a value that is not finite")
            shapes.add((len(grid), widths.pop()))
        if len(shapes) != 1:
            raise ValueError("the object, location and transition grids differ in shape")
        return self

    def log_density(self, role: str, table_xy_m: np.ndarray) -> np.ndarray:
        """Log density of ``role`` at each point, shape ``(N,)``.

        Points off the grid take the nearest cell.
        """
        import numpy as np

        grid = np.asarray(getattr(self, role))
        ny, nx = grid.shape
        xmin, ymin, xmax, ymax = self.extent_m
        ix = np.clip(((table_xy_m[:, 0] - xmin) / (xmax - xmin) * nx).astype(int), 0, nx - 1)
        iy = np.clip(((table_xy_m[:, 1] - ymin) / (ymax - ymin) * ny).astype(int), 0, ny - 1)
        return np.asarray(grid[iy, ix])


class _Params(BaseModel):
    model_config = FILE_MODEL


class LikelihoodParams(_Params):
    """The per-pair likelihood of consecutive fixations (lengths in metres).

    ``kind="paper"`` is eqs. 3-5 of the paper: an exponential of the distance
    between consecutive fixations inside an item segment, of ``D_max - d`` inside a
    transition, and a factor 1 for pairs that straddle a segment boundary.
    ``kind="step"`` reads lambda_s literally, as the mean step inside a transition
    (an exponential of ``d``), and lets the segment a pair enters emit it, so every
    pair has a likelihood.
    """

    kind: Likelihood = Field("paper", description="'paper' (eqs. 3-5) or 'step'")
    lambda_m_m: float = Field(0.0081, ge=1e-6, le=1.0, description="mean step on an item (m)")
    lambda_s_m: float = Field(0.0629, ge=1e-6, le=10.0, description="mean step in a transition (m)")
    outlier_weight: float = Field(
        0.0, ge=0, lt=1, description="weight of a uniform outlier component in item steps"
    )
    glance_weight: float = Field(
        0.0, ge=0, lt=1, description="weight of short item-like glances inside transitions"
    )
    jump_weight: float = Field(
        0.0,
        ge=0,
        lt=1,
        description="weight of a uniform component (any distance up to D_max) in transition "
        "steps ('step' likelihood): at a low rate one sample may cross the table",
    )


class FreeEnds(_Params):
    """Looking around before the first and after the last step is allowed."""

    min_head_s: float = Field(
        0.0,
        ge=0,
        le=3600,
        description="the first step's look starts at least this long after the recording "
        "starts (its first sample, missing ones included), e.g. while the first "
        "instruction is read (s)",
    )


class Glances(_Params):
    """Searching glances inside transitions, each a short item-like dwell of its own.

    See :mod:`grounding.segmentation.glances`: a transition holds up to ``max_per_transition``
    glances; each costs ``log(prob)`` once and lasts exponentially long in seconds
    (mean ``mean_s``).
    """

    max_per_transition: int = Field(2, ge=0, le=20, description="most glances in one transition")
    prob: float = Field(0.2, gt=0, le=1, description="prior factor of each glance")
    mean_s: float = Field(0.3, ge=1e-3, le=60, description="mean duration of a glance (s)")
    min_s: float = Field(0.0, ge=0, le=60, description="shortest glance (s)")
    prob_before_place: float | None = Field(
        None,
        gt=0,
        le=1,
        description="prior factor of a glance before a step that looks at its location "
        "(a place: people search for what to pick, not where they put it; null: prob)",
    )
    lag_s: float | None = Field(
        None,
        gt=0,
        le=10,
        description="compare each fixation of a look with the one this much later (s; "
        "items and glances last at least this long; null: off)",
    )
    same_m: SpreadM = Field(0.015, description="mean distance within a look at lag_s (m)")
    apart_m: float = Field(
        0.1, ge=1e-4, le=100, description="mean distance of unrelated fixations (m)"
    )


class Durations(_Params):
    """A prior on the time between consecutive item ends, relative to the demo's tempo.

    See :mod:`grounding.priors.durations`: ``log(interval / tempo)`` of an interval ending at
    a pick (``object``) or place (``location``) look is normal (learnt by ``glide
    fit``) mixed with a log-uniform share ``outlier_weight``; intervals beyond
    ``max_ratio`` tempos are impossible. The tempo is each demonstration's own median
    interval, from a first segmentation without the prior (``iterations`` rounds).
    """

    object_log_mean: float = Field(
        0.0, ge=-5, le=5, description="mean log(interval / tempo) ending at a pick look"
    )
    object_log_sd: float = Field(
        0.35, ge=1e-3, le=5, description="spread of log(interval / tempo) ending at a pick look"
    )
    location_log_mean: float = Field(
        0.0, ge=-5, le=5, description="mean log(interval / tempo) ending at a place look"
    )
    location_log_sd: float = Field(
        0.35, ge=1e-3, le=5, description="spread of log(interval / tempo) ending at a place look"
    )
    outlier_weight: float = Field(
        0.05, ge=0, lt=1, description="share of intervals from a log-uniform (pauses, slips)"
    )
    max_ratio: float = Field(8.0, gt=1, le=1000, description="the longest interval, in tempos")
    weight: float = Field(1.0, ge=0, le=100, description="exponent of the prior")
    iterations: int = Field(1, ge=1, le=10, description="rounds of tempo re-estimation")


class ItemRise(_Params):
    """A soft minimum duration of a step's look, in seconds, at any sample rate.

    The look passes ``stages`` rising stages, each lasting exponentially long (mean
    ``stage_s``), before its main stage (which lasts at least ``min_item_s``): a look
    of ``d`` seconds has prior weight about ``P(Erlang(stages, stage_s) < d)``,
    small for a look as short as a glance, about 1 for any long one (long looks are
    not penalised). See :func:`grounding.segmentation.glances.segment_with_glances`.
    """

    stage_s: float | None = Field(
        None,
        ge=1e-3,
        le=60,
        description="mean duration of a rising stage (s; null: min_item_s / stages, so "
        "that a task allowing shorter looks has a shorter soft minimum too)",
    )
    stages: int = Field(3, ge=1, le=10, description="rising stages")

    def stage_duration_s(self, min_item_s: float) -> float:
        """The mean duration of a stage (s), given the hard minimum look ``min_item_s``."""
        return self.stage_s if self.stage_s is not None else min_item_s / self.stages


class SegmentationParams(_Params):
    """Constraints on the item/transition segmentation."""

    min_item_s: float = Field(
        0.0, ge=0, le=60, description="shortest look that counts as a step's item (s)"
    )
    free_ends: FreeEnds | None = Field(
        None, description="allow looking around before the first and after the last item"
    )
    glances: Glances | None = Field(
        None, description="transitions may hold searching glances (short looks elsewhere)"
    )
    item_rise: ItemRise | None = Field(
        None, description="a soft minimum duration of a step's look (rising stages)"
    )
    durations: Durations | None = Field(
        None,
        description="a prior on the time between consecutive item ends (the tempo of "
        "the steps; not with glances)",
    )

    @model_validator(mode="after")
    def _durations_alone(self) -> SegmentationParams:
        if self.durations is not None and self.glances is not None:
            raise ValueError("segmentation.durations cannot be combined with glances")
        return self


class Trim(_Params):
    """An instance comes from the main dwell of its segment, not the whole segment."""

    choice: Literal["longest", "last"] = Field(
        "longest",
        description="the main dwell: the longest, or the last long one (before the hand acts)",
    )


class PickLooks(_Params):
    """A pick step's instance comes from its one look at the object.

    See :mod:`grounding.priors.pick_looks`: fixations near places looked at for other reasons
    are dropped, and the last main dwell is kept, never a mean across dwells.
    """

    exclude_m: float = Field(
        0.06,
        ge=0.0,
        le=10.0,
        description="fixations closer than this to a known place or a place step's "
        "instance are not looks at the picked object (m)",
    )
    min_share: float = Field(
        0.4,
        gt=0.0,
        le=1.0,
        description="the look is the last dwell holding this share of the longest one",
    )


class SelfRefine(_Params):
    """Segment the MAP plan again with the demonstration's own looks as priors.

    See :mod:`grounding.priors.self_refine`: each pick step's first estimate and each known
    place become a look prior of its step (``weight * N(place, sigma²) + (1 - weight)
    / area`` against ``1 / area`` per fixation).
    """

    look_sigma_m: SpreadM = Field(
        0.03, description="spread of a look's fixations about its place (m)"
    )
    look_weight: float = Field(
        0.5, gt=0.0, le=1.0, description="share of a look's fixations near its place"
    )


class InstanceParams(_Params):
    """How instances are estimated from their segments (lengths in metres)."""

    trim: Trim | None = Field(None, description="estimate from the main dwell of a segment")
    tower_drift: bool = Field(
        False, description="fit the building area with a drift per tower level"
    )
    revisit_sigma_m: float = Field(
        0.02,
        ge=1e-6,
        le=10.0,
        description="spread of cluster means between looks at one instance (m)",
    )
    level_drift_m: tuple[DriftM, DriftM] | None = Field(
        None,
        description="where gaze lands on a known place at stack level k, against the "
        "place: k times this (a stack seen at an angle; m per level; null: no drift)",
    )
    place_offset: bool = Field(
        False,
        description="remove the demo's gaze offset measured on its looks at known places "
        "(the median look minus place) and ground again",
    )
    pick_looks: PickLooks | None = Field(
        None,
        description="estimate each picked object from its one look, not the pick "
        "segment's mean (grounding.priors.pick_looks; null: off)",
    )
    self_refine: SelfRefine | None = Field(
        None,
        description="segment the MAP plan again with its own pick looks and the known "
        "places as look priors (grounding.priors.self_refine; null: off)",
    )


class ModelParams(_Params):
    """Parameters of the fixation-program model, in groups.

    ``likelihood``: the per-pair likelihood; ``segmentation``: minimum look and the
    free ends; ``instances``: trimming, tower drift, revisit spread; ``resample_hz``:
    the rate the per-pair statistics are for (faster programs are binned to it);
    ``despike``: drop short far bursts before inference; ``role_prior``: where each role's fixations
    fall (learnt). An optional group (``free_ends``, ``trim``) is off when ``null``.
    """

    likelihood: LikelihoodParams = LikelihoodParams()
    segmentation: SegmentationParams = SegmentationParams()
    instances: InstanceParams = InstanceParams()
    resample_hz: float | None = Field(
        None,
        ge=1.0,
        le=10_000,
        description="bin the fixations to at most this rate before inference, so that the "
        "per-pair statistics hold at any tracker rate (Hz; null: as recorded)",
    )
    pair_weight_hz: float | None = Field(
        None,
        ge=1.0,
        le=10_000,
        description="weight each pair of fixations (and each fixation's role-prior term) by "
        "the median sampling interval times this rate, so that evidence counts per second "
        "of gaze (Hz; null: 1 per pair)",
    )
    despike: bool = Field(
        False, description="drop short far bursts between agreeing fixations before inference"
    )
    role_prior: RolePrior | None = Field(
        None, description="where item and transition fixations fall, by role (learnt)"
    )


#: The paper's model, as Algorithm 1 uses it.
PAPER = ModelParams()
#: GLIDE's robust model: literal step likelihood, outliers and jumps, glances with
#: durations in seconds, tower drift, 60 Hz (faster programs binned to it, slower ones
#: weighted per second).
ROBUST = ModelParams(
    likelihood=LikelihoodParams(
        kind="step", outlier_weight=0.005, glance_weight=0.05, jump_weight=0.1
    ),
    segmentation=SegmentationParams(
        min_item_s=0.3,
        free_ends=FreeEnds(),
        glances=Glances(mean_s=0.15, prob_before_place=0.02),
    ),
    instances=InstanceParams(trim=Trim(), tower_drift=True),
    resample_hz=60.0,
    pair_weight_hz=60.0,
    despike=True,
)


def value_at(params: BaseModel, path: str) -> object:
    """The value at a dotted ``path`` (``"likelihood.lambda_m_m"``).

    Raises:
        KeyError: no such parameter (or a group that is off, ``null``, on the way).
    """
    value: object = params
    for name in path.split("."):
        if not isinstance(value, BaseModel) or name not in type(value).model_fields:
            raise KeyError(path)
        value = getattr(value, name)
    return value


def with_values(params: ModelParams, values: dict[str, object]) -> ModelParams:
    """A copy of ``params`` with the values at dotted paths replaced, validated.

    Args:
        params: the model.
        values: ``{"likelihood.lambda_m_m": 0.009, "segmentation.free_ends.min_head_s": 1.2}``.

    Raises:
        KeyError: a path names no parameter, or runs through a group that is off.
    """
    data = params.model_dump()
    for path, value in values.items():
        value_at(params, path)
        node = data
        *groups, leaf = path.split(".")
        for name in groups:
            node = node[name]
        node[leaf] = value.model_dump() if isinstance(value, BaseModel) else value
    return ModelParams.model_validate(data)
