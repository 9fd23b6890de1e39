"""A SLAM trajectory of the scene camera, scaled and aligned to the table by the tags.

Monocular visual SLAM (ORB-SLAM and the like) gives the scene camera's pose in a world
of its own, at an unknown scale. Where both the tags and SLAM give a pose, the camera
poses are paired and one similarity maps the SLAM world onto the table frame (the
paper's d_calib / d_vslam): its rotation from the paired orientations (a chordal mean),
its scale and translation from the paired camera positions by least squares. (Umeyama's
closed form on positions alone, :func:`umeyama`, needs the camera to travel; a seated
head moves centimetres, and millimetre pose noise then tilts the fitted world.)
The aligned trajectory then gives the head pose where no tag is in view.

Two text formats are read (the SLAM poses must be of the scene camera itself):

TUM (``.txt``)
    one pose per line, ``t tx ty tz qx qy qz qw``, whitespace-separated, ``t`` in
    seconds; ``#`` lines are comments.
EuRoC (``.csv``)
    ``#timestamp [ns], p_x [m], p_y, p_z, q_w, q_x, q_y, q_z`` and optionally more
    columns (velocities, biases), comma-separated, ``t`` in nanoseconds.

Either gives ``world_from_camera``. Timestamps are on the recording's clock; values
larger than the recording allows are taken as absolute and the recording's start is
subtracted (see :func:`read_pose_file`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from perception.errors import InputFileError
from perception.gaze3d.head_pose import FramePoses, GazePoses, interpolate_poses
from perception.io.input_files import check_input_file
from perception.io.validation import MAX_COORD_M

logger = logging.getLogger(__name__)

#: Fewest frames with both a tag pose and a SLAM pose to fit the alignment.
MIN_PAIRS = 10


@dataclass(frozen=True)
class SlamTrajectory:
    """Camera poses from a SLAM system, in its own world and scale.

    Attributes:
        t_s: shape ``(M,)``, seconds (the recording's clock), increasing.
        world_from_camera: shape ``(M, 4, 4)``.
        source: the file read.
        file_format: ``"tum"`` or ``"euroc"``.
    """

    t_s: np.ndarray
    world_from_camera: np.ndarray
    source: str
    file_format: str


def _poses(xyz: np.ndarray, quat_xyzw: np.ndarray) -> np.ndarray:
    out = np.tile(np.eye(4), (xyz.shape[0], 1, 1))
    out[:, :3, :3] = Rotation.from_quat(quat_xyzw).as_matrix()
    out[:, :3, 3] = xyz
    return out


def read_pose_file(
    path: str | Path, start_s: float = 0.0, duration_s: float | None = None
) -> SlamTrajectory:
    """Read a TUM or EuRoC trajectory.

    Args:
        path: the file.
        start_s: the recording's start on the file's clock, seconds; subtracted when the
            timestamps lie beyond ``duration_s`` (i.e. they are absolute).
        duration_s: the recording's length, seconds (None: never subtract).

    Returns:
        the trajectory, times in seconds from the recording's start.

    Raises:
        InputFileError: neither format, non-numbers, zero quaternions, fewer than two
            poses, or times not increasing.
    """
    path = check_input_file(path, "pose file")
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as err:
        raise InputFileError("pose file not found", path) from err
    except (OSError, UnicodeDecodeError) as err:
        raise InputFileError(f"cannot read the pose file ({err})", path) from err
    lines = [ln.strip() for ln in text.splitlines()]
    rows = [ln for ln in lines if ln and not ln.startswith("#")]
    header = next((ln for ln in lines if ln.startswith("#")), "")
    if not rows:
        raise InputFileError("pose file has no poses", path)
    euroc = "," in rows[0]
    values: list[list[float]] = []
    for row in rows:
        parts = row.split(",") if euroc else row.split()
        try:
            values.append([float(p) for p in parts])
        except ValueError:
            values = []
            break
    widths = {len(v) for v in values}
    ok = bool(values) and (widths == {8} if not euroc else min(widths) >= 8 and len(widths) == 1)
    if not ok or (euroc and header and "timestamp" not in header.lower() and len(header) > 1):
        raise InputFileError(
            "neither a TUM trajectory (t tx ty tz qx qy qz qw per line) nor a EuRoC csv "
            "(#timestamp [ns], p_x, p_y, p_z, q_w, q_x, q_y, q_z)",
            path,
        )
    arr = np.asarray(values, dtype=np.float64)
    if euroc:
        t = arr[:, 0] * 1e-9
        xyz, quat = arr[:, 1:4], arr[:, [5, 6, 7, 4]]
    else:
        t, xyz, quat = arr[:, 0], arr[:, 1:4], arr[:, 4:8]
    if not np.all(np.isfinite(arr[:, :8])):
        raise InputFileError("pose file has non-finite values or a zero quaternion", path)
    if np.abs(xyz).max() > MAX_COORD_M or np.abs(quat).max() > 1e6:  # norms stay finite
        raise InputFileError(
            f"pose file has a position beyond {MAX_COORD_M:g} m or a quaternion component "
            "beyond 1e6 (a unit quaternion is expected)",
            path,
        )
    norms = np.linalg.norm(quat, axis=1)
    if np.any(norms < 1e-9):
        raise InputFileError("pose file has non-finite values or a zero quaternion", path)
    if t.shape[0] < 2 or np.any(np.diff(t) <= 0):
        raise InputFileError("pose file needs at least two poses in increasing time", path)
    if duration_s is not None and t[0] > duration_s + 60.0:
        t = t - start_s
    fmt = "euroc" if euroc else "tum"
    logger.info("%s: %d %s poses over %.1f s", path, t.shape[0], fmt, t[-1] - t[0])
    return SlamTrajectory(t, _poses(xyz, quat / norms[:, None]), str(path), fmt)


def umeyama(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """The similarity ``dst ~ s R src + t`` minimising squared distances (Umeyama 1991).

    Args:
        src: shape ``(M, 3)``.
        dst: shape ``(M, 3)``.

    Returns:
        ``(s, R (3, 3), t (3,))``.
    """
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    a, b = src - mu_s, dst - mu_d
    cov = b.T @ a / src.shape[0]
    u, d, vt = np.linalg.svd(cov)
    sign = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        sign[2, 2] = -1
    rot = u @ sign @ vt
    var = float(np.mean(np.sum(a**2, axis=1)))
    scale = float(np.trace(np.diag(d) @ sign) / var) if var > 0 else 1.0
    return scale, rot, mu_d - scale * rot @ mu_s


def rotation_between(world_rot: np.ndarray, table_rot: np.ndarray) -> np.ndarray:
    """The rotation ``R`` with ``table_rot[i] ~ R @ world_rot[i]`` (chordal mean, SVD).

    Args:
        world_rot: shape ``(M, 3, 3)``.
        table_rot: shape ``(M, 3, 3)``.

    Returns:
        shape ``(3, 3)``.
    """
    acc = np.einsum("nij,nkj->ik", table_rot, world_rot)
    u, _, vt = np.linalg.svd(acc)
    sign = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(u @ vt)))])
    return np.asarray(u @ sign @ vt)


def scale_and_shift(src: np.ndarray, dst: np.ndarray, rot: np.ndarray) -> tuple[float, np.ndarray]:
    """Least-squares ``s, t`` with ``dst ~ s R src + t`` for a known rotation ``R``.

    Args:
        src: shape ``(M, 3)``.
        dst: shape ``(M, 3)``.
        rot: shape ``(3, 3)``.

    Returns:
        ``(s, t (3,))``.
    """
    a = (src - src.mean(axis=0)) @ rot.T
    b = dst - dst.mean(axis=0)
    denom = float(np.sum(a * a))
    scale = float(np.sum(a * b) / denom) if denom > 0 else 1.0
    return scale, dst.mean(axis=0) - scale * rot @ src.mean(axis=0)


def slam_poses_at(t_s: np.ndarray, slam: SlamTrajectory) -> tuple[np.ndarray, np.ndarray]:
    """SLAM poses interpolated at ``t_s`` (inside its time range only).

    Returns:
        ``(world_from_camera (N, 4, 4), inside (N,))``; NaN outside.
    """
    t = np.asarray(t_s, dtype=np.float64)
    out = np.full((t.shape[0], 4, 4), np.nan)
    inside = (t >= slam.t_s[0]) & (t <= slam.t_s[-1])
    if np.any(inside):
        hi = np.clip(np.searchsorted(slam.t_s, t[inside], side="right"), 1, slam.t_s.shape[0] - 1)
        out[inside] = interpolate_poses(t[inside], slam.t_s, slam.world_from_camera, hi - 1, hi)
    return out, inside


def align_to_table(
    slam: SlamTrajectory, frames: FramePoses
) -> tuple[float, np.ndarray, np.ndarray, float]:
    """The similarity taking the SLAM world to the table frame, from frames with tags.

    Returns:
        ``(scale, R (3, 3), t (3,), rms_m)``: ``table = scale R world + t`` and the RMS
        residual of the camera positions, metres.

    Raises:
        InputFileError: fewer than :data:`MIN_PAIRS` frames have both poses, or they
            do not span space (the camera did not move).
    """
    ok = frames.has_tag_pose
    world, inside = slam_poses_at(frames.t_s[ok], slam)
    table_pos = frames.table_from_camera[ok][inside, :3, 3]
    world_pos = world[inside, :3, 3]
    if table_pos.shape[0] < MIN_PAIRS:
        raise InputFileError(
            f"only {table_pos.shape[0]} frames have both a tag pose and a pose in this file "
            f"(at least {MIN_PAIRS} needed to scale and align it); are its timestamps on "
            "the recording's clock?",
            slam.source,
        )
    spread = np.linalg.svd(world_pos - world_pos.mean(axis=0), compute_uv=False)
    if spread[0] < 1e-6:
        raise InputFileError("the poses do not move: no scale can be fitted", slam.source)
    # a seated head moves a few centimetres: positions alone fix the rotation poorly
    # (Umeyama), so the rotation comes from the orientations, scale and shift from the
    # positions given it
    rot = rotation_between(world[inside, :3, :3], frames.table_from_camera[ok][inside, :3, :3])
    scale, trans = scale_and_shift(world_pos, table_pos, rot)
    resid = table_pos - (scale * world_pos @ rot.T + trans)
    rms = float(np.sqrt(np.mean(np.sum(resid**2, axis=1))))
    logger.info("SLAM alignment: scale %.4f, RMS %.4f m over %d frames", scale, rms, len(resid))
    return scale, rot, trans, rms


def fill_from_slam(
    t_s: np.ndarray, poses: GazePoses, frames: FramePoses, slam: SlamTrajectory
) -> GazePoses:
    """Give samples without a tag pose the aligned SLAM pose, where SLAM covers them.

    Args:
        t_s: sample times, shape ``(N,)``, seconds.
        poses: the tag-based poses (from :func:`perception.gaze3d.head_pose.poses_at`).
        frames: the per-frame tag poses, for the alignment.
        slam: the trajectory.

    Returns:
        a new :class:`GazePoses` (the input is not changed), source ``"slam"`` where filled.
    """
    scale, rot, trans, _ = align_to_table(slam, frames)
    world, inside = slam_poses_at(t_s, slam)
    fill = inside & ~poses.valid
    table = poses.table_from_camera.copy()
    aligned = np.tile(np.eye(4), (int(fill.sum()), 1, 1))
    aligned[:, :3, :3] = rot @ world[fill, :3, :3]
    aligned[:, :3, 3] = scale * world[fill, :3, 3] @ rot.T + trans
    table[fill] = aligned
    source = poses.source.copy()
    source[fill] = "slam"
    return replace(poses, table_from_camera=table, valid=poses.valid | fill, source=source)
