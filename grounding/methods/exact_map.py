"""The MAP plan of an exact pass, and its grounding with its class and the plans tied with it.

Given each plan length's segmentation, item-segment summary and plan posterior: the
MAP plan over all lengths (:func:`map_plan`), its instances (each pick estimated from its look with
``instances.pick_looks``: :mod:`grounding.priors.pick_looks`), the probability of its
class (the plans that group steps into instances as it does) and, with the task's
symmetry, the plans tied with it up to renaming interchangeable objects
(:mod:`grounding.posterior.symmetry`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from grounding.methods.exact_options import ExactOptions
from grounding.model.instances import (
    InstanceBelief,
    InstanceKey,
    SegmentSummary,
    beliefs,
    instance_keys,
)
from grounding.model.params import ModelParams
from grounding.model.plan_protocol import PlanSet, Step
from grounding.posterior.grounding_result import Grounding
from grounding.posterior.plan_posterior import InstanceEvidence, PlanPosterior, PlanScore
from grounding.posterior.symmetry import DEFAULT_TIE_CAP as TIE_CAP
from grounding.posterior.symmetry import map_ties
from grounding.segmentation.segment_bounds import labels_from_bounds
from grounding.segmentation.segment_chain import Segmentation
from perception.errors import OptionError
from perception.fixations.program import FixationProgram

if TYPE_CHECKING:
    from grounding.model.params import PickLooks
    from grounding.priors.known_places import KnownPlaces

#: One plan length's segmentation, its item segments' summary and its plan posterior.
PerLength = tuple[Segmentation, SegmentSummary, PlanPosterior]


def instance_evidence_of(
    summary: SegmentSummary, program: FixationProgram, params: ModelParams, options: ExactOptions
) -> InstanceEvidence:
    """The evidence of the instances a segmentation's item segments look at.

    Each instance's looks under a uniform prior over the table, or the Gaussian of its
    known place (``options.places``), then ``options.evidence_with``, if any.
    """
    from grounding.priors.known_places import instance_evidence

    area = program.table.area_m2
    evidence: InstanceEvidence = instance_evidence(
        summary, params.instances.revisit_sigma_m, area, options.places
    )
    if options.evidence_with is not None:
        evidence = options.evidence_with(evidence, summary)
    return evidence


@dataclass(frozen=True)
class MapPlan:
    """The MAP plan over every plan length, and what grounds it.

    Attributes:
        plan: the MAP plan.
        top: the best plans over all lengths, with their posterior log-probabilities.
        seg: the MAP plan's length's segmentation.
        summary: its item segments' summary (each pick from its look, with pick looks).
        instances: the MAP plan's instances.
        posterior: its length's plan posterior.
        num_plans: size of P_T.
        log_prior: the uniform log prior of one plan, ``-log |P_T|``.
        log_evidence: ``log p(F)`` over every length.
    """

    plan: tuple[Step, ...]
    top: list[PlanScore]
    seg: Segmentation
    summary: SegmentSummary
    instances: dict[InstanceKey, InstanceBelief]
    posterior: PlanPosterior
    num_plans: int
    log_prior: float
    log_evidence: float


def map_plan(
    program: FixationProgram,
    plan_set: PlanSet,
    params: ModelParams,
    options: ExactOptions,
    per_length: list[PerLength],
) -> MapPlan:
    """The MAP plan over the lengths the program was segmented for, and its instances."""
    xy = program.table_xy_m
    total_plans = plan_set.count()
    log_prior = -math.log(total_plans)
    totals = [seg.log_evidence + post.log_z for seg, _, post in per_length]
    skipped = any(math.isnan(t) for t in totals)  # ExactOptions.log_evidence is False
    if skipped and len(per_length) > 1:
        raise OptionError(
            "{param}=False ranks the plans of one length only, got several",
            parameter="log_evidence",
        )
    log_evidence = math.nan if skipped else float(np.logaddexp.reduce(totals)) + log_prior
    scored = []
    for seg, summary, post in per_length:
        for p in post.top:
            log_prob = seg.log_evidence + p.score + log_prior - log_evidence
            scored.append((log_prob, seg, summary, p))
    # within one length the plans rank by their score as by their probability
    scored.sort(key=lambda x: -x[3].score if skipped else -x[0])
    _, seg, summary, _ = scored[0]
    top = [PlanScore(p.steps, p.score, lp) for lp, _, _, p in scored[: options.top_k]]
    plan = top[0].steps
    instances = beliefs(plan, summary, xy, tower_drift=params.instances.tower_drift)
    looks = params.instances.pick_looks
    if looks is not None and options.estimate == "map":  # hook: grounding.priors.pick_looks
        summary, instances = _pick_looks(
            plan, summary, instances, xy, seg, options.places, looks, params
        )
    post = next(post for s, _, post in per_length if s is seg)
    return MapPlan(plan, top, seg, summary, instances, post, total_plans, log_prior, log_evidence)


def map_grounding(
    program: FixationProgram,
    params: ModelParams,
    options: ExactOptions,
    lengths: list[int],
    per_length: list[PerLength],
    best: MapPlan,
    same: PlanPosterior,
) -> Grounding:
    """The grounding of the MAP plan, with the probability of its class and its ties.

    Args:
        program: the prepared fixation program.
        params: the model.
        options: the exact method's options.
        lengths: P_T's plan lengths.
        per_length: those the program could be segmented for.
        best: the MAP plan (:func:`map_plan`).
        same: the posterior over the MAP plan's class: the plans that group steps into
            instances as it does.
    """
    symmetry = options.symmetry
    ties = None if symmetry is None else map_ties(same, symmetry, TIE_CAP)
    seg = best.seg
    class_log_prob = seg.log_evidence + same.log_z + best.log_prior - best.log_evidence
    places = options.places
    return Grounding(
        method="exact",
        params=params,
        program=program,
        plan=best.plan,
        step_bounds=seg.map_bounds[0::2].copy(),
        labels=labels_from_bounds(seg.map_bounds, len(program)),
        summary=best.summary,
        instances=best.instances,
        step_keys=instance_keys(best.plan),
        top=best.top,
        num_plans=best.num_plans,
        log_evidence=best.log_evidence,
        details={
            "estimate": options.estimate,
            "lengths": lengths,
            "map_class_size": same.num_plans,
            "map_class_probability": float(math.exp(min(class_log_prob, 0.0))),
            "map_ties": None if ties is None else ties.plans,
            "map_orbits": None if ties is None else ties.orbits,
            "map_ties_complete": None if ties is None else ties.complete,
            "interchangeable": None if symmetry is None else [list(g) for g in symmetry.groups],
            "beam": options.beam,
            "pruned": any(post.pruned for _, _, post in per_length) or same.pruned,
            "known_places": None
            if places is None
            else {k: v.model_dump(exclude_none=True) for k, v in places.places.items()},
        },
    )


def _pick_looks(
    plan: Sequence[Step],
    summary: SegmentSummary,
    instances: dict[InstanceKey, InstanceBelief],
    xy: np.ndarray,
    seg: Segmentation,
    places: KnownPlaces | None,
    looks: PickLooks,
    params: ModelParams,
) -> tuple[SegmentSummary, dict[InstanceKey, InstanceBelief]]:
    """The MAP plan's instances with each pick estimated from its look.

    See :func:`grounding.priors.pick_looks.with_pick_looks`; ``xy``: the program's fixations.
    """
    from grounding.priors.pick_looks import with_pick_looks

    known = (
        np.array([p.xy_m for p in places.places.values()])
        if places is not None and places.places
        else np.zeros((0, 2))
    )
    summary = with_pick_looks(
        plan, summary, instances, xy, seg.map_bounds[0::2], known, looks.exclude_m, looks.min_share
    )
    return summary, beliefs(plan, summary, xy, tower_drift=params.instances.tower_drift)
