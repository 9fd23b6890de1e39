"""The exact method's options: one :class:`ExactOptions` (:mod:`grounding.methods.exact`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from grounding.model.instances import SegmentSummary
from grounding.posterior.plan_posterior import InstanceEvidence
from perception.errors import OptionError

if TYPE_CHECKING:
    from grounding.methods.step_segments import LookPrior
    from grounding.posterior.symmetry import ObjectSymmetry
    from grounding.priors.known_places import KnownPlaces

#: How instances are estimated: from the MAP segmentation, or posterior memberships.
Estimate = Literal["map", "posterior"]

#: Adds evidence of its own to a segmentation's instance evidence:
#: ``(evidence, segment summary) -> evidence``.
EvidenceHook = Callable[[InstanceEvidence, SegmentSummary], InstanceEvidence]


@dataclass(frozen=True, eq=False)
class ExactOptions:
    """The exact method's options (:func:`~grounding.methods.exact.ground_exact`: as keywords).

    Raises:
        OptionError: ``estimate`` is neither ``"map"`` nor ``"posterior"``.

    Attributes:
        estimate: ``"map"`` (instances from the MAP segmentation) or
            ``"posterior"`` (fixations weighted by their posterior membership).
        top_k: plans kept in the posterior summary.
        beam: keep at most this many partial plans per plan-graph node in the plan
            posterior (approximate, for plan sets whose steps share instances in too
            many ways; :func:`~grounding.posterior.plan_posterior.plan_posterior`).
            ``None``: exact.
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
            (:mod:`grounding.posterior.symmetry`): the plans tied with the MAP plan are
            listed and counted up to renaming them (``details["map_ties"]``,
            ``["map_orbits"]``).
        log_evidence: ``False``: the segmentations under the step-duration prior skip
            their evidence (most of their cost), and the grounding's ``log_evidence``
            and its plans' probabilities are NaN; for a pass whose evidence is not
            used (the self-refinement's, which keeps the first pass's).
    """

    estimate: Estimate = "map"
    top_k: int = 5
    beam: int | None = None
    evidence_with: EvidenceHook | None = None
    places: KnownPlaces | None = None
    look_prior: LookPrior | None = None
    symmetry: ObjectSymmetry | None = None
    log_evidence: bool = True

    def __post_init__(self) -> None:
        if self.estimate not in ("map", "posterior"):
            raise OptionError(
                f"{{param}} must be 'map' or 'posterior', got '{self.estimate}'",
                parameter="estimate",
            )
