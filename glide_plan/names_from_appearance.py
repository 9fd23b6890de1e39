"""Names from appearance: a task's declared colours and what a camera saw, for grounding.

:func:`declared_colours_of` reads the colours a problem declares in its initial
state (``(cube-colour blue-1 blue)``, ``(colour c1 red)``).
:func:`appearance_evidence` returns the hook :func:`grounding.exact.ground_exact`
takes (``evidence_with``): for each segmentation it learns, with
:class:`~perception.instance_learning.InstanceLearner`, what each step's segment
shows in the images (a crop at the segment's mean), and adds the declared-colour
term of :class:`grounding.attributes.AppearanceEvidence` to the instance evidence.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from glide_plan.task import Task
from grounding.attributes import AppearanceEvidence, declared_colours
from grounding.instances import SegmentSummary
from grounding.plan_posterior import InstanceEvidence
from perception.instance_learning import COLOUR_CLASSES, InstanceLearner, View

logger = logging.getLogger(__name__)


def declared_colours_of(task: Task) -> dict[str, str]:
    """Symbol -> colour class from the problem's initial facts (see :func:`declared_colours`)."""
    facts = []
    for fnode, value in task.pddl.up_problem.explicit_initial_values.items():  # type: ignore[attr-defined]
        if fnode.is_fluent_exp() and value.is_true():
            facts.append((fnode.fluent().name, [str(a) for a in fnode.args]))
    return declared_colours(facts, COLOUR_CLASSES)


def seen_colours(
    segment_means_m: np.ndarray, views: Sequence[View], learner: InstanceLearner | None = None
) -> list[Mapping[str, float] | None]:
    """The colour distribution seen at each segment mean (``None``: no object there).

    Args:
        segment_means_m: shape ``(L, 2)``, metres in the table frame.
        views: images of the scene at the start, with their cameras.
        learner: hyper-parameters (default :class:`InstanceLearner`).
    """
    est = learner or InstanceLearner()
    points = {f"step-{j}": m[None, :] for j, m in enumerate(np.asarray(segment_means_m))}
    est.fit(points, views)
    out: list[Mapping[str, float] | None] = []
    for j in range(len(points)):
        app = est.appearances_[f"step-{j}"]
        out.append(app.colour_probs if app.status == "learnt" else None)
    return out


def appearance_evidence(
    declared: Mapping[str, str], views: Sequence[View], eps: float = 0.05
) -> Callable[[InstanceEvidence, SegmentSummary], InstanceEvidence]:
    """The ``evidence_with`` hook of :func:`grounding.exact.ground_exact`.

    Args:
        declared: symbol -> declared colour class.
        views: images of the scene at the start (a static camera), with cameras.
        eps: probability that a learnt colour is wrong.
    """
    cache: dict[bytes, list[Mapping[str, float] | None]] = {}

    def wrap(base: InstanceEvidence, summary: SegmentSummary) -> InstanceEvidence:
        key = np.round(summary.mean_m, 3).tobytes()
        if key not in cache:
            cache[key] = seen_colours(summary.mean_m, views)
        return AppearanceEvidence(base, declared, cache[key], len(COLOUR_CLASSES), eps)

    return wrap
