"""The table's background colours: what the crops around different instances share.

A quantised chromaticity (``r, g / (r + g + b)``) is background if it lies on the
borders of the crops of at least half of the instances, or fills a large share of all
the crops' borders (the table around the objects). A pixel of a background
chromaticity is background over a range of brightness (its shading and shadows);
pixels too dark to have a colour are background too. Images are BGR uint8.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from perception.appearance.instance_appearance import CropSite

#: Bins per chromaticity axis of the background model.
CHROMA_BINS = 48
#: Pixels darker than this (their largest channel, 0-255) are background: too dark to
#: have a colour. A saturated object's shaded side is dark in the mean of its channels
#: but not in its largest.
MIN_BRIGHTNESS = 30.0


def chroma(image_bgr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Chromaticity ``(r, g) / (r + g + b)``, shape ``(H, W, 2)``, and brightness (0-255).

    Args:
        image_bgr: shape ``(H, W, 3)``, uint8.

    Returns:
        The chromaticity and the mean of the channels, shape ``(H, W)``.
    """
    bgr = image_bgr.astype(np.float32)
    total = bgr.sum(axis=2)
    rg = bgr[..., [2, 1]] / np.maximum(total, 1.0)[..., None]
    return rg, total / 3.0


def chroma_codes(rg: np.ndarray, value: np.ndarray) -> np.ndarray:
    """Quantised chromaticity of each pixel, -1 for pixels too dark to have one.

    Args:
        rg: shape ``(H, W, 2)``, the chromaticity (:func:`chroma`).
        value: shape ``(H, W)``, each pixel's largest channel (0-255).

    Returns:
        shape ``(H, W)``, int: ``r_bin * CHROMA_BINS + g_bin``, or -1.
    """
    q = np.minimum((rg * CHROMA_BINS).astype(np.int64), CHROMA_BINS - 1)
    codes = q[..., 0] * CHROMA_BINS + q[..., 1]
    return np.asarray(np.where(value >= MIN_BRIGHTNESS, codes, -1))


def shared_background(
    sites: Mapping[str, Sequence[CropSite]],
    codes: Sequence[np.ndarray],
    brights: Sequence[np.ndarray],
    background_share: float,
    border_share: float,
) -> np.ndarray:
    """Chromaticities the crops share, rows ``(r, g, brightness lo, brightness hi)``.

    Args:
        sites: instance name -> its crops (view index, centre, box).
        codes: per view, its :func:`chroma_codes`, shape ``(H, W)``.
        brights: per view, its brightness (:func:`chroma`), shape ``(H, W)``.
        background_share: a colour on the crops' borders of at least this share of
            the instances is background (with two instances or more).
        border_share: a colour filling at least this share of all the crops' border
            pixels is background.

    Returns:
        shape ``(k, 4)``: each background colour's chromaticity and its brightness
        range (2nd to 98th percentile, 0-255).
    """
    per_instance, border_counts, n_border = _border_tallies(sites, codes)
    n_inst = len(sites)
    chosen = {c for c, m in per_instance.items() if n_inst >= 2 and m >= background_share * n_inst}
    chosen |= {c for c, m in border_counts.items() if m >= border_share * n_border}
    if not chosen and border_counts:
        chosen = {max(border_counts, key=lambda c: border_counts[c])}
    rows = []
    for c in sorted(chosen):
        values = np.concatenate(
            [
                brights[k][y0:y1, x0:x1][codes[k][y0:y1, x0:x1] == c]
                for crops in sites.values()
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


def _border_tallies(
    sites: Mapping[str, Sequence[CropSite]], codes: Sequence[np.ndarray]
) -> tuple[dict[int, int], dict[int, int], int]:
    """What the crops' borders show.

    Returns:
        colour code -> the instances on half of whose crop borders it shows (3% of
        the border at least); colour code -> its border pixels over every crop; and
        the number of border pixels.
    """
    per_instance: dict[int, int] = {}
    border_counts: dict[int, int] = {}
    n_border = 0
    for crops in sites.values():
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
    return per_instance, border_counts, n_border


def foreground_mask(image_bgr: np.ndarray, background: np.ndarray, chroma_tol: float) -> np.ndarray:
    """Pixels that are neither of a background chromaticity nor too dark.

    A pixel is background when its chromaticity is within ``chroma_tol`` of a
    background colour's and its brightness inside that colour's range (widened
    by half below, for shadows, and 15% above); pixels darker than
    ``MIN_BRIGHTNESS`` are background too (so black objects are not learnt).

    Args:
        image_bgr: shape ``(H, W, 3)``, uint8.
        background: shape ``(k, 4)``, rows of :func:`shared_background`.
        chroma_tol: chromaticity distance (``r/(r+g+b)``, ``g/(r+g+b)``).

    Returns:
        shape ``(H, W)``, bool, opened by a 3x3 square.
    """
    import cv2

    rg, bright = chroma(image_bgr)
    fg = image_bgr.max(axis=2) >= MIN_BRIGHTNESS
    for r, g, lo, hi in background:
        close = (rg[..., 0] - r) ** 2 + (rg[..., 1] - g) ** 2 < chroma_tol**2
        fg &= ~(close & (bright >= 0.5 * lo) & (bright <= 1.15 * hi))
    fg_u8 = cv2.morphologyEx(fg.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    return np.asarray(fg_u8.astype(bool))
