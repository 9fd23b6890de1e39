"""A pinhole camera that sees the table: projection and ray casting to the table plane.

Frames: ``world`` is the robot's frame (metres, z up); the table top is the plane
``z = table_z_m``. ``world_from_camera`` is a 4x4 rigid transform; the camera looks
along its +z axis, x to the right of the image, y down (OpenCV convention).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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
