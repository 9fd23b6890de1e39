"""Finding a learnt instance again in a new image, near a guess of its place.

Among a view's foreground objects within a search radius of the guess, each
separated from touching ones first, the one whose colour histogram, mean colour,
size and distance match best; its table position is the centre of the cube of the
learnt size whose silhouette fits it (table frame, metres; images BGR uint8).
"""

from __future__ import annotations

import logging
from collections.abc import Callable

import numpy as np

from perception.appearance.colour_classes import bhattacharyya, hs_histogram, lab
from perception.appearance.cube_fit import (
    CubePlacement,
    box_silhouette,
    fit_cube,
    one_cube,
    px_per_m2,
)
from perception.appearance.instance_appearance import Detection, InstanceAppearance, View
from perception.geometry.camera import PinholeCamera

logger = logging.getLogger(__name__)


def find_instance(
    name: str,
    app: InstanceAppearance,
    view: View,
    objects: tuple[np.ndarray, int],
    near_xy_m: np.ndarray | tuple[float, float],
    radius_m: float,
    min_similarity: float,
    min_cube_iou: float,
) -> Detection:
    """The object of ``view`` that best matches a learnt appearance near a guess.

    Args:
        name: the instance (for the log).
        app: its learnt appearance (``status == "learnt"``).
        view: the new image and its camera (checked).
        objects: the view's foreground objects: a label image, shape ``(H, W)``
            (0: background), and the number of labels.
        near_xy_m: shape ``(2,)``, where it is thought to be (table frame, metres).
        radius_m: search radius around the guess (metres on the table).
        min_similarity: least Bhattacharyya coefficient of the colour histograms.
        min_cube_iou: an object one cube's outline fits worse than this (IoU) holds
            touching objects, which are separated first.

    Returns:
        The detection (``status == "not-found"`` when nothing matches).
    """
    labels, n = objects
    cam = view.camera
    near = np.asarray(near_xy_m, dtype=float)
    guess_uv = cam.project(np.array([[near[0], near[1], app.size_m / 2]]))[0]
    px_m = float(np.sqrt(px_per_m2(cam, near, app.size_m / 2)))
    radius_px = radius_m * px_m
    areas, centroids = _label_stats(labels, n)
    expected = max(box_silhouette(cam, near, app.size_m)[1], 1.0)
    mean_lab = lab(app.mean_bgr.clip(0, 255).astype(np.uint8)[None, None])[0, 0].astype(float)
    image_lab = lab(view.image_bgr).astype(float)
    likeness = _likeness(cam, image_lab, mean_lab, near, app.size_m, radius_m, expected)
    best: tuple[float, float, np.ndarray, CubePlacement | None] | None = None
    for i in range(1, n):
        if not 0.3 * expected <= areas[i] or np.linalg.norm(centroids[i] - guess_uv) > radius_px:
            continue
        here = labels == i
        sim = bhattacharyya(hs_histogram(view.image_bgr[here]), app.hs_hist)
        if sim < min_similarity:
            continue
        # touching objects are separated first: the cube of this instance in them
        part, placed = one_cube(cam, here, near, app.size_m, likeness, min_cube_iou)
        if not part.any():
            continue
        ys, xs = np.nonzero(part)
        d = float(np.linalg.norm(np.array([xs.mean(), ys.mean()]) - guess_uv))
        delta_e = float(np.linalg.norm(image_lab[part].mean(axis=0) - mean_lab))
        score = _match_score(sim, delta_e, part.sum() / expected, d, radius_px)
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
            "not-found", nan, (float("nan"), float("nan")), 0.0, np.zeros(labels.shape, bool)
        )
    _, best_sim, mask, placed = best
    ys, xs = np.nonzero(mask)
    uv = np.array([xs.mean(), ys.mean()])
    if placed is not None:  # separated from touching objects: the fitted outline's centre
        xy = placed.xy_m
    else:
        xy, _ = fit_cube(cam, uv, float(mask.sum()), near, app.size_m)
    return Detection("found", xy, (float(uv[0]), float(uv[1])), best_sim, mask)


def _label_stats(labels: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Each label's pixel count, shape ``(n,)``, and centroid (pixels), shape ``(n, 2)``."""
    areas = np.bincount(labels.ravel(), minlength=n).astype(float)
    yy, xx = np.indices(labels.shape)
    with np.errstate(invalid="ignore", divide="ignore"):
        centroids = np.column_stack(
            [
                np.bincount(labels.ravel(), xx.ravel(), minlength=n) / areas,
                np.bincount(labels.ravel(), yy.ravel(), minlength=n) / areas,
            ]
        )
    return areas, centroids


def _likeness(
    camera: PinholeCamera,
    image_lab: np.ndarray,
    mean_lab: np.ndarray,
    near_xy_m: np.ndarray,
    size_m: float,
    radius_m: float,
    expected_px: float,
) -> Callable[[np.ndarray, np.ndarray], float]:
    """How well a candidate cube's pixels match the learnt colour and the guessed place.

    The returned score (higher is better) takes a candidate's pixels and those only it
    explains, both shape ``(H, W)``; the latter are judged when they are a fifth of the
    expected area ``expected_px`` at least.
    """

    def likeness(part: np.ndarray, only: np.ndarray) -> float:
        seen = only if only.sum() >= 0.2 * expected_px else part
        if not seen.any():
            return -np.inf
        delta_e = float(np.linalg.norm(image_lab[seen].mean(axis=0) - mean_lab))
        ys_, xs_ = np.nonzero(part)
        xy_part = camera.ray_to_plane(np.array([[xs_.mean(), ys_.mean()]]), size_m / 2)[0]
        d_m = float(np.hypot(*(xy_part[:2] - near_xy_m)))
        return -((delta_e / 12.0) ** 2) - (d_m / (0.5 * radius_m)) ** 2

    return likeness


def _match_score(
    similarity: float, delta_e: float, area_ratio: float, distance_px: float, radius_px: float
) -> float:
    """A candidate's score (0-1): its histogram similarity, weighed down.

    By its colour difference (Lab), its area against the expected one and its distance
    (pixels) from the guess.
    """
    size_ratio = np.log(area_ratio)
    return (
        similarity
        * float(np.exp(-0.5 * (delta_e / 12.0) ** 2))
        * float(np.exp(-0.5 * (size_ratio / 0.3) ** 2))
        * float(np.exp(-0.5 * (distance_px / (0.5 * radius_px)) ** 2))
    )
