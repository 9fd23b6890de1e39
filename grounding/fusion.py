"""Several demonstrations of one task in one scene, grounded jointly.

Every demonstration has its own order (its own plan and segmentation), but the scene
is shared: where a block waits before it is picked, where a slot is, is the same in
each. The joint grounding alternates:

1. each demonstration is grounded alone (:func:`~grounding.exact.ground_exact`, with
   the task's known places if it has any), then refined given its MAP plan
   (:func:`refine`): its looks are re-segmented with a per-step bonus for fixations
   near where the step's instance is believed to be;
2. the instances every demonstration found are fused (:func:`fuse_instances`): for
   each instance that stays where it was at the start (``(symbol, 0)``), a robust
   combination of the demonstrations' estimates;
3. each demonstration is grounded again with the *other* demonstrations' fused
   instances as known places (symbols no plan moves, in the plan posterior) and as
   look priors (every start-of-task instance, in the refined segmentation), so a
   look that one demonstration cannot place is placed by the others. A
   demonstration never receives its own estimates back as a prior.

Step 3 can be repeated; the output is one grounding per demonstration plus the
instances fused over all of them.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from grounding.calibration import place_offset, shifted
from grounding.exact import ground_exact
from grounding.instances import InstanceKey, instance_keys
from grounding.known_places import (
    KnownPlace,
    KnownPlaceEvidence,
    KnownPlaces,
    look_log_ratio,
    plan_set_symbols,
)
from grounding.method import Grounding
from grounding.params import ROBUST, ModelParams
from grounding.plan_posterior import GroupEvidence, PlanScore
from grounding.plans import LinearPlan, PlanSet
from perception.fixations import FixationProgram

logger = logging.getLogger(__name__)

#: Spread of a look's fixations about the place it is at (gaze error; m).
LOOK_SIGMA_M = 0.03
#: Share of a look's fixations near its place (the rest: anywhere on the table).
LOOK_WEIGHT = 0.5
#: Plans the first pass lists for re-ranking with priors on moved objects' starts.
RERANK_TOP_K = 50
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
) -> Grounding:
    """Ground, then re-segment given the MAP plan and where its instances are believed to be.

    The first pass is :func:`~grounding.exact.ground_exact` with ``places``. The MAP
    plan says which instance each step looks at; where that instance has a prior
    (a known place of its symbol, or ``instance_priors``), the second pass adds, inside
    that step's item segment, the per-fixation log ratio of a look at that place
    against a look anywhere (:func:`~grounding.known_places.look_log_ratio`). The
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
        beam: as :func:`~grounding.exact.ground_exact`.
        calibrate: measure the gaze offset on the looks at known places
            (:func:`~grounding.calibration.place_offset`) and ground the program
            shifted by it (the offset is in ``details["gaze_offset_m"]``).
    """
    top_k = RERANK_TOP_K if instance_priors else 5
    first = ground_exact(program, plan_set, params, places=places, beam=beam, top_k=top_k)
    offset = None
    if calibrate and places is not None:
        offset = place_offset(first, places)
        if offset is not None:
            program = shifted(program, offset.offset_m)
            first = ground_exact(program, plan_set, params, places=places, beam=beam, top_k=top_k)
    priors: dict[InstanceKey, KnownPlace] = dict(instance_priors or {})
    for symbol, place in (places.places if places is not None else {}).items():
        priors[(symbol, 0)] = place  # the task's own places win
    if instance_priors:
        own = set(places.places) if places is not None else set()
        starts = {k: p for k, p in instance_priors.items() if k[1] == 0 and k[0] not in own}
        first = rerank(first, starts, program.table.area_m2)
    keys = instance_keys(first.plan)
    per_step = [priors.get(k) for k in keys]
    if not any(p is not None for p in per_step):
        return first
    area = program.table.area_m2

    def look_prior(xy: np.ndarray) -> list[np.ndarray]:
        return look_log_ratio(xy, per_step, look_sigma_m, look_weight, area)

    second = ground_exact(
        program, LinearPlan(first.plan), params, places=places, look_prior=look_prior
    )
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


def weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    """The weighted median of ``values`` (shape ``(n,)``; ``weights`` > 0, same shape).

    The smallest value whose cumulative weight reaches half the total; with two
    values of equal weight, their mean.
    """
    order = np.argsort(values, kind="stable")
    v, w = values[order], weights[order]
    cum = np.cumsum(w)
    half = 0.5 * cum[-1]
    i = int(np.searchsorted(cum, half - 1e-12 * cum[-1]))
    if abs(cum[i] - half) <= 1e-12 * cum[-1] and i + 1 < len(v):
        return float(0.5 * (v[i] + v[i + 1]))
    return float(v[i])


def fuse_instances(
    groundings: Sequence[Grounding], floor_m: float = FUSED_SIGMA_FLOOR_M
) -> dict[InstanceKey, KnownPlace]:
    """The start-of-task instances of several groundings of one scene, fused.

    For every instance ``(symbol, 0)`` found by at least one grounding: the
    coordinate-wise median of the groundings' means weighted by how many fixations
    support each (robust to a demonstration that bound the symbol to the wrong
    look; a look one demonstration barely saw yields to one another saw well), with
    a standard deviation from the estimates' spread about it (scaled weighted
    median absolute deviation over the square root of their number), floored at
    ``floor_m``; one estimate alone gets ``max(floor_m, its own spread)``.

    Args:
        groundings: groundings of demonstrations in one scene.
        floor_m: the smallest standard deviation of a fused instance (m).

    Returns:
        ``{(symbol, 0): KnownPlace}``.
    """
    found: dict[InstanceKey, list[tuple[np.ndarray, float, float]]] = {}
    for g in groundings:
        for key, belief in g.instances.items():
            if key[1] != 0:
                continue
            spread = float(np.sqrt(np.trace(belief.cov_m2) / 2))
            weight = max(float(belief.n_fixations), 1e-3)
            found.setdefault(key, []).append((belief.mean_m, spread, weight))
    out = {}
    for key, estimates in found.items():
        means = np.asarray([m for m, _, _ in estimates])
        weights = np.asarray([w for _, _, w in estimates])
        centre = np.array([weighted_median(means[:, a], weights) for a in (0, 1)])
        if len(estimates) == 1:
            sigma = max(floor_m, estimates[0][1])
        else:
            mad = weighted_median(np.linalg.norm(means - centre, axis=1), weights)
            sigma = max(floor_m, 1.4826 * mad / np.sqrt(len(estimates)))
        out[key] = KnownPlace(xy_m=(float(centre[0]), float(centre[1])), sigma_m=sigma)
    return out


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
) -> Grounding:
    """Ground one demonstration given other demonstrations of the same scene.

    The others' start-of-task instances, fused (:func:`fuse_instances`), become known
    places of the symbols no plan moves (in the plan posterior; the task's own known
    places win) and look priors of every start-of-task instance (in the refined
    segmentation, :func:`refine`).

    Args:
        program: this demonstration's fixations.
        plan_set: its P_T.
        others: groundings of the other demonstrations (never this one's).
        params: the model.
        places: the task's known places.
        look_sigma_m: spread of a look's fixations about its place (m).
        look_weight: share of a look's fixations near its place.
        beam: as :func:`~grounding.exact.ground_exact`.
        calibrate: as :func:`refine`.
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
    return refine(
        program, plan_set, params, demo_places, fused, look_sigma_m, look_weight, beam, calibrate
    )


@dataclass(frozen=True)
class FusedGrounding:
    """Several demonstrations of one scene, grounded jointly.

    Attributes:
        groundings: one per demonstration, in the order given.
        instances: the start-of-task instances fused over all demonstrations.
        rounds: how many joint rounds ran after the separate groundings.
    """

    groundings: list[Grounding]
    instances: dict[InstanceKey, KnownPlace]
    rounds: int


def ground_demos(
    programs: Sequence[FixationProgram],
    plan_sets: Sequence[PlanSet],
    params: ModelParams = ROBUST,
    places: KnownPlaces | None = None,
    rounds: int = 1,
    look_sigma_m: float = LOOK_SIGMA_M,
    look_weight: float = LOOK_WEIGHT,
    beam: int | None = None,
    calibrate: bool = False,
) -> FusedGrounding:
    """Ground several demonstrations of one task in one scene jointly.

    Args:
        programs: one fixation program per demonstration.
        plan_sets: each demonstration's P_T (the same task: one plan set may be
            given for all, or one per demonstration).
        params: the model.
        places: the task's known places.
        rounds: joint rounds after the separate groundings (each: fuse the others,
            ground again).
        look_sigma_m: spread of a look's fixations about its place (m).
        look_weight: share of a look's fixations near its place.
        beam: as :func:`~grounding.exact.ground_exact`.
        calibrate: measure and remove each demonstration's gaze offset against the
            known places (:func:`refine`).

    Raises:
        ValueError: no programs, or a number of plan sets that is neither 1 nor one
            per program.
    """
    if not programs:
        raise ValueError("no demonstrations to ground")
    if len(plan_sets) not in (1, len(programs)):
        raise ValueError("give one plan set, or one per demonstration")
    sets = list(plan_sets) * len(programs) if len(plan_sets) == 1 else list(plan_sets)
    groundings = [
        refine(p, s, params, places, None, look_sigma_m, look_weight, beam, calibrate)
        for p, s in zip(programs, sets, strict=True)
    ]
    done = 0
    for _ in range(rounds if len(programs) > 1 else 0):
        groundings = [
            ground_with_others(
                program,
                plan_set,
                [g for j, g in enumerate(groundings) if j != i],
                params,
                places,
                look_sigma_m,
                look_weight,
                beam,
                calibrate,
            )
            for i, (program, plan_set) in enumerate(zip(programs, sets, strict=True))
        ]
        done += 1
    return FusedGrounding(groundings, fuse_instances(groundings), done)
