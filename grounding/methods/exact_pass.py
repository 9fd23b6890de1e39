"""One pass of exact grounding: every plan length's segment posterior and plan posterior.

The program is prepared (resampled, despiked) and, for each plan length it can fill,
segmented (:mod:`grounding.methods.step_segments`); the instances' evidence from its MAP
segmentation (or posterior memberships) gives the posterior over plans on the plan
graph (:mod:`grounding.posterior.plan_posterior`). The MAP plan over all lengths, and the
posterior over its class, give the grounding (:mod:`grounding.methods.exact_map`). Known
places are taken as given (where gaze sees them: :mod:`grounding.methods.exact` moves
them first).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import TYPE_CHECKING

from grounding.errors import GroundingError, InfeasibleSegmentation
from grounding.methods.exact_map import PerLength, instance_evidence_of, map_grounding, map_plan
from grounding.methods.exact_options import ExactOptions
from grounding.methods.step_segments import segment_length
from grounding.model.instances import summarise
from grounding.model.likelihood import pair_loglik, per_second
from grounding.model.params import ModelParams
from grounding.model.plan_protocol import PlanSet
from grounding.model.preparation import prepare
from grounding.posterior.grounding_result import Grounding, Progress
from grounding.posterior.plan_posterior import (
    DEFAULT_MAX_STATES,
    PosteriorTooLarge,
    plan_posterior,
    state_lattice,
)
from grounding.posterior.symmetry import DEFAULT_TIE_CAP as TIE_CAP
from grounding.segmentation.feasibility import check_length
from grounding.segmentation.segment_bounds import item_weights
from grounding.segmentation.segment_chain import Segmentation
from perception.fixations.program import FixationProgram

if TYPE_CHECKING:
    from grounding.posterior.state_lattice import StateLattice

logger = logging.getLogger(__name__)


def ground_once(
    program: FixationProgram,
    plan_set: PlanSet,
    params: ModelParams,
    options: ExactOptions,
    progress: Progress | None,
) -> Grounding:
    """One exact pass, on places already moved to where gaze sees them.

    Args:
        program: the fixation program (prepared here: resampled, despiked).
        plan_set: P_T.
        params: the model.
        options: the exact method's options (``options.places`` as gaze sees them).
        progress: called as ``progress(done, total)`` in thousandths of the work.

    Raises:
        GroundingError: too few fixations, no split meets the minimum durations for
            any plan length, or the plan posterior needs too many states.
    """
    check_length(program, min(plan_set.plan_lengths()))
    if options.estimate == "posterior" and params.segmentation.durations is not None:
        # the duration prior gives the MAP segmentation only
        logger.info("estimate=posterior: the step-duration prior is not used")
        params = params.model_copy(
            update={"segmentation": params.segmentation.model_copy(update={"durations": None})}
        )
    program = prepare(program, params)
    pairs = pair_loglik(program.table_xy_m, program.table.d_max_m, params.likelihood)
    if params.pair_weight_hz is not None:
        pairs = per_second(pairs, program.t_s, params.pair_weight_hz)

    def segment_of(length: int) -> Segmentation:
        return segment_length(
            program, plan_set, length, params, pairs, options.look_prior, options.log_evidence
        )

    return ground_segmented(program, plan_set, params, options, segment_of, progress)


def ground_segmented(
    program: FixationProgram,
    plan_set: PlanSet,
    params: ModelParams,
    options: ExactOptions,
    segment_of: Callable[[int], Segmentation],
    progress: Progress | None = None,
) -> Grounding:
    """The exact pass on a prepared program, given how to segment it for each plan length.

    The plan posterior of each length the program can fill, the MAP plan over them and
    its class: what :func:`ground_once` does after preparing the program. An online
    filter (:mod:`grounding.methods.online`) hands its own segmentations here, so that
    its final answer is the offline one.

    Args:
        program: the prepared fixation program (resampled, despiked).
        plan_set: P_T.
        params: the model.
        options: the exact method's options.
        segment_of: the segmentation for plans of a given number of steps (raises
            :class:`~grounding.errors.InfeasibleSegmentation` when none fits).
        progress: called as ``progress(done, total)`` in thousandths of the work.

    Raises:
        GroundingError: no split meets the minimum durations for any plan length, or
            the plan posterior needs too many states.
    """
    xy = program.table_xy_m
    t_len = len(program)
    lengths = list(plan_set.plan_lengths())
    check_length(program, lengths[0])
    lattices = _lattices(program, plan_set, lengths, options.beam)
    per_length: list[PerLength] = []
    unfit: list[str] = []
    for i, length in enumerate(lengths):
        if t_len < 2 * length - 1:
            continue
        try:
            seg = segment_of(length)
        except InfeasibleSegmentation as err:  # no split fits this length: try the others
            unfit.append(f"{length} plan steps: {err.message}")
            continue
        if options.estimate == "map":
            weights = item_weights(seg.map_bounds, xy, params.instances.trim)
        else:
            weights = seg.membership()[0::2]
        summary = summarise(weights, xy)
        evidence = instance_evidence_of(summary, program, params, options)
        try:
            post = plan_posterior(
                plan_set,
                length,
                evidence,
                top_k=options.top_k,
                beam=options.beam,
                max_states=DEFAULT_MAX_STATES,
                progress=_part(progress, i, len(lengths)),
                lattice=lattices[length],
            )
        except PosteriorTooLarge as err:
            raise GroundingError(err.template, program.source, parameter=err.parameter) from err
        per_length.append((seg, summary, post))
        if progress is not None:
            progress((i + 1) * 1000 // len(lengths), 1000)
    if not per_length:
        raise InfeasibleSegmentation(f"cannot segment {'; '.join(unfit)}", program.source)
    best = map_plan(program, plan_set, params, options, per_length)
    # The MAP plan's class: the plans that group steps into instances as it does.
    same = best.posterior
    if same.num_plans > 1:
        same = plan_posterior(
            plan_set,
            len(best.plan),
            instance_evidence_of(best.summary, program, params, options),
            top_k=1 if options.symmetry is None else TIE_CAP,
            same_groups_as=best.plan,
            beam=options.beam,
            lattice=lattices[len(best.plan)],
        )
    return map_grounding(program, params, options, lengths, per_length, best, same)


def _lattices(
    program: FixationProgram, plan_set: PlanSet, lengths: list[int], beam: int | None
) -> dict[int, StateLattice | None]:
    """The plan posterior's merged states of each plan length the program can fill.

    Counted on the plan graph first, so that a pass past its state bound refuses before
    any segmentation is done.
    """
    lattices: dict[int, StateLattice | None] = {}
    for length in lengths:
        if len(program) >= 2 * length - 1:
            try:
                lattices[length] = state_lattice(
                    plan_set, length, DEFAULT_MAX_STATES if beam is None else None
                )
            except PosteriorTooLarge as err:
                raise GroundingError(err.template, program.source, parameter=err.parameter) from err
    return lattices


def _part(progress: Progress | None, i: int, n: int) -> Progress | None:
    """Part ``i`` of ``n`` of a progress callback counting to 1,000."""
    if progress is None:
        return None
    report = progress

    def update(done: int, total: int) -> None:
        report((1000 * i + 1000 * done // max(total, 1)) // n, 1000)

    return update
