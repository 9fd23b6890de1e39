"""The segment posterior for one plan length under the model's segmentation priors.

What each step looks at (:func:`roles_by_step`), the per-fixation bonuses inside each
step's item segment (the role prior, a look prior such as places other
demonstrations found: :func:`segmentation_options`), and the segmentation they give
(:func:`segment_for`): the plain chain (:mod:`grounding.segmentation.segment_chain`),
the chain with the step-duration prior (:mod:`grounding.priors.durations`), or the
chain with glances inside transitions (:mod:`grounding.segmentation.glances`).
"""

from __future__ import annotations

import logging
from collections.abc import Callable

import numpy as np

from grounding.model.likelihood import PairLogLik, per_second_weight
from grounding.model.params import ModelParams
from grounding.model.plan_protocol import PlanSet
from grounding.segmentation.glances import LagTerms, segment_with_glances
from grounding.segmentation.segment_chain import Segmentation, segment
from grounding.segmentation.segment_options import SegmentationOptions
from perception.fixations.program import FixationProgram

logger = logging.getLogger(__name__)

#: Per-step, per-fixation log bonuses inside item segments, from the fixations (T, 2).
LookPrior = Callable[[np.ndarray], list[np.ndarray]]


def roles_by_step(plan_set: PlanSet, length: int) -> list[str] | None:
    """What each step of a plan of ``length`` steps looks at, if all plans agree."""
    roles: list[set[str]] = [set() for _ in range(length)]
    frontier, seen = [plan_set.root], {plan_set.root}
    while frontier:
        nxt = []
        for node in frontier:
            d = plan_set.depth(node)
            if d >= length or plan_set.is_final(node):
                continue
            for step, child in plan_set.successors(node):
                roles[d].add(step.looks_at)
                if child not in seen:
                    seen.add(child)
                    nxt.append(child)
        frontier = nxt
    if any(len(r) != 1 for r in roles):
        return None
    return [next(iter(r)) for r in roles]


def _role_bonus(
    program: FixationProgram, plan_set: PlanSet, length: int, params: ModelParams
) -> tuple[list[np.ndarray] | None, np.ndarray | None]:
    prior = params.role_prior
    if prior is None:
        return None, None
    roles = roles_by_step(plan_set, length)
    if roles is None:
        logger.warning("plans of %d steps differ in what each step looks at: no role prior", length)
        return None, None
    xy = program.table_xy_m
    by_role = {r: prior.log_density(r, xy) for r in set(roles)}
    return [by_role[r] for r in roles], prior.log_density("transition", xy)


def segmentation_options(
    program: FixationProgram,
    plan_set: PlanSet,
    length: int,
    params: ModelParams,
    look_prior: LookPrior | None = None,
) -> SegmentationOptions:
    """The model's constraints and per-fixation bonuses for plans of ``length`` steps.

    Args:
        program: the (prepared) fixation program, T fixations.
        plan_set: P_T (what each step looks at, for the role prior).
        length: L, the plan length.
        params: the model (``segmentation``, ``role_prior``, ``pair_weight_hz``).
        look_prior: per-step log bonuses from the fixations, shape ``(T, 2)`` -> L
            arrays of shape ``(T,)``, added inside each step's item segment.
    """
    item_bonus, trans_bonus = _role_bonus(program, plan_set, length, params)
    if params.pair_weight_hz is not None and item_bonus is not None:
        # per-fixation evidence counts per second too, as the pairs do
        w = per_second_weight(program.t_s, params.pair_weight_hz)
        item_bonus = [b * w for b in item_bonus]
        trans_bonus = trans_bonus * w if trans_bonus is not None else None
    if look_prior is not None:
        extra = look_prior(program.table_xy_m)
        base = item_bonus or [np.zeros(len(program))] * length
        item_bonus = [b + e for b, e in zip(base, extra, strict=True)]
    free_ends = params.segmentation.free_ends
    return SegmentationOptions(
        free_ends=free_ends is not None,
        min_item_s=params.segmentation.min_item_s,
        item_bonus=item_bonus,
        trans_bonus=trans_bonus,
        min_head_s=free_ends.min_head_s if free_ends is not None else 0.0,
        t0_s=program.t0_s,
    )


def segment_length(
    program: FixationProgram,
    plan_set: PlanSet,
    length: int,
    params: ModelParams,
    pairs: PairLogLik,
    look_prior: LookPrior | None = None,
    log_evidence: bool = True,
) -> Segmentation:
    """The segment posterior of ``program`` for plans of ``length`` steps.

    Args:
        program: the (prepared) fixation program.
        plan_set: P_T.
        length: L, the plan length.
        params: the model.
        pairs: the program's per-pair log-likelihoods (per second, with
            ``params.pair_weight_hz``).
        look_prior: as :func:`segmentation_options`.
        log_evidence: as :func:`segment_for`.

    Raises:
        InfeasibleSegmentation: no split into ``2L - 1`` segments meets the constraints.
    """
    options = segmentation_options(program, plan_set, length, params, look_prior)
    return segment_for(
        params,
        pairs,
        length,
        program.t_s,
        options,
        program.table_xy_m,
        program.table.d_max_m,
        roles_by_step(plan_set, length),
        log_evidence,
    )


def segment_for(
    params: ModelParams,
    pairs: PairLogLik,
    length: int,
    t_s: np.ndarray,
    options: SegmentationOptions,
    table_xy_m: np.ndarray,
    d_max_m: float,
    roles: list[str] | None = None,
    log_evidence: bool = True,
) -> Segmentation:
    """The segment posterior: the plain chain, or with glances inside transitions.

    With ``segmentation.durations`` the plain chain's MAP segmentation gives the
    demonstration's tempo and the chain is segmented again with the step-duration
    prior (:mod:`grounding.priors.durations`); if no split fits that prior, the plain one
    is kept.

    Args:
        params: the model (its ``segmentation`` chooses the pass).
        pairs: per-pair log-likelihoods of the T fixations.
        length: L, the plan length.
        t_s: sample times, shape ``(T,)``, seconds.
        options: the constraints and bonuses (:func:`segmentation_options`).
        table_xy_m: the fixations, shape ``(T, 2)``, metres (lagged-pair terms).
        d_max_m: the table's largest distance, metres.
        roles: what each step looks at (``"object"``, ``"location"``), if every plan
            of this length agrees; glances before a place then have their own prior
            factor.
        log_evidence: ``False``: with the step-duration prior, the MAP segmentation
            alone (its ``log_evidence`` is NaN; the costly summing passes are skipped).
    """
    glances = params.segmentation.glances
    rise = params.segmentation.item_rise
    if glances is None and rise is None:
        seg = segment(pairs, length, t_s, options)
        if params.segmentation.durations is not None:
            from grounding.priors.durations import with_durations

            seg = with_durations(
                seg,
                params.segmentation.durations,
                pairs,
                length,
                t_s,
                roles,
                options,
                log_evidence,
            )
        return seg
    # with no hard minimum and no stage duration of its own, the soft minimum is off
    rise_s = rise.stage_duration_s(options.min_item_s) if rise is not None else 0.0
    glance_prob_before = None
    if glances is not None and glances.prob_before_place is not None and roles is not None:
        glance_prob_before = [
            glances.prob if role == "object" else glances.prob_before_place for role in roles
        ]
    lag = None
    if glances is not None and glances.lag_s is not None:
        lag = LagTerms(
            glances.lag_s,
            glances.same_m,
            glances.apart_m,
            params.likelihood.outlier_weight,
            d_max_m,
        )
    return segment_with_glances(
        pairs,
        length,
        t_s,
        options,
        max_glances=glances.max_per_transition if glances is not None else 0,
        glance_prob=glances.prob if glances is not None else 1.0,
        glance_mean_s=glances.mean_s if glances is not None else 1.0,
        glance_min_s=glances.min_s if glances is not None else 0.0,
        item_rise_s=rise_s,
        item_rise_stages=rise.stages if rise is not None and rise_s > 0 else 0,
        glance_prob_before=glance_prob_before,
        lag=lag,
        table_xy_m=table_xy_m,
    )
