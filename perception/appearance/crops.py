"""Instance learning: an appearance from camera crops around grounded locations.

As in the paper (IV-D), the background colour is estimated from what the crops
share, each crop is reduced to its largest foreground object, and the crops give a
distribution over the instance's colour and size. A learnt instance is then found
again in another image: the foreground blob of its colour nearest a guess.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from perception.errors import GlideError


class AppearanceError(GlideError):
    """An image that cannot be used, or an instance that cannot be found."""


@dataclass(frozen=True)
class Appearance:
    """A learnt instance appearance.

    Attributes:
        mean_bgr: shape ``(3,)``: mean colour of the instance's pixels (0-255).
        std_bgr: shape ``(3,)``: their spread.
        area_px: median area of the instance in the crops (pixels).
        mean_crop_bgr: the mean appearance, shape ``(h, w, 3)``, uint8.
    """

    mean_bgr: np.ndarray
    std_bgr: np.ndarray
    area_px: float
    mean_crop_bgr: np.ndarray


def _check_image(image_bgr: np.ndarray) -> None:
    if image_bgr.ndim != 3 or image_bgr.shape[2] != 3 or image_bgr.size == 0:
        raise AppearanceError(f"expected a BGR image of shape (H, W, 3), got {image_bgr.shape}")


def background_colours(image_bgr: np.ndarray, min_share: float = 0.2) -> np.ndarray:
    """Colours covering at least ``min_share`` of an image or crop, shape ``(k, 3)``.

    A crop at the table's edge shows two backgrounds (the table and the floor); an
    object covers far less of a crop than either.
    """
    _check_image(image_bgr)
    pixels = image_bgr.reshape(-1, 3)
    quant = (pixels // 16).astype(np.int64)
    codes = quant[:, 0] * 256 + quant[:, 1] * 16 + quant[:, 2]
    counts = np.bincount(codes)
    found = [int(c) for c in np.flatnonzero(counts >= min_share * codes.size)]
    if not found:
        found = [int(counts.argmax())]
    return np.array([pixels[codes == c].mean(axis=0) for c in found])


def foreground_mask(
    image_bgr: np.ndarray, background_bgr: np.ndarray, tol: float = 40.0
) -> np.ndarray:
    """Pixels farther than ``tol`` from every background colour, shape ``(H, W)``.

    Args:
        image_bgr: shape ``(H, W, 3)``.
        background_bgr: one colour, shape ``(3,)``, or several, shape ``(k, 3)``.
        tol: colour distance (0-255 units).
    """
    bgs = np.atleast_2d(background_bgr)
    diff = np.min([np.linalg.norm(image_bgr.astype(float) - bg, axis=2) for bg in bgs], axis=0)
    return np.asarray(diff > tol)


def _largest_component(
    mask: np.ndarray,
    near_uv: tuple[float, float] | None = None,
    area_range_px: tuple[float, float] | None = None,
) -> np.ndarray | None:
    import cv2

    n, labels, stats, centroids = cv2.connectedComponentsWithStats(
        mask.astype(np.uint8), connectivity=8
    )
    if n <= 1:
        return None
    h, w = mask.shape
    x, y = stats[1:, cv2.CC_STAT_LEFT], stats[1:, cv2.CC_STAT_TOP]
    cw, ch = stats[1:, cv2.CC_STAT_WIDTH], stats[1:, cv2.CC_STAT_HEIGHT]
    inside = (x > 0) & (y > 0) & (x + cw < w) & (y + ch < h)  # not cut by the crop
    areas = stats[1:, cv2.CC_STAT_AREA].astype(float)
    score = (
        areas.copy()
        if near_uv is None
        else -np.linalg.norm(centroids[1:] - np.asarray(near_uv), axis=1)
    )
    score = np.where(inside, score, score - 1e9)  # prefer whole objects
    if area_range_px is not None:
        lo, hi = area_range_px
        sized = (areas >= lo) & (areas <= hi)
        if not sized.any():
            return None
        score = np.where(sized, score, score - 2e9)  # of the right size
    best = 1 + int(np.argmax(score))
    return np.asarray(labels == best)


def learn_appearance(
    image_bgr: np.ndarray,
    pixels_uv: Sequence[tuple[float, float]],
    radius_px: int,
    expected_area_px: float | None = None,
) -> Appearance:
    """Learn an instance's appearance from crops centred at its grounded fixations.

    Args:
        image_bgr: a camera image of the table, shape ``(H, W, 3)``, uint8.
        pixels_uv: the grounded fixations (or the instance mean) projected into it.
        radius_px: half the crop size (from the instance's spread).
        expected_area_px: if known, only blobs of 0.4 to 2.5 times this area count.

    Raises:
        AppearanceError: a bad image, or no foreground object in any crop.
    """
    _check_image(image_bgr)
    h, w = image_bgr.shape[:2]
    colours, areas, crops = [], [], []
    for u, v in pixels_uv:
        x0, y0 = max(int(u) - radius_px, 0), max(int(v) - radius_px, 0)
        x1, y1 = min(int(u) + radius_px + 1, w), min(int(v) + radius_px + 1, h)
        crop = image_bgr[y0:y1, x0:x1]
        if crop.size == 0:
            continue
        # the background is what the crop shows most (the table around the object)
        area_range = (
            None if expected_area_px is None else (0.4 * expected_area_px, 2.5 * expected_area_px)
        )
        comp = _largest_component(
            foreground_mask(crop, background_colours(crop)), (u - x0, v - y0), area_range
        )
        if comp is None:
            continue
        colours.append(crop[comp].reshape(-1, 3).astype(float))
        areas.append(float(comp.sum()))
        crops.append(crop)
    if not colours:
        raise AppearanceError("no foreground object near the grounded location")
    pixels = np.concatenate(colours)
    size = min(c.shape[0] for c in crops), min(c.shape[1] for c in crops)
    mean_crop = np.mean([c[: size[0], : size[1]].astype(float) for c in crops], axis=0)
    return Appearance(
        pixels.mean(axis=0), pixels.std(axis=0), float(np.median(areas)), mean_crop.astype(np.uint8)
    )


def detect(
    image_bgr: np.ndarray,
    appearance: Appearance,
    near_uv: tuple[float, float],
    radius_px: float,
    tol: float = 45.0,
    ignore: np.ndarray | None = None,
) -> tuple[float, float] | None:
    """Where a learnt instance is in an image, or ``None``.

    It is the centroid of the blob of its colour nearest ``near_uv`` within
    ``radius_px``.

    Args:
        image_bgr: shape ``(H, W, 3)``, uint8.
        appearance: the learnt instance.
        near_uv: the guess (pixels).
        radius_px: search radius (pixels).
        tol: colour distance that still matches (0-255 units).
        ignore: optional mask of pixels that are never the instance.
    """
    import cv2

    _check_image(image_bgr)
    diff = np.linalg.norm(image_bgr.astype(float) - appearance.mean_bgr, axis=2)
    match = diff < tol
    if ignore is not None:
        match &= ~ignore
    mask = match.astype(np.uint8)
    n, _, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    best, best_d = None, float("inf")
    for i in range(1, n):
        if stats[i, cv2.CC_STAT_AREA] < 0.3 * appearance.area_px:
            continue
        d = float(np.linalg.norm(centroids[i] - np.asarray(near_uv)))
        if d < radius_px and d < best_d:
            best, best_d = (float(centroids[i][0]), float(centroids[i][1])), d
    return best


@dataclass(frozen=True)
class Blob:
    """A foreground object in an image.

    Attributes:
        centroid_uv: pixel centroid ``(u, v)``.
        area_px: its area.
        mean_bgr: shape ``(3,)``: its colour, the per-channel median of its pixels.
    """

    centroid_uv: tuple[float, float]
    area_px: float
    mean_bgr: np.ndarray


def object_blobs(
    image_bgr: np.ndarray,
    expected_area_px: float,
    tol: float = 40.0,
    ignore: np.ndarray | None = None,
) -> list[Blob]:
    """Foreground blobs of about one object's size (0.4 to 2.5 times ``expected_area_px``).

    Args:
        image_bgr: shape ``(H, W, 3)``, uint8.
        expected_area_px: one object's area in the image.
        tol: colour distance from the background (0-255 units).
        ignore: optional mask, shape ``(H, W)``, of pixels that are never objects
            (the robot itself, from its model and joint state).
    """
    import cv2

    # a whole image shows the table in many shades: every colour on 2% of it is background
    mask = foreground_mask(image_bgr, background_colours(image_bgr, min_share=0.02), tol)
    if ignore is not None:
        mask &= ~ignore
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(
        mask.astype(np.uint8), connectivity=8
    )
    out = []
    for i in range(1, n):
        area = float(stats[i, cv2.CC_STAT_AREA])
        if 0.4 * expected_area_px <= area <= 2.5 * expected_area_px:
            # the colour most of it shows: the per-channel median, which the shaded
            # sides of a tall object seen off-centre do not pull towards dark
            colour = np.median(image_bgr[labels == i].reshape(-1, 3).astype(float), axis=0)
            out.append(Blob((float(centroids[i][0]), float(centroids[i][1])), area, colour))
    return out


def associate(
    guesses_uv: Sequence[tuple[float, float]], blobs: Sequence[Blob], max_px: float
) -> list[int | None]:
    """One distinct blob per guess, minimising the total distance (Hungarian method).

    Args:
        guesses_uv: where each instance is thought to be (pixels).
        blobs: the candidates.
        max_px: a guess farther than this from its blob gets ``None``.

    Returns:
        The blob index of each guess, or ``None``.
    """
    from scipy.optimize import linear_sum_assignment

    if not blobs or not guesses_uv:
        return [None] * len(guesses_uv)
    g = np.asarray(guesses_uv, dtype=float)
    c = np.asarray([b.centroid_uv for b in blobs])
    cost = np.linalg.norm(g[:, None, :] - c[None, :, :], axis=2)
    rows, cols = linear_sum_assignment(np.minimum(cost, 10 * max_px))
    out: list[int | None] = [None] * len(guesses_uv)
    for r, col in zip(rows, cols, strict=True):
        if cost[r, col] <= max_px:
            out[int(r)] = int(col)
    return out


def appearance_of(blob: Blob, image_bgr: np.ndarray) -> Appearance:
    """The appearance of an associated blob (its colour, size and a crop around it)."""
    u, v = (round(x) for x in blob.centroid_uv)
    r = max(int(np.sqrt(blob.area_px)), 2)
    crop = image_bgr[max(v - r, 0) : v + r + 1, max(u - r, 0) : u + r + 1]
    return Appearance(blob.mean_bgr, np.zeros(3), blob.area_px, crop.copy())
