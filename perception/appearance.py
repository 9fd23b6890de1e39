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


def background_colour(image_bgr: np.ndarray) -> np.ndarray:
    """The dominant colour of an image or crop (the table), shape ``(3,)``."""
    _check_image(image_bgr)
    quant = (image_bgr.reshape(-1, 3) // 16).astype(np.int64)
    codes = quant[:, 0] * 256 + quant[:, 1] * 16 + quant[:, 2]
    mode = np.bincount(codes).argmax()
    sel = codes == mode
    return np.asarray(image_bgr.reshape(-1, 3)[sel].mean(axis=0))


def foreground_mask(
    image_bgr: np.ndarray, background_bgr: np.ndarray, tol: float = 40.0
) -> np.ndarray:
    """Pixels whose colour is farther than ``tol`` from the background, shape ``(H, W)``."""
    diff = np.linalg.norm(image_bgr.astype(float) - background_bgr, axis=2)
    return np.asarray(diff > tol)


def _largest_component(
    mask: np.ndarray, near_uv: tuple[float, float] | None = None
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
    best = 1 + int(np.argmax(score))
    return np.asarray(labels == best)


def learn_appearance(
    image_bgr: np.ndarray, pixels_uv: Sequence[tuple[float, float]], radius_px: int
) -> Appearance:
    """Learn an instance's appearance from crops centred at its grounded fixations.

    Args:
        image_bgr: a camera image of the table, shape ``(H, W, 3)``, uint8.
        pixels_uv: the grounded fixations (or the instance mean) projected into it.
        radius_px: half the crop size (from the instance's spread).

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
        comp = _largest_component(foreground_mask(crop, background_colour(crop)), (u - x0, v - y0))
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
    """
    import cv2

    _check_image(image_bgr)
    diff = np.linalg.norm(image_bgr.astype(float) - appearance.mean_bgr, axis=2)
    mask = (diff < tol).astype(np.uint8)
    n, _, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    best, best_d = None, float("inf")
    for i in range(1, n):
        if stats[i, cv2.CC_STAT_AREA] < 0.3 * appearance.area_px:
            continue
        d = float(np.linalg.norm(centroids[i] - np.asarray(near_uv)))
        if d < radius_px and d < best_d:
            best, best_d = (float(centroids[i][0]), float(centroids[i][1])), d
    return best
