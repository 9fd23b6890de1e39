"""Removal of abrupt large outliers inside a dwell (the paper's own failure case).

A sample, or a short burst of samples, that jumps far away while the fixations
just before and just after it agree with each other is an outlier (a tracking
glitch), not a transition: a transition leaves one place for another. The test
compares the median of the ``window`` samples before and after each sample.
"""

from __future__ import annotations

import numpy as np


def window_medians(values: np.ndarray, window: int) -> np.ndarray:
    """Per-column medians of every run of ``window`` consecutive rows.

    An odd-even transposition network sorts the ``window`` shifted copies elementwise
    (``window`` rounds of minimum/maximum over whole arrays), which for short windows
    is several times faster than sorting each window.

    Args:
        values: shape ``(T, C)``.
        window: rows per run, at least 1 and at most T.

    Returns:
        Shape ``(T - window + 1, C)``: row ``s`` is the median of rows ``s .. s+window-1``.
    """
    n = values.shape[0] - window + 1
    # copies of the shifted rows, exchanged in place: no new array per comparison
    rows = [values[i : i + n].copy() for i in range(window)]
    spare = np.empty_like(rows[0])
    for r in range(window):
        for i in range(r % 2, window - 1, 2):
            np.minimum(rows[i], rows[i + 1], out=spare)
            np.maximum(rows[i], rows[i + 1], out=rows[i + 1])
            rows[i], spare = spare, rows[i]
    return np.asarray(0.5 * (rows[(window - 1) // 2] + rows[window // 2]))


def spike_mask(
    table_xy_m: np.ndarray, window: int = 6, jump_m: float = 0.05, same_m: float = 0.025
) -> np.ndarray:
    """Which fixations are outliers inside a dwell.

    Args:
        table_xy_m: fixations, shape ``(T, 2)``, metres.
        window: samples on each side whose median is the local cluster.
        jump_m: a sample farther than this from both medians is a candidate.
        same_m: ... and is an outlier when the two medians are this close.

    Returns:
        Boolean mask, shape ``(T,)``.
    """
    t_len = table_xy_m.shape[0]
    out = np.zeros(t_len, dtype=bool)
    if t_len < 2 * window + 1:
        return out
    med = window_medians(table_xy_m, window)  # median of samples [s, s + window)
    # samples window .. T - window - 1, the medians of the window before and after each
    n = t_len - 2 * window
    before = med[:n]
    after = med[window + 1 : window + 1 + n]
    x = table_xy_m[window : window + n]
    far_b = _distance(x, before) > jump_m
    far_a = _distance(x, after) > jump_m
    same = _distance(before, after) < same_m
    out[window : window + n] = far_b & far_a & same
    return out


def _distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise distance of two ``(n, 2)`` arrays, as ``np.linalg.norm(a - b, axis=1)``."""
    d = a - b
    return np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
