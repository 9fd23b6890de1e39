"""Cubes standing on the table, fitted to the pixels of an object in one image.

A cube's silhouette (the convex hull of its eight projected corners) is fitted to
an object's centroid and area (:func:`fit_cube`), or several outlines are placed in
a mask that holds touching objects (:func:`cube_placements`, :func:`one_cube`).
Frames: the table frame is z up with z = 0 on the table top (metres); pixels are
image coordinates of the given :class:`~perception.geometry.camera.PinholeCamera`.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from perception.geometry.camera import PinholeCamera

logger = logging.getLogger(__name__)

#: Yaws (degrees about z) at which a cube's outline is tried.
_YAWS_DEG = [0.0, 15.0, 30.0, 45.0, 60.0, 75.0]


def px_per_m2(camera: PinholeCamera, xy_m: np.ndarray, z_m: float) -> float:
    """Image area (pixels) of one square metre of the plane ``z_m`` at ``xy_m``.

    Args:
        camera: the camera (pose in the table frame).
        xy_m: shape ``(2,)``, the place on the plane (metres).
        z_m: the plane's height above the table (metres).
    """
    d = 0.01
    pts = np.array(
        [[xy_m[0], xy_m[1], z_m], [xy_m[0] + d, xy_m[1], z_m], [xy_m[0], xy_m[1] + d, z_m]]
    )
    uv = camera.project(pts)
    a, b = uv[1] - uv[0], uv[2] - uv[0]
    return float(abs(a[0] * b[1] - a[1] * b[0]) / d**2)


def in_front(camera: PinholeCamera, xyz_m: np.ndarray) -> np.ndarray:
    """Which points, shape ``(N, 3)`` in the table frame (metres), lie before the camera.

    Returns:
        shape ``(N,)``, bool.
    """
    camera_from_world = np.linalg.inv(camera.world_from_camera)
    z = xyz_m @ camera_from_world[2, :3] + camera_from_world[2, 3]
    return np.asarray(z > 1e-6)


def box_silhouette(
    camera: PinholeCamera, xy_m: np.ndarray, size_m: float
) -> tuple[np.ndarray, float]:
    """Centroid (pixels, shape ``(2,)``) and area (pixels) of an axis-aligned cube's silhouette.

    Args:
        camera: the camera (pose in the table frame).
        xy_m: shape ``(2,)``, the cube's centre on the table (metres).
        size_m: its side (metres).
    """
    import cv2

    h = size_m / 2
    corners = np.array(
        [
            [xy_m[0] + sx * h, xy_m[1] + sy * h, z]
            for sx in (-1, 1)
            for sy in (-1, 1)
            for z in (0.0, size_m)
        ]
    )
    hull = cv2.convexHull(camera.project(corners).astype(np.float32))
    m = cv2.moments(hull)
    if m["m00"] <= 0:
        return np.asarray(camera.project(corners).mean(axis=0)), 0.0
    return np.array([m["m10"] / m["m00"], m["m01"] / m["m00"]]), float(m["m00"])


def fit_cube(
    camera: PinholeCamera,
    centroid_uv: np.ndarray,
    area_px: float,
    xy0_m: np.ndarray,
    size_m: float | None = None,
) -> tuple[np.ndarray, float]:
    """The cube standing on the table whose silhouette has this centroid and area.

    Args:
        camera: the camera (pose in the table frame).
        centroid_uv: shape ``(2,)``, the object's pixel centroid.
        area_px: its pixel area.
        xy0_m: shape ``(2,)``, a first guess of its centre on the table (metres).
        size_m: its side if known (then only the position is fitted).

    Returns:
        Its centre on the table, shape ``(2,)`` (metres), and its side (metres).
    """
    s = 0.05 if size_m is None else size_m
    xy = np.asarray(xy0_m, dtype=float)
    target = np.asarray(centroid_uv, dtype=float)
    for _ in range(6):
        c, a = box_silhouette(camera, xy, s)
        if size_m is None and a > 0:
            s = float(np.clip(s * np.sqrt(area_px / a), 0.005, 1.0))
            c, a = box_silhouette(camera, xy, s)
        centre_uv = camera.project(np.array([[xy[0], xy[1], s / 2]]))[0]
        xy = camera.ray_to_plane(np.array([centre_uv + (target - c)]), s / 2)[0, :2]
    return xy, s


def cube_hull_px(
    camera: PinholeCamera, xy_m: np.ndarray, size_m: float, yaw_rad: float
) -> np.ndarray:
    """Image outline (convex hull, pixels) of a cube standing at ``xy_m``, shape ``(k, 2)``.

    Args:
        camera: the camera (pose in the table frame).
        xy_m: shape ``(2,)``, the cube's centre on the table (metres).
        size_m: its side (metres).
        yaw_rad: its rotation about z (radians).
    """
    import cv2

    h = size_m / 2
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    local = np.array([[sx * h, sy * h] for sx in (-1, 1) for sy in (-1, 1)])
    foot = local @ np.array([[c, s], [-s, c]]) + xy_m
    corners = np.column_stack([np.vstack([foot, foot]), np.repeat([0.0, size_m], 4)])
    return np.asarray(cv2.convexHull(camera.project(corners).astype(np.float32))[:, 0, :])


def hull_iou(camera: PinholeCamera, mask: np.ndarray, xy_m: np.ndarray, size_m: float) -> float:
    """Best IoU over yaw (0-1) of a cube's outline with a mask of shape ``(H, W)``.

    Args:
        camera: the camera (pose in the table frame).
        mask: shape ``(H, W)``, bool, not empty.
        xy_m: shape ``(2,)``, the cube's centre on the table (metres).
        size_m: its side (metres).
    """
    import cv2

    best = 0.0
    ys, xs = np.nonzero(mask)
    x0, y0 = xs.min() - 20, ys.min() - 20
    roi = mask[max(y0, 0) : ys.max() + 21, max(x0, 0) : xs.max() + 21]
    off = np.array([max(x0, 0), max(y0, 0)])
    for yaw in np.radians(_YAWS_DEG):
        canvas = np.zeros(roi.shape, np.uint8)
        hull = np.round(cube_hull_px(camera, xy_m, size_m, yaw) - off).astype(np.int32)
        cv2.fillConvexPoly(canvas, hull, 1)
        inter = float((roi & (canvas > 0)).sum())
        union = float((roi | (canvas > 0)).sum())
        best = max(best, inter / union if union else 0.0)
    return best


@dataclass(frozen=True)
class CubePlacement:
    """A cube's outline placed in an image.

    Attributes:
        fill: share of the outline's pixels inside the mask it was fitted to.
        size_m: its side (metres).
        xy_m: shape ``(2,)``, its centre on the table (metres).
        yaw_rad: its rotation about z.
    """

    fill: float
    size_m: float
    xy_m: np.ndarray
    yaw_rad: float

    def outline(
        self, camera: PinholeCamera, shape: tuple[int, int], grow_px: int = 2
    ) -> np.ndarray:
        """Its outline as a mask of ``shape``, grown by ``grow_px``."""
        import cv2

        canvas = np.zeros(shape, np.uint8)
        hull = np.round(cube_hull_px(camera, self.xy_m, self.size_m, self.yaw_rad)).astype(np.int32)
        cv2.fillConvexPoly(canvas, hull, 1)
        kernel = np.ones((2 * grow_px + 1, 2 * grow_px + 1), np.uint8)
        return np.asarray((cv2.dilate(canvas, kernel) if grow_px else canvas) > 0)


def cube_placements(
    camera: PinholeCamera,
    mask: np.ndarray,
    xy0_m: np.ndarray,
    size_m: float | None = None,
    search_m: float = 0.06,
    min_fill: float = 0.9,
) -> list[CubePlacement]:
    """The distinct cubes a mask may hold (several touching objects), best filled first.

    Cube outlines (the convex hull of its eight corners) are tried at positions on
    a 1 cm grid within ``search_m`` of ``xy0_m`` (those whose centre falls on the
    mask), at six yaws and (unless ``size_m`` is given) sizes of 3-10 cm. With an
    unknown size, the largest outline the mask fills to at least ``min_fill`` sets
    the size. Placements filled at least 80% as well as the best (an occluded cube), at least
    0.6 sizes apart, are returned, each refined on a 2 mm grid.

    Args:
        camera: the camera (pose in the table frame).
        mask: shape ``(H, W)``, the (possibly merged) object.
        xy0_m: shape ``(2,)``, where a cube is thought to be (metres).
        size_m: its side, if known.
        search_m: search half-width (metres).
        min_fill: least share of the outline the mask must fill (unknown size).

    Returns:
        The placements (at least one).
    """
    import cv2

    ys, xs = np.nonzero(mask)
    pad = 4
    x0, y0 = max(int(xs.min()) - pad, 0), max(int(ys.min()) - pad, 0)
    roi = mask[y0 : int(ys.max()) + pad + 1, x0 : int(xs.max()) + pad + 1]
    off = np.array([x0, y0])
    canvas = np.zeros(roi.shape, np.uint8)

    def fill(xy: np.ndarray, s: float, yaw: float) -> float:
        canvas[:] = 0
        hull = np.round(cube_hull_px(camera, xy, s, yaw) - off).astype(np.int32)
        cv2.fillConvexPoly(canvas, hull, 1)
        n = float(canvas.sum())
        return float((roi & (canvas > 0)).sum()) / n if n else 0.0

    yaws = np.radians(_YAWS_DEG)
    grid = _grid_on_mask(camera, roi, off, xy0_m, search_m)
    if size_m is None:
        best_per_size = []
        for s in np.arange(0.03, 0.1001, 0.01):
            best_per_size.append((max(fill(xy, s, y) for xy in grid for y in yaws), float(s)))
        good = [s for f, s in best_per_size if f >= min_fill]
        size = max(good) if good else max(best_per_size)[1]
    else:
        size = size_m
    coarse = sorted(((fill(xy, size, y), xy, y) for xy in grid for y in yaws), key=lambda r: -r[0])
    top = coarse[0][0]
    chosen: list[tuple[float, np.ndarray, float]] = []
    for f, xy, y in coarse:
        if f < 0.8 * top:
            break
        if all(np.hypot(*(xy - c[1])) >= 0.6 * size for c in chosen):
            chosen.append((f, xy, y))
    fine = np.arange(-0.01, 0.01001, 0.002)
    out = []
    for _, xy, y in chosen[:4]:
        f, best_xy, best_yaw = max(
            (
                (fill(xy + np.array([a, b]), size, y + dy), xy + np.array([a, b]), y + dy)
                for a in fine
                for b in fine
                for dy in np.radians([-7.5, 0.0, 7.5])
            ),
            key=lambda r: r[0],
        )
        out.append(CubePlacement(f, float(size), np.asarray(best_xy), float(best_yaw)))
    return sorted(out, key=lambda c: -c.fill)


def _grid_on_mask(
    camera: PinholeCamera, roi: np.ndarray, off: np.ndarray, xy0_m: np.ndarray, search_m: float
) -> np.ndarray:
    """Table places on a 1 cm grid around ``xy0_m`` whose cube centre falls on the mask.

    ``roi`` is the mask's box, its top-left corner at pixel ``off``. Returns shape
    ``(k, 2)`` (metres), ``xy0_m`` alone when no place falls on the mask.
    """
    x0, y0 = off
    steps = np.arange(-search_m, search_m + 1e-9, 0.01)
    grid = np.array([[xy0_m[0] + a, xy0_m[1] + b] for a in steps for b in steps])
    centre_uv = camera.project(np.column_stack([grid, np.full(len(grid), 0.03)]))
    u = np.round(centre_uv[:, 0] - x0).astype(int)
    v = np.round(centre_uv[:, 1] - y0).astype(int)
    inside = (u >= 0) & (v >= 0) & (u < roi.shape[1]) & (v < roi.shape[0])
    inside[inside] = roi[v[inside], u[inside]]
    return grid[inside] if inside.any() else np.asarray([xy0_m], dtype=float)


def one_cube(
    camera: PinholeCamera,
    mask: np.ndarray,
    xy0_m: np.ndarray,
    size_m: float | None,
    prefer: Callable[[np.ndarray, np.ndarray], float],
    min_cube_iou: float,
) -> tuple[np.ndarray, CubePlacement | None]:
    """The mask if one cube fits it, else the cube in it that ``prefer`` scores highest.

    Args:
        camera: the view's camera.
        mask: shape ``(H, W)``, an object (maybe several touching ones).
        xy0_m: shape ``(2,)``, where the instance is thought to be.
        size_m: its side, if known.
        prefer: scores a candidate cube from its pixels and the pixels only it
            explains (no other candidate's outline covers them), both ``(H, W)``.
        min_cube_iou: a mask one cube's outline fits at least this well (IoU) is one object.

    Returns:
        The cube's pixels, and its fitted placement when it was separated from
        touching objects (``None``: the mask is one object).
    """
    ys, xs = np.nonzero(mask)
    xy, side = fit_cube(camera, np.array([xs.mean(), ys.mean()]), float(mask.sum()), xy0_m, size_m)
    if hull_iou(camera, mask, xy, side) >= min_cube_iou:
        return mask, None
    logger.debug("object of %d px is not one cube: separating", int(mask.sum()))
    cands = cube_placements(camera, mask, xy0_m, size_m)
    outlines = [c.outline(camera, mask.shape) for c in cands]
    scored = []
    for i, (c, out) in enumerate(zip(cands, outlines, strict=True)):
        others = np.zeros(mask.shape, bool)
        for j, o in enumerate(outlines):
            if j != i:
                others |= o
        part = mask & out
        scored.append((prefer(part, part & ~others), i, part, c))
    _, _, part, chosen = max(scored, key=lambda t: (t[0], -t[1]))
    return part, chosen
