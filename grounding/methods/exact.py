"""Exact grounding: the segment posterior by forward-backward, the plan posterior on the graph.

The exact posterior over segment boundaries for each plan length
(:mod:`grounding.methods.step_segments`), its MAP segmentation (or the posterior
memberships), and the posterior over plans computed on the plan graph from which
steps share an instance (:mod:`grounding.posterior.plan_posterior`): one pass
(:mod:`grounding.methods.exact_pass`). The plan posterior is exact given the
segmentation; the two stages are not iterated. Around the pass, known places are moved
to where gaze sees them, the gaze offset measured on them is removed
(:mod:`grounding.priors.calibration`) and the MAP plan is segmented again with its own
looks as priors (:mod:`grounding.priors.self_refine`).

:func:`ground_exact` takes the method's options as keywords, :func:`run_exact` as one
:class:`~grounding.methods.exact_options.ExactOptions` (as the method registry calls it).
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

from grounding.errors import GroundingError
from grounding.methods.exact_options import Estimate, EvidenceHook, ExactOptions
from grounding.methods.exact_pass import ground_once
from grounding.methods.step_segments import LookPrior
from grounding.model.params import ROBUST, ModelParams
from grounding.model.plan_protocol import LinearPlan, PlanSet
from grounding.posterior.grounding_result import Grounding, Progress
from perception.fixations.program import FixationProgram

if TYPE_CHECKING:
    from grounding.posterior.symmetry import ObjectSymmetry
    from grounding.priors.known_places import KnownPlaces

# GroundingError: what ground_exact raises, importable beside it
__all__ = ["Estimate", "ExactOptions", "GroundingError", "ground_exact", "run_exact"]


def ground_exact(
    program: FixationProgram,
    plan_set: PlanSet,
    params: ModelParams = ROBUST,
    estimate: Estimate = "map",
    top_k: int = 5,
    progress: Progress | None = None,
    beam: int | None = None,
    evidence_with: EvidenceHook | None = None,
    places: KnownPlaces | None = None,
    look_prior: LookPrior | None = None,
    symmetry: ObjectSymmetry | None = None,
) -> Grounding:
    """Ground with exact segment inference and the plan posterior on the graph.

    Args:
        program: the fixation program.
        plan_set: P_T.
        params: the model (default: GLIDE's robust model).
        estimate: see :class:`ExactOptions`.
        top_k: see :class:`ExactOptions`.
        progress: called as ``progress(done, total)`` as the plan posterior runs,
            in thousandths of the work (plan lengths in turn).
        beam: see :class:`ExactOptions`.
        evidence_with: see :class:`ExactOptions`.
        places: see :class:`ExactOptions`.
        look_prior: see :class:`ExactOptions`.
        symmetry: see :class:`ExactOptions`.

    Raises:
        OptionError: ``estimate`` is neither ``"map"`` nor ``"posterior"``.
        GroundingError: fewer usable fixations than segments, no split of them
            meets the minimum durations (``min_item_s``, ``min_head_s``), or the
            exact plan posterior needs too many states (use ``beam``).
    """
    options = ExactOptions(estimate, top_k, beam, evidence_with, places, look_prior, symmetry)
    return run_exact(program, plan_set, params, options, progress)


def run_exact(
    program: FixationProgram,
    plan_set: PlanSet,
    params: ModelParams,
    options: ExactOptions,
    progress: Progress | None = None,
) -> Grounding:
    """:func:`ground_exact` with its options as one :class:`ExactOptions`.

    Raises:
        GroundingError: as :func:`ground_exact`.
    """
    from grounding.priors.known_places import as_seen

    given = options.places
    places = None if given is None else as_seen(given, params.instances.level_drift_m)

    # a pass that only measures the gaze offset may skip its evidence, if no plan
    # length has to be weighed against another
    one_length = len(list(plan_set.plan_lengths())) == 1

    def run(prog: FixationProgram, known: KnownPlaces | None, kept: bool = True) -> Grounding:
        evidence = options.log_evidence and (kept or not one_length)
        pass_options = replace(options, places=known, log_evidence=evidence)
        return ground_once(prog, plan_set, params, pass_options, progress)

    if places is not None and params.instances.place_offset:
        from grounding.priors.calibration import calibrated

        result = calibrated(program, places, run)
    else:
        result = run(program, places)
    again = params.instances.self_refine
    if again is None or options.look_prior is not None or options.estimate != "map":
        return result
    from grounding.priors.self_refine import self_refined

    plan = LinearPlan(result.plan)

    def resegment(prior: LookPrior) -> Grounding:
        # the same path as the first pass (the gaze offset measured again on the
        # refined looks at known places), for the MAP plan alone
        again_options = ExactOptions(
            "map", 1, options.beam, options.evidence_with, given, prior, log_evidence=False
        )
        return run_exact(program, plan, params, again_options)

    return self_refined(result, again, places, resegment)
