"""Scene-camera gaze + scene video + tags on the table -> gaze points in the table frame.

The chain of :mod:`perception.gaze3d.head_pose` and :mod:`perception.geometry.raycast`:
a pose per video frame from the tags, the pose at each gaze sample (SLERP between frames, short gaps
bridged, optionally a SLAM trajectory where the tags are out of view), each gaze ray cast
onto the table plane, and only the hits on the table kept (the markers file's outline,
or a margin around the tags). Every sample gets a diagnostic row: tags seen in its
frame, the fit's reprojection error, how its pose was found, and why it was dropped.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from perception.errors import InputFileError
from perception.gaze3d.head_pose import (
    DEFAULT_MAX_GAP_FRAMES,
    DEFAULT_MAX_REPROJ_PX,
    NO_TAGS,
    REJECTED,
    TRACKED,
    FramePoses,
    GazePoses,
    estimate_frame_poses,
    poses_at,
)
from perception.gaze3d.markers import TagLayout
from perception.gaze3d.scene_video import SceneVideo
from perception.gaze3d.slam_poses import SlamTrajectory, fill_from_slam
from perception.gaze3d.table_tracking import TrackingOptions
from perception.geometry.camera import CameraModel
from perception.geometry.raycast import cast_to_table

logger = logging.getLogger(__name__)

#: Why a sample has no table point (diagnostics ``status`` column).
STATUSES = ("placed", "off table", "ray misses the table", "no head pose", "no gaze ray")

#: Name of the per-sample diagnostics file in a demo folder.
DIAGNOSTICS_FILE = "gaze_table_diagnostics.csv"


@dataclass(frozen=True)
class GazeOnTableOptions:
    """Settings of the mapping.

    Attributes:
        max_gap_frames: longest run of frames without a pose that is bridged.
        max_reproj_px: gate on a frame's RMS reprojection error (pixels of the video).
        tracking: gates of the poses tracked on the table's texture between tag
            sightings; None: tag poses only.
    """

    max_gap_frames: int = DEFAULT_MAX_GAP_FRAMES
    max_reproj_px: float = DEFAULT_MAX_REPROJ_PX
    tracking: TrackingOptions | None = field(default_factory=TrackingOptions)


@dataclass(frozen=True)
class TableGaze:
    """Gaze samples mapped to the table.

    Attributes:
        t_s: sample times, shape ``(N,)``, seconds.
        table_xy_m: shape ``(N, 2)``, metres, table frame; NaN unless ``placed``.
        placed: shape ``(N,)``: the sample has a table point.
        status: shape ``(N,)`` strings, one of :data:`STATUSES`.
        poses: the pose per sample (source, bridged, nearest frame).
        frames: the per-frame tag poses.
        n_tags: known tags detected in the sample's nearest frame, shape ``(N,)``.
        reproj_px: RMS reprojection error of the nearest frame's fit, shape ``(N,)``.
        counts: samples per status, and frames with / without a pose.
    """

    t_s: np.ndarray
    table_xy_m: np.ndarray
    placed: np.ndarray
    status: np.ndarray
    poses: GazePoses
    frames: FramePoses
    n_tags: np.ndarray
    reproj_px: np.ndarray
    counts: dict[str, int] = field(default_factory=dict)

    def diagnostics_csv(self) -> str:
        """The per-sample diagnostics file (see :data:`DIAGNOSTICS_FILE`).

        Columns: ``t`` (s), ``x,y`` (m, empty unless placed), ``status``, ``pose``
        (``tags``, ``tracked``, ``bridged``, ``slam`` or ``none``), ``frame`` (nearest
        video frame, -1 outside), ``tags_seen``, ``reproj_px`` (the nearest frame's fit,
        tags or tracked; empty without one), ``gap_frames``, ``frame_pose`` (how the
        nearest frame was posed: ``tags``, ``tracked`` or ``dropped``) and ``inliers``
        (its table-texture matches when tracked, else 0).
        """
        lines = ["t,x,y,status,pose,frame,tags_seen,reproj_px,gap_frames,frame_pose,inliers"]
        near = self.poses.frame_index
        inside = near >= 0
        how = np.full(self.t_s.shape[0], "dropped", dtype=object)
        how[inside] = np.array(["tags", "dropped", "dropped", "tracked"])[
            self.frames.status[near[inside]]
        ]
        n_in = np.zeros(self.t_s.shape[0], dtype=np.int64)
        n_in[inside] = self.frames.inliers[near[inside]]
        for i in range(self.t_s.shape[0]):
            x, y = self.table_xy_m[i]
            xy = f"{x:.5f},{y:.5f}" if self.placed[i] else ","
            err = self.reproj_px[i]
            lines.append(
                f"{self.t_s[i]:.4f},{xy},{self.status[i]},{self.poses.source[i]},"
                f"{self.poses.frame_index[i]},{self.n_tags[i]},"
                f"{'' if not np.isfinite(err) else f'{err:.3f}'},{self.poses.gap_frames[i]},"
                f"{how[i]},{n_in[i]}"
            )
        return "\n".join(lines) + "\n"


def camera_for_video(
    camera: CameraModel, width_px: int, height_px: int, video: str | Path | None = None
) -> CameraModel:
    """The camera model at the video's resolution.

    A file that states no image size (Neon's ``scene_camera.json``) gets the video's; a
    model for another resolution of the same aspect is scaled.

    Raises:
        InputFileError: the model cannot describe a video of this size.
    """
    if (camera.width_px, camera.height_px) == (width_px, height_px):
        return camera
    cx, cy = camera.camera_matrix[0, 2], camera.camera_matrix[1, 2]
    if 0.3 * width_px < cx < 0.7 * width_px and 0.3 * height_px < cy < 0.7 * height_px:
        k, d = camera.camera_matrix, camera.dist_coefs
        return CameraModel(width_px, height_px, k, d, camera.model)
    factor = width_px / camera.width_px
    if abs(height_px / camera.height_px - factor) < 1e-3:
        return camera.scaled(factor)
    raise InputFileError(
        f"the camera model is for {camera.width_px}x{camera.height_px} images but the scene "
        f"video is {width_px}x{height_px}",
        video,
    )


def map_gaze_to_table(
    t_s: np.ndarray,
    rays_camera: np.ndarray,
    frame_t_s: np.ndarray,
    frames: Iterable[np.ndarray],
    layout: TagLayout,
    camera: CameraModel,
    options: GazeOnTableOptions | None = None,
    slam: SlamTrajectory | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> TableGaze:
    """Map scene-camera gaze rays to table-frame points.

    Args:
        t_s: gaze sample times, shape ``(N,)``, seconds.
        rays_camera: gaze directions in the scene camera frame, shape ``(N, 3)``.
        frame_t_s: scene video frame times, shape ``(F,)``, seconds (same clock).
        frames: the ``F`` frames in order (grey or BGR uint8, as recorded).
        layout: the tags on the table.
        camera: the scene camera at the frames' resolution.
        options: gap and gate settings.
        slam: an optional SLAM trajectory, aligned to the table here by the tag poses.
        progress: called with ``(frames done, total)``.

    Returns:
        the table points and per-sample diagnostics.
    """
    opts = options or GazeOnTableOptions()
    t = np.asarray(t_s, dtype=np.float64)
    rays = np.asarray(rays_camera, dtype=np.float64).reshape(-1, 3)
    frame_t = np.asarray(frame_t_s, dtype=np.float64)
    frame_poses = estimate_frame_poses(
        frames, frame_t, layout, camera, opts.max_reproj_px, progress, opts.tracking
    )
    gaze_poses = poses_at(t, frame_poses, opts.max_gap_frames)
    if slam is not None:
        gaze_poses = fill_from_slam(t, gaze_poses, frame_poses, slam)
    hits = cast_to_table(rays, gaze_poses.table_from_camera)
    on = layout.on_table(hits.table_xy_m)
    placed = hits.hit & on & gaze_poses.valid
    status = np.full(t.shape[0], "placed", dtype=object)
    status[~on] = "off table"
    status[~hits.hit] = "ray misses the table"
    status[~gaze_poses.valid] = "no head pose"
    status[~np.all(np.isfinite(rays), axis=1)] = "no gaze ray"
    near = gaze_poses.frame_index
    inside = near >= 0
    n_tags = np.zeros(t.shape[0], dtype=np.int64)
    n_tags[inside] = frame_poses.n_tags_seen[near[inside]]
    reproj = np.full(t.shape[0], np.nan)
    reproj[inside] = frame_poses.reproj_px[near[inside]]
    counts = {name: int(np.count_nonzero(status == name)) for name in STATUSES}
    counts |= {
        "frames": int(frame_poses.t_s.shape[0]),
        "frames with a pose": int(frame_poses.has_pose.sum()),
        "frames posed by tags": int(frame_poses.has_tag_pose.sum()),
        "frames tracked": int((frame_poses.status == TRACKED).sum()),
        "frames without a known tag": int((frame_poses.status == NO_TAGS).sum()),
        "frames refused by the reprojection gate": int((frame_poses.status == REJECTED).sum()),
        "samples bridged": int((gaze_poses.source == "bridged").sum()),
        "samples tracked": int((gaze_poses.source == "tracked").sum()),
        "samples posed by slam": int((gaze_poses.source == "slam").sum()),
    }
    logger.info("gaze on the table: %s", counts)
    return TableGaze(
        t,
        np.where(placed[:, None], hits.table_xy_m, np.nan),
        placed,
        status.astype(str),
        gaze_poses,
        frame_poses,
        n_tags,
        reproj,
        counts,
    )


def gaze_on_table_from_video(
    t_s: np.ndarray,
    rays_camera: np.ndarray,
    frame_t_s: np.ndarray,
    video_path: str | Path,
    layout: TagLayout,
    camera: CameraModel,
    options: GazeOnTableOptions | None = None,
    slam: SlamTrajectory | None = None,
    progress: Callable[[int, int], None] | None = None,
    timestamps_source: str | Path = "",
) -> TableGaze:
    """:func:`map_gaze_to_table` reading the frames from the scene video.

    Raises:
        InputFileError: the video cannot be opened, its frame count disagrees with
            ``frame_t_s``, or no known tag is seen in the whole recording.
    """
    video = SceneVideo(video_path, int(np.asarray(frame_t_s).shape[0]), timestamps_source)
    cam = camera_for_video(camera, video.width_px, video.height_px, video_path)
    result = map_gaze_to_table(
        t_s, rays_camera, frame_t_s, video.frames(progress), layout, cam, options, slam, None
    )
    if not np.any(result.frames.n_tags_seen > 0):
        ids = ", ".join(str(i) for i in layout.ids[:8])
        raise InputFileError(
            f"no tag of the markers file ({layout.family} ids {ids}) is seen in any of the "
            f"{video.n_frames} frames",
            video_path,
        )
    if not np.any(result.frames.has_pose):
        raise InputFileError(
            "tags are seen but no frame's pose passes the reprojection gate "
            f"({(options or GazeOnTableOptions()).max_reproj_px} px); check size_m and the "
            "camera file",
            video_path,
        )
    return result
