"""Cast gaze rays onto the table plane (z = 0 in the table frame).

Each gaze ray starts at the scene camera's centre (the eye's offset from it is below a
few centimetres and is ignored, as the vendors' scene-camera gaze already folds it in)
and runs along the unit direction the camera model gives for its pixel. The hit is where
it crosses ``z = 0``; rays parallel to the table or pointing away from it do not hit.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class TableHits:
    """Where gaze rays meet the table plane.

    Attributes:
        table_xy_m: shape ``(N, 2)``, metres, table frame; NaN where no hit.
        hit: shape ``(N,)``: the ray meets the plane in front of the camera.
        range_m: distance from the camera to the hit, shape ``(N,)`` (NaN: no hit).
    """

    table_xy_m: np.ndarray
    hit: np.ndarray
    range_m: np.ndarray


def cast_to_table(
    rays_camera: np.ndarray, table_from_camera: np.ndarray, min_range_m: float = 0.05
) -> TableHits:
    """Intersect camera-frame rays with the table plane.

    Args:
        rays_camera: shape ``(N, 3)``, gaze directions in the scene camera frame (any
            length); NaN rows do not hit.
        table_from_camera: shape ``(N, 4, 4)`` (one pose per ray) or ``(4, 4)``; NaN
            poses do not hit.
        min_range_m: hits nearer than this to the camera are refused (a ray grazing the
            plane at the camera's own height is noise, not a fixation).

    Returns:
        the hits.
    """
    rays = np.asarray(rays_camera, dtype=np.float64).reshape(-1, 3)
    poses = np.asarray(table_from_camera, dtype=np.float64)
    if poses.shape == (4, 4):
        poses = np.broadcast_to(poses, (rays.shape[0], 4, 4))
    if poses.shape != (rays.shape[0], 4, 4):
        raise ValueError(f"poses of shape {poses.shape} for {rays.shape[0]} rays")
    dirs = np.einsum("nij,nj->ni", poses[:, :3, :3], rays)
    origin = poses[:, :3, 3]
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = -origin[:, 2] / dirs[:, 2]
        pts = origin + dirs * scale[:, None]
        rng = scale * np.linalg.norm(dirs, axis=1)
        hit = np.isfinite(scale) & (scale > 0) & (rng >= min_range_m)
    hit &= np.all(np.isfinite(pts), axis=1)
    xy = np.where(hit[:, None], pts[:, :2], np.nan)
    return TableHits(xy, hit, np.where(hit, rng, np.nan))
