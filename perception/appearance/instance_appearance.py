"""What instance learning takes and gives: views, crops, appearances, detections.

A :class:`View` is an image of the table with its camera; the learner
(:class:`~perception.appearance.instance_learning.InstanceLearner`) turns views into an
:class:`InstanceAppearance` per instance and finds one again as a :class:`Detection`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from perception.appearance.colour_classes import COLOUR_CLASSES, HUE_BINS, SAT_BINS
from perception.appearance.crops import AppearanceError
from perception.geometry.camera import PinholeCamera

#: Side of the mean appearance crop (pixels).
MEAN_CROP_PX = 64

#: A crop to cut: the view's index, the projected fixation ``(u, v)`` (pixels) and the
#: box ``(x0, y0, x1, y1)`` in the image (x1, y1 exclusive).
CropSite = tuple[int, tuple[float, float], tuple[int, int, int, int]]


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


def no_object(crops: tuple[Crop, ...], n_fixations: int) -> InstanceAppearance:
    """The appearance of an empty place: no crop showed the instance's object."""
    return InstanceAppearance(
        "no-object",
        dict.fromkeys(COLOUR_CLASSES, 0.0),
        None,
        np.zeros((HUE_BINS, SAT_BINS)),
        np.zeros(3),
        float("nan"),
        float("nan"),
        np.zeros((MEAN_CROP_PX, MEAN_CROP_PX, 3), np.uint8),
        crops,
        n_fixations=n_fixations,
    )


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


def check_view(view: View) -> None:
    """Raise :class:`AppearanceError` unless ``view`` is a BGR uint8 image its camera's size."""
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
