"""Self-refinement: one demonstration's own pick looks as look priors, segmented again.

The multi-demonstration fusion (:mod:`grounding.methods.fusion`) re-segments a demonstration
with a per-step bonus for fixations near where other demonstrations found the step's
instance. A single demonstration can feed the same machinery with its own first
estimate: where each picked object was found (:mod:`grounding.priors.pick_looks`) and the
task's known places become look priors of the MAP plan's steps, and the MAP plan is
segmented again (:func:`~grounding.priors.known_places.look_log_ratio`). A pick segment that
ended one sample before, or began one sample after, the look at its block then moves
to cover it; the plan and its posterior stay those of the first pass.

On GAIPAT (12 development participants, the shipped duplo model) this moved 0.821 to
0.830 of the picks within 10 cm; the spread and weight of the look prior hardly
matter (0.830-0.831 for 2-5 cm and 0.3-0.8), and a second round adds nothing.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from grounding.model.instances import instance_keys
from grounding.model.params import SelfRefine
from grounding.posterior.grounding_result import Grounding
from grounding.priors.known_places import KnownPlace, KnownPlaces, look_log_ratio

logger = logging.getLogger(__name__)

#: Per-step, per-fixation log bonuses from the fixations (T, 2): L arrays of shape (T,).
LookPrior = Callable[[np.ndarray], list[np.ndarray]]


def look_priors(
    first: Grounding, places: KnownPlaces | None, sigma_m: float
) -> list[KnownPlace | None]:
    """Per step of the first grounding's plan, the place its look is expected at.

    Args:
        first: the first grounding.
        places: the task's known places (as gaze sees them), or None.
        sigma_m: standard deviation of the first estimate of a picked object (m).

    Returns:
        One entry per plan step: a step whose item has a known place gets that place;
        a step that looks at an object where it started gets the first grounding's
        estimate of it; other steps None.
    """
    known = places.places if places is not None else {}
    out: list[KnownPlace | None] = []
    for j, key in enumerate(instance_keys(first.plan)):
        symbol, version = key
        if symbol in known and version == 0:
            out.append(known[symbol])
        elif first.plan[j].looks_at == "object" and version == 0 and key in first.instances:
            mean = first.instances[key].mean_m
            out.append(KnownPlace(xy_m=(float(mean[0]), float(mean[1])), sigma_m=sigma_m))
        else:
            out.append(None)
    return out


def self_refined(
    first: Grounding,
    settings: SelfRefine,
    places: KnownPlaces | None,
    resegment: Callable[[LookPrior], Grounding],
) -> Grounding:
    """The first grounding's MAP plan segmented again with its own looks as priors.

    Args:
        first: the first grounding (plan, posterior, instances).
        settings: the look prior's spread and weight.
        places: the task's known places (as gaze sees them), or None.
        resegment: grounds the first grounding's plan alone, on the same program,
            with a look prior (:func:`~grounding.methods.exact.ground_exact`'s
            ``look_prior``).

    Returns:
        The second pass's segmentation and instances with the first pass's plan,
        listed plans, evidence and details (``details["self_refined"]`` is True);
        ``first`` itself when no step has a prior.
    """
    per_step = look_priors(first, places, settings.look_sigma_m)
    if not any(p is not None for p in per_step):
        return first
    area = first.program.table.area_m2

    def prior(table_xy_m: np.ndarray) -> list[np.ndarray]:
        return look_log_ratio(
            table_xy_m, per_step, settings.look_sigma_m, settings.look_weight, area
        )

    second = resegment(prior)
    return replace(
        second,
        top=first.top,
        num_plans=first.num_plans,
        log_evidence=first.log_evidence,
        details={**first.details, "self_refined": True},
    )
