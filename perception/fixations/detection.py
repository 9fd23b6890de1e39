"""Fixation detection on gaze rays: I-DT as in Pupil Player, I-VT as in Tobii's filter.

Both take sample times ``t_s`` (seconds, strictly increasing, shape ``(N,)``) and unit
gaze rays (shape ``(N, 3)``, any frame fixed to the head: the scene camera's, or the
vendor's own gaze directions) and return :class:`FixationEvents` over sample indices.
Angles are between rays, so they are visual angles at the eye whenever the rays start
at the eye. Rays from a scene camera's pixels (``CameraModel.pixels_to_rays``) start at
the camera, a few centimetres from the eye; for gaze at arm's length the difference is
a small fraction of a degree.

Gaze already mapped onto a surface has no ray. :func:`rays_from_plane` makes rays from
an eye placed a stated viewing distance (default 0.6 m, a seated person over a table)
above the centre of the gazed points, so that surface distances become angles: 1 cm at
0.6 m is about 0.95 degrees. The detectors are then as right as that distance is.
"""

from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass

import numpy as np

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class FixationEvents:
    """Fixations over a recording's samples.

    Attributes:
        start_index: first sample of each fixation, shape ``(K,)``.
        end_index: last sample of each fixation (inclusive), shape ``(K,)``.
        start_t_s: the first sample's time, shape ``(K,)``, seconds.
        end_t_s: the last sample's time, shape ``(K,)``, seconds.
        mean_ray: the normalised mean gaze ray of each fixation, shape ``(K, 3)``.
    """

    start_index: np.ndarray
    end_index: np.ndarray
    start_t_s: np.ndarray
    end_t_s: np.ndarray
    mean_ray: np.ndarray

    def __len__(self) -> int:
        return int(self.start_index.shape[0])

    @property
    def duration_s(self) -> np.ndarray:
        """Duration of each fixation (last sample minus first), shape ``(K,)``, seconds."""
        return np.asarray(self.end_t_s - self.start_t_s)


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray(v / n)


def angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle between unit rays, row by row.

    Args:
        a: shape ``(N, 3)``.
        b: shape ``(N, 3)``.

    Returns:
        shape ``(N,)``, degrees (NaN where either ray is NaN).
    """
    # atan2 of the cross and dot products: accurate at the small angles that matter here
    cross = np.linalg.norm(np.cross(a, b), axis=-1)
    dot = np.sum(a * b, axis=-1)
    return np.asarray(np.degrees(np.arctan2(cross, dot)))


def rays_from_plane(plane_xy_m: np.ndarray, viewing_distance_m: float) -> np.ndarray:
    """Rays from an eye above a plane to points on it, for angles between surface points.

    The eye is placed ``viewing_distance_m`` above the median of the finite points.

    Args:
        plane_xy_m: points on the plane, shape ``(N, 2)``, metres (NaN rows stay NaN).
        viewing_distance_m: the eye's height above the plane, metres.

    Returns:
        shape ``(N, 3)``: unit rays (x right, y down the plane's y, z into the plane).
    """
    finite = np.isfinite(plane_xy_m).all(axis=1)
    centre = np.median(plane_xy_m[finite], axis=0) if finite.any() else np.zeros(2)
    d = plane_xy_m - centre
    rays = np.stack([d[:, 0], -d[:, 1], np.full(len(d), viewing_distance_m)], axis=1)
    return _unit(rays)


def _events(t_s: np.ndarray, rays: np.ndarray, spans: list[tuple[int, int]]) -> FixationEvents:
    start = np.array([a for a, _ in spans], dtype=np.int64)
    end = np.array([b for _, b in spans], dtype=np.int64)
    mean = np.array([np.nanmean(rays[a : b + 1], axis=0) for a, b in spans]).reshape(-1, 3)
    return FixationEvents(start, end, t_s[start], t_s[end], _unit(mean))


def events_from_intervals(
    t_s: np.ndarray, rays: np.ndarray, start_t_s: np.ndarray, end_t_s: np.ndarray
) -> FixationEvents:
    """Fixations given as time intervals (a vendor's), over a recording's samples.

    Args:
        t_s: sample times, shape ``(N,)``, seconds.
        rays: unit gaze rays, shape ``(N, 3)``.
        start_t_s: interval starts, shape ``(K,)``, seconds.
        end_t_s: interval ends, shape ``(K,)``, seconds.

    Returns:
        One event per interval that holds at least one sample (first to last sample in it).
    """
    a = np.searchsorted(t_s, start_t_s, side="left")
    b = np.searchsorted(t_s, end_t_s, side="right") - 1
    spans = [(int(i), int(j)) for i, j in zip(a, b, strict=True) if j >= i]
    return _events(t_s, rays, spans)


def _dispersion_deg(rays: np.ndarray) -> float:
    """Largest angle between any two rays of a window (degrees), as Pupil measures it."""
    cos = np.clip(rays @ rays.T, -1.0, 1.0)
    return float(np.degrees(np.arccos(cos.min())))


def detect_idt(
    t_s: np.ndarray,
    rays: np.ndarray,
    confidence: np.ndarray | None = None,
    *,
    max_dispersion_deg: float = 1.5,
    min_duration_s: float = 0.080,
    max_duration_s: float = 0.220,
    min_confidence: float = 0.6,
) -> FixationEvents:
    """Dispersion-threshold fixations (I-DT), as Pupil Player's offline detector finds them.

    Samples whose confidence is not above ``min_confidence`` (or with a NaN ray) are
    left out, as Pupil Player does. From each start
    sample, the shortest window spanning ``min_duration_s`` is tested: if its dispersion
    (the largest angle between two of its rays) exceeds ``max_dispersion_deg`` the start
    moves one sample on; otherwise the window grows, while its dispersion stays within
    the limit and its span within ``max_duration_s``, and becomes a fixation; the next
    window starts after it. A longer steady gaze thus yields several fixations of at
    most ``max_duration_s``, as in Pupil Player.

    Args:
        t_s: sample times, shape ``(N,)``, seconds, increasing.
        rays: unit gaze rays, shape ``(N, 3)``.
        confidence: per sample, shape ``(N,)`` (None: all 1).
        max_dispersion_deg: dispersion limit, degrees.
        min_duration_s: shortest fixation, seconds.
        max_duration_s: longest fixation, seconds.
        min_confidence: samples at or below it are ignored.

    Returns:
        The fixations, indices into the caller's arrays.
    """
    ok = np.isfinite(rays).all(axis=1)
    if confidence is not None:
        ok &= confidence > min_confidence
    idx = np.flatnonzero(ok)
    t, r = t_s[idx], rays[idx]
    n = len(idx)
    cos_limit = np.cos(np.radians(max_dispersion_deg))
    spans: list[tuple[int, int]] = []
    s = 0
    while s < n:
        e = int(np.searchsorted(t, t[s] + min_duration_s, side="left"))
        if e >= n:
            break
        e = max(e, s + 1)
        if _dispersion_deg(r[s : e + 1]) > max_dispersion_deg:
            s += 1
            continue
        last = int(np.searchsorted(t, t[s] + max_duration_s, side="right")) - 1
        # grow one sample at a time: a new sample joins if it is within the limit of all
        while e < last and bool((r[s : e + 1] @ r[e + 1] >= cos_limit).all()):
            e += 1
        spans.append((int(idx[s]), int(idx[e])))
        s = e + 1
    return _events(t_s, rays, spans)


def _fill_gaps(t_s: np.ndarray, rays: np.ndarray, max_gap_s: float) -> np.ndarray:
    """Interpolate NaN runs whose valid neighbours are at most ``max_gap_s`` apart."""
    out = rays.copy()
    valid = np.isfinite(rays).all(axis=1)
    vi = np.flatnonzero(valid)
    for a, b in itertools.pairwise(vi.tolist()):
        if b - a > 1 and t_s[b] - t_s[a] <= max_gap_s:
            w = ((t_s[a + 1 : b] - t_s[a]) / (t_s[b] - t_s[a]))[:, None]
            out[a + 1 : b] = (1 - w) * rays[a] + w * rays[b]
    return _unit(out)


def angular_velocity_deg_s(t_s: np.ndarray, rays: np.ndarray, window_s: float) -> np.ndarray:
    """Angular velocity per sample over a window centred on it, as Tobii's I-VT computes it.

    The velocity at sample i is the angle between the first and the last sample within
    ``window_s / 2`` of it, over the time between them; a window holding one sample
    only is widened to its next (or previous) neighbour.

    Args:
        t_s: sample times, shape ``(N,)``, seconds.
        rays: unit rays, shape ``(N, 3)`` (NaN rows give NaN velocities nearby).
        window_s: the velocity window, seconds.

    Returns:
        shape ``(N,)``, degrees per second.
    """
    n = len(t_s)
    lo = np.searchsorted(t_s, t_s - window_s / 2 - 1e-9, side="left")
    hi = np.searchsorted(t_s, t_s + window_s / 2 + 1e-9, side="right") - 1
    single = lo == hi
    hi = np.where(single & (hi < n - 1), hi + 1, hi)
    lo = np.where(single & (lo == hi), np.maximum(lo - 1, 0), lo)
    dt = t_s[hi] - t_s[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray(angle_deg(rays[lo], rays[hi]) / dt)


def detect_ivt(
    t_s: np.ndarray,
    rays: np.ndarray,
    *,
    velocity_threshold_deg_s: float = 30.0,
    window_s: float = 0.020,
    max_gap_fill_s: float = 0.075,
    merge_max_gap_s: float = 0.075,
    merge_max_angle_deg: float = 0.5,
    min_duration_s: float = 0.060,
) -> FixationEvents:
    """Velocity-threshold fixations (I-VT), with the steps and defaults of Tobii's I-VT filter.

    In order: gaps of at most ``max_gap_fill_s`` (NaN rays, or samples missing from
    the arrays) are interpolated, longer ones end a fixation; the
    angular velocity of each sample is taken over ``window_s``; samples slower than
    ``velocity_threshold_deg_s`` are fixation samples, consecutive ones form a
    fixation; neighbouring fixations less than ``merge_max_gap_s`` apart whose mean
    rays differ by less than ``merge_max_angle_deg`` are merged; fixations shorter than
    ``min_duration_s`` are discarded. (Tobii's optional noise reduction, off by default
    there, is not applied.)

    Args:
        t_s: sample times, shape ``(N,)``, seconds, increasing.
        rays: unit gaze rays, shape ``(N, 3)``, NaN where gaze is missing.
        velocity_threshold_deg_s: fixation below this angular velocity, deg/s.
        window_s: velocity window, seconds.
        max_gap_fill_s: longest gap interpolated, seconds.
        merge_max_gap_s: longest gap between fixations merged, seconds.
        merge_max_angle_deg: largest angle between fixations merged, degrees.
        min_duration_s: shortest fixation kept, seconds.

    Returns:
        The fixations, indices into the caller's arrays.
    """
    filled = _fill_gaps(t_s, rays, max_gap_fill_s)
    vel = angular_velocity_deg_s(t_s, filled, window_s)
    slow = np.isfinite(vel) & (vel < velocity_threshold_deg_s)
    # samples a reader dropped leave a longer step instead of NaN rows: a step longer than
    # the gap fill (plus one sample period) is a gap that is not filled, and ends a fixation
    steps = np.diff(t_s)
    period = float(np.median(steps)) if steps.size else 0.0
    unfilled = np.concatenate([steps > max_gap_fill_s + period, [True]])
    spans: list[tuple[int, int]] = []
    i, n = 0, len(t_s)
    while i < n:
        if not slow[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and slow[j + 1] and not unfilled[j]:
            j += 1
        spans.append((i, j))
        i = j + 1
    merged: list[tuple[int, int]] = []
    for a, b in spans:
        if merged:
            pa, pb = merged[-1]
            gap = t_s[a] - t_s[pb]
            m_prev = _unit(np.nanmean(filled[pa : pb + 1], axis=0)[None])
            m_this = _unit(np.nanmean(filled[a : b + 1], axis=0)[None])
            if (
                gap <= merge_max_gap_s
                and float(angle_deg(m_prev, m_this)[0]) <= merge_max_angle_deg
            ):
                merged[-1] = (pa, b)
                continue
        merged.append((a, b))
    kept = [(a, b) for a, b in merged if t_s[b] - t_s[a] >= min_duration_s]
    return _events(t_s, filled, kept)
