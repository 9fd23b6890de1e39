"""Head poses between tag sightings: the table's own texture, anchored by the tags.

The table top is a plane whose frame the tags fix. Every frame with a tag pose lends
its view of the table to a map: ORB keypoints (OpenCV) are cast through the camera
model onto the plane, so each map point has a table position in metres and a
descriptor. A frame without a tag pose is matched against that map (the map points the
last pose predicts in view; the whole map after a look-away), and its pose is the
plane's pose fit to the matches: a RANSAC homography from table metres to undistorted
pixels throws out wrong matches and anything off the plane (objects, hands), then the
inliers go into ``solvePnP`` (IPPE, the planar solver, refined with Levenberg-Marquardt)
with the scale and world frame of the tags already in the map's metres.

Each tracked pose carries its quality (inlier matches, RMS reprojection error of the
inliers, the share of the image the inliers span). A frame whose pose fails a gate
(too few inliers, too large an error, inliers bunched in a corner) gets no pose: it is
dropped, never guessed. Frames tracked well extend the map where it has no point yet,
so the head may turn to parts of the table no tag-posed frame showed; points from tag
frames are never replaced by tracked ones, and their positions are averaged over the
tag frames that see them.

Why a map of table features rather than frame-to-frame optical flow: the map is matched
afresh in every frame, so errors do not chain from frame to frame while the view stays
on mapped texture, and after a look-away (no table in view) the first frame back is
posed against the map without any tag. Measured on the rendered recordings of
``benchmarks/bench_gaze3d.py`` (see the guide, docs/guide/gaze3d.md).

Frames and names as in :mod:`perception.gaze3d.head_pose`: ``table_from_camera`` takes
scene-camera points (x right, y down, z forward, metres) to the table frame (z up).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from perception.gaze3d.markers import TagLayout
from perception.geometry.camera import CameraModel
from perception.geometry.raycast import cast_to_table

logger = logging.getLogger(__name__)

#: Default gate: fewest inlier matches of a tracked pose.
DEFAULT_MIN_INLIERS = 40
#: Default gate: largest RMS reprojection error of a tracked pose's inliers, pixels.
DEFAULT_MAX_TRACK_REPROJ_PX = 2.0
#: Default gate: smallest share of the image's area the inliers' bounding box spans.
DEFAULT_MIN_SPREAD = 0.04
#: Frames are tracked at this width at most (larger videos are scaled down for it), pixels.
TRACK_MAX_WIDTH_PX = 800
#: After a look-away: the frame's strongest keypoints matched against ...
GLOBAL_QUERY = 600
#: ... the map's points seen in the most tag frames.
GLOBAL_MAP = 4000
#: ... one per square of this side, metres.
GLOBAL_CELL_M = 0.02
#: Guided matching: each keypoint is compared with this many map points projected nearest.
GUIDED_K = 12
#: A tracked pose is fit to the tag-fixed inliers alone when it has at least this many.
MIN_ANCHORED_FIT = 30
#: A tracked frame extends the map only when fewer of its inliers than this were fixed by tags.
GROW_BELOW = 60
#: A tracked camera may have moved at most this far from the last pose, plus ...
MAX_STEP_M = 0.03
#: ... this speed times the time since it, metres per second.
MAX_HEAD_SPEED_M_S = 1.0
#: Map resolution: one point per cell of this size on the table, metres.
CELL_M = 0.004


@dataclass(frozen=True)
class TrackingOptions:
    """Gates and effort of the table tracking.

    Attributes:
        min_inliers: fewest inlier matches for a tracked pose.
        max_reproj_px: largest RMS reprojection error of the inliers, pixels of the video.
        min_spread: smallest share of the image the inliers' bounding box covers.
        n_features: ORB keypoints detected per frame.
    """

    min_inliers: int = DEFAULT_MIN_INLIERS
    max_reproj_px: float = DEFAULT_MAX_TRACK_REPROJ_PX
    min_spread: float = DEFAULT_MIN_SPREAD
    n_features: int = 1500


@dataclass(frozen=True)
class TrackedPose:
    """One frame's pose from the table's texture.

    Attributes:
        table_from_camera: shape ``(4, 4)``.
        n_inliers: matches consistent with the pose.
        n_matches: map matches tried.
        reproj_px: RMS reprojection error of the inliers, pixels of the video.
        spread: share of the image the inliers' bounding box covers.
    """

    table_from_camera: np.ndarray
    n_inliers: int
    n_matches: int
    reproj_px: float
    spread: float


class TableTracker:
    """A map of the table's texture, grown from posed frames and matched by the others.

    Args:
        layout: the tags (their table area bounds the map).
        camera: the scene camera at the video's resolution.
        options: the gates.
    """

    def __init__(
        self, layout: TagLayout, camera: CameraModel, options: TrackingOptions | None = None
    ) -> None:
        self.options = options or TrackingOptions()
        self.layout = layout
        self._scale = min(1.0, TRACK_MAX_WIDTH_PX / camera.width_px)
        self.camera = camera if self._scale == 1.0 else camera.scaled(self._scale)
        self._k = self.camera.camera_matrix
        self._orb = cv2.ORB.create(
            nfeatures=self.options.n_features, scaleFactor=1.2, nlevels=6, fastThreshold=8
        )
        self._matcher = cv2.BFMatcher(cv2.NORM_HAMMING)
        self._xy = np.zeros((0, 2))
        self._desc = np.zeros((0, 32), dtype=np.uint8)
        self._n_obs = np.zeros(0, dtype=np.int64)
        self._anchored = np.zeros(0, dtype=bool)
        lo, hi = layout.extent_xy_m()
        self._lo, self._hi = lo, hi
        shape = np.ceil((hi - lo) / CELL_M).astype(int) + 1
        #: map point of each table cell (-1: none), cells of ``CELL_M`` from ``lo``
        self._grid = np.full((int(shape[0]), int(shape[1])), -1, dtype=np.int64)
        self._sample: tuple[int, np.ndarray] | None = None
        #: inliers of the last tracked pose that tag frames fixed
        self.last_anchored_inliers = 0

    @property
    def n_points(self) -> int:
        """Points in the map."""
        return int(self._xy.shape[0])

    def _features(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Keypoints as undistorted pixels ``(K, 2)`` (tracking scale), descriptors, responses."""
        gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        if self._scale != 1.0:
            size = (self.camera.width_px, self.camera.height_px)
            gray = cv2.resize(gray, size, interpolation=cv2.INTER_AREA)
        kps, desc = self._orb.detectAndCompute(gray, None)
        if desc is None or not kps:
            return np.zeros((0, 2)), np.zeros((0, 32), dtype=np.uint8), np.zeros(0)
        px = np.array([k.pt for k in kps], dtype=np.float64)
        response = np.array([k.response for k in kps], dtype=np.float64)
        und = self.camera.undistort_px(px)
        ok = np.all(np.isfinite(und), axis=1)
        return und[ok], desc[ok], response[ok]

    def _cast(self, und_px: np.ndarray, table_from_camera: np.ndarray) -> np.ndarray:
        """Table points of undistorted pixels under a pose, ``(K, 2)``; NaN off the table."""
        h = np.column_stack([und_px, np.ones(und_px.shape[0])])
        rays = h @ np.linalg.inv(self._k).T
        hits = cast_to_table(rays, table_from_camera)
        xy = hits.table_xy_m
        inside = np.all((xy >= self._lo) & (xy <= self._hi), axis=1)
        return np.where(inside[:, None], xy, np.nan)

    def add_view(self, image: np.ndarray, table_from_camera: np.ndarray, anchored: bool) -> int:
        """Lend a posed frame's view of the table to the map.

        Args:
            image: the frame, ``(H, W)`` grey or ``(H, W, 3)`` BGR uint8, as recorded.
            table_from_camera: its pose, shape ``(4, 4)``.
            anchored: the pose is from the tags (else tracked): only tag poses move
                existing points (a running mean); tracked poses only fill empty cells.

        Returns:
            points added.
        """
        und, desc, _ = self._features(image)
        return self._add(und, desc, table_from_camera, anchored)

    def _add(self, und: np.ndarray, desc: np.ndarray, pose: np.ndarray, anchored: bool) -> int:
        if und.shape[0] == 0:
            return 0
        xy = self._cast(und, pose)
        ok = np.flatnonzero(np.all(np.isfinite(xy), axis=1))
        cells = np.floor((xy[ok] - self._lo) / CELL_M).astype(np.int64)
        cells = np.clip(cells, 0, np.array(self._grid.shape) - 1)
        flat = cells[:, 0] * self._grid.shape[1] + cells[:, 1]
        # one keypoint per cell: the first (ORB's strongest come first)
        flat, first = np.unique(flat, return_index=True)
        j = ok[first]
        at = self._grid.reshape(-1)[flat]
        if anchored:
            old = at >= 0
            seen = at[old]
            ja = j[old]
            # a tag-fixed point seen again from a tag pose: average its position
            again = self._anchored[seen]
            dist = _POPCOUNT[np.bitwise_xor(self._desc[seen], desc[ja])].sum(axis=1)
            near = np.linalg.norm(self._xy[seen] - xy[ja], axis=1) < CELL_M
            avg = again & (dist < 40) & near
            pts, n = seen[avg], self._n_obs[seen[avg]]
            self._xy[pts] = (self._xy[pts] * n[:, None] + xy[ja[avg]]) / (n[:, None] + 1)
            self._n_obs[pts] = n + 1
            # a tag pose replaces a point a tracked pose placed
            swap = ~again
            pts = seen[swap]
            self._xy[pts], self._desc[pts] = xy[ja[swap]], desc[ja[swap]]
            self._anchored[pts], self._n_obs[pts] = True, 1
        fresh = at < 0
        n_new = int(fresh.sum())
        if n_new:
            start = self._xy.shape[0]
            self._grid.reshape(-1)[flat[fresh]] = np.arange(start, start + n_new)
            self._xy = np.vstack([self._xy, xy[j[fresh]]])
            self._desc = np.vstack([self._desc, desc[j[fresh]]])
            self._n_obs = np.concatenate([self._n_obs, np.ones(n_new, dtype=np.int64)])
            self._anchored = np.concatenate([self._anchored, np.full(n_new, anchored)])
        return n_new

    def track(
        self,
        image: np.ndarray,
        predicted: np.ndarray | None,
        grow: bool = True,
        last: tuple[np.ndarray, float] | None = None,
    ) -> TrackedPose | None:
        """The pose of a frame without a tag pose, or None when it cannot be trusted.

        Args:
            image: the frame, ``(H, W)`` grey or ``(H, W, 3)`` BGR uint8, as recorded.
            predicted: the expected ``table_from_camera`` (4, 4) (the last poses carried
                on): map points are matched near where it projects them; None (or no
                pose found near it): the frame is matched against a sample of the whole
                map.
            grow: add the frame's unmapped texture to the map when the pose is good.
            last: the last frame's pose with any pose ``(4, 4)`` and the seconds since:
                a pose whose camera moved farther than a head can in that time is
                refused.

        Returns:
            the pose and its quality, or None (too few consistent matches, or a gate
            failed).
        """
        if self.n_points < self.options.min_inliers:
            return None
        und, desc, response = self._features(image)
        if und.shape[0] < self.options.min_inliers:
            return None
        result = None
        if predicted is not None:
            for radius_px in (24.0, 80.0):
                pairs = self._guided_matches(und, desc, predicted, radius_px * self._scale)
                result = self._solve(und, pairs, predicted)
                if result is not None:
                    break
        if result is None:
            result = self._solve(und, self._global_matches(desc, response), None)
        if result is None:
            return None
        if last is not None:
            moved_m = float(np.linalg.norm(result.table_from_camera[:3, 3] - last[0][:3, 3]))
            if moved_m > MAX_STEP_M + MAX_HEAD_SPEED_M_S * max(last[1], 0.0):
                return None
        if (
            grow
            and self.last_anchored_inliers < GROW_BELOW
            and result.n_inliers >= 2 * self.options.min_inliers
            and result.reproj_px <= 0.75 * self.options.max_reproj_px
        ):
            # the view reaches texture the tag frames did not map: map it
            self._add(und, desc, result.table_from_camera, anchored=False)
        return result

    def _project(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Map points the pose sees, and their undistorted pixels ``(M, 2)``."""
        cam_from_table = np.linalg.inv(pose)
        p = self._xy @ cam_from_table[:3, :2].T + cam_from_table[:3, 3]
        front = p[:, 2] > 0.05
        with np.errstate(invalid="ignore", divide="ignore"):
            uv = (p @ self._k.T)[:, :2] / p[:, 2:3]
        w, h = self.camera.width_px, self.camera.height_px
        m = 0.1
        inside = (
            front
            & (uv[:, 0] > -m * w)
            & (uv[:, 0] < (1 + m) * w)
            & (uv[:, 1] > -m * h)
            & (uv[:, 1] < (1 + m) * h)
        )
        idx = np.flatnonzero(inside)
        return idx, uv[idx]

    def _guided_matches(
        self, und: np.ndarray, desc: np.ndarray, pose: np.ndarray, radius_px: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Each keypoint's best map point among those projected within ``radius_px``."""
        idx, uv = self._project(pose)
        if idx.shape[0] == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        k = min(GUIDED_K, idx.shape[0])
        near_px, nearest = cKDTree(uv).query(und, k=k, distance_upper_bound=radius_px)
        near_px, nearest = near_px.reshape(und.shape[0], k), nearest.reshape(und.shape[0], k)
        found = np.isfinite(near_px)
        cand = idx[np.where(found, nearest, 0)]  # (K, k) map indices
        xor = np.bitwise_xor(desc[:, None, :], self._desc[cand])
        dist = _POPCOUNT[xor].sum(axis=2, dtype=np.int64)
        dist[~found] = 10**6
        order = np.argsort(dist, axis=1)[:, :2]
        rows = np.arange(und.shape[0])
        best, second = (
            dist[rows, order[:, 0]],
            (dist[rows, order[:, 1]] if k > 1 else np.full(und.shape[0], 10**6)),
        )
        keep = (best <= 64) & (best < 0.9 * second)
        return rows[keep], cand[rows[keep], order[keep, 0]]

    def _global_matches(
        self, desc: np.ndarray, response: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Matches against a sample of the map spread over the table (after a look-away).

        The frame's strongest keypoints against one point per ``GLOBAL_CELL_M`` square of
        the table, the one seen in the most tag frames, and the map's most often seen
        points (a brute-force Hamming match, ratio test): a bounded cost whatever the
        map's size, wherever the head comes back to.
        """
        n_query = min(desc.shape[0], GLOBAL_QUERY)
        query = np.argsort(-response)[:n_query]
        sample = self._spread_sample()
        pairs = self._matcher.knnMatch(desc[query], self._desc[sample], k=2)
        q, t = [], []
        for pair in pairs:
            if len(pair) == 2 and pair[0].distance < 0.8 * pair[1].distance:
                q.append(pair[0].queryIdx)
                t.append(pair[0].trainIdx)
        return query[np.asarray(q, dtype=np.int64)], sample[np.asarray(t, dtype=np.int64)]

    def _spread_sample(self) -> np.ndarray:
        """Map points to match after a look-away, indices.

        One per coarse square of the table (the most often seen), and the points seen in
        the most tag frames: :data:`GLOBAL_MAP` at most.
        """
        if self._sample is not None and self._sample[0] == self.n_points:
            return self._sample[1]
        coarse = np.floor((self._xy - self._lo) / GLOBAL_CELL_M).astype(np.int64)
        key = coarse[:, 0] * (int(coarse[:, 1].max()) + 1) + coarse[:, 1]
        order = np.lexsort((-self._n_obs, ~self._anchored, key))
        first = np.ones(order.shape[0], dtype=bool)
        first[1:] = key[order[1:]] != key[order[:-1]]
        picked = order[first]
        rank = np.lexsort((-self._n_obs[picked], ~self._anchored[picked]))
        picked = picked[rank[: GLOBAL_MAP // 2]]  # the best-seen squares
        # and the points seen in the most tag frames, wherever they are
        best = np.lexsort((-self._n_obs, ~self._anchored))[: GLOBAL_MAP // 2]
        sample = np.union1d(picked, best)
        self._sample = (self.n_points, sample)
        return sample

    def _solve(
        self,
        und: np.ndarray,
        pairs: tuple[np.ndarray, np.ndarray],
        predicted: np.ndarray | None,
    ) -> TrackedPose | None:
        opts = self.options
        q, t = pairs
        n_matches = int(q.shape[0])
        if n_matches < opts.min_inliers:
            return None
        img = und[q]
        obj_xy = self._xy[t]
        gate_px = opts.max_reproj_px * self._scale  # tracking-scale pixels
        hom, mask = cv2.findHomography(obj_xy, img, cv2.RANSAC, 2.0 * gate_px)
        if hom is None or mask is None:
            return None
        inl = mask.reshape(-1).astype(bool)
        if int(inl.sum()) < opts.min_inliers:
            return None
        obj = np.column_stack([obj_xy, np.zeros(obj_xy.shape[0])])
        pose = self._pnp(obj[inl], img[inl], predicted)
        if pose is None:
            return None
        # re-select the inliers under the pose, refit
        rvec, tvec = pose
        anchored = self._anchored[t]
        for _ in range(2):
            proj, _ = cv2.projectPoints(obj, rvec, tvec, self._k, None)
            err = np.linalg.norm(proj.reshape(-1, 2) - img, axis=1)
            inl = err < 1.5 * gate_px
            if int(inl.sum()) < opts.min_inliers:
                return None
            # enough points fixed by tag poses: fit to those alone (no drift from
            # points placed by tracked poses)
            fit = inl & anchored if int((inl & anchored).sum()) >= MIN_ANCHORED_FIT else inl
            rvec, tvec = cv2.solvePnPRefineLM(obj[fit], img[fit], self._k, None, rvec, tvec)
        self.last_anchored_inliers = int((inl & anchored).sum())
        proj, _ = cv2.projectPoints(obj[inl], rvec, tvec, self._k, None)
        rms = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - img[inl]) ** 2, axis=1))))
        lo, hi = img[inl].min(axis=0), img[inl].max(axis=0)
        spread = float(np.prod(hi - lo) / (self.camera.width_px * self.camera.height_px))
        n_in = int(inl.sum())
        table_from_camera = _to_matrix(rvec, tvec)
        reproj_video_px = rms / self._scale
        if (
            n_in < opts.min_inliers
            or reproj_video_px > opts.max_reproj_px
            or spread < opts.min_spread
            or table_from_camera[2, 3] <= 0
        ):
            return None
        return TrackedPose(table_from_camera, n_in, n_matches, reproj_video_px, spread)

    def _pnp(
        self, obj: np.ndarray, img: np.ndarray, predicted: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray] | None:
        result = cv2.solvePnPGeneric(obj, img, self._k, None, flags=cv2.SOLVEPNP_IPPE)
        n, rvecs, tvecs = int(result[0]), result[1], result[2]
        best: tuple[float, np.ndarray, np.ndarray] | None = None
        for r, t in zip(rvecs[:n], tvecs[:n], strict=True):
            r, t = cv2.solvePnPRefineLM(obj, img, self._k, None, r.copy(), t.copy())
            pose = _to_matrix(r, t)
            if pose[2, 3] <= 0:
                continue
            proj, _ = cv2.projectPoints(obj, r, t, self._k, None)
            score = float(np.mean(np.sum((proj.reshape(-1, 2) - img) ** 2, axis=1)))
            if predicted is not None:
                turn = (
                    Rotation.from_matrix(pose[:3, :3])
                    * Rotation.from_matrix(predicted[:3, :3]).inv()
                ).magnitude()
                score += 10.0 * float(turn)
            if best is None or score < best[0]:
                best = (score, r, t)
        if best is None:
            return None
        return best[1], best[2]


#: Set bits of every byte value.
_POPCOUNT = np.array([bin(i).count("1") for i in range(256)], dtype=np.uint8)


def _to_matrix(rvec: np.ndarray, tvec: np.ndarray) -> np.ndarray:
    rot, _ = cv2.Rodrigues(rvec)
    out = np.eye(4)
    out[:3, :3] = rot.T
    out[:3, 3] = -rot.T @ np.asarray(tvec, dtype=np.float64).reshape(3)
    return out
