"""Exact grounding: the segment posterior by forward-backward, the plan posterior on the graph.

The exact posterior over segment boundaries for each plan length
(:mod:`grounding.segmentation.segment_chain`), its MAP segmentation (or the posterior
memberships), and the posterior over plans computed on the plan graph from which
steps share an instance (:mod:`grounding.posterior.plan_posterior`). The plan posterior is
exact given the segmentation; the two stages are not iterated.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Literal

import numpy as np

from grounding.errors import GroundingError, InfeasibleSegmentation
from grounding.model.instances import (
    InstanceBelief,
    InstanceKey,
    SegmentSummary,
    beliefs,
    instance_keys,
    summarise,
)
from grounding.model.likelihood import PairLogLik, pair_loglik, per_second, per_second_weight
from grounding.model.params import ROBUST, ModelParams, PickLooks
from grounding.model.plan_protocol import LinearPlan, PlanSet, Step
from grounding.model.preparation import prepare
from grounding.posterior.grounding_result import Grounding, Progress
from grounding.posterior.plan_posterior import (
    DEFAULT_MAX_STATES,
    InstanceEvidence,
    PlanScore,
    PosteriorTooLarge,
    plan_posterior,
    state_lattice,
)
from grounding.posterior.symmetry import DEFAULT_TIE_CAP as TIE_CAP
from grounding.posterior.symmetry import map_ties
from grounding.segmentation.feasibility import check_length
from grounding.segmentation.glances import LagTerms, segment_with_glances
from grounding.segmentation.segment_bounds import item_weights, labels_from_bounds
from grounding.segmentation.segment_chain import Segmentation, segment
from perception.fixations.program import FixationProgram

if TYPE_CHECKING:
    from grounding.posterior.state_lattice import StateLattice
    from grounding.posterior.symmetry import ObjectSymmetry
    from grounding.priors.known_places import KnownPlaces

logger = logging.getLogger(__name__)

#: Per-step, per-fixation log bonuses inside item segments, from the fixations (T, 2).
LookPrior = Callable[[np.ndarray], list[np.ndarray]]

#: How instances are estimated: from the MAP segmentation, or posterior memberships.
Estimate = Literal["map", "posterior"]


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


def _segment(
    params: ModelParams,
    pairs: PairLogLik,
    length: int,
    free_ends: bool,
    t_s: np.ndarray,
    min_item_s: float,
    item_bonus: list[np.ndarray] | None,
    trans_bonus: np.ndarray | None,
    min_head_s: float,
    t0_s: float,
    table_xy_m: np.ndarray,
    d_max_m: float,
    roles: list[str] | None = None,
) -> Segmentation:
    """The segment posterior: the plain chain, or with glances inside transitions.

    With ``segmentation.durations`` the plain chain's MAP segmentation gives the
    demonstration's tempo and the chain is segmented again with the step-duration
    prior (:mod:`grounding.priors.durations`); if no split fits that prior, the plain one
    is kept.

    ``roles``: what each step looks at (``"object"``, ``"location"``), if every plan
    of this length agrees; glances before a place then have their own prior factor.
    """
    glances = params.segmentation.glances
    rise = params.segmentation.item_rise
    if glances is None and rise is None:
        seg = segment(
            pairs,
            length,
            free_ends=free_ends,
            t_s=t_s,
            min_item_s=min_item_s,
            item_bonus=item_bonus,
            trans_bonus=trans_bonus,
            min_head_s=min_head_s,
            t0_s=t0_s,
        )
        if params.segmentation.durations is not None:
            from grounding.priors.durations import with_durations

            seg = with_durations(
                seg,
                params.segmentation.durations,
                pairs,
                length,
                t_s,
                roles,
                free_ends=free_ends,
                min_item_s=min_item_s,
                item_bonus=item_bonus,
                trans_bonus=trans_bonus,
                min_head_s=min_head_s,
                t0_s=t0_s,
            )
        return seg
    # with no hard minimum and no stage duration of its own, the soft minimum is off
    rise_s = rise.stage_duration_s(min_item_s) if rise is not None else 0.0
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
        max_glances=glances.max_per_transition if glances is not None else 0,
        glance_prob=glances.prob if glances is not None else 1.0,
        glance_mean_s=glances.mean_s if glances is not None else 1.0,
        glance_min_s=glances.min_s if glances is not None else 0.0,
        item_rise_s=rise_s,
        item_rise_stages=rise.stages if rise is not None and rise_s > 0 else 0,
        glance_prob_before=glance_prob_before,
        free_ends=free_ends,
        min_item_s=min_item_s,
        item_bonus=item_bonus,
        trans_bonus=trans_bonus,
        min_head_s=min_head_s,
        t0_s=t0_s,
        lag=lag,
        table_xy_m=table_xy_m,
    )


def _part(progress: Progress | None, i: int, n: int) -> Progress | None:
    """Part ``i`` of ``n`` of a progress callback counting to 1,000."""
    if progress is None:
        return None
    report = progress

    def update(done: int, total: int) -> None:
        report((1000 * i + 1000 * done // max(total, 1)) // n, 1000)

    return update


def ground_exact(
    program: FixationProgram,
    plan_set: PlanSet,
    params: ModelParams = ROBUST,
    estimate: Estimate = "map",
    top_k: int = 5,
    progress: Progress | None = None,
    beam: int | None = None,
    evidence_with: Callable[[InstanceEvidence, SegmentSummary], InstanceEvidence] | None = None,
    places: KnownPlaces | None = None,
    look_prior: LookPrior | None = None,
    symmetry: ObjectSymmetry | None = None,
) -> Grounding:
    """Ground with exact segment inference and the plan posterior on the graph.

    Args:
        program: the fixation program.
        plan_set: P_T.
        params: the model (default: GLIDE's robust model).
        estimate: ``"map"`` (instances from the MAP segmentation) or
            ``"posterior"`` (fixations weighted by their posterior membership).
        top_k: plans kept in the posterior summary.
        progress: called as ``progress(done, total)`` as the plan posterior runs,
            in thousandths of the work (plan lengths in turn).
        beam: keep at most this many partial plans per plan-graph node in the plan
            posterior (approximate, for plan sets whose steps share instances in too
            many ways; :func:`~grounding.posterior.plan_posterior.plan_posterior`). ``None``:
            exact.
        evidence_with: adds evidence of its own to each segmentation's instance
            evidence (``(evidence, segment summary) -> evidence``), such as what was
            seen at each step (:class:`~grounding.priors.attributes.AppearanceEvidence`).
        places: known places of some symbols (:mod:`grounding.priors.known_places`): a
            Gaussian prior on their instances in the plan posterior (moved by
            ``instances.level_drift_m`` per stack level; with
            ``instances.place_offset`` the demo's gaze offset measured on them is
            removed and the program grounded again:
            :func:`~grounding.priors.calibration.calibrated`).
        look_prior: per-step log bonuses added inside each step's item segment,
            computed from the (despiked) fixations, shape ``(T, 2)`` -> L arrays of
            shape ``(T,)`` (e.g. looks at places other demonstrations found).
        symmetry: the task's interchangeable objects
            (:mod:`grounding.posterior.symmetry`): the plans tied with the MAP plan are listed
            and counted up to renaming them (``details["map_ties"]``,
            ``["map_orbits"]``).

    Raises:
        GroundingError: fewer usable fixations than segments, no split of them
            meets the minimum durations (``min_item_s``, ``min_head_s``), or the
            exact plan posterior needs too many states (use ``beam``).
    """
    if estimate not in ("map", "posterior"):
        raise ValueError("estimate must be 'map' or 'posterior'")
    from grounding.priors.known_places import as_seen

    given = places
    if places is not None:
        places = as_seen(places, params.instances.level_drift_m)

    def run(prog: FixationProgram, known: KnownPlaces | None) -> Grounding:
        return _ground_exact(
            prog,
            plan_set,
            params,
            estimate,
            top_k,
            progress,
            beam,
            evidence_with,
            known,
            look_prior,
            symmetry,
        )

    if places is not None and params.instances.place_offset:
        from grounding.priors.calibration import calibrated

        result = calibrated(program, places, run)
    else:
        result = run(program, places)
    again = params.instances.self_refine
    if again is None or look_prior is not None or estimate != "map":
        return result
    from grounding.priors.self_refine import self_refined

    plan = LinearPlan(result.plan)

    def resegment(prior: LookPrior) -> Grounding:
        # the same path as the first pass (the gaze offset measured again on the
        # refined looks at known places), for the MAP plan alone
        return ground_exact(
            program, plan, params, "map", 1, None, beam, evidence_with, given, prior
        )

    return self_refined(result, again, places, resegment)


def _ground_exact(
    program: FixationProgram,
    plan_set: PlanSet,
    params: ModelParams,
    estimate: Estimate,
    top_k: int,
    progress: Progress | None,
    beam: int | None,
    evidence_with: Callable[[InstanceEvidence, SegmentSummary], InstanceEvidence] | None,
    places: KnownPlaces | None,
    look_prior: LookPrior | None,
    symmetry: ObjectSymmetry | None = None,
) -> Grounding:
    """:func:`ground_exact` on places already moved to where gaze sees them."""
    from grounding.priors.known_places import instance_evidence

    check_length(program, min(plan_set.plan_lengths()))
    if estimate == "posterior" and params.segmentation.durations is not None:
        # the duration prior gives the MAP segmentation only
        logger.info("estimate=posterior: the step-duration prior is not used")
        params = params.model_copy(
            update={"segmentation": params.segmentation.model_copy(update={"durations": None})}
        )
    program = prepare(program, params)
    xy = program.table_xy_m
    t_len = len(program)
    lengths = list(plan_set.plan_lengths())
    check_length(program, lengths[0])
    # The plan posterior's merged states are counted on the plan graph first, so that
    # a pass past its state bound refuses before any segmentation is done.
    lattices: dict[int, StateLattice | None] = {}
    for length in lengths:
        if t_len >= 2 * length - 1:
            try:
                lattices[length] = state_lattice(
                    plan_set, length, DEFAULT_MAX_STATES if beam is None else None
                )
            except PosteriorTooLarge as err:
                raise GroundingError(err.message, program.source) from err
    pairs = pair_loglik(xy, program.table.d_max_m, params.likelihood)
    if params.pair_weight_hz is not None:
        pairs = per_second(pairs, program.t_s, params.pair_weight_hz)
    free_ends = params.segmentation.free_ends
    per_length = []
    unfit: list[str] = []
    for i, length in enumerate(lengths):
        if t_len < 2 * length - 1:
            continue
        item_bonus, trans_bonus = _role_bonus(program, plan_set, length, params)
        if params.pair_weight_hz is not None and item_bonus is not None:
            # per-fixation evidence counts per second too, as the pairs do
            w = per_second_weight(program.t_s, params.pair_weight_hz)
            item_bonus = [b * w for b in item_bonus]
            trans_bonus = trans_bonus * w if trans_bonus is not None else None
        if look_prior is not None:
            extra = look_prior(xy)
            base = item_bonus or [np.zeros(t_len)] * length
            item_bonus = [b + e for b, e in zip(base, extra, strict=True)]
        try:
            seg = _segment(
                params,
                pairs,
                length,
                free_ends=free_ends is not None,
                t_s=program.t_s,
                min_item_s=params.segmentation.min_item_s,
                item_bonus=item_bonus,
                trans_bonus=trans_bonus,
                min_head_s=free_ends.min_head_s if free_ends is not None else 0.0,
                t0_s=program.t0_s,
                table_xy_m=xy,
                d_max_m=program.table.d_max_m,
                roles=roles_by_step(plan_set, length),
            )
        except InfeasibleSegmentation as err:  # no split fits this length: try the others
            unfit.append(f"{length} plan steps: {err.message}")
            continue
        if estimate == "map":
            weights = item_weights(seg.map_bounds, xy, params.instances.trim)
        else:
            weights = seg.membership()[0::2]
        summary = summarise(weights, xy)
        area = program.table.area_m2
        evidence: InstanceEvidence = instance_evidence(
            summary, params.instances.revisit_sigma_m, area, places
        )
        if evidence_with is not None:
            evidence = evidence_with(evidence, summary)
        try:
            post = plan_posterior(
                plan_set,
                length,
                evidence,
                top_k=top_k,
                beam=beam,
                max_states=DEFAULT_MAX_STATES,
                progress=_part(progress, i, len(lengths)),
                lattice=lattices[length],
            )
        except PosteriorTooLarge as err:
            raise GroundingError(err.message, program.source) from err
        per_length.append((seg, summary, post))
        if progress is not None:
            progress((i + 1) * 1000 // len(lengths), 1000)
    if not per_length:
        raise InfeasibleSegmentation(f"cannot segment {'; '.join(unfit)}", program.source)
    total_plans = plan_set.count()
    log_prior = -math.log(total_plans)
    totals = [seg.log_evidence + post.log_z for seg, _, post in per_length]
    log_evidence = float(np.logaddexp.reduce(totals)) + log_prior
    scored = []
    for (seg, summary, post), _total in zip(per_length, totals, strict=True):
        for p in post.top:
            log_prob = seg.log_evidence + p.score + log_prior - log_evidence
            scored.append((log_prob, seg, summary, p))
    scored.sort(key=lambda x: -x[0])
    _, seg, summary, _ = scored[0]
    top = [PlanScore(p.steps, p.score, lp) for lp, _, _, p in scored[:top_k]]
    plan = top[0].steps
    instances = beliefs(plan, summary, xy, tower_drift=params.instances.tower_drift)
    looks = params.instances.pick_looks
    if looks is not None and estimate == "map":  # hook: grounding.priors.pick_looks
        summary, instances = _pick_looks(plan, summary, instances, xy, seg, places, looks, params)
    # The MAP plan's class: the plans that group steps into instances as it does.
    same = next(post for s, _, post in per_length if s is seg)
    if same.num_plans > 1:
        area = program.table.area_m2
        evidence = instance_evidence(summary, params.instances.revisit_sigma_m, area, places)
        if evidence_with is not None:
            evidence = evidence_with(evidence, summary)
        same = plan_posterior(
            plan_set,
            len(plan),
            evidence,
            top_k=1 if symmetry is None else TIE_CAP,
            same_groups_as=plan,
            beam=beam,
            lattice=lattices[len(plan)],
        )
    ties = None if symmetry is None else map_ties(same, symmetry, TIE_CAP)
    class_log_prob = seg.log_evidence + same.log_z + log_prior - log_evidence
    return Grounding(
        method="exact",
        params=params,
        program=program,
        plan=plan,
        step_bounds=seg.map_bounds[0::2].copy(),
        labels=labels_from_bounds(seg.map_bounds, t_len),
        summary=summary,
        instances=instances,
        step_keys=instance_keys(plan),
        top=top,
        num_plans=total_plans,
        log_evidence=log_evidence,
        details={
            "estimate": estimate,
            "lengths": lengths,
            "map_class_size": same.num_plans,
            "map_class_probability": float(math.exp(min(class_log_prob, 0.0))),
            "map_ties": None if ties is None else ties.plans,
            "map_orbits": None if ties is None else ties.orbits,
            "map_ties_complete": None if ties is None else ties.complete,
            "interchangeable": None if symmetry is None else [list(g) for g in symmetry.groups],
            "beam": beam,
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
