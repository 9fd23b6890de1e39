"""Several demonstrations of one task in one scene, grounded jointly.

Every demonstration has its own order (its own plan and segmentation), but the scene
is shared: where a block waits before it is picked, where a slot is, is the same in
each. The joint grounding:

1. each demonstration is grounded alone (:func:`~grounding.methods.exact.ground_exact`, with
   the task's known places if it has any), then refined given its MAP plan
   (:func:`refine`): its looks are re-segmented with a per-step bonus for fixations
   near where the step's instance is believed to be;
2. the instances the demonstrations found alone are fused (:func:`fuse_instances`):
   for each instance where it was at the start (``(symbol, 0)``), the densest
   agreement among the demonstrations' estimates;
3. each demonstration is grounded again (:func:`ground_with_others`) with the
   *other* demonstrations' fused instances as known places (symbols no plan moves,
   in the plan posterior), as the places each pick look is weighed against in the
   plan posterior (where moved objects start:
   :class:`~grounding.priors.shared_map.MapPlaceEvidence`, so the order of the picks
   comes from this demonstration's looks and the places from the map), as a
   re-ranking of its listed plans (moved objects the plan posterior cannot weigh) and
   as look priors (in the refined segmentation). A demonstration never receives its
   own estimate back as a prior.

The output is one grounding per demonstration (step 3) and the instances fused over
the separate groundings (step 2 over all of them: each demonstration's own evidence
counted once; on GAIPAT, fusing the step-3 groundings instead was no better).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from grounding.methods.exact import ground_exact
from grounding.methods.exact_options import EvidenceHook
from grounding.model.instances import InstanceKey, SegmentSummary, instance_keys
from grounding.model.params import ROBUST, ModelParams
from grounding.model.plan_protocol import LinearPlan, PlanSet, start_looked_symbols
from grounding.posterior.grounding_result import Grounding
from grounding.posterior.plan_posterior import GroupEvidence, InstanceEvidence, PlanScore
from grounding.priors.calibration import place_offset, shifted
from grounding.priors.known_places import (
    KnownPlace,
    KnownPlaceEvidence,
    KnownPlaces,
    look_log_ratio,
    plan_set_symbols,
)
from grounding.priors.shared_map import (
    LookError,
    MapPlaceEvidence,
    SharedPlace,
    bind_to_map,
    on_table,
)
from perception.fixations.program import FixationProgram

logger = logging.getLogger(__name__)

#: Spread of a look's fixations about the place it is at (gaze error; m).
LOOK_SIGMA_M = 0.03
#: Share of a look's fixations near its place (the rest: anywhere on the table).
LOOK_WEIGHT = 0.5
#: Plans the first pass lists for re-ranking with priors on moved objects' starts.
RERANK_TOP_K = 50
#: Two demonstrations' estimates of one instance agree within this distance (m).
FUSE_RADIUS_M = 0.05
#: Floor on a fused instance's standard deviation (m): demonstrations that agree
#: closely still see the place through gaze with a few cm of calibration error.
FUSED_SIGMA_FLOOR_M = 0.015


def refine(
    program: FixationProgram,
    plan_set: PlanSet,
    params: ModelParams = ROBUST,
    places: KnownPlaces | None = None,
    instance_priors: Mapping[InstanceKey, KnownPlace] | None = None,
    look_sigma_m: float = LOOK_SIGMA_M,
    look_weight: float = LOOK_WEIGHT,
    beam: int | None = None,
    calibrate: bool = False,
    evidence_with: EvidenceHook | None = None,
    evidence_symbols: frozenset[str] = frozenset(),
) -> Grounding:
    """Ground, then re-segment given the MAP plan and where its instances are believed to be.

    The first pass is :func:`~grounding.methods.exact.ground_exact` with ``places``. The MAP
    plan says which instance each step looks at; where that instance has a prior
    (a known place of its symbol, or ``instance_priors``), the second pass adds, inside
    that step's item segment, the per-fixation log ratio of a look at that place
    against a look anywhere (:func:`~grounding.priors.known_places.look_log_ratio`). The
    plan, its posterior and the class of plans come from the first pass; the
    segmentation and the instances from the second.

    Args:
        program: the fixation program.
        plan_set: P_T.
        params: the model.
        places: known places of symbols no plan moves.
        instance_priors: priors on instances ``(symbol, version)`` (e.g. from other
            demonstrations), used in the second pass only.
        look_sigma_m: spread of a look's fixations about its place (m).
        look_weight: share of a look's fixations near its place.
        beam: as :func:`~grounding.methods.exact.ground_exact`.
        calibrate: measure the gaze offset on the looks at known places
            (:func:`~grounding.priors.calibration.place_offset`) and ground the program
            shifted by it (the offset is in ``details["gaze_offset_m"]``).
        evidence_with: evidence of its own added in the first pass's plan posterior
            (as :class:`~grounding.methods.exact_options.ExactOptions`); the start
            priors of the symbols it names in ``evidence_symbols`` are not used again
            to re-rank.
        evidence_symbols: the symbols whose start ``evidence_with`` weighs.
    """
    top_k = RERANK_TOP_K if instance_priors else 5

    def first_pass(prog: FixationProgram) -> Grounding:
        return ground_exact(
            prog, plan_set, params, places=places, beam=beam, top_k=top_k,
            evidence_with=evidence_with,
        )  # fmt: skip

    first = first_pass(program)
    offset = None
    if calibrate and places is not None:
        offset = place_offset(first, places)
        if offset is not None:
            program = shifted(program, offset.offset_m)
            first = first_pass(program)
    priors: dict[InstanceKey, KnownPlace] = dict(instance_priors or {})
    for symbol, place in (places.places if places is not None else {}).items():
        priors[(symbol, 0)] = place  # the task's own places win
    if instance_priors:
        own = set(places.places) if places is not None else set()
        own |= evidence_symbols  # weighed in the plan posterior already
        starts = {k: p for k, p in instance_priors.items() if k[1] == 0 and k[0] not in own}
        first = rerank(first, starts, program.table.area_m2)
    keys = instance_keys(first.plan)
    per_step = [priors.get(k) for k in keys]
    if not any(p is not None for p in per_step):
        return on_table(first)
    area = program.table.area_m2

    def look_prior(xy: np.ndarray) -> list[np.ndarray]:
        return look_log_ratio(xy, per_step, look_sigma_m, look_weight, area)

    second = ground_exact(
        program, LinearPlan(first.plan), params, places=places, look_prior=look_prior
    )
    second = on_table(second)  # the table supports every object
    return replace(
        second,
        top=first.top,
        num_plans=first.num_plans,
        log_evidence=first.log_evidence,
        details={
            **first.details,
            "refined": True,
            "gaze_offset_m": None if offset is None else offset.offset_m.tolist(),
        },
    )


def rerank(
    grounding: Grounding, priors: Mapping[InstanceKey, KnownPlace], area_m2: float
) -> Grounding:
    """The grounding's listed plans re-scored with priors on start-of-task instances.

    The plan posterior takes known places of symbols no plan moves only; a prior on
    where a moved object starts (another demonstration saw it there) applies to its
    instance ``(symbol, 0)``, which a listed plan names exactly. Each listed plan's
    log probability gains, per such instance, the log marginal of its looks under
    the Gaussian prior minus that under the uniform one; the plans are re-ranked and
    their probabilities renormalised over the list (an approximation when the list
    is shorter than P_T). The best becomes the grounding's plan (its segmentation is
    unchanged: :func:`refine` re-segments it).
    """
    moved = {k[0]: p for k, p in priors.items() if k[1] == 0}
    if not moved:
        return grounding
    uniform = GroupEvidence(grounding.summary, grounding.params.instances.revisit_sigma_m, area_m2)
    known = KnownPlaceEvidence(
        grounding.summary,
        grounding.params.instances.revisit_sigma_m,
        area_m2,
        KnownPlaces(places=moved),
    )
    scored = []
    for plan in grounding.top:
        groups: dict[InstanceKey, list[int]] = {}
        for j, key in enumerate(instance_keys(plan.steps)):
            groups.setdefault(key, []).append(j)
        gain = 0.0
        if len(plan.steps) == len(grounding.plan):  # the segmentation the summary is of
            for (symbol, version), idx in groups.items():
                if version == 0 and symbol in moved:
                    gain += known(symbol, tuple(idx)) - uniform(symbol, tuple(idx))
        scored.append((plan.log_prob + gain, plan))
    if not scored:
        return grounding
    total = float(np.logaddexp.reduce([lp for lp, _ in scored]))
    scored.sort(key=lambda x: -x[0])
    top = [PlanScore(p.steps, p.score, lp - total) for lp, p in scored]
    return replace(grounding, plan=top[0].steps, step_keys=instance_keys(top[0].steps), top=top)


def fuse_instances(
    groundings: Sequence[Grounding],
    floor_m: float = FUSED_SIGMA_FLOOR_M,
    radius_m: float = FUSE_RADIUS_M,
    error: LookError | None = None,
) -> dict[InstanceKey, KnownPlace]:
    """The start-of-task instances of several groundings of one scene, fused.

    For every instance ``(symbol, 0)`` found by at least one grounding, the densest
    agreement among the groundings' estimates: each estimate weighs the square root
    of the fixations supporting it; the estimate with the most weight within
    ``radius_m`` of it (itself included) is the mode, and the fused place is the
    weighted mean of the estimates within ``radius_m`` of the mode. A demonstration
    that bound the symbol to a wrong look (a neighbouring block, a slip) is outvoted
    by those that agree; of two that disagree, the better supported wins. Its
    standard deviation is the weighted RMS distance of those estimates from the place
    over the square root of their number, floored at ``floor_m`` (one estimate alone:
    ``max(floor_m, its own spread)``); with the scene's look ``error``, that error
    over the square root of their number instead (floored too).

    Args:
        groundings: groundings of demonstrations in one scene.
        floor_m: the smallest standard deviation of a fused instance (m).
        radius_m: how close two estimates must be to agree (m).
        error: the scene's look error (:func:`look_error`), or None.

    Returns:
        ``{(symbol, 0): KnownPlace}``.
    """
    out = {}
    for key, estimates in _estimates(groundings).items():
        centre, sigma, near = _fuse_one(estimates, floor_m, radius_m)
        if error is not None:
            sigma = max(floor_m, error.sigma_m / np.sqrt(int(near.sum())))
        out[key] = KnownPlace(xy_m=(float(centre[0]), float(centre[1])), sigma_m=sigma)
    return out


def shared_places(
    groundings: Sequence[Grounding],
    error: LookError,
    floor_m: float = FUSED_SIGMA_FLOOR_M,
    radius_m: float = FUSE_RADIUS_M,
) -> dict[InstanceKey, SharedPlace]:
    """The start-of-task instances of other demonstrations, fused, with their support.

    As :func:`fuse_instances` with the look error: the place is the densest agreement,
    its standard deviation the look error over the square root of the number of
    demonstrations that agree on it (at least ``floor_m``).
    """
    out = {}
    for key, estimates in _estimates(groundings).items():
        centre, _, near = _fuse_one(estimates, floor_m, radius_m)
        n = int(near.sum())
        sigma = max(floor_m, error.sigma_m / np.sqrt(n))
        out[key] = SharedPlace(xy_m=(float(centre[0]), float(centre[1])), sigma_m=sigma, n_demos=n)
    return out


def look_error(
    groundings: Sequence[Grounding],
    floor_m: float = FUSED_SIGMA_FLOOR_M,
    radius_m: float = FUSE_RADIUS_M,
) -> LookError:
    """How far one demonstration's look at an object falls from it, in this scene.

    Measured on the demonstrations themselves (no ground truth): for every
    start-of-task instance two or more of them found, the distances of their estimates
    from the fused place (:func:`fuse_instances`), scaled by ``sqrt(n / (n - 1))`` for
    the place being their own mean. Their median over the scene, over
    ``sqrt(2 ln 2)`` (the median of a 2-D Gaussian's radius in standard deviations),
    is the look error per axis (at least ``floor_m``). Fewer than two demonstrations
    of any instance: :data:`LOOK_SIGMA_M`.
    """
    dists: list[float] = []
    for estimates in _estimates(groundings).values():
        n = len(estimates)
        if n < 2:
            continue
        centre, _, _ = _fuse_one(estimates, floor_m, radius_m)
        means = np.asarray([m for m, _, _ in estimates])
        dists += (np.linalg.norm(means - centre, axis=1) * np.sqrt(n / (n - 1))).tolist()
    if not dists:
        return LookError(sigma_m=LOOK_SIGMA_M)
    return LookError(sigma_m=max(floor_m, float(np.median(dists)) / np.sqrt(2 * np.log(2))))


def _estimates(
    groundings: Sequence[Grounding],
) -> dict[InstanceKey, list[tuple[np.ndarray, float, float]]]:
    """Per start-of-task instance: each grounding's mean, spread (m) and weight."""
    found: dict[InstanceKey, list[tuple[np.ndarray, float, float]]] = {}
    for g in groundings:
        for key, belief in g.instances.items():
            if key[1] != 0:
                continue
            spread = float(np.sqrt(np.trace(belief.cov_m2) / 2))
            weight = float(np.sqrt(max(float(belief.n_fixations), 1e-3)))
            found.setdefault(key, []).append((belief.mean_m, spread, weight))
    return found


def _fuse_one(
    estimates: list[tuple[np.ndarray, float, float]], floor_m: float, radius_m: float
) -> tuple[np.ndarray, float, np.ndarray]:
    """The densest agreement of one instance's estimates: place, sigma, which agree."""
    means = np.asarray([m for m, _, _ in estimates])
    weights = np.asarray([w for _, _, w in estimates])
    close = np.linalg.norm(means[:, None] - means[None], axis=2) < radius_m
    mode = int(np.argmax(close @ weights + 1e-9 * weights))
    near = close[mode]
    centre = (weights[near, None] * means[near]).sum(axis=0) / weights[near].sum()
    if len(estimates) == 1:
        sigma = max(floor_m, estimates[0][1])
    else:
        d2 = ((means[near] - centre) ** 2).sum(axis=1)
        rms = float(np.sqrt((weights[near] * d2).sum() / weights[near].sum()))
        sigma = max(floor_m, rms / np.sqrt(int(near.sum())))
    return centre, sigma, near


def ground_with_others(
    program: FixationProgram,
    plan_set: PlanSet,
    others: Sequence[Grounding],
    params: ModelParams = ROBUST,
    places: KnownPlaces | None = None,
    look_sigma_m: float = LOOK_SIGMA_M,
    look_weight: float = LOOK_WEIGHT,
    beam: int | None = None,
    calibrate: bool = False,
    error: LookError | None = None,
) -> Grounding:
    """Ground one demonstration given other demonstrations of the same scene.

    The others' start-of-task instances, fused (:func:`fuse_instances`), become known
    places of the symbols no plan moves (in the plan posterior; the task's own known
    places win), the places each look at a moved object's start is weighed against in
    the plan posterior (:class:`~grounding.priors.shared_map.MapPlaceEvidence`, for the
    objects no plan looks at after moving them) and look priors of every start-of-task
    instance (in the refined segmentation, :func:`refine`). Each start-of-task instance
    of the plan is then bound to the others' place unless this demonstration's own look
    contradicts it (:func:`~grounding.priors.shared_map.bind_to_map`, at the scene's
    look error).

    Args:
        program: this demonstration's fixations.
        plan_set: its P_T.
        others: groundings of the other demonstrations (never this one's).
        params: the model.
        places: the task's known places.
        look_sigma_m: spread of a look's fixations about its place (m).
        look_weight: share of a look's fixations near its place.
        beam: as :func:`~grounding.methods.exact.ground_exact`.
        calibrate: as :func:`refine`.
        error: the scene's look error (:func:`look_error`; default: measured on
            ``others``).
    """
    fused = fuse_instances(others)
    looked, moved = plan_set_symbols(plan_set)
    shared = {
        symbol: place
        for (symbol, _), place in fused.items()
        if symbol in looked and symbol not in moved
    }
    own = places.places if places is not None else {}
    demo_places = KnownPlaces(places={**shared, **own})
    scene_error = error if error is not None else look_error(others)
    support = shared_places(others, scene_error)
    starts = start_looked_symbols(plan_set)
    # where the others saw each moved object start: weighed against this demo's pick
    # looks in the plan posterior (which object each pick took)
    map_starts = {
        symbol: place
        for (symbol, version), place in support.items()
        if version == 0 and symbol in moved and symbol in starts and symbol not in own
    }
    revisit_sigma_m = params.instances.revisit_sigma_m
    area_m2 = program.table.area_m2

    def with_map(evidence: InstanceEvidence, summary: SegmentSummary) -> InstanceEvidence:
        return MapPlaceEvidence(
            evidence, summary, map_starts, scene_error, revisit_sigma_m, area_m2
        )

    grounding = refine(
        program,
        plan_set,
        params,
        demo_places,
        fused,
        look_sigma_m,
        look_weight,
        beam,
        calibrate,
        evidence_with=with_map if map_starts else None,
        evidence_symbols=frozenset(map_starts),
    )
    return bind_to_map(grounding, support, scene_error, keep=frozenset(own))


@dataclass(frozen=True)
class FusedGrounding:
    """Several demonstrations of one scene, grounded jointly.

    Attributes:
        groundings: one per demonstration, in the order given.
        instances: the start-of-task instances fused over all demonstrations.
        rounds: 1 if the demonstrations were grounded again given the others, else 0.
    """

    groundings: list[Grounding]
    instances: dict[InstanceKey, KnownPlace]
    rounds: int


@dataclass(frozen=True, eq=False)
class FusionOptions:
    """How several demonstrations of one scene are grounded jointly (:func:`ground_demos`).

    Attributes:
        places: the task's known places.
        joint: ground each demonstration again given the others (``False``: the
            separate groundings, fused).
        look_sigma_m: spread of a look's fixations about its place (m).
        look_weight: share of a look's fixations near its place.
        beam: as :class:`~grounding.methods.exact_options.ExactOptions`.
        calibrate: measure and remove each demonstration's gaze offset against the
            known places (:func:`refine`).
    """

    places: KnownPlaces | None = None
    joint: bool = True
    look_sigma_m: float = LOOK_SIGMA_M
    look_weight: float = LOOK_WEIGHT
    beam: int | None = None
    calibrate: bool = False


def ground_demos(
    programs: Sequence[FixationProgram],
    plan_sets: Sequence[PlanSet],
    params: ModelParams = ROBUST,
    options: FusionOptions | None = None,
) -> FusedGrounding:
    """Ground several demonstrations of one task in one scene jointly.

    Args:
        programs: one fixation program per demonstration.
        plan_sets: each demonstration's P_T (the same task: one plan set may be
            given for all, or one per demonstration).
        params: the model.
        options: known places, joint or separate, look priors, beam, calibration
            (:class:`FusionOptions`; default: joint, no known places).

    Raises:
        ValueError: no programs, or a number of plan sets that is neither 1 nor one
            per program.
    """
    opts = options if options is not None else FusionOptions()
    places, look_sigma_m, look_weight = opts.places, opts.look_sigma_m, opts.look_weight
    beam, calibrate = opts.beam, opts.calibrate
    if not programs:
        raise ValueError("no demonstrations to ground")
    if len(plan_sets) not in (1, len(programs)):
        raise ValueError("give one plan set, or one per demonstration")
    sets = list(plan_sets) * len(programs) if len(plan_sets) == 1 else list(plan_sets)
    alone = [
        refine(p, s, params, places, None, look_sigma_m, look_weight, beam, calibrate)
        for p, s in zip(programs, sets, strict=True)
    ]
    groundings = alone
    done = 0
    error = look_error(alone) if len(programs) > 1 else None
    if opts.joint and len(programs) > 1:
        groundings = [
            ground_with_others(
                program,
                plan_set,
                [g for j, g in enumerate(alone) if j != i],
                params,
                places,
                look_sigma_m,
                look_weight,
                beam,
                calibrate,
                error,
            )
            for i, (program, plan_set) in enumerate(zip(programs, sets, strict=True))
        ]
        done += 1
    return FusedGrounding(groundings, fuse_instances(alone, error=error), done)
