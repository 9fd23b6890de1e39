"""Head pose per scene-video frame from the AprilTags on the table, and at each gaze sample.

Stages, each on arrays:

1. :func:`detect_tags`: OpenCV's ArUco detector (``cv2.aruco.ArucoDetector`` with the
   layout's AprilTag dictionary) on the frame as recorded (distorted), sub-pixel corners.
2. :func:`estimate_pose`: the detected corners of every known tag are undistorted with the
   camera model and go into one ``solvePnP`` (IPPE, the planar solver, for one tag or
   many: all corners lie on z = 0), refined with Levenberg-Marquardt. A pose whose RMS
   reprojection error exceeds a gate is refused; with several tags, each tag is first
   left out in turn and the best subset kept (a misread or occluded tag). With one tag IPPE's
   two mirror solutions can be close; the one nearer the previous frame's rotation wins.
3. Frames without a tag pose are posed from the table's texture
   (:mod:`perception.gaze3d.table_tracking`): a map of the table's features that every
   tag-posed frame lends its view to; a tracked pose that fails its gates is dropped.
4. :func:`poses_at`: the pose at each gaze timestamp, translation linear and rotation
   SLERP between the two frames around it; frames without a pose are bridged only when
   the run of missing frames is at most ``max_gap_frames``, else the samples are dropped
   (and counted).

Frames and names: ``table_from_camera`` is a 4x4 rigid transform taking scene-camera
points (x right, y down, z forward, metres) to the table frame (z up, the table top at
z = 0).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from perception.gaze3d.markers import TagLayout
from perception.gaze3d.table_tracking import TableTracker, TrackingOptions
from perception.geometry.camera import CameraModel

logger = logging.getLogger(__name__)

#: Default gate on a frame's RMS reprojection error, pixels of the scene video.
DEFAULT_MAX_REPROJ_PX = 2.0
#: Default longest run of frames without a tag pose that interpolation bridges.
DEFAULT_MAX_GAP_FRAMES = 3

#: Tag-posed frames lend their view to the table map at most every this many frames.
MAP_EVERY_FRAMES = 3
#: A frame is tracked from the last pose carried on if it is at most this many frames old.
PREDICT_MAX_FRAMES = 10

#: Per-frame status codes of :class:`FramePoses`: a tag pose, no known tag seen (and no
#: tracked pose), tags seen but refused by the reprojection gate (and no tracked pose),
#: a pose tracked from the table's texture.
POSE_OK, NO_TAGS, REJECTED, TRACKED = 0, 1, 2, 3
STATUS_NAMES = {
    POSE_OK: "tag pose",
    NO_TAGS: "no known tag",
    REJECTED: "reprojection gate",
    TRACKED: "tracked",
}


@dataclass(frozen=True)
class DetectedTags:
    """Known tags found in one frame.

    Attributes:
        ids: shape ``(K,)``.
        corners_px: shape ``(K, 4, 2)``, distorted pixels, OpenCV's corner order.
    """

    ids: np.ndarray
    corners_px: np.ndarray


@dataclass(frozen=True)
class PoseEstimate:
    """One frame's pose.

    Attributes:
        table_from_camera: shape ``(4, 4)``.
        reproj_px: RMS reprojection error of the tags used, pixels (undistorted image).
        n_tags: tags used in the fit.
    """

    table_from_camera: np.ndarray
    reproj_px: float
    n_tags: int


@dataclass(frozen=True)
class FramePoses:
    """Poses of every frame of a scene video.

    Attributes:
        t_s: frame times, shape ``(F,)``, seconds (the gaze samples' clock).
        table_from_camera: shape ``(F, 4, 4)``, NaN where the frame has no pose.
        n_tags_seen: known tags detected, shape ``(F,)``.
        n_tags_used: tags in the accepted fit, shape ``(F,)`` (0 without a pose).
        reproj_px: RMS reprojection error of the fit (tags or tracked), shape ``(F,)``
            (NaN: no fit).
        status: ``POSE_OK``, ``NO_TAGS``, ``REJECTED`` or ``TRACKED`` per frame,
            shape ``(F,)``.
        n_inliers: table-texture matches of a tracked pose, shape ``(F,)`` (0 for the
            other frames); None: no tracking was run.
    """

    t_s: np.ndarray
    table_from_camera: np.ndarray
    n_tags_seen: np.ndarray
    n_tags_used: np.ndarray
    reproj_px: np.ndarray
    status: np.ndarray
    n_inliers: np.ndarray | None = None

    @property
    def has_pose(self) -> np.ndarray:
        """Frames with an accepted pose (tags or tracked), shape ``(F,)``."""
        return np.asarray((self.status == POSE_OK) | (self.status == TRACKED))

    @property
    def has_tag_pose(self) -> np.ndarray:
        """Frames posed by the tags, shape ``(F,)``."""
        return np.asarray(self.status == POSE_OK)

    @property
    def inliers(self) -> np.ndarray:
        """``n_inliers``, zeros when no tracking was run, shape ``(F,)``."""
        if self.n_inliers is None:
            return np.zeros(self.status.shape[0], dtype=np.int64)
        return self.n_inliers


@dataclass(frozen=True)
class GazePoses:
    """The head pose at each gaze sample.

    Attributes:
        table_from_camera: shape ``(N, 4, 4)``, NaN where no pose.
        valid: shape ``(N,)``: a pose was found.
        bridged: shape ``(N,)``: the pose was interpolated across frames without one.
        source: shape ``(N,)`` strings: ``"tags"``, ``"tracked"`` (a frame around the
            sample was posed from the table's texture), ``"bridged"``, ``"slam"`` or
            ``"none"``.
        frame_index: the nearest frame, shape ``(N,)`` (-1 outside the video).
        gap_frames: frames without a pose between the two used, shape ``(N,)``.
    """

    table_from_camera: np.ndarray
    valid: np.ndarray
    bridged: np.ndarray
    source: np.ndarray
    frame_index: np.ndarray
    gap_frames: np.ndarray


def make_detector(layout: TagLayout) -> cv2.aruco.ArucoDetector:
    """An ArUco detector for the layout's tag family, with sub-pixel corner refinement."""
    dictionary = cv2.aruco.getPredefinedDictionary(layout.dictionary)
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.cornerRefinementWinSize = 3
    params.cornerRefinementMaxIterations = 50
    params.cornerRefinementMinAccuracy = 0.01
    return cv2.aruco.ArucoDetector(dictionary, params)


def detect_tags(
    image: np.ndarray, layout: TagLayout, detector: cv2.aruco.ArucoDetector | None = None
) -> DetectedTags:
    """Find the layout's tags in one frame.

    Args:
        image: shape ``(H, W)`` grey or ``(H, W, 3)`` BGR, uint8, as recorded (distorted).
        layout: the tags on the table; ids not in it are ignored.
        detector: a reusable :func:`make_detector` (made here if None).

    Returns:
        the known tags found, each id once (a duplicate detection keeps the larger one).
    """
    det = detector if detector is not None else make_detector(layout)
    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    corners, ids, _ = det.detectMarkers(gray)
    if ids is None or len(ids) == 0:
        return DetectedTags(np.zeros(0, dtype=np.int64), np.zeros((0, 4, 2)))
    found: dict[int, np.ndarray] = {}
    known = set(layout.ids.tolist())
    for raw_id, c in zip(ids.reshape(-1).tolist(), corners, strict=True):
        tag_id = int(raw_id)
        pts = np.asarray(c, dtype=np.float64).reshape(4, 2)
        if tag_id not in known:
            continue
        if tag_id in found and _area(found[tag_id]) >= _area(pts):
            continue
        found[tag_id] = pts
    order = sorted(found)
    return DetectedTags(
        np.array(order, dtype=np.int64),
        np.stack([found[i] for i in order]) if order else np.zeros((0, 4, 2)),
    )


def _area(quad: np.ndarray) -> float:
    x, y = quad[:, 0], quad[:, 1]
    return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2)


def _to_matrix(rvec: np.ndarray, tvec: np.ndarray) -> np.ndarray:
    """``table_from_camera`` from solvePnP's camera-from-table ``rvec, tvec``."""
    rot, _ = cv2.Rodrigues(rvec)
    out = np.eye(4)
    out[:3, :3] = rot.T
    out[:3, 3] = -rot.T @ np.asarray(tvec, dtype=np.float64).reshape(3)
    return out


def _rms(
    obj: np.ndarray, img: np.ndarray, k: np.ndarray, rvec: np.ndarray, tvec: np.ndarray
) -> float:
    proj, _ = cv2.projectPoints(obj, rvec, tvec, k, None)
    return float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - img) ** 2, axis=1))))


def _fit(
    obj: np.ndarray, img: np.ndarray, k: np.ndarray, previous: np.ndarray | None
) -> tuple[np.ndarray, float] | None:
    """IPPE + LM on planar points; None if no solution has the camera above the table."""
    result = cv2.solvePnPGeneric(obj, img, k, None, flags=cv2.SOLVEPNP_IPPE)
    n, rvecs, tvecs = int(result[0]), result[1], result[2]
    cands: list[tuple[float, np.ndarray, np.ndarray]] = []
    for r, t in zip(rvecs[:n], tvecs[:n], strict=True):
        r, t = cv2.solvePnPRefineLM(obj, img, k, None, r.copy(), t.copy())
        pose = _to_matrix(r, t)
        if pose[2, 3] <= 0:  # the camera below the table top: the mirror solution
            continue
        cands.append((_rms(obj, img, k, r, t), r, t))
    if not cands:
        return None
    cands.sort(key=lambda c: c[0])
    best = cands[0]
    if previous is not None and len(cands) > 1 and cands[1][0] < 1.5 * max(best[0], 1e-3):
        # ambiguous (a lone tag seen nearly head-on): keep the one nearer the last pose
        prev_rot = Rotation.from_matrix(previous[:3, :3])

        def turn(c: tuple[float, np.ndarray, np.ndarray]) -> float:
            rot = Rotation.from_matrix(_to_matrix(c[1], c[2])[:3, :3])
            return float((rot * prev_rot.inv()).magnitude())

        best = min(cands[:2], key=turn)
    return _to_matrix(best[1], best[2]), best[0]


def estimate_pose(
    tags: DetectedTags,
    layout: TagLayout,
    camera: CameraModel,
    max_reproj_px: float = DEFAULT_MAX_REPROJ_PX,
    previous: np.ndarray | None = None,
) -> PoseEstimate | None:
    """One ``solvePnP`` over all visible known tags' corners.

    Args:
        tags: the frame's detections.
        layout: the tags' corners in the table frame.
        camera: the scene camera (corners are undistorted with it first).
        max_reproj_px: gate on the RMS reprojection error, pixels.
        previous: the last frame's ``table_from_camera`` (4, 4), to break a single tag's
            two-fold ambiguity; None if unknown.

    Returns:
        the pose, or None when no tag is seen or every fit fails the gate.
    """
    if tags.ids.shape[0] == 0:
        return None
    k = camera.camera_matrix
    und = camera.undistort_px(tags.corners_px.reshape(-1, 2)).reshape(-1, 4, 2)
    keep = [i for i in range(tags.ids.shape[0]) if np.all(np.isfinite(und[i]))]

    def fit(subset: list[int]) -> tuple[np.ndarray, float] | None:
        obj = np.concatenate([layout.corners_of(int(tags.ids[i])) for i in subset])
        img = np.concatenate([und[i] for i in subset])
        return _fit(obj, img, k, previous)

    best = fit(keep) if keep else None
    while keep:
        if best is not None and best[1] <= max_reproj_px:
            return PoseEstimate(best[0], best[1], len(keep))
        if len(keep) < 2:
            return None
        # a misread or occluded tag: leave each tag out in turn, keep the best subset
        trials = []
        for drop in range(len(keep)):
            subset = keep[:drop] + keep[drop + 1 :]
            trials.append((fit(subset), subset))
        usable = [(f, sub) for f, sub in trials if f is not None]
        if not usable:
            return None
        best, keep = min(usable, key=lambda fs: fs[0][1])
    return None


def estimate_frame_poses(
    frames: Iterable[np.ndarray],
    frame_t_s: np.ndarray,
    layout: TagLayout,
    camera: CameraModel,
    max_reproj_px: float = DEFAULT_MAX_REPROJ_PX,
    progress: Callable[[int, int], None] | None = None,
    tracking: TrackingOptions | None = None,
) -> FramePoses:
    """The pose of every frame: from the tags, else tracked on the table's texture.

    Args:
        frames: the frames in order, each ``(H, W)`` grey or ``(H, W, 3)`` BGR uint8.
        frame_t_s: each frame's time, shape ``(F,)``, seconds.
        layout: the tags on the table.
        camera: the scene camera at the frames' resolution.
        max_reproj_px: gate on a frame's RMS reprojection error, pixels.
        progress: called with ``(frames done, total)``.
        tracking: the gates of the table tracking; None: tag poses only.

    Returns:
        per-frame poses (exactly ``F`` frames are consumed from ``frames``).
    """
    n = int(frame_t_s.shape[0])
    poses = np.full((n, 4, 4), np.nan)
    seen = np.zeros(n, dtype=np.int64)
    used = np.zeros(n, dtype=np.int64)
    reproj = np.full(n, np.nan)
    status = np.full(n, NO_TAGS, dtype=np.int64)
    inliers = np.zeros(n, dtype=np.int64)
    detector = make_detector(layout)
    tracker = TableTracker(layout, camera, tracking) if tracking is not None else None
    previous: np.ndarray | None = None
    last_map_frame, last_posed = -(10**9), -1
    done = 0
    for i, frame in enumerate(frames):
        if i >= n:
            break
        tags = detect_tags(frame, layout, detector)
        seen[i] = tags.ids.shape[0]
        est = estimate_pose(tags, layout, camera, max_reproj_px, previous)
        if est is not None:
            poses[i] = est.table_from_camera
            used[i], reproj[i], status[i] = est.n_tags, est.reproj_px, POSE_OK
            previous = est.table_from_camera
            if tracker is not None and i - last_map_frame >= MAP_EVERY_FRAMES:
                tracker.add_view(frame, est.table_from_camera, anchored=True)
                last_map_frame = i
        else:
            if seen[i] > 0:
                status[i] = REJECTED
            if tracker is not None:
                last = None
                if last_posed >= 0:
                    last = (poses[last_posed], float(frame_t_s[i] - frame_t_s[last_posed]))
                tracked = tracker.track(frame, _predict(poses, i), last=last)
                if tracked is not None:
                    poses[i] = tracked.table_from_camera
                    reproj[i], status[i] = tracked.reproj_px, TRACKED
                    inliers[i] = tracked.n_inliers
                    previous = tracked.table_from_camera
        if np.isfinite(poses[i, 0, 0]):
            last_posed = i
        done = i + 1
        if progress is not None:
            progress(done, n)
    if done < n:
        raise ValueError(f"{done} frames for {n} timestamps")
    logger.info(
        "head poses: %d of %d frames from tags, %d tracked on the table's texture, %d "
        "without (%d without a known tag, %d refused by the gate)",
        int((status == POSE_OK).sum()),
        n,
        int((status == TRACKED).sum()),
        int(((status == NO_TAGS) | (status == REJECTED)).sum()),
        int((status == NO_TAGS).sum()),
        int((status == REJECTED).sum()),
    )
    return FramePoses(
        np.asarray(frame_t_s, dtype=np.float64),
        poses,
        seen,
        used,
        reproj,
        status,
        inliers if tracker is not None else None,
    )


def _predict(poses: np.ndarray, i: int) -> np.ndarray | None:
    """Frame ``i``'s expected pose: the last two frames' motion carried on, or the last pose.

    Args:
        poses: ``(F, 4, 4)`` ``table_from_camera``, NaN where no pose (yet).
        i: the frame.

    Returns:
        the prediction, or None when no frame of the last :data:`PREDICT_MAX_FRAMES` has
        a pose.
    """
    for j in range(i - 1, max(i - 1 - PREDICT_MAX_FRAMES, -1), -1):
        if np.isfinite(poses[j, 0, 0]):
            if j == i - 1 and i >= 2 and np.isfinite(poses[j - 1, 0, 0]):
                return np.asarray(poses[j] @ (np.linalg.inv(poses[j - 1]) @ poses[j]))
            return np.asarray(poses[j])
    return None


def interpolate_poses(
    t_s: np.ndarray, key_t_s: np.ndarray, key_poses: np.ndarray, a: np.ndarray, b: np.ndarray
) -> np.ndarray:
    """Poses between key poses: rotation SLERPed, translation linear.

    Args:
        t_s: times, shape ``(N,)``, seconds.
        key_t_s: key pose times, shape ``(F,)``.
        key_poses: shape ``(F, 4, 4)`` rigid transforms.
        a: index of the key pose before each time, shape ``(N,)``.
        b: index of the key pose after it, shape ``(N,)`` (``a == b``: that pose).

    Returns:
        shape ``(N, 4, 4)``.
    """
    ta, tb = key_t_s[a], key_t_s[b]
    span = tb - ta
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(span > 0, (t_s - ta) / span, 0.0)
    frac = np.clip(frac, 0.0, 1.0)
    ra = Rotation.from_matrix(key_poses[a, :3, :3])
    rb = Rotation.from_matrix(key_poses[b, :3, :3])
    rel = (rb * ra.inv()).as_rotvec()
    rot = Rotation.from_rotvec(rel * frac[:, None]) * ra
    out = np.tile(np.eye(4), (t_s.shape[0], 1, 1))
    out[:, :3, :3] = rot.as_matrix()
    out[:, :3, 3] = key_poses[a, :3, 3] * (1 - frac[:, None]) + key_poses[b, :3, 3] * frac[:, None]
    return out


def poses_at(
    t_s: np.ndarray, frames: FramePoses, max_gap_frames: int = DEFAULT_MAX_GAP_FRAMES
) -> GazePoses:
    """The head pose at each gaze timestamp from the frames' tag poses.

    Between two frames with a pose, the rotation is SLERPed and the translation linear.
    When frames between them have no pose, the interval is bridged only if at most
    ``max_gap_frames`` frames are missing. Before the first / after the last frame a
    sample takes the edge frame's pose if it is within one frame interval of it.

    Args:
        t_s: gaze sample times, shape ``(N,)``, seconds (the frames' clock).
        frames: the per-frame poses.
        max_gap_frames: longest run of frames without a pose that is bridged (>= 0).

    Returns:
        the pose per sample and how it was found.
    """
    t = np.asarray(t_s, dtype=np.float64)
    n, f = t.shape[0], frames.t_s.shape[0]
    out = np.full((n, 4, 4), np.nan)
    valid = np.zeros(n, dtype=bool)
    bridged = np.zeros(n, dtype=bool)
    gap = np.zeros(n, dtype=np.int64)
    nearest = np.full(n, -1, dtype=np.int64)
    source = np.full(n, "none", dtype=object)
    if f == 0 or n == 0:
        return GazePoses(out, valid, bridged, source.astype(str), nearest, gap)
    ft = frames.t_s
    ok = frames.has_pose
    interval = float(np.median(np.diff(ft))) if f > 1 else 1.0
    idx = np.searchsorted(ft, t, side="right")  # frames[idx-1] <= t < frames[idx]
    lo = idx - 1
    hi = idx
    # nearest frame (for diagnostics)
    lo_c, hi_c = np.clip(lo, 0, f - 1), np.clip(hi, 0, f - 1)
    pick_hi = np.abs(ft[hi_c] - t) < np.abs(t - ft[lo_c])
    near = np.where(pick_hi, hi_c, lo_c)
    inside = (t >= ft[0] - interval) & (t <= ft[-1] + interval)
    nearest[inside] = near[inside]
    # last frame with a pose at or before i, first at or after i
    pos = np.arange(f)
    prev_ok = np.maximum.accumulate(np.where(ok, pos, -1))
    next_ok = np.minimum.accumulate(np.where(ok, pos, f)[::-1])[::-1]
    a = np.where(lo >= 0, prev_ok[np.clip(lo, 0, f - 1)], -1)
    b = np.where(hi < f, next_ok[np.clip(hi, 0, f - 1)], f)
    # edges: before the first frame / after the last one
    before = (lo < 0) & ok[0] & (t >= ft[0] - interval)
    after = (hi >= f) & ok[f - 1] & (t <= ft[f - 1] + interval)
    a = np.where(before, 0, a)
    b = np.where(before, 0, b)
    a = np.where(after, f - 1, a)
    b = np.where(after, f - 1, b)
    both = (a >= 0) & (b < f)
    missing = np.where(both, b - a - 1, 0)
    # a sample exactly on a frame with a pose (a == b) has missing = -1
    use = both & (missing <= max_gap_frames)
    if np.any(use):
        out[use] = interpolate_poses(t[use], ft, frames.table_from_camera, a[use], b[use])
    valid[use] = True
    gap[use] = np.maximum(missing[use], 0)
    bridged[use] = missing[use] > 0
    tracked = frames.status == TRACKED
    by_texture = np.zeros(n, dtype=bool)
    by_texture[use] = tracked[a[use]] | tracked[b[use]]
    source[use] = np.where(bridged[use], "bridged", np.where(by_texture[use], "tracked", "tags"))
    return GazePoses(out, valid, bridged, source.astype(str), nearest, gap)
