"""Camera models: a pinhole camera that sees the table, and eye trackers' scene cameras.

Frames: ``world`` is the robot's frame (metres, z up); the table top is the plane
``z = table_z_m``. ``world_from_camera`` is a 4x4 rigid transform; the camera looks
along its +z axis, x to the right of the image, y down (OpenCV convention).

:class:`CameraModel` is a scene camera with lens distortion (OpenCV's radial-tangential
model with up to 8 coefficients, or its fisheye model with 4): gaze pixels become unit
rays in the camera frame and back. Readers build it from the vendors' calibration files:
Neon / Invisible ``scene_camera.json``, Pupil Core ``world.intrinsics`` (msgpack) and
Tobii Glasses 3 ``recording.g3``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import cv2
import numpy as np

from perception.errors import InputFileError
from perception.io.input_files import check_input_file
from perception.io.json_toml import read_json_object

logger = logging.getLogger(__name__)

#: Neon's scene camera image size (width, height) in pixels; Invisible's is 1088 x 1080.
NEON_SCENE_SIZE_PX = (1600, 1200)

# iterative undistortion: OpenCV's default (5 iterations) leaves pixel-level errors at
# the edge of a wide-angle lens; these settle to well under 1e-3 px
_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics and pose of a camera.

    Attributes:
        width_px: image width.
        height_px: image height.
        fx_px: focal length along x (pixels).
        fy_px: focal length along y (pixels).
        cx_px: principal point x (pixels).
        cy_px: principal point y (pixels).
        world_from_camera: shape ``(4, 4)``.
    """

    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    world_from_camera: np.ndarray

    @classmethod
    def looking_down(
        cls, centre_xy_m: tuple[float, float], height_m: float, fov_deg: float, size_px: int
    ) -> PinholeCamera:
        """A square camera ``height_m`` above ``centre_xy_m``, looking straight down.

        Image x runs along world +x and image y along world -y.
        """
        f = size_px / (2 * np.tan(np.radians(fov_deg) / 2))
        pose = np.eye(4)
        pose[:3, :3] = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
        pose[:3, 3] = (centre_xy_m[0], centre_xy_m[1], height_m)
        return cls(size_px, size_px, f, f, size_px / 2, size_px / 2, pose)

    def project(self, world_xyz_m: np.ndarray) -> np.ndarray:
        """Pixels of world points.

        Args:
            world_xyz_m: shape ``(N, 3)``, metres.

        Returns:
            shape ``(N, 2)``: ``(u, v)`` pixel coordinates.
        """
        camera_from_world = np.linalg.inv(self.world_from_camera)
        pts = world_xyz_m @ camera_from_world[:3, :3].T + camera_from_world[:3, 3]
        u = self.fx_px * pts[:, 0] / pts[:, 2] + self.cx_px
        v = self.fy_px * pts[:, 1] / pts[:, 2] + self.cy_px
        return np.stack([u, v], axis=1)

    def ray_to_plane(self, pixels_uv: np.ndarray, plane_z_m: float) -> np.ndarray:
        """Cast rays through pixels onto the horizontal plane ``z = plane_z_m``.

        Args:
            pixels_uv: shape ``(N, 2)``.
            plane_z_m: height of the plane in the world frame (metres).

        Returns:
            shape ``(N, 3)``: world points (metres).
        """
        dirs_cam = np.stack(
            [
                (pixels_uv[:, 0] - self.cx_px) / self.fx_px,
                (pixels_uv[:, 1] - self.cy_px) / self.fy_px,
                np.ones(pixels_uv.shape[0]),
            ],
            axis=1,
        )
        rot, origin = self.world_from_camera[:3, :3], self.world_from_camera[:3, 3]
        dirs = dirs_cam @ rot.T
        scale = (plane_z_m - origin[2]) / dirs[:, 2]
        return np.asarray(origin + dirs * scale[:, None])


@dataclass(frozen=True, eq=False)
class CameraModel:
    """A scene camera's intrinsics and lens distortion (OpenCV conventions).

    Attributes:
        width_px: image width.
        height_px: image height.
        camera_matrix: shape ``(3, 3)``: ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]``, pixels.
        dist_coefs: OpenCV radial-tangential ``(k1, k2, p1, p2[, k3[, k4, k5, k6]])``,
            shape ``(4,)``, ``(5,)`` or ``(8,)``; or fisheye ``(k1, k2, k3, k4)``, ``(4,)``.
        model: ``"radial"`` or ``"fisheye"``.
    """

    width_px: int
    height_px: int
    camera_matrix: np.ndarray
    dist_coefs: np.ndarray
    model: Literal["radial", "fisheye"] = "radial"

    def __post_init__(self) -> None:
        k = np.array(self.camera_matrix, dtype=np.float64)
        d = np.array(self.dist_coefs, dtype=np.float64).reshape(-1)
        if k.shape != (3, 3) or not np.all(np.isfinite(k)):
            raise ValueError(f"camera_matrix must be a finite 3x3 matrix, got shape {k.shape}")
        if self.model == "fisheye" and d.shape != (4,):
            raise ValueError(f"fisheye dist_coefs need 4 values, got {d.size}")
        if self.model == "radial" and d.size not in (4, 5, 8, 12, 14):
            raise ValueError(f"radial dist_coefs need 4, 5, 8, 12 or 14 values, got {d.size}")
        if not np.all(np.isfinite(d)):
            raise ValueError("dist_coefs must be finite")
        k.setflags(write=False)
        d.setflags(write=False)
        object.__setattr__(self, "camera_matrix", k)
        object.__setattr__(self, "dist_coefs", d)

    @property
    def _k(self) -> np.ndarray:
        return self.camera_matrix

    @property
    def _d(self) -> np.ndarray:
        return self.dist_coefs

    def scaled(self, factor: float) -> CameraModel:
        """The same lens for the image resized by ``factor`` (focal length, centre scale).

        Pixel centres follow OpenCV's ``resize`` convention (``u' = (u + 0.5) f - 0.5``).
        """
        k = self._k.copy()
        k[:2, :] *= factor
        k[0, 2] += 0.5 * factor - 0.5
        k[1, 2] += 0.5 * factor - 0.5
        return CameraModel(
            round(self.width_px * factor), round(self.height_px * factor), k, self._d, self.model
        )

    def _normalised(self, gaze_px: np.ndarray) -> np.ndarray:
        pts = np.ascontiguousarray(np.asarray(gaze_px, dtype=np.float64).reshape(-1, 1, 2))
        if pts.shape[0] == 0:
            return np.zeros((0, 2))
        if self.model == "fisheye":
            out = cv2.fisheye.undistortPoints(pts, self._k, self._d, criteria=_UNDISTORT_CRITERIA)
        else:
            out = cv2.undistortPoints(pts, self._k, self._d, criteria=_UNDISTORT_CRITERIA)
        xy = np.asarray(out, dtype=np.float64).reshape(-1, 2)
        return self._refine(xy, pts.reshape(-1, 2))

    def _refine(self, xy: np.ndarray, target_px: np.ndarray) -> np.ndarray:
        """Newton steps on the forward model where OpenCV's fixed-point iteration stalls.

        That happens at the far corners of a strongly distorted lens.
        """
        xy = xy.copy()
        err = np.linalg.norm(self._project_xy(xy) - target_px, axis=1)
        todo = np.flatnonzero(~(err < 1e-6))
        eps = 1e-7
        du, dv = np.array([eps, 0.0]), np.array([0.0, eps])
        for _ in range(8):
            if todo.size == 0:
                break
            p = xy[todo]
            res = self._project_xy(p) - target_px[todo]
            fine = np.linalg.norm(res, axis=1) < 1e-6
            ju = (self._project_xy(p + du) - self._project_xy(p - du)) / (2 * eps)
            jv = (self._project_xy(p + dv) - self._project_xy(p - dv)) / (2 * eps)
            jac = np.stack([ju, jv], axis=2)  # (M, 2 outputs, 2 inputs)
            usable = (
                ~fine & np.all(np.isfinite(res), axis=1) & np.all(np.isfinite(jac), axis=(1, 2))
            )
            usable &= np.abs(np.linalg.det(np.where(np.isfinite(jac), jac, 1.0))) > 1e-12
            step = np.zeros_like(p)
            if np.any(usable):
                step[usable] = np.linalg.solve(jac[usable], res[usable][:, :, None])[:, :, 0]
            xy[todo] = p - step
            todo = todo[usable]
        # beyond the radius where the calibrated polynomial folds back (the far corners
        # of Neon's image) no ray maps to the pixel: those stay NaN
        if todo.size or np.any(~(err < 1e-6)):
            bad = np.flatnonzero(~(err < 1e-6))
            final = np.linalg.norm(self._project_xy(xy[bad]) - target_px[bad], axis=1)
            xy[bad[~(final < 1e-3)]] = np.nan
        return xy

    def _project_xy(self, xy: np.ndarray) -> np.ndarray:
        return self.rays_to_pixels(np.column_stack([xy, np.ones(xy.shape[0])]))

    def pixels_to_rays(self, gaze_px: np.ndarray) -> np.ndarray:
        """Unit rays through (distorted) image pixels.

        Args:
            gaze_px: shape ``(N, 2)``: ``(u, v)`` pixels in the recorded (distorted) image.

        Returns:
            shape ``(N, 3)``: unit vectors in the camera frame (x right, y down, z forward).
            NaN rows stay NaN; so do pixels outside the lens model's valid range (where
            no direction projects to them, e.g. past the radius where a fitted
            polynomial folds back).
        """
        px = np.asarray(gaze_px, dtype=np.float64).reshape(-1, 2)
        rays = np.full((px.shape[0], 3), np.nan)
        ok = np.all(np.isfinite(px), axis=1)
        xy = self._normalised(px[ok])
        v = np.column_stack([xy, np.ones(xy.shape[0])])
        with np.errstate(invalid="ignore"):
            rays[ok] = v / np.linalg.norm(v, axis=1, keepdims=True)
        return rays

    def undistort_px(self, gaze_px: np.ndarray) -> np.ndarray:
        """Pixels with the lens distortion removed, in the same camera matrix.

        Args:
            gaze_px: shape ``(N, 2)``, distorted pixels.

        Returns:
            shape ``(N, 2)``: pixels of an ideal pinhole camera with ``camera_matrix``.
        """
        rays = self.pixels_to_rays(gaze_px)
        uvw = rays @ self._k.T
        return np.asarray(uvw[:, :2] / uvw[:, 2:3])

    def rays_to_pixels(self, rays: np.ndarray) -> np.ndarray:
        """Distorted image pixels of camera-frame directions (or points).

        Args:
            rays: shape ``(N, 3)`` in the camera frame; any length, z must be positive.

        Returns:
            shape ``(N, 2)``: ``(u, v)`` pixels with distortion; NaN where ``z <= 0``.
        """
        r = np.asarray(rays, dtype=np.float64).reshape(-1, 3)
        out = np.full((r.shape[0], 2), np.nan)
        ok = np.all(np.isfinite(r), axis=1) & (r[:, 2] > 0)
        if not np.any(ok):
            return out
        pts = np.ascontiguousarray(r[ok].reshape(-1, 1, 3))
        zero = np.zeros(3)
        if self.model == "fisheye":
            proj, _ = cv2.fisheye.projectPoints(pts, zero, zero, self._k, self._d)
        else:
            proj, _ = cv2.projectPoints(pts, zero, zero, self._k, self._d)
        out[ok] = np.asarray(proj, dtype=np.float64).reshape(-1, 2)
        return out


def _camera_from(
    path: Path,
    size_px: tuple[int, int],
    camera_matrix: Any,
    dist_coefs: Any,
    model: Literal["radial", "fisheye"],
) -> CameraModel:
    """Build a :class:`CameraModel`, turning shape errors into one line naming ``path``."""
    try:
        k = np.asarray(camera_matrix, dtype=np.float64)
        d = np.asarray(dist_coefs, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise InputFileError(f"camera values are not numbers ({err})", path) from err
    if k.shape != (3, 3):
        raise InputFileError(f"camera matrix must be 3x3, got shape {k.shape}", path)
    if d.ndim > 2 or (d.ndim == 2 and 1 not in d.shape):
        raise InputFileError(f"distortion coefficients must be a vector, got {d.shape}", path)
    width, height = (int(v) for v in size_px)
    if width <= 0 or height <= 0:
        raise InputFileError(f"image size must be positive, got {width}x{height}", path)
    try:
        return CameraModel(width, height, k, d.reshape(-1), model)
    except ValueError as err:
        raise InputFileError(str(err), path) from err


def read_neon_scene_camera(
    path: str | Path, size_px: tuple[int, int] = NEON_SCENE_SIZE_PX
) -> CameraModel:
    """Read a Neon / Invisible Cloud export's ``scene_camera.json``.

    The file holds ``camera_matrix`` (3x3) and the distortion coefficients
    ``(k1, k2, p1, p2, k3, k4, k5, k6)``, spelled ``distortion_coefficients`` in real
    exports and ``dist_coefs`` in the format documentation; both are accepted, as a flat
    list or a 1xN nested one. The file does not state the image size.

    Args:
        path: the JSON file.
        size_px: ``(width, height)`` of the scene video; Neon's 1600x1200 by default
            (Invisible: 1088x1080).

    Returns:
        the radial-tangential camera model.

    Raises:
        InputFileError: missing keys, wrong shapes, or not JSON.
    """
    path = Path(path)
    data = read_json_object(path)
    if "camera_matrix" not in data:
        raise InputFileError("no 'camera_matrix' key", path)
    for key in ("distortion_coefficients", "dist_coefs"):
        if key in data:
            dist = data[key]
            break
    else:
        raise InputFileError("no 'distortion_coefficients' (or 'dist_coefs') key", path)
    return _camera_from(path, size_px, data["camera_matrix"], dist, "radial")


def read_pupil_intrinsics(path: str | Path) -> CameraModel:
    """Read a Pupil Core ``world.intrinsics`` file (msgpack).

    The file maps ``"version"`` to an int and a resolution key such as ``"(1280, 720)"``
    to ``camera_matrix``, ``dist_coefs``, ``resolution`` and ``cam_type`` (``"radial"``
    or ``"fisheye"``). With several resolutions, the first is used.

    Args:
        path: the ``.intrinsics`` file.

    Returns:
        the camera model of the stated type.

    Raises:
        InputFileError: not msgpack, no intrinsics entry, unknown type or wrong shapes.
    """
    import msgpack

    path = Path(path)
    check_input_file(path, "file")
    try:
        raw = path.read_bytes()
    except FileNotFoundError as err:
        raise InputFileError("file not found", path) from err
    except OSError as err:
        raise InputFileError(f"cannot read ({err})", path) from err
    try:
        data = msgpack.unpackb(raw, raw=False, strict_map_key=False)
    except (ValueError, TypeError, msgpack.UnpackException) as err:  # TypeError: a map as key
        raise InputFileError(f"not a msgpack intrinsics file ({err})", path) from err
    if not isinstance(data, dict):
        raise InputFileError("expected a msgpack map", path)
    entries = [v for k, v in data.items() if k != "version" and isinstance(v, dict)]
    if not entries:
        raise InputFileError("no intrinsics entry (a resolution key such as '(1280, 720)')", path)
    entry = entries[0]
    for key in ("camera_matrix", "dist_coefs", "resolution"):
        if key not in entry:
            raise InputFileError(f"intrinsics entry has no '{key}'", path)
    cam_type = entry.get("cam_type", "radial")
    if cam_type not in ("radial", "fisheye"):
        raise InputFileError(
            f"cam_type {str(cam_type)[:40]!r} is neither 'radial' nor 'fisheye'", path
        )
    res = entry["resolution"]
    if not isinstance(res, (list, tuple)) or len(res) != 2:
        raise InputFileError(f"resolution must be [width, height], got {str(res)[:60]}", path)
    return _camera_from(
        path, (res[0], res[1]), entry["camera_matrix"], entry["dist_coefs"], cam_type
    )


def read_tobii_g3_calibration(path: str | Path) -> CameraModel:
    """Read the scene camera calibration of a Tobii Glasses 3 ``recording.g3`` file.

    ``scenecamera.camera-calibration`` holds ``focal-length`` ``[fx, fy]``,
    ``principal-point`` ``[cx, cy]``, ``skew``, ``radial-distortion`` ``[k1, k2, k3]``,
    ``tangential-distortion`` ``[p1, p2]`` and ``resolution`` ``[width, height]`` (pixels);
    they become OpenCV's ``(k1, k2, p1, p2, k3)`` model.

    Args:
        path: the ``recording.g3`` JSON file.

    Returns:
        the radial-tangential camera model.

    Raises:
        InputFileError: missing keys, wrong shapes, or not JSON.
    """
    path = Path(path)
    data = read_json_object(path)
    scene = data.get("scenecamera")
    calib = scene.get("camera-calibration") if isinstance(scene, dict) else None
    if not isinstance(calib, dict):
        raise InputFileError("no 'scenecamera.camera-calibration' object", path)
    keys = ("focal-length", "principal-point", "radial-distortion", "tangential-distortion")
    for key in (*keys, "resolution"):
        if key not in calib:
            raise InputFileError(f"camera-calibration has no '{key}'", path)
    try:
        f = np.asarray(calib["focal-length"], dtype=np.float64).reshape(-1)
        c = np.asarray(calib["principal-point"], dtype=np.float64).reshape(-1)
        radial = np.asarray(calib["radial-distortion"], dtype=np.float64).reshape(-1)
        tangential = np.asarray(calib["tangential-distortion"], dtype=np.float64).reshape(-1)
        res = np.asarray(calib["resolution"], dtype=np.float64).reshape(-1)
        skew = float(calib.get("skew", 0.0))
    except (TypeError, ValueError) as err:
        raise InputFileError(f"camera-calibration values are not numbers ({err})", path) from err
    shapes = {"focal-length": (f, 2), "principal-point": (c, 2), "radial-distortion": (radial, 3)}
    shapes |= {"tangential-distortion": (tangential, 2), "resolution": (res, 2)}
    for key, (arr, n) in shapes.items():
        if arr.size != n:
            raise InputFileError(f"'{key}' needs {n} values, got {arr.size}", path)
    k = np.array([[f[0], skew, c[0]], [0.0, f[1], c[1]], [0.0, 0.0, 1.0]])
    dist = np.array([radial[0], radial[1], tangential[0], tangential[1], radial[2]])
    return _camera_from(path, (int(res[0]), int(res[1])), k, dist, "radial")


def read_camera_file(path: str | Path, size_px: tuple[int, int] | None = None) -> CameraModel:
    """Read a scene camera model from any of the vendor files GLIDE knows, by content.

    Accepted: a Tobii Glasses 3 ``recording.g3`` (or its recording folder), a Neon /
    Invisible ``scene_camera.json`` (``camera_matrix`` and distortion; it states no
    image size, so ``size_px`` gives it) and a Pupil ``.intrinsics`` file (msgpack).

    Args:
        path: the file (or a Glasses 3 recording folder).
        size_px: ``(width, height)`` of the scene video, for a file without a size.

    Returns:
        The camera model.

    Raises:
        InputFileError: missing, or none of these formats (naming what was expected).
    """
    p = Path(path)
    if p.is_dir():
        if not (p / "recording.g3").is_file():
            raise InputFileError(
                "is a folder without recording.g3; expected a camera file (recording.g3, "
                "scene_camera.json or world.intrinsics)",
                p,
            )
        p = p / "recording.g3"
    raw = check_input_file(p, "camera file").read_bytes()
    if p.suffix == ".intrinsics" or raw.lstrip()[:1] != b"{":
        return read_pupil_intrinsics(p)
    data = read_json_object(p)
    if "scenecamera" in data:
        return read_tobii_g3_calibration(p)
    if "camera_matrix" in data:
        if size_px is None:
            raise InputFileError(
                "states no image size; the scene video's size is needed with it", p
            )
        return read_neon_scene_camera(p, size_px)
    raise InputFileError(
        "is neither a Glasses 3 recording.g3 ('scenecamera') nor a scene_camera.json "
        "('camera_matrix')",
        p,
    )
