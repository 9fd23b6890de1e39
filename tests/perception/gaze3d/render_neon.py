"""Rendered Neon recordings of a table with AprilTags, with the true gaze on the table.

A textured table top (z = 0) with tags at known poses is rendered by casting every
pixel's ray (through Neon's real distorted lens, ``tests/data/neon/scene_camera.json``,
scaled to the video size) onto the plane and sampling the texture with ``cv2.remap``,
at 2x2 supersampling. The head is a seated person's: it sways a little, follows the gaze
with a lag (fast head turns when the gaze jumps far), and twice looks away from the table
so that no tag is in view. Gaze is a sequence of fixations on the table at 200 Hz; its
pixels are the true table points projected into the camera at the true head pose, with
Gaussian angular noise (per axis) added to the ray.

The export is written in the Pupil Cloud "Timeseries Data + Scene Video" layout:
``gaze.csv``, ``world_timestamps.csv``, ``scene_camera.json``, ``info.json``,
``events.csv`` and the ``.mp4``. The truth is returned (and can be saved beside it).

Used by ``tests/perception/test_gaze3d.py`` (a small export) and
``benchmarks/bench_gaze3d.py``; :func:`write_pro_lab_export` rewrites an export as a
Tobii Pro Lab data export of a Glasses recording (``benchmarks/bench_pro_lab_glasses.py``).
"""

from __future__ import annotations

import json
import math
import shutil
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from perception.gaze3d.markers import MarkersFile, TagLayout, layout_from_model
from perception.geometry.camera import CameraModel, read_neon_scene_camera

NEON_JSON = Path(__file__).resolve().parents[2] / "data" / "neon" / "scene_camera.json"

TABLE_W_M, TABLE_H_M = 1.2, 0.8
TEXTURE_M_PER_PX = 0.0005

#: The tags of the rendered table: id -> (x_m, y_m, yaw_deg).
TAGS: dict[int, tuple[float, float, float]] = {
    0: (0.06, 0.06, 0.0),
    1: (0.60, 0.05, 0.0),
    2: (1.14, 0.06, 90.0),
    3: (1.14, 0.40, 0.0),
    4: (1.14, 0.74, 180.0),
    5: (0.60, 0.75, 0.0),
    6: (0.06, 0.74, -90.0),
    7: (0.06, 0.40, 0.0),
    8: (0.35, 0.40, 45.0),
    9: (0.85, 0.40, 0.0),
}
TAG_SIZE_M = 0.06
#: Where the wearer looks when looking away (someone standing at the left), metres.
LOOK_AWAY_XYZ_M = (-1.2, 0.3, 1.1)


def markers_toml(
    tags: dict[int, tuple[float, float, float]] = TAGS, size_m: float = TAG_SIZE_M
) -> str:
    """The markers file of the rendered table (only the three required keys)."""
    lines = ['family = "tag36h11"', f"size_m = {size_m}", "[tags]"]
    lines += [f"{i} = [{x}, {y}, {yaw}]" for i, (x, y, yaw) in tags.items()]
    return "\n".join(lines) + "\n"


def layout() -> TagLayout:
    """The rendered table's tags as a layout."""
    return layout_from_model(MarkersFile(family="tag36h11", size_m=TAG_SIZE_M, tags=TAGS))


def table_texture(
    rng: np.random.Generator,
    tags: TagLayout,
    origin_m: tuple[float, float] = (0.0, 0.0),
    size_m: tuple[float, float] = (TABLE_W_M, TABLE_H_M),
    radius_m: float | None = None,
    detail_rng: np.random.Generator | None = None,
) -> np.ndarray:
    """Grey texture of the table top, ``TEXTURE_M_PER_PX`` per pixel.

    ``detail_rng`` (None: none): wood grain, scratches and a few flat things lying on the table (sheets,
    a mat, coasters) over the smooth blotches, so the top has texture a camera can track.

    Pixel ``(row, col)`` shows table point ``origin_m + (col, row) * TEXTURE_M_PER_PX``
    (pixel centres); a round table (``radius_m``, centred in the texture) has floor
    around it.
    """
    w, h = round(size_m[0] / TEXTURE_M_PER_PX), round(size_m[1] / TEXTURE_M_PER_PX)
    noise = rng.normal(0, 1, (h // 40 + 2, w // 40 + 2)).astype(np.float32)
    wood = cv2.resize(noise, (w, h), interpolation=cv2.INTER_CUBIC)
    tex = np.clip(170 + 18 * wood, 110, 215).astype(np.float32)
    fine = cv2.GaussianBlur(rng.normal(0, 6, (h, w)).astype(np.float32), (0, 0), 3)
    tex = np.clip(tex + fine, 0, 255)
    if detail_rng is not None:
        tex = _wood_and_objects(tex, detail_rng, tags, origin_m)
    dictionary = cv2.aruco.getPredefinedDictionary(tags.dictionary)
    side_px = round(tags.size_m / TEXTURE_M_PER_PX)
    for tag_id in tags.ids:
        img = cv2.aruco.generateImageMarker(dictionary, int(tag_id), side_px, borderBits=1)
        corners = (tags.corners_of(int(tag_id))[:, :2] - origin_m) / TEXTURE_M_PER_PX
        # white paper around the tag (one cell wide), then the tag itself
        centre = corners.mean(axis=0)
        paper = centre + (corners - centre) * 1.25
        cv2.fillConvexPoly(tex, np.round(paper * 16).astype(np.int32), 245.0, cv2.LINE_AA, 4)
        src = np.array([[0, 0], [side_px, 0], [side_px, side_px], [0, side_px]], np.float32)
        # warp the tag into its bounding box only
        x0, y0 = np.floor(corners.min(axis=0)).astype(int) - 2
        x1, y1 = np.ceil(corners.max(axis=0)).astype(int) + 2
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
        local = (corners - [x0, y0]).astype(np.float32)
        warp = cv2.getPerspectiveTransform(src, local)
        size = (int(x1 - x0), int(y1 - y0))
        mask = cv2.warpPerspective(np.full_like(img, 255), warp, size, flags=cv2.INTER_LINEAR)
        tag = cv2.warpPerspective(img, warp, size, flags=cv2.INTER_LINEAR)
        alpha = mask.astype(np.float32) / 255.0
        roi = tex[y0:y1, x0:x1]
        tex[y0:y1, x0:x1] = roi * (1 - alpha) + tag.astype(np.float32) * alpha
    if radius_m is not None:
        yy, xx = np.mgrid[0:h, 0:w]
        r_px = radius_m / TEXTURE_M_PER_PX
        outside = (xx + 0.5 - w / 2) ** 2 + (yy + 0.5 - h / 2) ** 2 > r_px**2
        tex[outside] = 60.0
    return tex.astype(np.float32)


def _wood_and_objects(
    tex: np.ndarray, rng: np.random.Generator, tags: TagLayout, origin_m: tuple[float, float]
) -> np.ndarray:
    """Wood grain along x, scratches and flat things on the table (kept off the tags)."""
    h, w = tex.shape
    # grain: noise stretched along x (fibres ~10 cm long, ~1.5 mm apart), a little wavy
    streak = rng.normal(0, 1, (h // 3 + 2, w // 200 + 2)).astype(np.float32)
    grain = cv2.resize(streak, (w, h), interpolation=cv2.INTER_CUBIC)
    rings = np.sin(np.linspace(0, 2 * math.pi * rng.uniform(8, 14), h))[:, None]
    out = tex + 10 * grain + 6 * rings.astype(np.float32)
    # speckle (pores) at a millimetre scale
    pores = cv2.GaussianBlur(rng.normal(0, 40, (h, w)).astype(np.float32), (0, 0), 1.2)
    out += pores
    for _ in range(int(rng.integers(15, 30))):  # thin scratches
        p0 = rng.uniform([0, 0], [w, h])
        p1 = p0 + rng.normal(0, 120, 2)
        shade = float(rng.choice([-35.0, 30.0]))
        cv2.line(
            out,
            tuple(np.round(p0).astype(int)),
            tuple(np.round(p1).astype(int)),
            float(np.clip(np.mean(out) + shade, 0, 255)),
            1,
            cv2.LINE_AA,
        )
    keep_out = [
        (tags.corners_of(int(i))[:, :2].mean(axis=0) - origin_m) / TEXTURE_M_PER_PX
        for i in tags.ids
    ]
    clear_px = 1.2 * tags.size_m / TEXTURE_M_PER_PX
    placed = 0
    for _ in range(200):
        if placed >= 7:
            break
        centre = rng.uniform([0.1 * w, 0.1 * h], [0.9 * w, 0.9 * h])
        half = rng.uniform(0.02, 0.09, 2) / TEXTURE_M_PER_PX
        if any(np.linalg.norm(centre - c) < np.linalg.norm(half) + clear_px for c in keep_out):
            continue
        placed += 1
        angle = rng.uniform(0, 180)
        box = cv2.boxPoints(
            ((float(centre[0]), float(centre[1])), (float(2 * half[0]), float(2 * half[1])), angle)
        )
        shade = float(rng.uniform(40, 240))
        if rng.random() < 0.35:  # a coaster (disc)
            cv2.circle(
                out, tuple(np.round(centre).astype(int)), int(half[0]), shade, -1, cv2.LINE_AA
            )
        else:  # a sheet, a book, a mat
            cv2.fillConvexPoly(out, np.round(box).astype(np.int32), shade, cv2.LINE_AA)
            if rng.random() < 0.6:  # printed lines on it
                for k in range(int(rng.integers(3, 12))):
                    f = (k + 1) / 13
                    a, b = box[0] + (box[3] - box[0]) * f, box[1] + (box[2] - box[1]) * f
                    ink = float(np.clip(shade - rng.uniform(40, 120), 0, 255))
                    cv2.line(
                        out,
                        tuple(np.round(a).astype(int)),
                        tuple(np.round(b).astype(int)),
                        ink,
                        2,
                        cv2.LINE_AA,
                    )
    return np.clip(out, 0, 255).astype(np.float32)


def cover_tags(
    tex: np.ndarray, rng: np.random.Generator, tags: TagLayout, origin_m: tuple[float, float]
) -> np.ndarray:
    """The texture with every tag hidden under a flat object (a box, a plate, a hand's shadow)."""
    out = tex.copy()
    for tag_id in tags.ids:
        corners = (tags.corners_of(int(tag_id))[:, :2] - origin_m) / TEXTURE_M_PER_PX
        centre = corners.mean(axis=0) + rng.normal(0, 0.01 / TEXTURE_M_PER_PX, 2)
        side = 1.25 * tags.size_m / TEXTURE_M_PER_PX * math.sqrt(2)
        size = rng.uniform(1.2, 2.0, 2) * side
        shade = float(rng.uniform(50, 220))
        box = cv2.boxPoints(
            (
                (float(centre[0]), float(centre[1])),
                (float(size[0]), float(size[1])),
                float(rng.uniform(0, 180)),
            )
        )
        shadow = np.round(box + 0.004 / TEXTURE_M_PER_PX).astype(np.int32)
        cv2.fillConvexPoly(out, shadow, float(np.mean(tex) * 0.6), cv2.LINE_AA)
        cv2.fillConvexPoly(out, np.round(box).astype(np.int32), shade, cv2.LINE_AA)
        # a label on the lid
        lab = cv2.boxPoints(
            (
                (float(centre[0]), float(centre[1])),
                (float(size[0] * 0.5), float(size[1] * 0.3)),
                float(rng.uniform(0, 180)),
            )
        )
        cv2.fillConvexPoly(out, np.round(lab).astype(np.int32), float(255 - shade), cv2.LINE_AA)
    return out


def render_frame(
    texture: np.ndarray,
    camera: CameraModel,
    table_from_camera: np.ndarray,
    origin_m: tuple[float, float] = (0.0, 0.0),
) -> np.ndarray:
    """One grey frame (uint8, ``(H, W)``) of the textured table, no supersampling."""
    rays = _pixel_rays(camera)
    d = rays @ table_from_camera[:3, :3].T
    o = table_from_camera[:3, 3]
    with np.errstate(invalid="ignore", divide="ignore"):
        s = -o[2] / d[:, 2]
    s[~(s > 0)] = np.nan
    mx = (o[0] + d[:, 0] * s - origin_m[0]) / TEXTURE_M_PER_PX - 0.5
    my = (o[1] + d[:, 1] * s - origin_m[1]) / TEXTURE_M_PER_PX - 0.5
    shape = (camera.height_px, camera.width_px)
    img = cv2.remap(
        texture,
        np.nan_to_num(mx, nan=-10.0).reshape(shape).astype(np.float32),
        np.nan_to_num(my, nan=-10.0).reshape(shape).astype(np.float32),
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=60.0,
    )
    return np.clip(img, 0, 255).astype(np.uint8)


_RAYS: dict[int, tuple[CameraModel, np.ndarray]] = {}


def _pixel_rays(camera: CameraModel) -> np.ndarray:
    """Every pixel's ray, ``(H * W, 3)``, computed once per camera."""
    hit = _RAYS.get(id(camera))
    if hit is None or hit[0] is not camera:
        grid = np.mgrid[0 : camera.height_px, 0 : camera.width_px].astype(np.float64)
        px = np.column_stack([grid[1].ravel(), grid[0].ravel()])
        hit = (camera, camera.pixels_to_rays(px))
        _RAYS[id(camera)] = hit
    return hit[1]


def neon_camera(width_px: int) -> CameraModel:
    """Neon's scene camera scaled to a video ``width_px`` wide."""
    full = read_neon_scene_camera(NEON_JSON)
    return full.scaled(width_px / full.width_px)


def look_at(eye: np.ndarray, target: np.ndarray, roll_rad: float = 0.0) -> np.ndarray:
    """``table_from_camera`` of a camera at ``eye`` looking at ``target`` (z up world)."""
    z = target - eye
    z = z / np.linalg.norm(z)
    x = np.cross(z, np.array([0.0, 0.0, 1.0]))
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)
    rot = np.column_stack([x, y, z]) @ Rotation.from_rotvec([0.0, 0.0, roll_rad]).as_matrix()
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = eye
    return out


@dataclass(frozen=True)
class Scenario:
    """A head and gaze trajectory.

    Attributes:
        gaze_t_s: shape ``(N,)``, seconds from the start.
        gaze_xyz_m: true gaze point, shape ``(N, 3)`` (z = 0 on the table plane).
        on_table: the true point is on the table top, shape ``(N,)``.
        pose_fn: time (s, array) -> ``table_from_camera`` (M, 4, 4).
    """

    gaze_t_s: np.ndarray
    gaze_xyz_m: np.ndarray
    on_table: np.ndarray
    pose_fn: Callable[[np.ndarray], np.ndarray]


def seated_scenario(
    duration_s: float,
    rng: np.random.Generator,
    rate_hz: float = 200.0,
    away_at_s: tuple[float, ...] = (),
) -> Scenario:
    """Fixations on the table, a lagging head with fast turns, and look-aways."""
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    # fixation targets: 0.2-0.6 s each, anywhere on the table (away from the edge)
    starts, points = [0.0], [rng.uniform([0.15, 0.12], [1.05, 0.68])]
    while starts[-1] < duration_s:
        starts.append(starts[-1] + rng.uniform(0.2, 0.6))
        jump = rng.random() < 0.25
        nxt = (
            rng.uniform([0.15, 0.12], [1.05, 0.68]) if jump else points[-1] + rng.normal(0, 0.08, 2)
        )
        points.append(np.clip(nxt, [0.08, 0.08], [1.12, 0.72]))
    idx = np.searchsorted(np.array(starts), t, side="right") - 1
    fix = np.array(points)[idx]
    away = np.zeros(t.shape[0], dtype=bool)
    for a in away_at_s:
        away |= (t >= a) & (t < a + 0.8)
    # 20 ms saccades between fixations (linear), so gaze is continuous
    gaze = fix.copy()
    sacc = 0.02
    for s in starts[1:]:
        m = (t >= s) & (t < s + sacc)
        k = int(np.searchsorted(t, s))
        if 0 < k < t.shape[0] and np.any(m):
            w = ((t[m] - s) / sacc)[:, None]
            gaze[m] = fix[k - 1] * (1 - w) + fix[m] * w
    gaze3 = np.column_stack([gaze, np.zeros(t.shape[0])])
    # looking away: at someone standing to the left, above the table (no tag in view)
    gaze3[away] = LOOK_AWAY_XYZ_M
    on_table = np.all((gaze >= 0) & (gaze <= [TABLE_W_M, TABLE_H_M]), axis=1) & ~away
    pose_fn = following_head(t, gaze3, (0.60, -0.30, 0.45), rng)
    return Scenario(t, gaze3, on_table, pose_fn)


def following_head(
    t_s: np.ndarray,
    gaze_xyz_m: np.ndarray,
    eye_xyz_m: tuple[float, float, float],
    rng: np.random.Generator,
    aim_offset_y_m: float = 0.06,
    order: int = 1,
) -> Callable[[np.ndarray], np.ndarray]:
    """A head that sways around ``eye_xyz_m`` and aims at a low-passed gaze point.

    Time constant 0.12 s: fast head turns when the gaze jumps far. ``order=1`` (one
    first-order lag) starts a turn at full speed; ``order=2`` (two lags of 0.06 s,
    critically damped) accelerates smoothly, as real head movements do. The camera points a
    little beyond the gaze (``aim_offset_y_m`` along +y; the scene camera sits above the
    eye, so gaze lands below the image centre, as on a real headset). NaN gaze rows hold
    the last aim.

    Returns:
        time (s, array) -> ``table_from_camera`` (M, 4, 4).
    """
    rate = 1.0 / float(np.median(np.diff(t_s)))
    alpha = 1 - math.exp(-(1.0 / rate) / (0.12 / order))
    first = int(np.argmax(np.all(np.isfinite(gaze_xyz_m), axis=1)))
    aim = np.empty_like(gaze_xyz_m)
    source = gaze_xyz_m
    for _ in range(order):
        aim = np.empty_like(gaze_xyz_m)
        aim[0] = source[first] if np.all(np.isfinite(source[first])) else gaze_xyz_m[first]
        for i in range(1, t_s.shape[0]):
            g = source[i]
            aim[i] = aim[i - 1] + alpha * (g - aim[i - 1]) if np.all(np.isfinite(g)) else aim[i - 1]
        source = aim
    phase = rng.uniform(0, 2 * math.pi, 6)
    ex, ey, ez = eye_xyz_m

    def pose_fn(ts: np.ndarray) -> np.ndarray:
        ts = np.atleast_1d(np.asarray(ts, dtype=float))
        ax = np.interp(ts, t_s, aim[:, 0])
        ay = np.interp(ts, t_s, aim[:, 1])
        az = np.interp(ts, t_s, aim[:, 2])
        eye = np.column_stack(
            [
                ex + 0.04 * np.sin(0.7 * ts + phase[0]),
                ey + 0.03 * np.sin(0.5 * ts + phase[1]),
                ez + 0.02 * np.sin(0.9 * ts + phase[2]),
            ]
        )
        out = np.empty((ts.shape[0], 4, 4))
        for i in range(ts.shape[0]):
            target = np.array([ax[i], ay[i] + aim_offset_y_m, az[i]])
            roll = 0.06 * math.sin(1.1 * ts[i] + phase[3])
            out[i] = look_at(eye[i], target, roll)
        return out

    return pose_fn


@dataclass(frozen=True)
class RenderedExport:
    """What was written and the truth per gaze sample.

    Attributes:
        folder: the export folder.
        camera: the scene camera at the video's size.
        gaze_t_s: gaze sample times, seconds from the recording's start.
        true_xy_m: true gaze point, shape ``(N, 2)``.
        on_table: the true point is on the table.
        in_view: the sample's nearest frame shows at least one whole tag.
        gaze_px: written pixels (noisy), shape ``(N, 2)``; NaN: outside the image (not written).
        floor_xy_m: the noisy pixel's ray cast under the TRUE head pose, shape ``(N, 2)``.
        frame_t_s: frame times, seconds from the start.
        start_ns: the recording's start (UTC ns).
        frame_table_from_camera: the true head pose of each frame, shape ``(F, 4, 4)``.
    """

    folder: Path
    camera: CameraModel
    gaze_t_s: np.ndarray
    true_xy_m: np.ndarray
    on_table: np.ndarray
    in_view: np.ndarray
    gaze_px: np.ndarray
    floor_xy_m: np.ndarray
    frame_t_s: np.ndarray
    start_ns: int
    frame_table_from_camera: np.ndarray

    def save_truth(self, path: Path) -> None:
        """The truth arrays as ``.npz``."""
        np.savez(
            path,
            gaze_t_s=self.gaze_t_s,
            true_xy_m=self.true_xy_m,
            on_table=self.on_table,
            in_view=self.in_view,
            floor_xy_m=self.floor_xy_m,
        )


def _cast(rays_cam: np.ndarray, poses: np.ndarray) -> np.ndarray:
    d = np.einsum("nij,nj->ni", poses[:, :3, :3], rays_cam)
    o = poses[:, :3, 3]
    with np.errstate(invalid="ignore", divide="ignore"):
        s = -o[:, 2] / d[:, 2]
    s = np.where(s > 0, s, np.nan)
    return np.asarray((o + d * s[:, None])[:, :2])


def _noisy(rays: np.ndarray, noise_deg: float, rng: np.random.Generator) -> np.ndarray:
    """Rays turned by Gaussian angles (per axis, degrees) about two axes normal to them."""
    if noise_deg <= 0:
        return rays
    ref = np.where(np.abs(rays[:, 0:1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    u = np.cross(rays, ref)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(rays, u)
    a = np.radians(rng.normal(0, noise_deg, (rays.shape[0], 2)))
    out = rays + np.tan(a[:, 0:1]) * u + np.tan(a[:, 1:2]) * v
    return np.asarray(out / np.linalg.norm(out, axis=1, keepdims=True))


def render_export(
    folder: Path,
    duration_s: float = 12.0,
    size_px: tuple[int, int] = (640, 480),
    noise_deg: float = 0.0,
    seed: int = 0,
    away_at_s: tuple[float, ...] = (4.0, 8.5),
    fps: float = 30.0,
    tags: TagLayout | None = None,
    scenario: Scenario | None = None,
    supersample: int = 2,
    cover_tags_after_s: float | None = None,
) -> RenderedExport:
    """Render one Neon Cloud export of the table and return the truth.

    Args:
        folder: the export folder to create.
        duration_s: recording length, seconds.
        size_px: video ``(width, height)``; Neon's lens scaled from 1600x1200.
        noise_deg: angular gaze noise, standard deviation per axis, degrees.
        seed: random seed (texture, fixations, noise).
        away_at_s: times when the head turns away from the table for 0.8 s.
        fps: scene video rate (Neon: 30 Hz).
        tags: the tags (default: :data:`TAGS`).
        scenario: head and gaze (default: :func:`seated_scenario`).
        supersample: pixels rendered per output pixel along each axis (1: fast, aliased).
        cover_tags_after_s: from then on every tag is hidden under a flat object.
    """
    (one,) = render_exports(
        [folder],
        [noise_deg],
        duration_s,
        size_px,
        seed,
        away_at_s,
        fps,
        tags,
        scenario,
        supersample,
        cover_tags_after_s=cover_tags_after_s,
    )
    return one


def render_exports(
    folders: list[Path],
    noise_deg: list[float],
    duration_s: float = 12.0,
    size_px: tuple[int, int] = (640, 480),
    seed: int = 0,
    away_at_s: tuple[float, ...] = (4.0, 8.5),
    fps: float = 30.0,
    tags: TagLayout | None = None,
    scenario: Scenario | None = None,
    supersample: int = 2,
    table_origin_m: tuple[float, float] = (0.0, 0.0),
    table_size_m: tuple[float, float] = (TABLE_W_M, TABLE_H_M),
    table_radius_m: float | None = None,
    cover_tags_after_s: float | None = None,
    detail: bool = True,
) -> list[RenderedExport]:
    """Render the video once and write one export per gaze noise level (same head, video).

    See :func:`render_export` for the arguments; ``folders[i]`` gets ``noise_deg[i]``.
    The table top spans ``table_origin_m`` to ``table_origin_m + table_size_m`` (a disc
    of ``table_radius_m`` inside that square when given). From ``cover_tags_after_s`` on
    every tag is hidden under a flat object (no tag can be seen). ``detail``: the table
    has wood grain and flat things on it (else only smooth blotches).
    """
    rng = np.random.default_rng(seed)
    folder = folders[0]
    layout_ = tags or layout()
    full = read_neon_scene_camera(NEON_JSON)
    cam = full.scaled(size_px[0] / full.width_px)
    assert (cam.width_px, cam.height_px) == size_px
    sc = scenario or seated_scenario(duration_s, rng, away_at_s=away_at_s)
    detail_rng = np.random.default_rng([seed, 7]) if detail else None
    texture = table_texture(rng, layout_, table_origin_m, table_size_m, table_radius_m, detail_rng)
    covered = None
    if cover_tags_after_s is not None:
        covered = cover_tags(texture, np.random.default_rng([seed, 8]), layout_, table_origin_m)
    folder.mkdir(parents=True, exist_ok=True)
    start_ns = 1_700_000_000_000_000_000 + int(rng.integers(0, 10**12))
    # frames: 30 Hz with a little jitter
    n_frames = int(duration_s * fps)
    frame_t = np.arange(n_frames) / fps + rng.uniform(-0.002, 0.002, n_frames)
    frame_t[0] = 0.0
    # supersampled pixel rays (fixed in the camera frame)
    ss = cam.scaled(float(supersample))
    grid = np.mgrid[0 : ss.height_px, 0 : ss.width_px].astype(np.float64)
    px = np.column_stack([grid[1].ravel(), grid[0].ravel()])
    rays = ss.pixels_to_rays(px)
    section = str(uuid.UUID(int=int(rng.integers(0, 2**63))))
    recording = str(uuid.UUID(int=int(rng.integers(0, 2**63))))
    end_ns = start_ns + int(duration_s * 1e9)
    video = folder / f"{section[:8]}_{start_ns}-{end_ns}.mp4"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter.fourcc(*"mp4v"), fps, size_px)
    if not writer.isOpened():
        raise RuntimeError("OpenCV cannot write mp4v video here")
    poses = sc.pose_fn(frame_t)
    in_view_frame = np.zeros(n_frames, dtype=bool)
    all_corners = layout_.corners_table_m.reshape(-1, 3)
    rx, ry, rz = (np.ascontiguousarray(rays[:, j], dtype=np.float32) for j in range(3))
    shape = (ss.height_px, ss.width_px)
    for i in range(n_frames):
        pose = poses[i].astype(np.float32)
        rot, o = pose[:3, :3], pose[:3, 3]
        dx = rot[0, 0] * rx + rot[0, 1] * ry + rot[0, 2] * rz
        dy = rot[1, 0] * rx + rot[1, 1] * ry + rot[1, 2] * rz
        dz = rot[2, 0] * rx + rot[2, 1] * ry + rot[2, 2] * rz
        with np.errstate(invalid="ignore", divide="ignore"):
            s = -o[2] / dz
        s[~(s > 0)] = np.nan  # rays above the horizon (and NaN rays) miss the plane
        mx = (o[0] + dx * s - table_origin_m[0]) / TEXTURE_M_PER_PX - 0.5
        my = (o[1] + dy * s - table_origin_m[1]) / TEXTURE_M_PER_PX - 0.5
        np.nan_to_num(mx, copy=False, nan=-10.0)
        np.nan_to_num(my, copy=False, nan=-10.0)
        hidden = covered is not None and frame_t[i] >= float(cover_tags_after_s or 0.0)
        img = cv2.remap(
            covered if hidden and covered is not None else texture,
            mx.reshape(shape),
            my.reshape(shape),
            cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=60.0,
        )
        small = cv2.resize(img, size_px, interpolation=cv2.INTER_AREA)
        bgr = cv2.cvtColor(np.clip(small, 0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)
        writer.write(bgr)
        # a tag is in view when all its corners project into the image
        cam_from_table = np.linalg.inv(pose)
        pc = np.einsum("ij,nj->ni", cam_from_table[:3, :3], all_corners) + cam_from_table[:3, 3]
        uv = cam.rays_to_pixels(pc)
        # a direction past the lens model's valid angle folds back into the image: only
        # pixels whose ray returns the same direction are really seen
        back = cam.pixels_to_rays(uv)
        unit = pc / np.linalg.norm(pc, axis=1, keepdims=True)
        seen = np.nan_to_num(np.sum(back * unit, axis=1)) > 1 - 1e-6
        seen &= np.all(
            np.isfinite(uv) & (uv >= 0) & (uv <= [cam.width_px - 1, cam.height_px - 1]), axis=1
        )
        in_view_frame[i] = bool(np.any(np.all(seen.reshape(-1, 4), axis=1))) and not hidden
    writer.release()
    # gaze: true point -> camera ray at the true pose -> noise -> pixel
    gt = sc.gaze_t_s
    gposes = sc.pose_fn(gt)
    p3 = sc.gaze_xyz_m
    inv = np.linalg.inv(gposes)
    rc = np.einsum("nij,nj->ni", inv[:, :3, :3], p3) + inv[:, :3, 3]
    rc /= np.linalg.norm(rc, axis=1, keepdims=True)
    near = np.clip(np.searchsorted(frame_t, gt), 0, n_frames - 1)
    prev = np.clip(near - 1, 0, n_frames - 1)
    near = np.where(np.abs(frame_t[prev] - gt) < np.abs(frame_t[near] - gt), prev, near)
    true_xy = np.where(sc.on_table[:, None], sc.gaze_xyz_m[:, :2], np.nan)
    out: list[RenderedExport] = []
    for k, (dest, noise) in enumerate(zip(folders, noise_deg, strict=True)):
        if dest != folder:
            dest.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(video, dest / video.name)
        noisy = _noisy(rc, noise, np.random.default_rng([seed, k]))
        gpx = cam.rays_to_pixels(noisy)
        inside_img = np.all(
            np.isfinite(gpx) & (gpx >= 0) & (gpx <= [cam.width_px - 1, cam.height_px - 1]),
            axis=1,
        )
        inside_img &= np.nan_to_num(np.sum(cam.pixels_to_rays(gpx) * noisy, axis=1)) > 1 - 1e-6
        gpx = np.round(np.where(inside_img[:, None], gpx, np.nan), 3)
        # the floor: the written pixel's ray under the true pose
        floor_xy = _cast(cam.pixels_to_rays(gpx), gposes)
        _write_files(dest, cam, gt, gpx, frame_t, start_ns, end_ns, section, recording, duration_s)
        out.append(
            RenderedExport(
                dest,
                cam,
                gt,
                true_xy,
                sc.on_table,
                in_view_frame[near],
                gpx,
                floor_xy,
                frame_t,
                start_ns,
                poses,
            )
        )
    return out


def _write_files(
    folder: Path,
    cam: CameraModel,
    gaze_t_s: np.ndarray,
    gaze_px: np.ndarray,
    frame_t_s: np.ndarray,
    start_ns: int,
    end_ns: int,
    section: str,
    recording: str,
    duration_s: float,
) -> None:
    k = cam.camera_matrix
    (folder / "scene_camera.json").write_text(
        json.dumps(
            {
                "camera_matrix": k.tolist(),
                "distortion_coefficients": [cam.dist_coefs.tolist()],
                "serial_number": "578846",
                "version": 1,
            }
        )
    )
    info = {
        "android_device_id": "e5ebe313d6c572a2",
        "android_device_model": "rtwo_ge",
        "android_device_name": "Neon Companion",
        "app_version": "2.9.19",
        "calib_version": 1,
        "data_format_version": "2.5",
        "duration": int(duration_s * 1e9),
        "firmware_version": [24, 8],
        "frame_id": "12",
        "frame_name": "I can see clearly now",
        "gaze_offset": [0.0, 0.0],
        "module_serial_number": "578846",
        "os_version": "15",
        "pipeline_version": "2.8.0",
        "recording_id": recording,
        "start_time": start_ns,
        "template_data": {
            "id": str(uuid.UUID(int=7)),
            "version": "1",
            "recording_name": "render",
            "data": {},
        },
        "wearer_id": str(uuid.UUID(int=9)),
        "gaze_mode": "binocular",
        "gaze_frequency": 200,
        "wearer_name": "rendered",
        "workspace_id": str(uuid.UUID(int=11)),
    }
    (folder / "info.json").write_text(json.dumps(info))
    lines = ["section id,recording id,timestamp [ns]"]
    lines += [f"{section},{recording},{start_ns + round(t * 1e9)}" for t in frame_t_s]
    (folder / "world_timestamps.csv").write_text("\n".join(lines) + "\n")
    cols = "section id,recording id,timestamp [ns],gaze x [px],gaze y [px],worn,fixation id,blink id,azimuth [deg],elevation [deg]"
    rows = [cols]
    rays = cam.pixels_to_rays(np.nan_to_num(gaze_px, nan=cam.width_px / 2))
    az = np.degrees(np.arctan2(rays[:, 0], rays[:, 2]))
    el = np.degrees(np.arctan2(-rays[:, 1], np.hypot(rays[:, 0], rays[:, 2])))
    for t, (x, y), a, e in zip(gaze_t_s, gaze_px, az, el, strict=True):
        if not np.isfinite(x):
            continue  # outside the scene camera: a real export has no such sample
        rows.append(
            f"{section},{recording},{start_ns + round(t * 1e9)},{x:.3f},{y:.3f},1.0,,,{a:.6f},{e:.6f}"
        )
    (folder / "gaze.csv").write_text("\n".join(rows) + "\n")
    events = ["recording id,timestamp [ns],name,type"]
    events += [
        f"{recording},{start_ns},recording.begin,recording",
        f"{recording},{end_ns},recording.end,recording",
    ]
    (folder / "events.csv").write_text("\n".join(events) + "\n")


def write_pro_lab_export(export: RenderedExport, folder: Path) -> tuple[Path, Path, Path]:
    """The rendered recording as a Pro Lab data export of a Glasses recording.

    Its gaze rows in Pro Lab's Glasses columns (whole pixels in the scene video, the
    recording clock in ms), a gyroscope row between samples, the scene video, and the
    camera model as a ``scene_camera.json`` (a file without an image size).
    """
    folder.mkdir()
    (video,) = sorted(export.folder.glob("*.mp4"))
    shutil.copyfile(video, folder / "scene.mp4")
    shutil.copyfile(export.folder / "scene_camera.json", folder / "scene_camera.json")
    w, h = export.camera.width_px, export.camera.height_px
    head = (
        "Recording timestamp [ms]\tSensor\tRecording media width [px]\tRecording media height [px]"
    )
    lines = [f"{head}\tGaze point X [MCS px]\tGaze point Y [MCS px]\tValidity left\tValidity right"]
    for t, (x, y) in zip(export.gaze_t_s, export.gaze_px, strict=True):
        ms = f"{t * 1000:.3f}"
        lines.append(f"{ms}\tGyroscope\t{w}\t{h}\t\t\t\t")
        if np.isfinite(x):
            lines.append(f"{ms}\tEye Tracker\t{w}\t{h}\t{x:.0f}\t{y:.0f}\tValid\tValid")
        else:
            lines.append(f"{ms}\tEye Tracker\t{w}\t{h}\t\t\tInvalid\tInvalid")
    tsv = folder / "Data Export.tsv"
    tsv.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return tsv, folder / "scene.mp4", folder / "scene_camera.json"
