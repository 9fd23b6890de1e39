"""A static camera that sees the table: the camera file and its reader.

The camera file is TOML (or JSON with the same keys) in OpenCV's conventions: the
camera looks along its +z axis, image x to the right, image y down; pixel ``(0, 0)``
is the centre of the top-left pixel. Lengths are metres, the pose is in the table
frame (the frame of the fixation program: x, y on the table top, z up, z = 0 on the
table top)::

    # camera.toml
    [intrinsics]
    width_px = 640
    height_px = 480
    fx_px = 600.0
    fy_px = 600.0
    cx_px = 319.5
    cy_px = 239.5
    # optional, OpenCV's (k1, k2, p1, p2[, k3]): images are undistorted on reading
    dist_coeffs = [0.0, 0.0, 0.0, 0.0, 0.0]

    [pose]
    # either the camera's pose in the table frame, a 4x4 rigid transform (rows) ...
    table_from_camera = [[1, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 2.0], [0, 0, 0, 1]]
    # ... or OpenCV's solvePnP output (the table in the camera frame):
    # rvec = [rx, ry, rz]   (Rodrigues vector, radians)
    # tvec = [tx, ty, tz]   (metres)

A pose that is not rigid (rotation not orthonormal with determinant +1, or a last
row other than ``0 0 0 1``) or a missing intrinsic is refused in one line naming the
file.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from perception.errors import InputFileError
from perception.geometry.camera import PinholeCamera
from perception.io.input_files import check_input_file

logger = logging.getLogger(__name__)

INTRINSICS = ("width_px", "height_px", "fx_px", "fy_px", "cx_px", "cy_px")
#: Largest deviation of ``R^T R`` from the identity accepted as a rotation.
RIGID_TOL = 1e-4


@dataclass(frozen=True)
class StaticCamera:
    """A camera read from a camera file.

    Attributes:
        camera: intrinsics and ``world_from_camera`` (here: table from camera).
        dist_coeffs: OpenCV distortion coefficients, shape ``(k,)`` (zeros: none).
        path: the file it was read from.
    """

    camera: PinholeCamera
    dist_coeffs: np.ndarray
    path: Path


def _load(path: Path) -> dict[str, Any]:
    from perception.io.json_toml import (
        load_json,
        load_toml,
    )  # regular files, limits, finite numbers

    data: Any = (
        load_json(path, "camera file")
        if path.suffix.lower() == ".json"
        else load_toml(path, "camera file")
    )
    if not isinstance(data, dict):
        raise InputFileError("camera file must hold [intrinsics] and [pose] tables", path)
    return data


#: The largest intrinsic accepted (pixels): far beyond any sensor, small enough to stay finite.
MAX_PX = 1e6


def _number(table: dict[str, Any], key: str, path: Path) -> float:
    if key not in table:
        raise InputFileError(f"camera file has no intrinsics.{key}", path)
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not abs(value) <= MAX_PX:
        shown = str(value)[:40]
        raise InputFileError(
            f"camera file: intrinsics.{key} must be a number of pixels up to {MAX_PX:g}, got "
            f"{shown}",
            path,
        )
    if value <= 0 and key != "cx_px" and key != "cy_px":
        raise InputFileError(f"camera file: intrinsics.{key} must be positive, got {value}", path)
    return float(value)


def _matrix(value: Any, shape: tuple[int, ...], what: str, path: Path) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise InputFileError(f"camera file: {what} must be numbers", path) from err
    if arr.shape != shape or not np.isfinite(arr).all():
        raise InputFileError(
            f"camera file: {what} must be {'x'.join(map(str, shape))} finite numbers", path
        )
    return arr


def _pose(pose: dict[str, Any], path: Path) -> np.ndarray:
    """``table_from_camera`` from either form of the [pose] table."""
    if "table_from_camera" in pose:
        m = _matrix(pose["table_from_camera"], (4, 4), "pose.table_from_camera", path)
        if not np.allclose(m[3], (0.0, 0.0, 0.0, 1.0), atol=RIGID_TOL):
            raise InputFileError(
                "camera file: pose.table_from_camera is not rigid (last row must be 0 0 0 1)",
                path,
            )
        rot = m[:3, :3]
        err = float(np.abs(rot.T @ rot - np.eye(3)).max())
        if err > RIGID_TOL or np.linalg.det(rot) < 0:
            raise InputFileError(
                "camera file: pose.table_from_camera is not rigid (its rotation is not "
                f"orthonormal with determinant +1; off by {err:.2g})",
                path,
            )
        return m
    if "rvec" in pose and "tvec" in pose:
        import cv2

        rvec = _matrix(pose["rvec"], (3,), "pose.rvec", path)
        tvec = _matrix(pose["tvec"], (3,), "pose.tvec", path)
        rot, _ = cv2.Rodrigues(rvec)
        camera_from_table = np.eye(4)
        camera_from_table[:3, :3] = rot
        camera_from_table[:3, 3] = tvec
        return np.asarray(np.linalg.inv(camera_from_table))
    raise InputFileError("camera file: [pose] needs table_from_camera, or rvec and tvec", path)


def read_camera_file(path: str | Path, pose_from: np.ndarray | None = None) -> StaticCamera:
    """Read and validate a static camera file (TOML, or JSON by its suffix).

    Args:
        path: the camera file (format in this module's docstring).
        pose_from: a ``table_from_camera`` given elsewhere (a moving camera's frames,
            :mod:`perception.appearance.scene_frames`): the file then needs only ``[intrinsics]``.

    Returns:
        The camera, its pose in the table frame.

    Raises:
        InputFileError: missing or unreadable file, a missing or non-positive
            intrinsic, or a pose that is not a rigid transform.
    """
    p = Path(path)
    data = _load(p)
    intr = data.get("intrinsics")
    if not isinstance(intr, dict):
        raise InputFileError("camera file has no [intrinsics] table", p)
    values = {k: _number(intr, k, p) for k in INTRINSICS}
    for k in ("width_px", "height_px"):
        if values[k] != int(values[k]):
            raise InputFileError(f"camera file: intrinsics.{k} must be a whole number", p)
    dist = np.zeros(5)
    if "dist_coeffs" in intr:
        try:
            raw = np.asarray(intr["dist_coeffs"], dtype=float).ravel()
        except (TypeError, ValueError, OverflowError):
            raw = np.zeros(0)  # not numbers: refused below
        if raw.size not in (4, 5, 8, 12, 14) or not np.isfinite(raw).all():
            raise InputFileError(
                "camera file: intrinsics.dist_coeffs must be 4, 5, 8, 12 or 14 numbers (OpenCV)",
                p,
            )
        dist = raw
    pose = data.get("pose")
    if pose_from is None:
        if not isinstance(pose, dict):
            raise InputFileError("camera file has no [pose] table", p)
        pose_from = _pose(pose, p)
    camera = PinholeCamera(
        int(values["width_px"]),
        int(values["height_px"]),
        values["fx_px"],
        values["fy_px"],
        values["cx_px"],
        values["cy_px"],
        np.asarray(pose_from, dtype=float),
    )
    return StaticCamera(camera, dist, p)


def camera_file_text(camera: PinholeCamera) -> str:
    """The TOML text of a camera file for ``camera`` (its pose taken as table from camera)."""
    rows = ", ".join(
        "[" + ", ".join(f"{v:.9g}" for v in row) + "]" for row in camera.world_from_camera
    )
    return (
        "[intrinsics]\n"
        f"width_px = {camera.width_px}\nheight_px = {camera.height_px}\n"
        f"fx_px = {camera.fx_px:.9g}\nfy_px = {camera.fy_px:.9g}\n"
        f"cx_px = {camera.cx_px:.9g}\ncy_px = {camera.cy_px:.9g}\n\n"
        f"[pose]\ntable_from_camera = [{rows}]\n"
    )


@contextlib.contextmanager
def _quiet_c_stderr() -> Iterator[None]:
    """Silence what C libraries write to file descriptor 2 inside the block.

    A broken image makes libpng print ``libpng error: ...`` on stderr before OpenCV
    returns None; the refusal must stay one line.
    """
    try:
        saved = os.dup(2)
    except OSError:
        yield
        return
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def read_image(path: str | Path, camera: StaticCamera | None = None) -> np.ndarray:
    """Read an image as BGR uint8, undistorted with the camera's coefficients if any.

    Args:
        path: a PNG/JPEG/... file OpenCV can read.
        camera: if given, the image must have its size, and is undistorted.

    Returns:
        shape ``(H, W, 3)``, uint8, BGR.

    Raises:
        InputFileError: missing or unreadable image, or a size other than the camera's.
    """
    import cv2

    p = check_input_file(path, "image")  # not found, a folder, a FIFO: one line
    with _quiet_c_stderr():  # libpng/libjpeg print their complaints about a broken file
        image = cv2.imread(str(p), cv2.IMREAD_COLOR)
    if image is None:
        raise InputFileError("image cannot be read (not an image format OpenCV knows)", p)
    if camera is not None:
        cam = camera.camera
        if image.shape[:2] != (cam.height_px, cam.width_px):
            raise InputFileError(
                f"image is {image.shape[1]}x{image.shape[0]} px but its camera file "
                f"{camera.path.name} says {cam.width_px}x{cam.height_px}",
                p,
            )
        if np.any(camera.dist_coeffs != 0):
            k = np.array([[cam.fx_px, 0, cam.cx_px], [0, cam.fy_px, cam.cy_px], [0, 0, 1]])
            image = cv2.undistort(image, k, camera.dist_coeffs)
    return np.ascontiguousarray(image)
