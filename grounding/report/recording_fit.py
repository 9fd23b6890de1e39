"""Does a recording fit the task it was grounded against?

Grounding always returns the best plan of the task's plan set, so a recording of
another task still grounds, often with its best plan at probability 1. Three figures
the grounding already holds tell a recording that cannot be this task:

* **dwells per step**: a dwell is a look, consecutive fixations on one place lasting
  at least :data:`DWELL_MIN_S` (glances do not count). Real demonstrations show
  between about half a dwell and two dwells per plan step (people look ahead, back
  and around); far more dwells than that means a longer task than the plan, far
  fewer a shorter one;
* **gaze near the instances**: the share of the fixations within
  :data:`NEAR_RADIUS_M` of some instance of the grounded plan. A demonstration looks
  at what it handles; a recording of another task leaves much of its gaze away from
  every instance the plan can bind;
* **looks off a tower's line**: an instance that three or more place steps look at
  (the building area of a tower, a bin) is seen at one place, or, as a tower grows,
  at places drifting along a line (its levels seen at an angle). The largest distance
  of one of its looks from the line fitted to them says whether the plan binds looks
  at different places to one instance.

:func:`recording_fit` computes them and a one-line warning when one is out of the
range that demonstrations of their own task never leave. The thresholds lie a quarter
beyond every real GAIPAT trial grounded against its own figure (70 trials of 12
participants; GAIPAT's figures have no instance that three steps look at) and every
simulated demonstration of tower-3, tower-4, tower-5 and sort-6 (60 and 200 Hz,
searching glances) whose grounding is right;
``benchmarks/bench_fit.py`` measures them and the warnings on recordings of other
tasks. A recording can pass all three and still show another task: the checks tell
a recording that cannot be this task, not that it is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grounding.model.instances import InstanceKey, key_name
from grounding.posterior.grounding_result import Grounding

#: Largest step between consecutive fixations of one dwell (m).
DWELL_STEP_M = 0.025
#: Consecutive runs whose medians lie closer than this are one dwell (m).
DWELL_MERGE_M = 0.03
#: Shortest dwell counted: shorter runs are glances or saccades (s).
DWELL_MIN_S = 0.25
#: Warn above this many dwells per plan step (demonstrations of their task: at most
#: 2.21 on GAIPAT, 1.6 simulated; 2.21 x 1.25, rounded up).
MAX_DWELLS_PER_STEP = 2.8
#: Warn below this many dwells per plan step (at least 0.44 on GAIPAT; 0.44 / 1.25).
MIN_DWELLS_PER_STEP = 0.35
#: A fixation within this distance of an instance's mean is near it (m).
NEAR_RADIUS_M = 0.05
#: Warn when a smaller share of the fixations lies near an instance (at least 0.70 on
#: GAIPAT, 0.54 simulated with searching glances; 0.54 / 1.25).
MIN_NEAR_SHARE = 0.43
#: Warn when a look at an instance of three or more place steps lies farther than
#: this from the line its looks drift along (m). Simulated towers and bins grounded
#: right reach 4.4 cm (seeds 0-14 of ``bench_fit.py``'s demos), the bundled tower-5
#: example 6.2 cm: 6.2 x 1.25, rounded up. (The Marker Mapper test recording against
#: tower-3 also reaches 6.2 cm, so it does not warn: these checks cannot tell it.)
MAX_OFF_LINE_M = 0.08


@dataclass(frozen=True)
class RecordingFit:
    """How well a recording fits the task it was grounded against.

    Attributes:
        dwells: looks in the recording (dwells of at least :data:`DWELL_MIN_S`).
        steps: steps of the MAP plan.
        near_share: share of the fixations within :data:`NEAR_RADIUS_M` of an
            instance's mean (0..1).
        off_line_m: the largest distance of a look at an instance of three or more
            place steps from the line its looks drift along (m; ``None``: no such
            instance).
        off_line_instance: that instance's key name (``""``: none).
        warning: one line naming the figures out of range; ``""``: the recording fits.
    """

    dwells: int
    steps: int
    near_share: float
    off_line_m: float | None
    off_line_instance: str
    warning: str

    @property
    def dwells_per_step(self) -> float:
        """Dwells per plan step (``0.0`` for a plan of no step)."""
        return self.dwells / self.steps if self.steps else 0.0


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


def near_share(
    table_xy_m: np.ndarray, instances_xy_m: np.ndarray, radius_m: float = NEAR_RADIUS_M
) -> float:
    """The share of the fixations within ``radius_m`` of one of the instances.

    Args:
        table_xy_m: fixations, shape ``(T, 2)``, metres, table frame.
        instances_xy_m: instance means, shape ``(K, 2)``, metres, table frame.
        radius_m: the radius (m).

    Returns:
        The share, 0..1 (0 for an empty program or no instance).
    """
    if table_xy_m.shape[0] == 0 or instances_xy_m.shape[0] == 0:
        return 0.0
    from scipy.spatial import cKDTree

    nearest_m, _ = cKDTree(instances_xy_m).query(table_xy_m, k=1, distance_upper_bound=radius_m)
    return float(np.mean(nearest_m <= radius_m))


def largest_off_line(grounding: Grounding) -> tuple[str, float | None]:
    """The look farthest from its instance's drift line, over instances of 3+ place steps.

    A step's look is the (trimmed) mean of its item segment. For an instance that
    three or more steps look at, all of them place steps, the looks ``m_j`` are
    fitted as ``mu + k_j * delta`` (``k_j = 0, 1, ...`` in plan order; least squares
    weighted by the segments' fixations), the model of a tower whose levels drift
    along the view direction; a bin's looks lie near a point, ``delta`` near 0.

    Args:
        grounding: a grounding (its plan, step instances and segment summary).

    Returns:
        ``(key, distance_m)``: the instance's key name and the largest distance of one
        of its looks from the line (m); ``("", None)`` when no instance qualifies.
    """
    looks = np.asarray(grounding.summary.mean_m, dtype=float)
    weights = np.maximum(np.asarray(grounding.summary.n_eff, dtype=float), 1e-9)
    groups: dict[InstanceKey, list[int]] = {}
    for j, key in enumerate(grounding.step_keys):
        groups.setdefault(key, []).append(j)
    worst_key, worst_m = "", None
    for key, steps in groups.items():
        if len(steps) < 3 or any(grounding.plan[j].looks_at != "location" for j in steps):
            continue
        levels = np.arange(len(steps), dtype=float)
        root_w = np.sqrt(weights[steps])
        design = np.stack([np.ones_like(levels), levels], axis=1) * root_w[:, None]
        coef = np.linalg.lstsq(design, looks[steps] * root_w[:, None], rcond=None)[0]
        residual_m = looks[steps] - (coef[0] + levels[:, None] * coef[1])
        off_m = float(np.max(np.hypot(*residual_m.T)))
        if worst_m is None or off_m > worst_m:
            worst_key, worst_m = key_name(key), off_m
    return worst_key, worst_m


def recording_fit(grounding: Grounding) -> RecordingFit:
    """The recording's fit to the task: the three figures and a warning.

    Args:
        grounding: the grounding of the recording against the task.

    Returns:
        The figures, with a one-line ``warning`` when the recording may not show the task.
    """
    program = grounding.program
    dwells = count_dwells(program.t_s, program.table_xy_m)
    steps = len(grounding.plan)
    means = np.asarray([b.mean_m for b in grounding.instances.values()], dtype=float)
    share = near_share(program.table_xy_m, means.reshape(-1, 2))
    off_key, off_m = largest_off_line(grounding)
    problems = []
    per_step = dwells / steps if steps else 0.0
    if steps and per_step > MAX_DWELLS_PER_STEP:
        problems.append(
            f"{dwells} dwells for a plan of {steps} steps ({per_step:.2f} per step, over "
            f"{MAX_DWELLS_PER_STEP:g})"
        )
    elif steps and per_step < MIN_DWELLS_PER_STEP:
        problems.append(
            f"{dwells} dwells for a plan of {steps} steps ({per_step:.2f} per step, under "
            f"{MIN_DWELLS_PER_STEP:g})"
        )
    if share < MIN_NEAR_SHARE:
        problems.append(
            f"{share:.0%} of the fixations lie within {NEAR_RADIUS_M * 100:g} cm of an "
            f"instance (under {MIN_NEAR_SHARE:.0%})"
        )
    if off_m is not None and off_m > MAX_OFF_LINE_M:
        problems.append(
            f"a look at {off_key} lies {off_m * 100:.1f} cm off the line its looks drift "
            f"along (over {MAX_OFF_LINE_M * 100:g} cm)"
        )
    warning = "; ".join(problems) + ": the recording may not show this task" if problems else ""
    return RecordingFit(dwells, steps, share, off_m, off_key, warning)
