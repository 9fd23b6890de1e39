"""Names from appearance: a task's declared colours and what a camera saw, for grounding.

:func:`declared_colours_of` reads the colours a problem declares in its initial
state (``(cube-colour blue-1 blue)``, ``(colour c1 red)``) and, optionally, in an
attributes file (``[colour]`` ``blue-1 = "blue"``,
:func:`glide_plan.learning.learnt_file.read_declared_colours`).
Two hooks of :func:`grounding.methods.exact.ground_exact` (``evidence_with``) add the
declared-colour term of :class:`grounding.priors.attributes.AppearanceEvidence` to the
instance evidence of each segmentation:

* :func:`appearance_evidence`, from images: for each segmentation it learns, with
  :class:`~perception.appearance.instance_learning.InstanceLearner`, what each step's segment
  shows (crops at the segment's fixations);
* :func:`learnt_evidence`, from the output of ``glide learn`` (the two-pass flow:
  ground, learn, ground again): each step's segment mean takes the colour
  distribution of the learnt instance nearest it, within ``radius_m``.

Both read the scene as it was at the start (images taken before the demonstration):
the term assumes each look is at an object where it stood at the start, as every
look is in tasks where nothing is picked twice.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from glide_plan.task.interchangeable import problem_facts
from glide_plan.task.loading import Task
from grounding.model.instances import SegmentSummary
from grounding.posterior.plan_posterior import InstanceEvidence
from grounding.priors.attributes import AppearanceEvidence, declared_colours
from perception.appearance.instance_learning import COLOUR_CLASSES, InstanceLearner, View

if TYPE_CHECKING:
    from glide_plan.learning.learnt_file import LearntAppearances

logger = logging.getLogger(__name__)

#: Hook type of :func:`grounding.methods.exact.ground_exact`'s ``evidence_with``.
EvidenceHook = Callable[[InstanceEvidence, SegmentSummary], InstanceEvidence]

#: A segment mean takes a learnt instance's colours within this distance (metres).
LEARNT_RADIUS_M = 0.05


def declared_colours_of(task: Task, attributes: str | Path | None = None) -> dict[str, str]:
    """Symbol -> colour class from the problem's initial facts and an attributes file.

    Args:
        task: the task (its facts: see :func:`grounding.priors.attributes.declared_colours`).
        attributes: an attributes file (``[colour]`` table); where it and the problem
            disagree about a symbol, the file wins.

    Raises:
        InputFileError: an unreadable attributes file.
        LearnError: a colour in it that is not a colour class, or a symbol the task
            does not have.
    """
    facts = [(p, list(args)) for p, args in problem_facts(task).init]
    out = declared_colours(facts, COLOUR_CLASSES)
    if attributes is not None:
        from glide_plan.errors import LearnError
        from glide_plan.learning.learnt_file import read_declared_colours

        objects = problem_facts(task).objects
        for symbol, colour in sorted(read_declared_colours(attributes).items()):
            if symbol not in objects:
                raise LearnError(f"{attributes}: '{symbol}' is not an object of {task.name}")
            if colour not in COLOUR_CLASSES:
                raise LearnError(
                    f"{attributes}: '{symbol}' is declared '{colour}', not a colour class "
                    f"({', '.join(COLOUR_CLASSES)})"
                )
            out[symbol] = colour
    return out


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
) -> EvidenceHook:
    """The ``evidence_with`` hook of :func:`grounding.methods.exact.ground_exact`.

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


def seen_from_learnt(
    segment_means_m: np.ndarray, learnt: LearntAppearances, radius_m: float = LEARNT_RADIUS_M
) -> list[Mapping[str, float] | None]:
    """The colour distribution of the learnt instance nearest each segment mean.

    Args:
        segment_means_m: shape ``(L, 2)``, metres in the table frame.
        learnt: the output of ``glide learn``.
        radius_m: a segment farther than this from every learnt instance saw nothing.

    Returns:
        Per segment the learnt colour probabilities, or ``None`` (nothing learnt
        there, or an instance that showed no object: an empty place).
    """
    insts = list(learnt.instances.values())
    if not insts:
        return [None] * len(segment_means_m)
    xy = np.array([i.table_xy_m for i in insts], dtype=float)
    out: list[Mapping[str, float] | None] = []
    for m in np.asarray(segment_means_m, dtype=float):
        d = np.hypot(*(xy - m).T)
        k = int(np.argmin(d))
        near = insts[k]
        ok = d[k] <= radius_m and near.status == "learnt" and near.colour_probabilities
        out.append(dict(near.colour_probabilities) if ok else None)
    return out


def learnt_evidence(
    declared: Mapping[str, str],
    learnt: LearntAppearances,
    eps: float = 0.05,
    radius_m: float = LEARNT_RADIUS_M,
) -> EvidenceHook:
    """The ``evidence_with`` hook of the exact grounding, from ``glide learn``'s instances.

    Args:
        declared: symbol -> declared colour class.
        learnt: the learnt appearances (:func:`glide_plan.learning.learnt_file.read_learnt`).
        eps: probability that a learnt colour is wrong.
        radius_m: see :func:`seen_from_learnt`.
    """

    def wrap(base: InstanceEvidence, summary: SegmentSummary) -> InstanceEvidence:
        seen = seen_from_learnt(summary.mean_m, learnt, radius_m)
        return AppearanceEvidence(base, declared, seen, len(COLOUR_CLASSES), eps)

    return wrap


def check_declared_shown(
    declared: Mapping[str, str], learnt: LearntAppearances, source: str | Path
) -> None:
    """Refuse declared colours that no learnt instance shows.

    Raises:
        LearnError: a declared colour no learnt instance has.
    """
    from glide_plan.errors import LearnError

    shown = {i.colour for i in learnt.instances.values() if i.status == "learnt"}
    for symbol, colour in sorted(declared.items()):
        if colour not in shown:
            raise LearnError(
                f"{source}: '{symbol}' is declared '{colour}' but no instance looks "
                f"{colour} (learnt: {', '.join(sorted(c for c in shown if c)) or 'none'})"
            )
