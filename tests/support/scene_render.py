"""Render a table top of boxes with pybullet's camera (extra ``sim``).

A static camera's image of the table and its segmentation buffer (which body each
pixel shows), for instance learning tests, the learning benchmark and demos. The
table frame is the world here: z up, the table top at z = 0. The camera is a
:class:`~perception.geometry.camera.PinholeCamera` in OpenCV's conventions; it is turned into
pybullet's OpenGL view and projection matrices so that ``camera.project`` lands on
the rendered pixels.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import numpy as np

from perception.errors import GlideError
from perception.geometry.camera import PinholeCamera

logger = logging.getLogger(__name__)

#: A light wood table top (RGBA, 0-1).
TABLE_RGBA = (0.75, 0.62, 0.45, 1.0)


@dataclass(frozen=True)
class Box:
    """A box standing on the table.

    Attributes:
        name: its symbol.
        xy_m: centre on the table (metres, table frame).
        size_m: edge length (metres; a cube).
        rgb: colour, 0-1.
        yaw_rad: rotation about z.
    """

    name: str
    xy_m: tuple[float, float]
    size_m: float
    rgb: tuple[float, float, float]
    yaw_rad: float = 0.0


@dataclass(frozen=True)
class Lighting:
    """pybullet's tiny-renderer light.

    Attributes:
        direction: towards the light (table frame).
        colour: light colour, 0-1.
        ambient: ambient coefficient.
        diffuse: diffuse coefficient.
        specular: specular coefficient.
        shadow: cast shadows.
    """

    direction: tuple[float, float, float] = (0.3, 0.2, 1.0)
    colour: tuple[float, float, float] = (1.0, 1.0, 1.0)
    ambient: float = 0.6
    diffuse: float = 0.4
    specular: float = 0.05
    shadow: bool = False


@dataclass(frozen=True)
class Rendered:
    """A rendered image.

    Attributes:
        image_bgr: shape ``(H, W, 3)``, uint8.
        body_of_px: shape ``(H, W)``: which box each pixel shows (its index in the
            list given), -1 for the table or nothing.
    """

    image_bgr: np.ndarray
    body_of_px: np.ndarray


def _pybullet() -> Any:
    try:
        import pybullet
    except ImportError as err:
        raise GlideError("rendering needs pybullet: pip install -e '.[sim]'") from err
    return pybullet


def gl_matrices(
    camera: PinholeCamera, near_m: float = 0.05, far_m: float = 10.0
) -> tuple[list[float], list[float]]:
    """Pybullet's (column-major) view and projection matrices of an OpenCV camera."""
    camera_from_world = np.linalg.inv(camera.world_from_camera)
    gl_from_cv = np.diag([1.0, -1.0, -1.0, 1.0])
    view = gl_from_cv @ camera_from_world
    w, h = camera.width_px, camera.height_px
    n, f = near_m, far_m
    # pixel (u, v) with v downwards, the centre of pixel 0 at 0.5 in OpenGL's window
    proj = np.array(
        [
            [2 * camera.fx_px / w, 0.0, 1.0 - 2 * (camera.cx_px + 0.5) / w, 0.0],
            [0.0, 2 * camera.fy_px / h, 2 * (camera.cy_px + 0.5) / h - 1.0, 0.0],
            [0.0, 0.0, -(f + n) / (f - n), -2 * f * n / (f - n)],
            [0.0, 0.0, -1.0, 0.0],
        ]
    )
    return view.T.ravel().tolist(), proj.T.ravel().tolist()


def render_boxes(
    boxes: list[Box],
    camera: PinholeCamera,
    lighting: Lighting | None = None,
    table_radius_m: float = 0.6,
) -> Rendered:
    """Render boxes on a round table from ``camera`` (headless, tiny renderer).

    Args:
        boxes: the objects.
        camera: the static camera, pose in the table frame.
        lighting: the light (default :class:`Lighting`).
        table_radius_m: radius of the round table top (metres).

    Returns:
        The image and which box each pixel shows.
    """
    p = _pybullet()
    light = lighting or Lighting()
    client = p.connect(p.DIRECT)
    try:
        col = p.createCollisionShape(
            p.GEOM_CYLINDER, radius=table_radius_m, height=0.04, physicsClientId=client
        )
        vis = p.createVisualShape(
            p.GEOM_CYLINDER,
            radius=table_radius_m,
            length=0.04,
            rgbaColor=TABLE_RGBA,
            physicsClientId=client,
        )
        p.createMultiBody(0, col, vis, [0, 0, -0.02], physicsClientId=client)
        ids = []
        for b in boxes:
            half = [b.size_m / 2] * 3
            v = p.createVisualShape(
                p.GEOM_BOX, halfExtents=half, rgbaColor=(*b.rgb, 1.0), physicsClientId=client
            )
            ids.append(
                p.createMultiBody(
                    0,
                    -1,
                    v,
                    [b.xy_m[0], b.xy_m[1], b.size_m / 2],
                    p.getQuaternionFromEuler([0, 0, b.yaw_rad]),
                    physicsClientId=client,
                )
            )
        view, proj = gl_matrices(camera)
        _, _, rgba, _, seg = p.getCameraImage(
            camera.width_px,
            camera.height_px,
            view,
            proj,
            renderer=p.ER_TINY_RENDERER,
            lightDirection=list(light.direction),
            lightColor=list(light.colour),
            lightAmbientCoeff=light.ambient,
            lightDiffuseCoeff=light.diffuse,
            lightSpecularCoeff=light.specular,
            shadow=int(light.shadow),
            physicsClientId=client,
        )
    finally:
        p.disconnect(physicsClientId=client)
    shape = (camera.height_px, camera.width_px)
    rgb = np.reshape(np.asarray(rgba, dtype=np.uint8), (*shape, 4))[:, :, :3]
    seg_arr = np.reshape(np.asarray(seg), shape)
    body = np.full(shape, -1, np.int64)
    for k, i in enumerate(ids):
        body[seg_arr == i] = k
    return Rendered(np.ascontiguousarray(rgb[:, :, ::-1]), body)


def oblique_camera(
    distance_m: float,
    elevation_deg: float,
    azimuth_deg: float,
    width_px: int = 640,
    height_px: int = 480,
    fov_deg: float = 50.0,
    target_xy_m: tuple[float, float] = (0.0, 0.0),
) -> PinholeCamera:
    """A camera on a sphere around a table point, looking at it (OpenCV frame).

    Args:
        distance_m: from the target point.
        elevation_deg: above the table plane (90: straight down).
        azimuth_deg: bearing of the camera from the target, about z.
        width_px: image width.
        height_px: image height.
        fov_deg: vertical field of view.
        target_xy_m: the point looked at (on the table).
    """
    el, az = np.radians(elevation_deg), np.radians(azimuth_deg)
    target = np.array([target_xy_m[0], target_xy_m[1], 0.0])
    eye = target + distance_m * np.array(
        [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)]
    )
    z = target - eye
    z /= np.linalg.norm(z)
    up = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.999 else np.array([0.0, 1.0, 0.0])
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, y, z])
    pose[:3, 3] = eye
    f = height_px / (2 * np.tan(np.radians(fov_deg) / 2))
    return PinholeCamera(width_px, height_px, f, f, (width_px - 1) / 2, (height_px - 1) / 2, pose)
