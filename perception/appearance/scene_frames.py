"""A folder of eye-tracker scene frames with their head poses, for instance learning.

The eye tracker's scene camera moves with the head; each frame is an image of the
table from the head pose at its time. A frames folder (``glide learn``'s frames) reads::

    DIR/
      camera.toml     # the scene camera's [intrinsics] (static_camera's format; a
                      # [pose] table, if present, is ignored: every frame has its own)
      frames.csv      # one row per frame
      frame-0000.png  # ... the images the rows name, relative to DIR

``frames.csv`` has the columns ``image,t_s,tx_m,ty_m,tz_m,qx,qy,qz,qw``: the image,
its time on the fixation program's clock (seconds), and the camera's pose in the
table frame (table from camera: position in metres and a unit quaternion ``x y z w``,
OpenCV camera axes: +z along the view, x right, y down). This is the pose
:mod:`perception.gaze3d.head_pose` estimates per frame from the tags on the table
(``PoseEstimate.world_from_camera``, its world being the table), written out one row
per frame. A frame is used for the fixations nearest its time
(:class:`~perception.appearance.instance_learning.InstanceLearner`'s ``max_frame_dt_s``).

Refused, one line naming the file: a missing column, a number that is not finite, a
quaternion that is not of unit length (the pose is not a rotation), no rows, an image
that cannot be read or has the wrong size.
"""

from __future__ import annotations

import csv
import io
import logging
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from perception.appearance.static_camera import StaticCamera, read_camera_file
from perception.errors import InputFileError
from perception.io.input_files import read_input_text

logger = logging.getLogger(__name__)

FRAMES_CSV = "frames.csv"
CAMERA_FILE = "camera.toml"
COLUMNS = ("image", "t_s", "tx_m", "ty_m", "tz_m", "qx", "qy", "qz", "qw")
#: A quaternion whose norm is further than this from 1 is not a rotation.
UNIT_TOL = 1e-3
MAX_FRAMES_BYTES = 16 * 1024 * 1024


@dataclass(frozen=True)
class SceneFrame:
    """One scene frame: its image file, time and camera (pose in the table frame).

    Attributes:
        image: the image file.
        t_s: its time (seconds, the fixation program's clock).
        camera: intrinsics and ``table_from_camera``.
    """

    image: Path
    t_s: float
    camera: StaticCamera


def pose_matrix(t_m: np.ndarray, q_xyzw: np.ndarray) -> np.ndarray:
    """A 4x4 rigid transform from a position (metres) and a unit quaternion ``x y z w``."""
    x, y, z, w = np.asarray(q_xyzw, dtype=float) / np.linalg.norm(q_xyzw)
    m = np.eye(4)
    m[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    m[:3, 3] = t_m
    return m


def quaternion_xyzw(rotation: np.ndarray) -> np.ndarray:
    """The unit quaternion ``x y z w`` of a 3x3 rotation matrix."""
    from scipy.spatial.transform import Rotation

    return np.asarray(Rotation.from_matrix(rotation).as_quat())


def frames_csv_text(rows: list[tuple[str, float, np.ndarray]]) -> str:
    """``frames.csv`` for ``(image, t_s, table_from_camera 4x4)`` rows."""
    out = io.StringIO()
    out.write(",".join(COLUMNS) + "\n")
    for image, t_s, pose in rows:
        q = quaternion_xyzw(pose[:3, :3])
        values = [*pose[:3, 3], *q]
        out.write(f"{image},{t_s:.6f}," + ",".join(f"{v:.9g}" for v in values) + "\n")
    return out.getvalue()


def read_frames_folder(folder: str | Path) -> list[SceneFrame]:
    """Read a scene-frames folder (format in this module's docstring).

    Raises:
        InputFileError: a missing or malformed ``camera.toml`` or ``frames.csv``, a
            pose that is not rigid, or no frames.
    """
    root = Path(folder)
    if not root.is_dir():
        raise InputFileError("scene-frames folder not found (or not a folder)", root)
    path = root / FRAMES_CSV
    text = read_input_text(path, "scene-frames file", MAX_FRAMES_BYTES)
    reader = csv.DictReader(io.StringIO(text.lstrip("\ufeff")))
    missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
    if missing:
        raise InputFileError(f"frames.csv lacks the column(s) {', '.join(missing)}", path)
    intrinsics = read_camera_file(root / CAMERA_FILE, pose_from=np.eye(4))
    frames = []
    for line, row in enumerate(reader, start=2):
        try:
            values = np.array([float(row[c]) for c in COLUMNS[1:]])
        except (TypeError, ValueError) as err:
            raise InputFileError(f"frames.csv line {line}: a value is not a number", path) from err
        if not np.isfinite(values).all():
            raise InputFileError(f"frames.csv line {line}: a value is not finite", path)
        q = values[4:]
        if abs(float(np.linalg.norm(q)) - 1.0) > UNIT_TOL:
            raise InputFileError(
                f"frames.csv line {line}: the camera pose is not rigid (quaternion qx qy qz qw "
                f"has length {np.linalg.norm(q):.4g}, not 1)",
                path,
            )
        image = (row["image"] or "").strip()
        if not image:
            raise InputFileError(f"frames.csv line {line}: no image named", path)
        pose = pose_matrix(values[1:4], q)
        camera = replace(intrinsics, camera=replace(intrinsics.camera, world_from_camera=pose))
        frames.append(SceneFrame(root / image, float(values[0]), camera))
    if not frames:
        raise InputFileError("frames.csv has no frames", path)
    logger.info("%d scene frames from %s", len(frames), root)
    return frames
