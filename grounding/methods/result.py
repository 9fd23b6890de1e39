"""What every inference method returns, and what they share.

An inference method (:mod:`grounding.methods.exact`, :mod:`grounding.methods.importance_sampling`;
looked up by name in :mod:`grounding.methods.registry`) takes a fixation program and a plan
set and returns a :class:`Grounding`: the chosen plan, each step's segment, the
instances and the posterior summary.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, Literal, Protocol

import numpy as np

from grounding.model.despike import spike_mask
from grounding.model.instances import InstanceBelief, InstanceKey, SegmentSummary
from grounding.model.params import ModelParams, Trim
from grounding.model.plan_protocol import PlanSet, Step
from grounding.model.resample import resample
from grounding.posterior.plan_posterior import PlanScore
from grounding.segmentation.segment_chain import dominant_dwells
from perception.fixations.program import FixationProgram

#: A progress callback: ``progress(done, total)``.
Progress = Callable[[int, int], None]

#: The inference methods' names (the CLI's ``--method`` choices).
MethodName = Literal["exact", "is"]


@dataclass(frozen=True)
class Grounding:
    """The result of grounding one fixation program.

    Attributes:
        method: ``"exact"`` or ``"is"``.
        params: the model parameters used.
        program: the fixations inference ran on (after despiking, if enabled).
        plan: the chosen plan (the MAP plan).
        step_bounds: shape ``(L, 2)``: inclusive fixation index range of each step's
            item segment (MAP or weighted-average boundaries).
        labels: shape ``(T,)``: segment index ``0..2L-2`` of every fixation (even:
            the item segment of step ``k // 2``; odd: a transition).
        summary: the item segments' weights and statistics.
        instances: belief per instance.
        step_keys: the instance each step looks at.
        top: the best plans with their posterior log-probabilities.
        num_plans: size of P_T.
        log_evidence: log p(F) up to the constant of the chosen method.
        details: method-specific figures (samples, effective sample size, ...).
    """

    method: MethodName
    params: ModelParams
    program: FixationProgram
    plan: tuple[Step, ...]
    step_bounds: np.ndarray
    labels: np.ndarray
    summary: SegmentSummary
    instances: dict[InstanceKey, InstanceBelief]
    step_keys: list[InstanceKey]
    top: list[PlanScore]
    num_plans: int
    log_evidence: float
    details: dict[str, Any] = field(default_factory=dict)


#: Rounds of despiking (each on what the rounds before kept).
DESPIKE_ROUNDS = 3


def prepare(program: FixationProgram, params: ModelParams) -> FixationProgram:
    """The program inference runs on: resampled, then despiked.

    With ``params.resample_hz``, binned to that rate (:mod:`grounding.model.resample`); then,
    with ``params.despike``, outliers removed.
    """
    if params.resample_hz is not None:
        program = resample(program, params.resample_hz)
    if not params.despike:
        return program
    # A burst longer than half the window is removed from its middle outwards: once
    # its middle is gone, its edges lie between agreeing medians too.
    keep = np.ones(len(program), dtype=bool)
    for _ in range(DESPIKE_ROUNDS):
        idx = np.flatnonzero(keep)
        spikes = spike_mask(program.table_xy_m[idx])
        if not spikes.any():
            break
        keep[idx[spikes]] = False
    if keep.all():
        return program
    return replace(program, t_s=program.t_s[keep], table_xy_m=program.table_xy_m[keep])


def labels_from_bounds(bounds: np.ndarray, t_len: int) -> np.ndarray:
    """Segment index of every fixation, shape ``(T,)``, from segment bounds ``(K, 2)``."""
    labels = np.zeros(t_len, dtype=np.int64)
    for k, (a, b) in enumerate(bounds):
        labels[int(a) : int(b) + 1] = k
    return labels


def item_weights(bounds: np.ndarray, xy: np.ndarray, trim: Trim | None) -> np.ndarray:
    """Item-segment weights (L, T) from all-segment bounds (K, 2).

    With ``trim``, only the main dwell of each segment counts (:func:`dominant_dwells`).
    """
    items = bounds[0::2]
    if trim is not None:
        return dominant_dwells(xy, items, choose=trim.choice)
    w = np.zeros((items.shape[0], xy.shape[0]))
    for j, (a, b) in enumerate(items):
        w[j, int(a) : int(b) + 1] = 1.0
    return w


class Method(Protocol):
    """An inference method: fixation program x plan set -> grounding."""

    def __call__(
        self, program: FixationProgram, plan_set: PlanSet, params: ModelParams, **options: Any
    ) -> Grounding:
        """Ground ``program`` against ``plan_set``."""
        ...
