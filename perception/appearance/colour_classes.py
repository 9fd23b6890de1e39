"""Named colour classes of pixels, hue/saturation histograms and their likeness.

A pixel's class is read from its HSV hue when it is saturated and bright enough
(:data:`HUE_CLASSES`), else it is white, grey or black. Images are BGR uint8.
"""

from __future__ import annotations

import numpy as np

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


def bhattacharyya(p: np.ndarray, q: np.ndarray) -> float:
    """Bhattacharyya coefficient of two normalised histograms of one shape (0-1)."""
    return float(np.sum(np.sqrt(p * q)))


def lab(image_bgr: np.ndarray) -> np.ndarray:
    """CIE Lab of a BGR uint8 image, shape ``(H, W, 3)``, uint8 (OpenCV's scaling)."""
    import cv2

    return np.asarray(cv2.cvtColor(image_bgr, cv2.COLOR_BGR2LAB))
