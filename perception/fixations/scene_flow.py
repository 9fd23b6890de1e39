"""Head rotation from the scene video's optic flow, for recordings without an IMU.

Pupil Labs' fixation detector compensates head motion with the optic flow of the scene
video (Drews & Dierkes 2024, see :mod:`perception.fixations.head_motion`). This module
measures the same motion as a rotation of the scene camera between consecutive frames,
so that :func:`perception.fixations.head_motion.detect_ivat` subtracts it from the gaze's
velocity exactly as it subtracts a gyroscope's:

1. each frame is converted to grey and downscaled to ``FlowOptions.width_px``;
2. corners (Shi-Tomasi) of the earlier frame of each pair are tracked into the later one
   with pyramidal Lucas-Kanade flow, and kept only if tracking back lands within
   ``max_back_error_px`` of where they started;
3. the tracked points, scaled back to the recorded image, become rays through the camera
   model (its lens distortion included); the rotation taking the later frame's rays onto
   the earlier one's is fitted by least squares (Kabsch) inside a RANSAC loop of
   two-ray samples, inliers within ``max_residual_deg``;
4. the rotation over the frames' time step is the camera's angular velocity at the
   step's midpoint, in the camera's axes: what a gyroscope fixed to the scene camera
   would read.

A pair with fewer than ``min_inliers`` inliers (a blank wall, motion blur, a dark
frame), or whose later frame repeats the earlier one (a stalled scene camera writes the
same image again: real Neon videos have such frames), gives no rate; the detector
interpolates across a gap of up to 0.1 s and beyond it uses no correction, as without
an IMU.
Head translation (parallax of the near table) is absorbed by the fitted rotation as
far as a rotation can describe it; independently moving things (hands) are outliers.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import cv2
import numpy as np

from perception.fixations.imu import ImuSamples
from perception.geometry.camera import CameraModel

logger = logging.getLogger(__name__)

#: :attr:`perception.fixations.imu.ImuSamples.sensor` of a rotation measured in the video.
OPTIC_FLOW_SENSOR = "scene video optic flow"


@dataclass(frozen=True)
class FlowOptions:
    """How the flow is measured.

    Attributes:
        width_px: frames are downscaled to this width before tracking, pixels.
        max_features: corners tracked per frame pair.
        min_inliers: a pair with fewer inlier tracks gives no rate.
        max_residual_deg: a track is an inlier when the fitted rotation carries its ray
            within this angle of the tracked one, degrees.
        max_back_error_px: forward-backward tracking error above which a track is
            dropped, downscaled pixels.
        ransac_iterations: two-ray samples tried per pair.
        lk_window_px: Lucas-Kanade window side, downscaled pixels.
        lk_levels: pyramid levels above the base.
        repeated_max_diff: a frame whose mean absolute difference from the one before
            is below this (grey levels of the downscaled frame) is a repeat (a stalled
            camera writes the same image again under a new timestamp): its pair gives
            no rate.
    """

    width_px: int = 320
    max_features: int = 150
    min_inliers: int = 12
    max_residual_deg: float = 0.6
    max_back_error_px: float = 1.0
    ransac_iterations: int = 40
    lk_window_px: int = 15
    lk_levels: int = 2
    repeated_max_diff: float = 0.5


@dataclass(frozen=True)
class SceneFlow:
    """The scene camera's rotation rate between consecutive video frames.

    Attributes:
        t_s: midpoint of each frame pair, shape ``(F - 1,)``, seconds (the frames' clock).
        rate_deg_s: angular velocity in the scene camera's axes (x right, y down,
            z forward), shape ``(F - 1, 3)``, degrees per second (NaN rows: not measured).
        n_inliers: inlier tracks of each pair, shape ``(F - 1,)``.
        residual_deg: RMS angle between the inlier rays and the fitted rotation's,
            shape ``(F - 1,)``, degrees (NaN: not measured).
        source: the video the frames came from (for messages and ``recording.json``).
    """

    t_s: np.ndarray
    rate_deg_s: np.ndarray
    n_inliers: np.ndarray
    residual_deg: np.ndarray
    source: str

    @property
    def measured(self) -> np.ndarray:
        """Pairs with a rate, shape ``(F - 1,)``, boolean."""
        return np.asarray(np.isfinite(self.rate_deg_s).all(axis=1))

    def head_rotation(self) -> ImuSamples:
        """The measured rates as gyroscope samples in the camera's axes.

        Pairs without a rate are left out (the detector interpolates across a gap of up
        to 0.1 s, beyond it applies no correction).

        Returns:
            :class:`ImuSamples` with ``camera_from_imu`` the identity and
            ``sensor`` :data:`OPTIC_FLOW_SENSOR`.
        """
        ok = self.measured
        return ImuSamples(
            self.t_s[ok], self.rate_deg_s[ok], np.eye(3), self.source, OPTIC_FLOW_SENSOR
        )


def fit_rotation(rays_a: np.ndarray, rays_b: np.ndarray) -> np.ndarray:
    """The rotation ``R`` minimising ``sum |a_k - R b_k|^2`` (Kabsch).

    Args:
        rays_a: unit rays, shape ``(K, 3)``, or a stack of such sets ``(S, K, 3)``.
        rays_b: the same directions in another frame, the same shape.

    Returns:
        ``(3, 3)`` (or ``(S, 3, 3)``) rotation taking ``rays_b``'s frame to ``rays_a``'s.
    """
    m = np.swapaxes(rays_a, -1, -2) @ rays_b
    u, _, vt = np.linalg.svd(m)
    fix = np.ones(m.shape[:-1])
    fix[..., 2] = np.where(np.linalg.det(u @ vt) < 0, -1.0, 1.0)
    return np.asarray((u * fix[..., None, :]) @ vt)


def _cos_to(rays_a: np.ndarray, rays_b: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Cosine of the angle between each ``a_k`` and ``R b_k`` (``rot``: ``(3, 3)`` or a stack)."""
    return np.asarray(np.sum(rays_a * (rays_b @ np.swapaxes(rot, -1, -2)), axis=-1))


def robust_rotation(
    rays_a: np.ndarray,
    rays_b: np.ndarray,
    max_residual_deg: float,
    iterations: int,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """RANSAC over two-ray samples, then least squares on the inliers.

    Args:
        rays_a: unit rays in the earlier frame, shape ``(K, 3)``.
        rays_b: the tracked rays in the later frame, shape ``(K, 3)``.
        max_residual_deg: inlier limit, degrees.
        iterations: samples tried.
        rng: the random source of the samples.

    Returns:
        ``(camera_a_from_camera_b, inliers)``: ``(3, 3)`` and a boolean mask ``(K,)``.
    """
    k = rays_a.shape[0]
    cos_limit = float(np.cos(np.radians(max_residual_deg)))
    if k < 2:
        return np.eye(3), np.zeros(k, dtype=bool)
    first = rng.integers(0, k, iterations)
    second = (first + rng.integers(1, k, iterations)) % k  # never the same ray twice
    pick = np.stack([first, second], axis=1)
    rots = fit_rotation(rays_a[pick], rays_b[pick])  # (S, 3, 3)
    inl = _cos_to(rays_a[None], rays_b[None], rots) >= cos_limit  # (S, K)
    best = inl[int(np.argmax(inl.sum(axis=1)))]
    if best.sum() < 2:
        return np.eye(3), best
    rot = fit_rotation(rays_a[best], rays_b[best])
    inliers = _cos_to(rays_a, rays_b, rot) >= cos_limit
    if inliers.sum() >= 2:
        rot = fit_rotation(rays_a[inliers], rays_b[inliers])
    return rot, inliers


def _rotvec(rot: np.ndarray) -> np.ndarray:
    """Rotation vector (axis times angle, radians) of a rotation matrix."""
    vec, _ = cv2.Rodrigues(rot)
    return np.asarray(vec.reshape(3))


def scene_flow(
    frames: Iterable[np.ndarray],
    frame_t_s: np.ndarray,
    camera: CameraModel,
    options: FlowOptions | None = None,
    source: str = "",
    progress: Callable[[int, int], None] | None = None,
) -> SceneFlow:
    """The camera's rotation rate between each pair of consecutive frames.

    Args:
        frames: the video's frames in order, ``(H, W)`` grey or ``(H, W, 3)`` BGR uint8,
            ``H x W`` the camera model's image size.
        frame_t_s: each frame's time, shape ``(F,)``, seconds, increasing.
        camera: the scene camera's model at the frames' size.
        options: tracking and fitting settings.
        source: the video's name, kept in the result.
        progress: called with ``(frames done, total)`` after each frame.

    Returns:
        The :class:`SceneFlow` over the ``F - 1`` pairs.

    Raises:
        ValueError: a frame of another size than the camera's image, or more frames than
            ``frame_t_s`` (the caller checks the video against its timestamps).
    """
    opts = options or FlowOptions()
    n = int(frame_t_s.shape[0])
    pairs = max(n - 1, 0)
    rate = np.full((pairs, 3), np.nan)
    n_inl = np.zeros(pairs, dtype=np.int64)
    resid = np.full(pairs, np.nan)
    scale = min(1.0, opts.width_px / camera.width_px)
    size = (round(camera.width_px * scale), round(camera.height_px * scale))
    lk = {
        "winSize": (opts.lk_window_px, opts.lk_window_px),
        "maxLevel": opts.lk_levels,
        "criteria": (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01),
    }
    min_distance = max(3.0, size[0] / 40)
    rng = np.random.default_rng(0)
    prev: np.ndarray | None = None
    for i, frame in enumerate(frames):
        if i >= n:
            raise ValueError(f"more frames than the {n} frame times")
        if frame.shape[:2] != (camera.height_px, camera.width_px):
            raise ValueError(
                f"frame {i} is {frame.shape[1]}x{frame.shape[0]} px, the camera model "
                f"{camera.width_px}x{camera.height_px}"
            )
        grey = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame
        small = grey if scale == 1.0 else cv2.resize(grey, size, interpolation=cv2.INTER_AREA)
        repeated = prev is not None and float(np.mean(cv2.absdiff(small, prev))) < (
            opts.repeated_max_diff
        )
        if prev is not None and not repeated:
            dt = float(frame_t_s[i] - frame_t_s[i - 1])
            got = _pair_rotation(prev, small, camera, scale, opts, lk, min_distance, rng)
            if got is not None and dt > 0:
                rot, inliers, res = got
                rate[i - 1] = np.degrees(_rotvec(rot)) / dt
                n_inl[i - 1] = inliers
                resid[i - 1] = res
        prev = small
        if progress is not None:
            progress(i + 1, n)
    t_mid = 0.5 * (frame_t_s[:-1] + frame_t_s[1:]) if n > 1 else np.zeros(0)
    flow = SceneFlow(np.asarray(t_mid, dtype=np.float64), rate, n_inl, resid, source)
    logger.info(
        "optic flow of %s: a rotation in %d of %d frame pairs", source or "the video",
        int(flow.measured.sum()), pairs,
    )  # fmt: skip
    return flow


def _pair_rotation(
    prev: np.ndarray,
    cur: np.ndarray,
    camera: CameraModel,
    scale: float,
    opts: FlowOptions,
    lk: dict[str, object],
    min_distance: float,
    rng: np.random.Generator,
) -> tuple[np.ndarray, int, float] | None:
    """``(camera_prev_from_camera_cur, inliers, residual_deg)`` of one pair, or None."""
    pts = cv2.goodFeaturesToTrack(
        prev, maxCorners=opts.max_features, qualityLevel=0.01, minDistance=min_distance
    )
    if pts is None or len(pts) < opts.min_inliers:
        return None
    nxt, status, _ = cv2.calcOpticalFlowPyrLK(prev, cur, pts, None, **lk)  # type: ignore[call-overload]
    back, status_b, _ = cv2.calcOpticalFlowPyrLK(cur, prev, nxt, None, **lk)  # type: ignore[call-overload]
    fb = np.linalg.norm((back - pts).reshape(-1, 2), axis=1)
    ok = (status.ravel() == 1) & (status_b.ravel() == 1) & (fb <= opts.max_back_error_px)
    if ok.sum() < opts.min_inliers:
        return None
    # downscaled pixel centres back to the recorded image's pixel coordinates
    a_px = (pts.reshape(-1, 2)[ok] + 0.5) / scale - 0.5
    b_px = (nxt.reshape(-1, 2)[ok] + 0.5) / scale - 0.5
    rays_a = camera.pixels_to_rays(a_px)
    rays_b = camera.pixels_to_rays(b_px)
    good = np.isfinite(rays_a).all(axis=1) & np.isfinite(rays_b).all(axis=1)
    if good.sum() < opts.min_inliers:
        return None
    rays_a, rays_b = rays_a[good], rays_b[good]
    rot, inliers = robust_rotation(
        rays_a, rays_b, opts.max_residual_deg, opts.ransac_iterations, rng
    )
    if inliers.sum() < opts.min_inliers:
        return None
    cos = np.clip(_cos_to(rays_a[inliers], rays_b[inliers], rot), -1.0, 1.0)
    res_deg = np.degrees(np.arccos(cos))
    return rot, int(inliers.sum()), float(np.sqrt(np.mean(res_deg**2)))
