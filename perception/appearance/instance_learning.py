"""Instance learning (the paper's IV-D): what each grounded instance looks like.

Arrays in, arrays out. For each instance the caller gives its grounded fixations
in the table frame (metres) and the learner is given images with their cameras
(:class:`View`). Then, as in the paper:

1. every fixation is projected into every image (at ``fixation_z_m`` above the
   table, an object's centre) and a square crop is cut around it, its half-size
   proportional to the instance's spread (``crop_sigmas`` times its 1-sigma, at
   least ``min_crop_half_m``);
2. the background is what the crops share: a quantised chromaticity
   (``r, g / (r + g + b)``) is background if it lies on the borders of the crops of
   at least half of the instances, or fills a large share of all the crops' borders
   (the table around the objects). The paper's "difference between every two
   crops" is read this way: a colour common to the surroundings of different
   instances is no one instance's. A pixel of a background chromaticity is
   background over a range of brightness (its shading and shadows); pixels too dark
   to have a colour are background too;
3. the foreground is split into objects (connected pixels of one colour class), and
   each crop votes for the object covering most of a disc at its centre; the object
   with most votes in a view is the instance's there (none if fewer than
   ``min_votes`` of the crops agree: an empty place). An object that one cube's
   outline does not fit (touching or overlapping neighbours) is separated by
   fitting cube outlines to it (:func:`cube_placements`), keeping the cube the
   crops' centres fall in;
4. the object gives a distribution over named colour classes (the share of its
   pixels in each class), a hue/saturation histogram, the mean colour, the size in
   metres (the side of the cube whose silhouette has its area and centroid,
   :func:`fit_cube`) with its spread over the views, and the mean appearance crop
   (the agreeing crops, re-centred on the object, resized to ``MEAN_CROP_PX``,
   averaged).

A learnt instance is found again in a new image with :meth:`InstanceLearner.detect`:
among the objects within a search radius of a guess, each separated from touching
ones first, the one whose colour histogram, mean colour, size and distance match
best; its table position is the centre of the cube of the learnt size whose
silhouette fits it.

Frames: the table frame is z up with z = 0 on the table top; each
:class:`~perception.geometry.camera.PinholeCamera`'s ``world_from_camera`` is its pose in
that frame. Images are BGR uint8.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal, Self

import numpy as np

from perception.appearance.crops import AppearanceError
from perception.geometry.camera import PinholeCamera

logger = logging.getLogger(__name__)

#: Side of the mean appearance crop (pixels).
MEAN_CROP_PX = 64
#: Hue (OpenCV 0-180) and saturation (0-256) bins of the colour histogram.
HUE_BINS, SAT_BINS = 18, 4
#: Named colour classes: hue ranges in degrees (0-360), for saturated pixels.
HUE_CLASSES: tuple[tuple[str, float, float], ...] = (
    ("red", 345.0, 15.0),
    ("orange", 15.0, 40.0),
    ("yellow", 40.0, 70.0),
    ("green", 70.0, 165.0),
    ("cyan", 165.0, 195.0),
    ("blue", 195.0, 255.0),
    ("purple", 255.0, 290.0),
    ("magenta", 290.0, 345.0),
)
#: Every colour class, the achromatic ones last.
COLOUR_CLASSES: tuple[str, ...] = (*(c for c, _, _ in HUE_CLASSES), "white", "grey", "black")
#: Below this saturation (0-255) a pixel is achromatic; below this value, black.
MIN_SATURATION, MIN_VALUE = 60, 30
#: Bins per chromaticity axis of the background model.
CHROMA_BINS = 48
#: Pixels darker than this (their largest channel, 0-255) are background: too dark to
#: have a colour. A saturated object's shaded side is dark in the mean of its channels
#: but not in its largest.
MIN_BRIGHTNESS = 30.0


@dataclass(frozen=True)
class View:
    """An image of the table and the camera that took it.

    Attributes:
        image_bgr: shape ``(H, W, 3)``, uint8.
        camera: intrinsics and pose in the table frame (its size must match the image).
        name: how messages name it (a file name).
        t_s: when it was taken (seconds, the fixation program's clock), for a moving
            camera's frames (the eye tracker's scene camera at its head pose): a
            fixation is then projected only into the frame nearest its time.
    """

    image_bgr: np.ndarray
    camera: PinholeCamera
    name: str = "image"
    t_s: float | None = None


@dataclass(frozen=True)
class Crop:
    """One crop around a projected fixation.

    Attributes:
        view: index of the view it was cut from.
        centre_uv: the projected fixation (pixels).
        box_xyxy: ``(x0, y0, x1, y1)`` of the crop in the image (x1, y1 exclusive).
        used: its object agreed with the instance's colour and was learnt from.
        mask: shape ``(y1 - y0, x1 - x0)``, the object's pixels in the crop (all
            False when none was found).
    """

    view: int
    centre_uv: tuple[float, float]
    box_xyxy: tuple[int, int, int, int]
    used: bool
    mask: np.ndarray


@dataclass(frozen=True)
class InstanceAppearance:
    """What one instance looks like.

    Attributes:
        status: ``"learnt"``, or ``"no-object"`` when no crop shows a foreground
            object (an empty place on the table, such as a building area).
        colour_probs: share of the instance's pixels in each of :data:`COLOUR_CLASSES`.
        colour: the most probable class (``None`` for no object).
        hs_hist: shape ``(HUE_BINS, SAT_BINS)``, the hue/saturation histogram (sums to 1).
        mean_bgr: shape ``(3,)``, mean colour of its pixels.
        size_m: median side of the square of its area at the table plane (metres).
        size_std_m: spread of that size over the crops (metres).
        mean_crop_bgr: shape ``(MEAN_CROP_PX, MEAN_CROP_PX, 3)`` uint8, the mean
            appearance (zeros for no object).
        crops: every crop cut for it.
        masks: view index -> shape ``(H, W)`` mask of its pixels in that view.
        n_fixations: fixations the crops came from.
    """

    status: Literal["learnt", "no-object"]
    colour_probs: dict[str, float]
    colour: str | None
    hs_hist: np.ndarray
    mean_bgr: np.ndarray
    size_m: float
    size_std_m: float
    mean_crop_bgr: np.ndarray
    crops: tuple[Crop, ...]
    masks: dict[int, np.ndarray] = field(default_factory=dict)
    n_fixations: int = 0

    @property
    def n_crops_used(self) -> int:
        """Crops the appearance was learnt from."""
        return sum(c.used for c in self.crops)


@dataclass(frozen=True)
class Detection:
    """A learnt instance found (or not) in an image.

    Attributes:
        status: ``"found"`` or ``"not-found"``.
        table_xy_m: shape ``(2,)``, the instance's centre on the table (NaN if not found).
        centroid_uv: the component's centroid (pixels; NaN if not found).
        similarity: Bhattacharyya coefficient of the colour histograms (0-1).
        mask: shape ``(H, W)``, its pixels.
    """

    status: Literal["found", "not-found"]
    table_xy_m: np.ndarray
    centroid_uv: tuple[float, float]
    similarity: float
    mask: np.ndarray


def _check_view(view: View) -> None:
    img = view.image_bgr
    if img.ndim != 3 or img.shape[2] != 3 or img.size == 0 or img.dtype != np.uint8:
        raise AppearanceError(
            f"{view.name}: expected a BGR uint8 image of shape (H, W, 3), "
            f"got {img.dtype} {img.shape}"
        )
    cam = view.camera
    if img.shape[:2] != (cam.height_px, cam.width_px):
        raise AppearanceError(
            f"{view.name}: image is {img.shape[1]}x{img.shape[0]} px, its camera "
            f"{cam.width_px}x{cam.height_px}"
        )


def _lab(image_bgr: np.ndarray) -> np.ndarray:
    import cv2

    return np.asarray(cv2.cvtColor(image_bgr, cv2.COLOR_BGR2LAB))


def _chroma(image_bgr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Chromaticity ``(r, g) / (r + g + b)``, shape ``(H, W, 2)``, and brightness (0-255)."""
    bgr = image_bgr.astype(np.float32)
    total = bgr.sum(axis=2)
    chroma = bgr[..., [2, 1]] / np.maximum(total, 1.0)[..., None]
    return chroma, total / 3.0


def _chroma_codes(chroma: np.ndarray, value: np.ndarray) -> np.ndarray:
    """Quantised chromaticity of each pixel, -1 for pixels too dark to have one."""
    q = np.minimum((chroma * CHROMA_BINS).astype(np.int64), CHROMA_BINS - 1)
    codes = q[..., 0] * CHROMA_BINS + q[..., 1]
    return np.asarray(np.where(value >= MIN_BRIGHTNESS, codes, -1))


def colour_classes(image_bgr: np.ndarray) -> np.ndarray:
    """The named colour class of each pixel (an index into :data:`COLOUR_CLASSES`).

    Args:
        image_bgr: shape ``(..., 3)``, uint8.

    Returns:
        shape ``(...)``, int.
    """
    import cv2

    flat = np.ascontiguousarray(image_bgr.reshape(-1, 1, 3))
    hsv = cv2.cvtColor(flat, cv2.COLOR_BGR2HSV).reshape(-1, 3).astype(float)
    hue_deg, sat, val = hsv[:, 0] * 2.0, hsv[:, 1], hsv[:, 2]
    out = np.full(hue_deg.shape, COLOUR_CLASSES.index("grey"), dtype=np.int64)
    chromatic = (sat >= MIN_SATURATION) & (val >= MIN_VALUE)
    for k, (_, lo, hi) in enumerate(HUE_CLASSES):
        inside = (hue_deg >= lo) | (hue_deg < hi) if lo > hi else (hue_deg >= lo) & (hue_deg < hi)
        out[chromatic & inside] = k
    out[~chromatic & (val >= 200)] = COLOUR_CLASSES.index("white")
    out[val < MIN_VALUE] = COLOUR_CLASSES.index("black")
    return out.reshape(image_bgr.shape[:-1])


def hs_histogram(pixels_bgr: np.ndarray) -> np.ndarray:
    """Normalised hue/saturation histogram of pixels, shape ``(HUE_BINS, SAT_BINS)``.

    Args:
        pixels_bgr: shape ``(N, 3)``, uint8.
    """
    import cv2

    if len(pixels_bgr) == 0:
        return np.zeros((HUE_BINS, SAT_BINS))
    hsv = cv2.cvtColor(np.ascontiguousarray(pixels_bgr.reshape(-1, 1, 3)), cv2.COLOR_BGR2HSV)
    h = np.minimum(hsv[:, 0, 0].astype(int) * HUE_BINS // 180, HUE_BINS - 1)
    s = np.minimum(hsv[:, 0, 1].astype(int) * SAT_BINS // 256, SAT_BINS - 1)
    hist = np.bincount(h * SAT_BINS + s, minlength=HUE_BINS * SAT_BINS).astype(float)
    return np.asarray(hist.reshape(HUE_BINS, SAT_BINS) / hist.sum())


def _bhattacharyya(p: np.ndarray, q: np.ndarray) -> float:
    return float(np.sum(np.sqrt(p * q)))


def _px_per_m2(camera: PinholeCamera, xy_m: np.ndarray, z_m: float) -> float:
    """Image area (pixels) of one square metre of the plane ``z_m`` at ``xy_m``."""
    d = 0.01
    pts = np.array(
        [[xy_m[0], xy_m[1], z_m], [xy_m[0] + d, xy_m[1], z_m], [xy_m[0], xy_m[1] + d, z_m]]
    )
    uv = camera.project(pts)
    a, b = uv[1] - uv[0], uv[2] - uv[0]
    return float(abs(a[0] * b[1] - a[1] * b[0]) / d**2)


def _in_front(camera: PinholeCamera, xyz_m: np.ndarray) -> np.ndarray:
    camera_from_world = np.linalg.inv(camera.world_from_camera)
    z = xyz_m @ camera_from_world[2, :3] + camera_from_world[2, 3]
    return np.asarray(z > 1e-6)


def _box_silhouette(
    camera: PinholeCamera, xy_m: np.ndarray, size_m: float
) -> tuple[np.ndarray, float]:
    """Centroid (pixels) and area (pixels) of a cube's silhouette standing at ``xy_m``."""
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
        c, a = _box_silhouette(camera, xy, s)
        if size_m is None and a > 0:
            s = float(np.clip(s * np.sqrt(area_px / a), 0.005, 1.0))
            c, a = _box_silhouette(camera, xy, s)
        centre_uv = camera.project(np.array([[xy[0], xy[1], s / 2]]))[0]
        xy = camera.ray_to_plane(np.array([centre_uv + (target - c)]), s / 2)[0, :2]
    return xy, s


def _cube_hull_px(
    camera: PinholeCamera, xy_m: np.ndarray, size_m: float, yaw_rad: float
) -> np.ndarray:
    """Image outline (convex hull, pixels) of a cube standing at ``xy_m``, shape ``(k, 2)``."""
    import cv2

    h = size_m / 2
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    local = np.array([[sx * h, sy * h] for sx in (-1, 1) for sy in (-1, 1)])
    foot = local @ np.array([[c, s], [-s, c]]) + xy_m
    corners = np.column_stack([np.vstack([foot, foot]), np.repeat([0.0, size_m], 4)])
    return np.asarray(cv2.convexHull(camera.project(corners).astype(np.float32))[:, 0, :])


def _hull_iou(camera: PinholeCamera, mask: np.ndarray, xy_m: np.ndarray, size_m: float) -> float:
    """Best IoU over yaw of a cube's outline with a mask."""
    import cv2

    best = 0.0
    ys, xs = np.nonzero(mask)
    x0, y0 = xs.min() - 20, ys.min() - 20
    roi = mask[max(y0, 0) : ys.max() + 21, max(x0, 0) : xs.max() + 21]
    off = np.array([max(x0, 0), max(y0, 0)])
    for yaw in np.radians([0.0, 15.0, 30.0, 45.0, 60.0, 75.0]):
        canvas = np.zeros(roi.shape, np.uint8)
        hull = np.round(_cube_hull_px(camera, xy_m, size_m, yaw) - off).astype(np.int32)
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
        hull = np.round(_cube_hull_px(camera, self.xy_m, self.size_m, self.yaw_rad)).astype(
            np.int32
        )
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
        hull = np.round(_cube_hull_px(camera, xy, s, yaw) - off).astype(np.int32)
        cv2.fillConvexPoly(canvas, hull, 1)
        n = float(canvas.sum())
        return float((roi & (canvas > 0)).sum()) / n if n else 0.0

    yaws = np.radians([0.0, 15.0, 30.0, 45.0, 60.0, 75.0])
    steps = np.arange(-search_m, search_m + 1e-9, 0.01)
    grid = np.array([[xy0_m[0] + a, xy0_m[1] + b] for a in steps for b in steps])
    centre_uv = camera.project(np.column_stack([grid, np.full(len(grid), 0.03)]))
    u = np.round(centre_uv[:, 0] - x0).astype(int)
    v = np.round(centre_uv[:, 1] - y0).astype(int)
    inside = (u >= 0) & (v >= 0) & (u < roi.shape[1]) & (v < roi.shape[0])
    inside[inside] = roi[v[inside], u[inside]]
    grid = grid[inside] if inside.any() else np.asarray([xy0_m], dtype=float)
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


class InstanceLearner:
    """Learns each grounded instance's appearance from camera images (paper IV-D).

    Follows the scikit-learn contract: ``__init__`` takes hyper-parameters only,
    :meth:`fit` returns ``self``, learnt state ends in ``_``.

    Args:
        crop_sigmas: crop half-size in multiples of the instance's 1-sigma (largest axis).
        min_crop_half_m: smallest crop half-size (metres on the table).
        max_crop_half_m: largest crop half-size (metres on the table).
        max_crops: at most this many fixations per instance are cropped (evenly spaced).
        background_share: a colour in the crops of at least this share of the
            instances is background.
        border_share: a colour filling at least this share of the crops' border
            pixels is background.
        chroma_tol: a pixel this close to a background colour's chromaticity
            (``r/(r+g+b)``, ``g/(r+g+b)``), and about as bright, is background.
        min_object_m: components smaller than a square of this side are noise (metres).
        consensus_tol: Lab distance from the instance's median colour beyond which a
            crop's component is another object.
        fixation_z_m: height at which the fixations are projected into the images
            (metres above the table): an object's centre rather than its base, so that
            in an oblique camera a crop is centred on the object's image, not on its
            base (which an object in front may hide).
        min_votes: an object is the instance's in a view only if at least this share
            of the view's crops show it at their centre (else: no object there).
        min_cube_iou: an object whose pixels a single cube's outline fits worse than
            this (IoU) holds several touching objects: the one nearest the grounded
            place is separated from it (:func:`single_cube`).
        max_frame_dt_s: with timed views (a moving camera's frames) and fixation
            times, a fixation is cropped from the frame nearest its time, if within
            this many seconds.
    """

    def __init__(
        self,
        crop_sigmas: float = 3.0,
        min_crop_half_m: float = 0.07,
        max_crop_half_m: float = 0.15,
        max_crops: int = 40,
        background_share: float = 0.5,
        border_share: float = 0.3,
        chroma_tol: float = 0.03,
        min_object_m: float = 0.015,
        consensus_tol: float = 30.0,
        fixation_z_m: float = 0.03,
        min_votes: float = 0.4,
        min_cube_iou: float = 0.75,
        max_frame_dt_s: float = 0.1,
    ) -> None:
        self.max_frame_dt_s = max_frame_dt_s
        self.min_votes = min_votes
        self.min_cube_iou = min_cube_iou
        self.crop_sigmas = crop_sigmas
        self.min_crop_half_m = min_crop_half_m
        self.max_crop_half_m = max_crop_half_m
        self.max_crops = max_crops
        self.background_share = background_share
        self.border_share = border_share
        self.chroma_tol = chroma_tol
        self.min_object_m = min_object_m
        self.consensus_tol = consensus_tol
        self.fixation_z_m = fixation_z_m

    # -- background ---------------------------------------------------------------

    def foreground(self, image_bgr: np.ndarray) -> np.ndarray:
        """Pixels that are neither of a learnt background chromaticity nor too dark.

        A pixel is background when its chromaticity is within ``chroma_tol`` of a
        background colour's and its brightness inside that colour's range (widened
        by half below, for shadows, and 15% above); pixels darker than
        ``MIN_BRIGHTNESS`` are background too (so black objects are not learnt).

        Args:
            image_bgr: shape ``(H, W, 3)``, uint8.

        Returns:
            shape ``(H, W)``, bool.

        Raises:
            AppearanceError: called before :meth:`fit`.
        """
        import cv2

        bg = self._fitted("background_")
        chroma, bright = _chroma(image_bgr)
        fg = image_bgr.max(axis=2) >= MIN_BRIGHTNESS
        for r, g, lo, hi in bg:
            close = (chroma[..., 0] - r) ** 2 + (chroma[..., 1] - g) ** 2 < self.chroma_tol**2
            fg &= ~(close & (bright >= 0.5 * lo) & (bright <= 1.15 * hi))
        fg_u8 = cv2.morphologyEx(fg.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
        return np.asarray(fg_u8.astype(bool))

    def _fitted(self, name: str) -> np.ndarray:
        if not hasattr(self, name):
            raise AppearanceError("this InstanceLearner is not fitted yet: call fit() first")
        return np.asarray(getattr(self, name))

    def _crop_half_px(self, camera: PinholeCamera, xy_m: np.ndarray, sigma_m: float) -> int:
        half_m = float(
            np.clip(self.crop_sigmas * sigma_m, self.min_crop_half_m, self.max_crop_half_m)
        )
        return max(round(half_m * np.sqrt(_px_per_m2(camera, xy_m, self.fixation_z_m))), 3)

    def _cut_crops(
        self,
        name: str,
        fixations_xy_m: np.ndarray,
        sigma_m: float,
        views: Sequence[View],
        t_s: np.ndarray | None = None,
    ) -> list[tuple[int, tuple[float, float], tuple[int, int, int, int]]]:
        finite = np.isfinite(fixations_xy_m).all(axis=1)
        pts = fixations_xy_m[finite]
        times = None if t_s is None else np.asarray(t_s, dtype=float)[finite]
        if len(pts) == 0:
            raise AppearanceError(f"instance '{name}' has no grounded fixations")
        if len(pts) > self.max_crops:
            pick = np.linspace(0, len(pts) - 1, self.max_crops).round().astype(int)
            pts = pts[pick]
            times = None if times is None else times[pick]
        centre = np.median(pts, axis=0)
        # a moving camera's frames: each fixation goes into the frame nearest its time
        frame_of = np.full(len(pts), -1)
        if times is not None:
            view_t = np.array([np.nan if v.t_s is None else v.t_s for v in views])
            if np.isfinite(view_t).any():
                gap = np.abs(times[:, None] - np.where(np.isfinite(view_t), view_t, np.inf))
                nearest = gap.argmin(axis=1)
                close = gap[np.arange(len(pts)), nearest] <= self.max_frame_dt_s
                frame_of = np.where(close, nearest, -2)
        out = []
        for k, view in enumerate(views):
            cam = view.camera
            xyz = np.column_stack([pts, np.full(len(pts), self.fixation_z_m)])
            uv = cam.project(xyz)
            front = _in_front(cam, xyz)
            half = self._crop_half_px(cam, centre, sigma_m)
            mine = (frame_of == k) | (frame_of == -1) | (view.t_s is None)  # static: all
            for (u, v), ok in zip(uv, front & mine, strict=True):
                if not ok or not (0 <= u < cam.width_px and 0 <= v < cam.height_px):
                    continue
                x0, y0 = max(round(u) - half, 0), max(round(v) - half, 0)
                x1 = min(round(u) + half + 1, cam.width_px)
                y1 = min(round(v) + half + 1, cam.height_px)
                out.append((k, (float(u), float(v)), (x0, y0, x1, y1)))
        if not out:
            if (frame_of == -2).all():
                raise AppearanceError(
                    f"instance '{name}': no scene frame within {self.max_frame_dt_s:g} s of "
                    f"its {len(pts)} fixations"
                )
            where = "the image" if len(views) == 1 else f"all {len(views)} images"
            raise AppearanceError(
                f"instance '{name}': all its {len(pts)} crops fall outside {where}"
            )
        return out

    def _background(
        self,
        boxes: Mapping[str, list[tuple[int, tuple[float, float], tuple[int, int, int, int]]]],
        codes: Sequence[np.ndarray],
        brights: Sequence[np.ndarray],
    ) -> np.ndarray:
        """Chromaticities the crops share, rows ``(r, g, brightness lo, brightness hi)``."""
        n_inst = len(boxes)
        per_instance: dict[int, int] = {}
        border_counts: dict[int, int] = {}
        n_border = 0
        for crops in boxes.values():
            seen: dict[int, int] = {}
            for k, _, (x0, y0, x1, y1) in crops:
                patch = codes[k][y0:y1, x0:x1]
                ring = np.concatenate([patch[0], patch[-1], patch[1:-1, 0], patch[1:-1, -1]])
                vals, counts = np.unique(ring, return_counts=True)
                for c in vals[(counts >= 0.03 * ring.size) & (vals >= 0)]:
                    seen[int(c)] = seen.get(int(c), 0) + 1
                n_border += ring.size
                for c, m in zip(*np.unique(ring[ring >= 0], return_counts=True), strict=True):
                    border_counts[int(c)] = border_counts.get(int(c), 0) + int(m)
            for c, m in seen.items():
                if m >= 0.5 * len(crops):
                    per_instance[c] = per_instance.get(c, 0) + 1
        chosen = {
            c
            for c, m in per_instance.items()
            if n_inst >= 2 and m >= self.background_share * n_inst
        }
        chosen |= {c for c, m in border_counts.items() if m >= self.border_share * n_border}
        if not chosen and border_counts:
            chosen = {max(border_counts, key=lambda c: border_counts[c])}
        rows = []
        for c in sorted(chosen):
            values = np.concatenate(
                [
                    brights[k][y0:y1, x0:x1][codes[k][y0:y1, x0:x1] == c]
                    for crops in boxes.values()
                    for k, _, (x0, y0, x1, y1) in crops
                ]
            )
            lo, hi = np.percentile(values, [2, 98]) if values.size else (0.0, 255.0)
            rows.append(
                (
                    (c // CHROMA_BINS + 0.5) / CHROMA_BINS,
                    (c % CHROMA_BINS + 0.5) / CHROMA_BINS,
                    lo,
                    hi,
                )
            )
        return np.array(rows, dtype=float).reshape(-1, 4)

    # -- one instance ---------------------------------------------------------------

    def _objects(self, image_bgr: np.ndarray, fg: np.ndarray) -> tuple[np.ndarray, int]:
        """Foreground objects of a view: connected pixels of one colour class.

        Returns:
            A label image, shape ``(H, W)`` (0: background), and the number of labels.
        """
        import cv2

        classes = colour_classes(image_bgr)
        labels = np.zeros(fg.shape, np.int32)
        n = 1
        for c in np.unique(classes[fg]):
            k, lab = cv2.connectedComponents((fg & (classes == c)).astype(np.uint8), connectivity=8)
            if k > 1:
                labels = np.where(lab > 0, lab + (n - 1), labels)
                n += k - 1
        return labels, n

    def _vote(
        self, labels: np.ndarray, box: tuple[int, int, int, int], centre_uv: tuple[float, float]
    ) -> int:
        """The object a crop shows nearest its centre (0: none)."""
        x0, y0, x1, y1 = box
        sub = labels[y0:y1, x0:x1]
        if not sub.any():
            return 0
        h, w = sub.shape
        yy, xx = np.mgrid[0:h, 0:w]
        d2 = (xx - (centre_uv[0] - x0)) ** 2 + (yy - (centre_uv[1] - y0)) ** 2
        r_central = max(min(h, w) / 5.0, 2.0)
        central = sub[(d2 <= r_central**2) & (sub > 0)]
        if not central.size:
            return 0
        vals, counts = np.unique(central, return_counts=True)
        return int(vals[np.argmax(counts)])

    def _one_object(
        self,
        camera: PinholeCamera,
        mask: np.ndarray,
        xy0_m: np.ndarray,
        size_m: float | None,
        prefer: Callable[[np.ndarray, np.ndarray], float],
    ) -> tuple[np.ndarray, CubePlacement | None]:
        """The mask if one cube fits it, else the cube in it that ``prefer`` scores highest.

        Args:
            camera: the view's camera.
            mask: shape ``(H, W)``, an object (maybe several touching ones).
            xy0_m: shape ``(2,)``, where the instance is thought to be.
            size_m: its side, if known.
            prefer: scores a candidate cube from its pixels and the pixels only it
                explains (no other candidate's outline covers them), both ``(H, W)``.

        Returns:
            The cube's pixels, and its fitted placement when it was separated from
            touching objects (``None``: the mask is one object).
        """
        ys, xs = np.nonzero(mask)
        xy, side = fit_cube(
            camera, np.array([xs.mean(), ys.mean()]), float(mask.sum()), xy0_m, size_m
        )
        if _hull_iou(camera, mask, xy, side) >= self.min_cube_iou:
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

    def _learn_one(
        self,
        crops: list[tuple[int, tuple[float, float], tuple[int, int, int, int]]],
        views: Sequence[View],
        objects: Sequence[tuple[np.ndarray, np.ndarray]],
        centre_xy_m: np.ndarray,
        n_fixations: int,
    ) -> InstanceAppearance:
        import cv2

        votes: list[int] = []
        for k, uv, box in crops:
            labels, areas = objects[k]
            lab = self._vote(labels, box, uv)
            min_px = self.min_object_m**2 * _px_per_m2(
                views[k].camera, centre_xy_m, self.fixation_z_m
            )
            votes.append(lab if lab and areas[lab] >= min_px else 0)
        winners: dict[int, int] = {}
        for k in {c[0] for c in crops}:
            mine = [v for (kk, _, _), v in zip(crops, votes, strict=True) if kk == k and v]
            n_view = sum(c[0] == k for c in crops)
            if mine:
                vals, counts = np.unique(mine, return_counts=True)
                if counts.max() >= self.min_votes * n_view:
                    winners[k] = int(vals[np.argmax(counts)])
        out_crops: list[Crop] = []
        masks: dict[int, np.ndarray] = {}
        for (k, uv, box), v in zip(crops, votes, strict=True):
            x0, y0, x1, y1 = box
            used = k in winners and v == winners[k]
            sub = (
                objects[k][0][y0:y1, x0:x1] == winners[k]
                if used
                else np.zeros((y1 - y0, x1 - x0), bool)
            )
            out_crops.append(Crop(k, uv, box, used, sub))
        for k, lab in winners.items():
            points = np.array([[round(c[1][0]), round(c[1][1])] for c in crops if c[0] == k])

            def votes_for(part: np.ndarray, only: np.ndarray, pts: np.ndarray = points) -> float:
                h, w = part.shape
                ok = (pts[:, 0] >= 0) & (pts[:, 1] >= 0) & (pts[:, 0] < w) & (pts[:, 1] < h)
                inside = float(part[pts[ok, 1], pts[ok, 0]].sum())
                return inside + 0.5 * float(only[pts[ok, 1], pts[ok, 0]].sum())

            part, _ = self._one_object(
                views[k].camera, objects[k][0] == lab, centre_xy_m, None, votes_for
            )
            if part.any():
                masks[k] = part
        # a view whose object vanished when touching ones were pulled apart taught nothing
        out_crops = [
            c
            if not c.used or c.view in masks
            else Crop(c.view, c.centre_uv, c.box_xyxy, False, np.zeros_like(c.mask))
            for c in out_crops
        ]
        if not masks:
            return InstanceAppearance(
                "no-object",
                dict.fromkeys(COLOUR_CLASSES, 0.0),
                None,
                np.zeros((HUE_BINS, SAT_BINS)),
                np.zeros(3),
                float("nan"),
                float("nan"),
                np.zeros((MEAN_CROP_PX, MEAN_CROP_PX, 3), np.uint8),
                tuple(out_crops),
                n_fixations=n_fixations,
            )
        sizes, means = [], []
        for k, m in masks.items():
            ys, xs = np.nonzero(m)
            h, w = m.shape
            if xs.min() > 0 and ys.min() > 0 and xs.max() < w - 1 and ys.max() < h - 1:
                _, side = fit_cube(
                    views[k].camera, np.array([xs.mean(), ys.mean()]), float(m.sum()), centre_xy_m
                )
                sizes.append(side)
        # the mean appearance: the crops that agreed, re-centred on the object and resized
        for c in out_crops:
            if not c.used:
                continue
            ys, xs = np.nonzero(masks[c.view])
            cu, cv_ = xs.mean(), ys.mean()
            side = 1.6 * max(xs.max() - xs.min() + 1, ys.max() - ys.min() + 1)
            img = views[c.view].image_bgr
            # centred between the object and the fixation: the crops' own jitter shows
            cu, cv_ = 0.5 * (cu + c.centre_uv[0]), 0.5 * (cv_ + c.centre_uv[1])
            a0, b0 = round(cu - side / 2), round(cv_ - side / 2)
            a1, b1 = a0 + round(side), b0 + round(side)
            if a0 >= 0 and b0 >= 0 and a1 <= img.shape[1] and b1 <= img.shape[0] and a1 > a0:
                patch = cv2.resize(
                    img[b0:b1, a0:a1], (MEAN_CROP_PX, MEAN_CROP_PX), interpolation=cv2.INTER_AREA
                )
                means.append(patch.astype(float))
        pixels = np.concatenate([views[k].image_bgr[m] for k, m in masks.items()])
        classes = colour_classes(pixels)
        counts = np.bincount(classes, minlength=len(COLOUR_CLASSES)).astype(float)
        probs = counts / counts.sum()
        mean_crop = (
            np.mean(means, axis=0).astype(np.uint8)
            if means
            else np.zeros((MEAN_CROP_PX, MEAN_CROP_PX, 3), np.uint8)
        )
        return InstanceAppearance(
            "learnt",
            {c: float(p) for c, p in zip(COLOUR_CLASSES, probs, strict=True)},
            COLOUR_CLASSES[int(np.argmax(probs))],
            hs_histogram(pixels),
            pixels.astype(float).mean(axis=0),
            float(np.median(sizes)) if sizes else float("nan"),
            float(np.std(sizes)) if sizes else float("nan"),
            mean_crop,
            tuple(out_crops),
            masks,
            n_fixations,
        )

    # -- the estimator ----------------------------------------------------------------

    def fit(
        self,
        fixations_xy_m: Mapping[str, np.ndarray],
        views: Sequence[View],
        sigma_m: Mapping[str, float] | None = None,
        fixation_times_s: Mapping[str, np.ndarray] | None = None,
    ) -> Self:
        """Learn the appearance of every instance.

        Args:
            fixations_xy_m: instance name -> its grounded fixations, shape ``(N, 2)``,
                metres in the table frame (NaN rows are skipped).
            views: the images and their cameras.
            sigma_m: instance name -> 1-sigma of its position (metres; largest axis);
                the crop size follows it. Missing: ``min_crop_half_m``.
            fixation_times_s: instance name -> the times of its fixations, shape
                ``(N,)``, seconds: with views that have times (scene frames of a
                moving camera), each fixation is cropped only from the frame nearest
                its time (within ``max_frame_dt_s``). Without: every fixation is
                cropped from every view (static cameras).

        Returns:
            ``self``, with ``background_`` (shape ``(k, 4)``: chromaticity ``r, g`` and
            the brightness range of each background colour) and
            ``appearances_`` (name -> :class:`InstanceAppearance`).

        Raises:
            AppearanceError: no views, a bad image, an instance without fixations, or
                one whose crops all fall outside every image.
        """
        if not views:
            raise AppearanceError("instance learning needs at least one image")
        for view in views:
            _check_view(view)
        if not fixations_xy_m:
            raise AppearanceError("instance learning needs at least one instance")
        sig = dict(sigma_m or {})
        boxes = {}
        centres = {}
        counts = {}
        for name, pts in fixations_xy_m.items():
            arr = np.asarray(pts, dtype=float).reshape(-1, 2)
            times = None if fixation_times_s is None else fixation_times_s.get(name)
            boxes[name] = self._cut_crops(name, arr, sig.get(name, 0.0), views, times)
            finite = arr[np.isfinite(arr).all(axis=1)]
            centres[name] = np.median(finite, axis=0)
            counts[name] = len(finite)
        chromas = [_chroma(v.image_bgr) for v in views]
        codes = [
            _chroma_codes(c, v.image_bgr.max(axis=2))
            for (c, _), v in zip(chromas, views, strict=True)
        ]
        self.background_ = self._background(boxes, codes, [b for _, b in chromas])
        objects = []
        for v in views:
            labels, n = self._objects(v.image_bgr, self.foreground(v.image_bgr))
            objects.append((labels, np.bincount(labels.ravel(), minlength=n)))
        self.appearances_ = {
            name: self._learn_one(boxes[name], views, objects, centres[name], counts[name])
            for name in fixations_xy_m
        }
        logger.info(
            "learnt %d of %d instances against %d background colours",
            sum(a.status == "learnt" for a in self.appearances_.values()),
            len(self.appearances_),
            len(self.background_),
        )
        return self

    def detect(
        self,
        name: str,
        view: View,
        near_xy_m: np.ndarray | tuple[float, float],
        radius_m: float = 0.10,
        min_similarity: float = 0.5,
    ) -> Detection:
        """Find a learnt instance in a new image near a guess.

        Args:
            name: the instance.
            view: the new image and its camera.
            near_xy_m: shape ``(2,)``, where it is thought to be (table frame, metres).
            radius_m: search radius around the guess (metres on the table).
            min_similarity: least Bhattacharyya coefficient of the colour histograms.

        Returns:
            The detection (``status == "not-found"`` when nothing matches).

        Raises:
            AppearanceError: unfitted, an unknown or unlearnt instance, or a bad image.
        """
        self._fitted("background_")
        if name not in self.appearances_:
            raise AppearanceError(f"no learnt instance '{name}'")
        app = self.appearances_[name]
        if app.status != "learnt":
            raise AppearanceError(f"instance '{name}' showed no object: nothing to detect")
        _check_view(view)
        cam = view.camera
        near = np.asarray(near_xy_m, dtype=float)
        guess_uv = cam.project(np.array([[near[0], near[1], app.size_m / 2]]))[0]
        px_m = float(np.sqrt(_px_per_m2(cam, near, app.size_m / 2)))
        radius_px = radius_m * px_m
        fg = self.foreground(view.image_bgr)
        labels, n = self._objects(view.image_bgr, fg)
        areas = np.bincount(labels.ravel(), minlength=n).astype(float)
        yy, xx = np.indices(labels.shape)
        with np.errstate(invalid="ignore", divide="ignore"):
            centroids = np.column_stack(
                [
                    np.bincount(labels.ravel(), xx.ravel(), minlength=n) / areas,
                    np.bincount(labels.ravel(), yy.ravel(), minlength=n) / areas,
                ]
            )
        expected = max(_box_silhouette(cam, near, app.size_m)[1], 1.0)
        mean_lab = _lab(app.mean_bgr.clip(0, 255).astype(np.uint8)[None, None])[0, 0].astype(float)
        image_lab = _lab(view.image_bgr).astype(float)

        def likeness(part: np.ndarray, only: np.ndarray) -> float:
            seen = only if only.sum() >= 0.2 * expected else part
            if not seen.any():
                return -np.inf
            delta_e = float(np.linalg.norm(image_lab[seen].mean(axis=0) - mean_lab))
            ys_, xs_ = np.nonzero(part)
            xy_part = cam.ray_to_plane(np.array([[xs_.mean(), ys_.mean()]]), app.size_m / 2)[0]
            d_m = float(np.hypot(*(xy_part[:2] - near)))
            return -((delta_e / 12.0) ** 2) - (d_m / (0.5 * radius_m)) ** 2

        best: tuple[float, float, np.ndarray, CubePlacement | None] | None = None
        for i in range(1, n):
            if (
                not 0.3 * expected <= areas[i]
                or np.linalg.norm(centroids[i] - guess_uv) > radius_px
            ):
                continue
            here = labels == i
            sim = _bhattacharyya(hs_histogram(view.image_bgr[here]), app.hs_hist)
            if sim < min_similarity:
                continue
            # touching objects are separated first: the cube of this instance in them
            part, placed = self._one_object(cam, here, near, app.size_m, likeness)
            if not part.any():
                continue
            ys, xs = np.nonzero(part)
            d = float(np.linalg.norm(np.array([xs.mean(), ys.mean()]) - guess_uv))
            delta_e = float(np.linalg.norm(image_lab[part].mean(axis=0) - mean_lab))
            size_ratio = np.log(part.sum() / expected)
            score = (
                sim
                * float(np.exp(-0.5 * (delta_e / 12.0) ** 2))
                * float(np.exp(-0.5 * (size_ratio / 0.3) ** 2))
                * float(np.exp(-0.5 * (d / (0.5 * radius_px)) ** 2))
            )
            logger.debug(
                "%s candidate %d: %d px of %d (expected %.0f), similarity %.2f, dE %.1f, "
                "%.0f px away: %.3g",
                name,
                i,
                part.sum(),
                areas[i],
                expected,
                sim,
                delta_e,
                d,
                score,
            )
            if best is None or score > best[0]:
                best = (score, sim, part, placed)
        if best is None:
            nan = np.full(2, np.nan)
            return Detection(
                "not-found", nan, (float("nan"), float("nan")), 0.0, np.zeros(fg.shape, bool)
            )
        _, best_sim, mask, placed = best
        ys, xs = np.nonzero(mask)
        uv = np.array([xs.mean(), ys.mean()])
        if placed is not None:  # separated from touching objects: the fitted outline's centre
            xy = placed.xy_m
        else:
            xy, _ = fit_cube(cam, uv, float(mask.sum()), near, app.size_m)
        return Detection("found", xy, (float(uv[0]), float(uv[1])), best_sim, mask)
