"""What grounding one fixation program returns: the :class:`Grounding`.

Every inference method (:mod:`grounding.methods`) takes a fixation program and a plan
set and returns a :class:`Grounding`: the chosen plan, each step's segment, the
instances and the posterior summary. It lives below the methods so that what refines
or reports a grounding (:mod:`grounding.priors`, :mod:`grounding.report`) needs no
method.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

if TYPE_CHECKING:  # annotations only: the plan posterior's refusal path stays light
    import numpy as np

    from grounding.model.instances import InstanceBelief, InstanceKey, SegmentSummary
    from grounding.model.params import ModelParams
    from grounding.model.plan_protocol import Step
    from grounding.posterior.plan_posterior import PlanScore
    from perception.fixations.program import FixationProgram

#: A progress callback: ``progress(done, total)``.
Progress = Callable[[int, int], None]

#: The inference methods' names (the CLI's method choices).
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
