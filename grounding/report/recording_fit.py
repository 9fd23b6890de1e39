"""Does a recording fit the task it was grounded against?

Grounding always returns the best plan of the task's plan set, even for a recording of
another task: the posterior is relative to the plans, so the best plan of a wrong task
can still have probability 1. Two figures the grounding already holds tell a misfit:

* **dwells against steps**: a demonstration of the task shows about one look (a dwell:
  consecutive fixations on one place) per plan step; many more or many fewer dwells
  than steps means the recording shows something else;
* **explained share**: the share of the fixations that lie within the look radius of
  the instance their MAP step looks at; a recording of another task leaves many
  fixations away from every step's instance;
* **revisits**: the steps that look at one instance (the plan says they look at one
  place: the building area of a tower, the bin a second object goes into) should
  look at one place; the largest distance between consecutive looks at one instance;
* **split looks**: consecutive steps at different instances look at different
  places; two such looks closer than a dwell's extent (:data:`DWELL_MERGE_M`) are one
  look the plan splits into two steps.

:func:`recording_fit` computes both and a one-line warning when either is out of the
range simulated demonstrations of the task never leave (``benchmarks/recording_fit.py``
measures it).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from grounding.posterior.grounding_result import Grounding

#: Largest step between consecutive fixations of one dwell (m).
DWELL_STEP_M = 0.025
#: Consecutive runs whose medians lie closer than this are one dwell (m).
DWELL_MERGE_M = 0.03
#: Shortest dwell counted: shorter runs are glances or saccades (s).
DWELL_MIN_S = 0.25
#: A fixation within this distance of its step's look is explained by it (m).
LOOK_RADIUS_M = 0.05
#: Warn when dwells / steps falls below this.
MIN_DWELLS_PER_STEP = 0.95
#: Warn when dwells / steps exceeds this.
MAX_DWELLS_PER_STEP = 1.8
#: Warn when the explained share falls below this.
MIN_EXPLAINED_SHARE = 0.7
#: Warn when two consecutive looks at one instance lie farther apart than this (m): a
#: tower seen at an angle moves the look a few centimetres per level, a bin spans less.
MAX_REVISIT_M = 0.25


@dataclass(frozen=True)
class RecordingFit:
    """How well a recording fits the task it was grounded against.

    Attributes:
        dwells: looks in the recording (dwells of at least :data:`DWELL_MIN_S`).
        steps: steps of the MAP plan.
        explained_share: share of the fixations within :data:`LOOK_RADIUS_M` of the
            look of the step the MAP segmentation gives them (0..1).
        revisit_m: largest distance between consecutive looks of the MAP plan's steps
            at one instance (m; 0: no instance is looked at twice).
        split_step: the first of the two consecutive steps at different instances
            whose looks lie closest (``-1``: a plan of one step).
        split_m: the distance between those two looks (m; ``inf``: none).
        warning: one line naming the figures out of range; ``""``: the recording fits.
    """

    dwells: int
    steps: int
    explained_share: float
    revisit_m: float
    split_step: int
    split_m: float
    warning: str


def count_dwells(
    t_s: np.ndarray,
    table_xy_m: np.ndarray,
    step_m: float = DWELL_STEP_M,
    merge_m: float = DWELL_MERGE_M,
    min_s: float = DWELL_MIN_S,
) -> int:
    """The looks in a fixation program: dwells lasting at least ``min_s``.

    Consecutive fixations closer than ``step_m`` form runs; consecutive runs whose
    medians lie within ``merge_m`` of each other are one dwell (a look broken by a
    blink or a jitter).

    Args:
        t_s: fixation times, shape ``(T,)``, seconds.
        table_xy_m: fixations, shape ``(T, 2)``, metres, table frame.
        step_m: largest step inside a run (m).
        merge_m: largest distance between the medians of consecutive runs of a dwell (m).
        min_s: shortest dwell counted (s).

    Returns:
        The number of dwells.
    """
    n = t_s.shape[0]
    if n == 0:
        return 0
    steps_m = np.hypot(*np.diff(table_xy_m, axis=0).T)
    new_run = np.concatenate([[True], steps_m >= step_m])
    run_id = np.cumsum(new_run) - 1
    starts = np.flatnonzero(new_run)
    sizes = np.diff(np.append(starts, n))
    medians = np.empty((starts.shape[0], 2))
    for axis in (0, 1):  # the median of each run: sorted within runs, its middle value(s)
        ordered = table_xy_m[np.lexsort((table_xy_m[:, axis], run_id)), axis]
        medians[:, axis] = 0.5 * (ordered[starts + (sizes - 1) // 2] + ordered[starts + sizes // 2])
    # a run starts a new dwell unless its median is within merge_m of the previous run's
    new_dwell = np.concatenate([[True], np.hypot(*np.diff(medians, axis=0).T) >= merge_m])
    first = starts[new_dwell]
    last = np.append(first[1:], n) - 1
    return int(np.count_nonzero(t_s[last] - t_s[first] >= min_s))


def explained_share(grounding: Grounding, radius_m: float = LOOK_RADIUS_M) -> float:
    """Share of the fixations within ``radius_m`` of their MAP step's look.

    A step's look is the (trimmed) mean of its item segment, where the person looked
    during the step (an instance on a tower is seen a little off its base, one look
    per level: the look, not the pooled instance, is what the step explains).
    Fixations of a transition (odd segment labels) are explained when they lie within
    ``radius_m`` of the look of the step before or after it.

    Args:
        grounding: a grounding (its labels and segment summary).
        radius_m: the look radius (m).

    Returns:
        The share, 0..1 (0 for an empty program).
    """
    xy = grounding.program.table_xy_m
    labels = np.asarray(grounding.labels, dtype=np.int64)
    if xy.shape[0] == 0:
        return 0.0
    means = np.asarray(grounding.summary.mean_m, dtype=float)
    before = np.clip(labels // 2, 0, len(means) - 1)
    after = np.clip((labels + 1) // 2, 0, len(means) - 1)
    near_before = np.hypot(*(xy - means[before]).T) <= radius_m
    near_after = np.hypot(*(xy - means[after]).T) <= radius_m
    return float(np.mean(near_before | near_after))


def largest_revisit_m(grounding: Grounding) -> float:
    """The largest distance between consecutive looks at one instance (m).

    A step's look is the (trimmed) mean of its item segment; steps whose MAP
    instance is the same (one place by the plan) are taken in plan order.

    Args:
        grounding: a grounding (its step instances and segment summary).

    Returns:
        The distance in metres (0 when no instance is looked at by two steps).
    """
    looks = np.asarray(grounding.summary.mean_m, dtype=float)
    last: dict[object, np.ndarray] = {}
    largest = 0.0
    for key, look in zip(grounding.step_keys, looks, strict=True):
        if key in last:
            largest = max(largest, float(np.hypot(*(look - last[key]))))
        last[key] = look
    return largest


def closest_steps(grounding: Grounding) -> tuple[int, float]:
    """The consecutive steps at different instances whose looks lie closest.

    Args:
        grounding: a grounding (its step instances and segment summary).

    Returns:
        ``(j, distance_m)``: steps ``j`` and ``j + 1`` (0-based), their looks'
        distance in metres; ``(-1, inf)`` when no two consecutive steps look at
        different instances.
    """
    looks = np.asarray(grounding.summary.mean_m, dtype=float)
    keys = grounding.step_keys
    gaps = np.hypot(*np.diff(looks, axis=0).T) if len(keys) > 1 else np.zeros(0)
    gaps = np.where([a != b for a, b in itertools.pairwise(keys)], gaps, np.inf)
    if gaps.size == 0 or not np.isfinite(gaps.min()):
        return -1, float("inf")
    j = int(np.argmin(gaps))
    return j, float(gaps[j])


def recording_fit(grounding: Grounding) -> RecordingFit:
    """The recording's fit to the task: dwells, steps, explained share and a warning.

    Args:
        grounding: the grounding of the recording against the task.

    Returns:
        The figures, with a one-line ``warning`` when the recording may not show the task.
    """
    program = grounding.program
    dwells = count_dwells(program.t_s, program.table_xy_m)
    steps = len(grounding.plan)
    share = explained_share(grounding)
    revisit_m = largest_revisit_m(grounding)
    split_step, split_m = closest_steps(grounding)
    problems = []
    if steps and not MIN_DWELLS_PER_STEP <= dwells / steps <= MAX_DWELLS_PER_STEP:
        problems.append(f"{dwells} dwells for a plan of {steps} steps")
    if share < MIN_EXPLAINED_SHARE:
        problems.append(
            f"its looks explain {share:.0%} of the fixations (within {LOOK_RADIUS_M * 100:g} cm)"
        )
    if revisit_m > MAX_REVISIT_M:
        problems.append(
            f"two looks at one place lie {revisit_m * 100:.0f} cm apart "
            f"(over {MAX_REVISIT_M * 100:g} cm)"
        )
    if split_m < DWELL_MERGE_M:
        problems.append(
            f"steps {split_step + 1} and {split_step + 2} look at places "
            f"{split_m * 100:.1f} cm apart (one look; under {DWELL_MERGE_M * 100:g} cm)"
        )
    warning = "; ".join(problems) + ": the recording may not show this task" if problems else ""
    return RecordingFit(dwells, steps, share, revisit_m, split_step, split_m, warning)
