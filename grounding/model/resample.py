"""Resampling a fixation program to a fixed rate, so that grounding does not depend on it.

The model's per-pair statistics (the mean step on an item, lambda_m, and in a
transition, lambda_s), the despike window and the glance likelihood are counted in
consecutive samples, and were measured at 60 Hz (the paper's SMI glasses). A tracker
at 200 Hz puts three times as many pairs into the same saccade, each a third as long,
and interpolated (upsampled) gaze makes every step inside a dwell short and
correlated. Binning the samples into intervals of ``1 / rate_hz`` seconds and
keeping one point per occupied interval (the median of its samples, at their mean
time) gives the model the sampling it was built for; a program already at or below
that rate passes through almost unchanged (an interval holds at most one sample,
save for timing jitter).
"""

from __future__ import annotations

import logging
from dataclasses import replace

import numpy as np

from perception.fixations.program import FixationProgram

logger = logging.getLogger(__name__)


def bin_medians(
    t_s: np.ndarray, table_xy_m: np.ndarray, rate_hz: float
) -> tuple[np.ndarray, np.ndarray]:
    """One point per occupied interval of ``1 / rate_hz`` seconds.

    Intervals are counted from the first sample. Each occupied interval gives the
    per-axis median of its samples, at their mean time.

    Args:
        t_s: sample times, shape ``(T,)``, seconds, increasing.
        table_xy_m: points, shape ``(T, 2)``, metres, finite.
        rate_hz: the target rate (samples per second), positive.

    Returns:
        ``(t_s, table_xy_m)`` of shapes ``(N,)`` and ``(N, 2)``, ``N <= T``.
    """
    if t_s.shape[0] == 0:
        return t_s, table_xy_m
    # a half-interval offset, so that samples exactly at the target rate keep one
    # interval each despite rounding
    bins = np.floor((t_s - t_s[0]) * rate_hz + 0.5).astype(np.int64)
    new = np.concatenate([[True], bins[1:] != bins[:-1]])
    if new.all():
        return t_s, table_xy_m
    starts = np.flatnonzero(new)
    sizes = np.diff(np.append(starts, t_s.shape[0])).astype(np.intp)
    run_id = np.cumsum(new) - 1
    t_out = np.add.reduceat(t_s, starts) / sizes
    xy_out = np.empty((starts.shape[0], 2))
    for axis in (0, 1):
        values = table_xy_m[:, axis]
        ordered = values[np.lexsort((values, run_id))]
        xy_out[:, axis] = 0.5 * (ordered[starts + (sizes - 1) // 2] + ordered[starts + sizes // 2])
    return np.asarray(t_out), xy_out


def resample(program: FixationProgram, rate_hz: float) -> FixationProgram:
    """``program`` at no more than ``rate_hz`` samples per second (:func:`bin_medians`).

    Args:
        program: the fixation program.
        rate_hz: the target rate (samples per second), positive.

    Returns:
        The same program when no interval holds two samples, else a new one.
    """
    t_s, xy = bin_medians(program.t_s, program.table_xy_m, rate_hz)
    if t_s is program.t_s:
        return program
    logger.debug("resampled %d fixations to %d at %g Hz", len(program), t_s.shape[0], rate_hz)
    start_s = program.start_s if program.start_s is not None else float(program.t_s[0])
    return replace(program, t_s=t_s, table_xy_m=xy, start_s=start_s)
