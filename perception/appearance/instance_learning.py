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
   fitting cube outlines to it
   (:func:`~perception.appearance.cube_fit.cube_placements`), keeping the cube the
   crops' centres fall in;
4. the object gives a distribution over named colour classes (the share of its
   pixels in each class), a hue/saturation histogram, the mean colour, the size in
   metres (the side of the cube whose silhouette has its area and centroid,
   :func:`~perception.appearance.cube_fit.fit_cube`) with its spread over the views,
   and the mean appearance crop (the agreeing crops, re-centred on the object,
   resized to ``MEAN_CROP_PX``, averaged).

A learnt instance is found again in a new image with :meth:`InstanceLearner.detect`:
among the objects within a search radius of a guess, each separated from touching
ones first, the one whose colour histogram, mean colour, size and distance match
best; its table position is the centre of the cube of the learnt size whose
silhouette fits it.

Frames: the table frame is z up with z = 0 on the table top; each
:class:`~perception.geometry.camera.PinholeCamera`'s ``world_from_camera`` is its pose in
that frame. Images are BGR uint8.

The learner's inputs and outputs are in :mod:`~perception.appearance.instance_appearance`,
the background in :mod:`~perception.appearance.table_background`, the colour classes in
:mod:`~perception.appearance.colour_classes` and the cube outlines in
:mod:`~perception.appearance.cube_fit`; their names are importable from here too.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import Self

import numpy as np

from perception.appearance.colour_classes import (
    COLOUR_CLASSES,
    colour_classes,
    hs_histogram,
)
from perception.appearance.crops import AppearanceError
from perception.appearance.cube_fit import (
    fit_cube,
    in_front,
    one_cube,
    px_per_m2,
)
from perception.appearance.instance_appearance import (
    MEAN_CROP_PX,
    Crop,
    CropSite,
    Detection,
    InstanceAppearance,
    View,
    check_view,
    no_object,
)
from perception.appearance.instance_search import find_instance
from perception.appearance.table_background import (
    chroma,
    chroma_codes,
    foreground_mask,
    shared_background,
)
from perception.geometry.camera import PinholeCamera

__all__ = [
    "COLOUR_CLASSES",
    "Crop",
    "Detection",
    "InstanceAppearance",
    "InstanceLearner",
    "View",
    "colour_classes",
]

logger = logging.getLogger(__name__)

#: A view's foreground objects: its label image, shape ``(H, W)`` (0: background),
#: and each label's pixel count, shape ``(n,)``.
Objects = tuple[np.ndarray, np.ndarray]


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
            place is separated from it (:func:`~perception.appearance.cube_fit.one_cube`).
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
        return foreground_mask(image_bgr, self._fitted("background_"), self.chroma_tol)

    def _fitted(self, name: str) -> np.ndarray:
        if not hasattr(self, name):
            raise AppearanceError("this InstanceLearner is not fitted yet: call fit() first")
        return np.asarray(getattr(self, name))

    def _background_of(
        self, sites: Mapping[str, list[CropSite]], views: Sequence[View]
    ) -> np.ndarray:
        """The background colours the instances' crops share, shape ``(k, 4)``."""
        chromas = [chroma(v.image_bgr) for v in views]
        codes = [
            chroma_codes(c, v.image_bgr.max(axis=2))
            for (c, _), v in zip(chromas, views, strict=True)
        ]
        return shared_background(
            sites, codes, [b for _, b in chromas], self.background_share, self.border_share
        )

    # -- crops ------------------------------------------------------------------------

    def _crop_half_px(self, camera: PinholeCamera, xy_m: np.ndarray, sigma_m: float) -> int:
        half_m = float(
            np.clip(self.crop_sigmas * sigma_m, self.min_crop_half_m, self.max_crop_half_m)
        )
        return max(round(half_m * np.sqrt(px_per_m2(camera, xy_m, self.fixation_z_m))), 3)

    def _frame_of(self, times: np.ndarray | None, views: Sequence[View], n: int) -> np.ndarray:
        """Each fixation's view: -1 every view (no times), -2 none (no frame near its time)."""
        frame_of = np.full(n, -1)
        if times is not None:
            view_t = np.array([np.nan if v.t_s is None else v.t_s for v in views])
            if np.isfinite(view_t).any():
                gap = np.abs(times[:, None] - np.where(np.isfinite(view_t), view_t, np.inf))
                nearest = gap.argmin(axis=1)
                close = gap[np.arange(n), nearest] <= self.max_frame_dt_s
                frame_of = np.where(close, nearest, -2)
        return frame_of

    def _cut_crops(
        self,
        name: str,
        fixations_xy_m: np.ndarray,
        sigma_m: float,
        views: Sequence[View],
        t_s: np.ndarray | None = None,
    ) -> list[CropSite]:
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
        frame_of = self._frame_of(times, views, len(pts))
        out = []
        for k, view in enumerate(views):
            cam = view.camera
            xyz = np.column_stack([pts, np.full(len(pts), self.fixation_z_m)])
            uv = cam.project(xyz)
            front = in_front(cam, xyz)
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

    # -- objects ----------------------------------------------------------------------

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
            k, lab_ = cv2.connectedComponents(
                (fg & (classes == c)).astype(np.uint8), connectivity=8
            )
            if k > 1:
                labels = np.where(lab_ > 0, lab_ + (n - 1), labels)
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

    # -- one instance ---------------------------------------------------------------

    def _votes(
        self,
        crops: list[CropSite],
        views: Sequence[View],
        objects: Sequence[Objects],
        centre_xy_m: np.ndarray,
    ) -> list[int]:
        """Each crop's object (0: none, or one smaller than ``min_object_m``)."""
        votes: list[int] = []
        for k, uv, box in crops:
            labels, areas = objects[k]
            lab_ = self._vote(labels, box, uv)
            min_px = self.min_object_m**2 * px_per_m2(
                views[k].camera, centre_xy_m, self.fixation_z_m
            )
            votes.append(lab_ if lab_ and areas[lab_] >= min_px else 0)
        return votes

    def _winners(self, crops: list[CropSite], votes: list[int]) -> dict[int, int]:
        """View index -> the object at least ``min_votes`` of its crops show."""
        winners: dict[int, int] = {}
        for k in {c[0] for c in crops}:
            mine = [v for (kk, _, _), v in zip(crops, votes, strict=True) if kk == k and v]
            n_view = sum(c[0] == k for c in crops)
            if mine:
                vals, counts = np.unique(mine, return_counts=True)
                if counts.max() >= self.min_votes * n_view:
                    winners[k] = int(vals[np.argmax(counts)])
        return winners

    def _instance_masks(
        self,
        crops: list[CropSite],
        winners: Mapping[int, int],
        views: Sequence[View],
        objects: Sequence[Objects],
        centre_xy_m: np.ndarray,
    ) -> dict[int, np.ndarray]:
        """View index -> the instance's pixels, shape ``(H, W)``, in each view that shows it.

        The view's object is separated from touching ones: the cube most crop centres
        fall in.
        """
        masks: dict[int, np.ndarray] = {}
        for k, lab_ in winners.items():
            points = np.array([[round(c[1][0]), round(c[1][1])] for c in crops if c[0] == k])

            def votes_for(part: np.ndarray, only: np.ndarray, pts: np.ndarray = points) -> float:
                h, w = part.shape
                ok = (pts[:, 0] >= 0) & (pts[:, 1] >= 0) & (pts[:, 0] < w) & (pts[:, 1] < h)
                inside = float(part[pts[ok, 1], pts[ok, 0]].sum())
                return inside + 0.5 * float(only[pts[ok, 1], pts[ok, 0]].sum())

            part, _ = one_cube(
                views[k].camera,
                objects[k][0] == lab_,
                centre_xy_m,
                None,
                votes_for,
                self.min_cube_iou,
            )
            if part.any():
                masks[k] = part
        return masks

    def _learn_one(
        self,
        crops: list[CropSite],
        views: Sequence[View],
        objects: Sequence[Objects],
        centre_xy_m: np.ndarray,
        n_fixations: int,
    ) -> InstanceAppearance:
        votes = self._votes(crops, views, objects, centre_xy_m)
        winners = self._winners(crops, votes)
        out_crops = _crop_records(crops, votes, winners, objects)
        masks = self._instance_masks(crops, winners, views, objects, centre_xy_m)
        # a view whose object vanished when touching ones were pulled apart taught nothing
        out_crops = [
            c
            if not c.used or c.view in masks
            else Crop(c.view, c.centre_uv, c.box_xyxy, False, np.zeros_like(c.mask))
            for c in out_crops
        ]
        if not masks:
            return no_object(tuple(out_crops), n_fixations)
        sizes = _sizes_m(masks, views, centre_xy_m)
        pixels = np.concatenate([views[k].image_bgr[m] for k, m in masks.items()])
        classes = colour_classes(pixels)
        counts = np.bincount(classes, minlength=len(COLOUR_CLASSES)).astype(float)
        probs = counts / counts.sum()
        return InstanceAppearance(
            "learnt",
            {c: float(p) for c, p in zip(COLOUR_CLASSES, probs, strict=True)},
            COLOUR_CLASSES[int(np.argmax(probs))],
            hs_histogram(pixels),
            pixels.astype(float).mean(axis=0),
            float(np.median(sizes)) if sizes else float("nan"),
            float(np.std(sizes)) if sizes else float("nan"),
            _mean_crop(out_crops, masks, views),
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
            check_view(view)
        if not fixations_xy_m:
            raise AppearanceError("instance learning needs at least one instance")
        sig = dict(sigma_m or {})
        sites = {}
        centres = {}
        counts = {}
        for name, pts in fixations_xy_m.items():
            arr = np.asarray(pts, dtype=float).reshape(-1, 2)
            times = None if fixation_times_s is None else fixation_times_s.get(name)
            sites[name] = self._cut_crops(name, arr, sig.get(name, 0.0), views, times)
            finite = arr[np.isfinite(arr).all(axis=1)]
            centres[name] = np.median(finite, axis=0)
            counts[name] = len(finite)
        self.background_ = self._background_of(sites, views)
        objects = []
        for v in views:
            labels, n = self._objects(v.image_bgr, self.foreground(v.image_bgr))
            objects.append((labels, np.bincount(labels.ravel(), minlength=n)))
        self.appearances_ = {
            name: self._learn_one(sites[name], views, objects, centres[name], counts[name])
            for name in fixations_xy_m
        }
        logger.info(
            "learnt %d of %d instances against %d background colours",
            sum(a.status == "learnt" for a in self.appearances_.values()),
            len(self.appearances_),
            len(self.background_),
        )
        return self

    def _learnt(self, name: str) -> InstanceAppearance:
        """The learnt appearance of ``name``, which showed an object."""
        self._fitted("background_")
        if name not in self.appearances_:
            raise AppearanceError(f"no learnt instance '{name}'")
        app = self.appearances_[name]
        if app.status != "learnt":
            raise AppearanceError(f"instance '{name}' showed no object: nothing to detect")
        return app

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
        app = self._learnt(name)
        check_view(view)
        labels, n = self._objects(view.image_bgr, self.foreground(view.image_bgr))
        return find_instance(
            name, app, view, (labels, n), near_xy_m, radius_m, min_similarity, self.min_cube_iou
        )


def _crop_records(
    crops: list[CropSite],
    votes: list[int],
    winners: Mapping[int, int],
    objects: Sequence[Objects],
) -> list[Crop]:
    """Each crop, used when its vote is its view's winner, with the winner's pixels in it."""
    out: list[Crop] = []
    for (k, uv, box), v in zip(crops, votes, strict=True):
        x0, y0, x1, y1 = box
        used = k in winners and v == winners[k]
        sub = (
            objects[k][0][y0:y1, x0:x1] == winners[k]
            if used
            else np.zeros((y1 - y0, x1 - x0), bool)
        )
        out.append(Crop(k, uv, box, used, sub))
    return out


def _sizes_m(
    masks: Mapping[int, np.ndarray], views: Sequence[View], centre_xy_m: np.ndarray
) -> list[float]:
    """The side (metres) of the cube fitted in each view whose mask is inside the image."""
    sizes = []
    for k, m in masks.items():
        ys, xs = np.nonzero(m)
        h, w = m.shape
        if xs.min() > 0 and ys.min() > 0 and xs.max() < w - 1 and ys.max() < h - 1:
            _, side = fit_cube(
                views[k].camera, np.array([xs.mean(), ys.mean()]), float(m.sum()), centre_xy_m
            )
            sizes.append(side)
    return sizes


def _mean_crop(
    crops: Sequence[Crop], masks: Mapping[int, np.ndarray], views: Sequence[View]
) -> np.ndarray:
    """The mean appearance: the crops that agreed, re-centred on the object and resized.

    Returns:
        shape ``(MEAN_CROP_PX, MEAN_CROP_PX, 3)``, uint8 (zeros when no crop fits the image).
    """
    import cv2

    means = []
    for c in crops:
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
    if not means:
        return np.zeros((MEAN_CROP_PX, MEAN_CROP_PX, 3), np.uint8)
    return np.asarray(np.mean(means, axis=0).astype(np.uint8))
