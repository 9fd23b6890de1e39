"""The in-memory recording every eye-tracker reader returns, and the demo folder it becomes.

A reader (one module per vendor format: :mod:`perception.recordings.pupil_core`,
:mod:`perception.recordings.neon`, :mod:`perception.recordings.tobii`) turns whatever
a tracker wrote into one :class:`Recording`: sample times ``t_s`` in seconds from the
recording's start,
gaze either in scene-camera pixels (``gaze_px``, as recorded, i.e. distorted, with the
scene camera's model) or as points on the table (``table_xy_m``, for exports that a
vendor's surface tool already mapped), a confidence per sample, and what was dropped
and why. Samples a reader drops (low confidence, blink, not worn, off the surface) are
counted per reason in ``dropped``; they never reach the arrays.

:func:`write_demo_folder` writes the folder ``glide ground`` reads:

``fixations.csv``
    ``t,x,y,duration``: one row per fixation (or per sample with ``fixations="none"``),
    ``t`` the fixation's start in seconds from the recording's start, ``x,y`` its mean
    position in metres in the table frame, ``duration`` in seconds (0 for samples).
    Written only when the gaze is on the table (surface exports).
``gaze_camera.csv``
    Scene-camera imports: one row per kept sample, ``t`` (s), ``x_px,y_px`` the
    undistorted pixel (same camera matrix as the recording), ``ray_x,ray_y,ray_z`` the
    unit gaze ray in the scene camera frame (x right, y down, z forward) and
    ``confidence`` (0..1).
``fixations_camera.csv``
    Scene-camera imports with a fixation detector: ``t_start,t_end`` (s), ``x_px,y_px``
    (undistorted pixel of the mean ray), ``ray_x,ray_y,ray_z`` (mean unit ray).
``recording.json``
    A :class:`RecordingInfo`: source, device, rates, dropped counts and the detector.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict

from perception.errors import InputFileError, OptionError
from perception.io.output_files import atomic_write_bytes, atomic_write_text, staged_folder

if TYPE_CHECKING:
    from perception.fixations.detection import FixationEvents
    from perception.fixations.imu import ImuSamples
    from perception.geometry.camera import CameraModel

logger = logging.getLogger(__name__)

#: The files a demo folder may hold (an existing folder is replaced only if it has no others).
DEMO_FILES = (
    "recording.json",
    "fixations.csv",
    "gaze_camera.csv",
    "fixations_camera.csv",
    # imports onto the table by markers (perception.gaze3d.import_on_table)
    "gaze_table_diagnostics.csv",
    "gaze_table.png",
)


@dataclass(frozen=True)
class VendorFixations:
    """Fixations the tracker's own software detected.

    Attributes:
        start_t_s: start of each fixation, shape ``(K,)``, seconds from the recording's start.
        end_t_s: end of each fixation, shape ``(K,)``, seconds.
        detector: the vendor's detector, as the vendor names it.
    """

    start_t_s: np.ndarray
    end_t_s: np.ndarray
    detector: str


@dataclass(frozen=True)
class SurfacePlacement:
    """Where a vendor's tracked surface lies in the table frame.

    The surface frame has its origin at the surface's bottom-left corner (as seen in the
    vendor's surface editor), x along its bottom edge, y along its left edge, in metres.

    Attributes:
        width_m: surface width (along its x).
        height_m: surface height (along its y).
        origin_xy_m: table-frame position of the surface's bottom-left corner, metres.
        angle_deg: rotation of the surface's x axis from the table's x axis (counter-clockwise).
    """

    width_m: float
    height_m: float
    origin_xy_m: tuple[float, float] = (0.0, 0.0)
    angle_deg: float = 0.0

    def to_table(self, surface_norm_xy: np.ndarray) -> np.ndarray:
        """Table-frame points of normalised surface points.

        Args:
            surface_norm_xy: shape ``(N, 2)``, surface coordinates in ``[0, 1]``, origin
                bottom-left, y up.

        Returns:
            shape ``(N, 2)``: table-frame points, metres.
        """
        local = surface_norm_xy * np.array([self.width_m, self.height_m])
        a = math.radians(self.angle_deg)
        rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        return np.asarray(local @ rot.T + np.asarray(self.origin_xy_m))


def parse_surface_placement(
    surface_size: str, surface_origin: str = "0,0", surface_angle_deg: float = 0.0
) -> SurfacePlacement:
    """A :class:`SurfacePlacement` from its size and origin as text ``"W,H"``, ``"X,Y"``.

    Args:
        surface_size: the surface's width and height, ``"W,H"`` (metres).
        surface_origin: where its bottom-left corner lies on the table, ``"X,Y"`` (metres).
        surface_angle_deg: its rotation about the table's z axis (degrees).

    Raises:
        OptionError: not two numbers, or a size that is not positive (``parameter`` the
            one that is wrong).
    """

    def pair(text: str, parameter: str) -> tuple[float, float]:
        try:
            values = [float(v) for v in text.split(",")]
        except ValueError:
            values = []
        if len(values) != 2 or not all(math.isfinite(v) for v in values):
            raise OptionError(
                f"{{param}} must be two numbers in metres, got '{text}'", parameter=parameter
            )
        return values[0], values[1]

    w, h = pair(surface_size, "surface_size")
    if w <= 0 or h <= 0:
        raise OptionError(
            f"{{param}} must be positive metres, got '{surface_size}'", parameter="surface_size"
        )
    if not math.isfinite(surface_angle_deg):
        raise OptionError(
            f"{{param}} must be a number of degrees, got {surface_angle_deg}",
            parameter="surface_angle_deg",
        )
    origin = pair(surface_origin, "surface_origin")
    return SurfacePlacement(w, h, origin, float(surface_angle_deg))


@dataclass(frozen=True)
class Recording:
    """Gaze samples of one recording, whatever the tracker.

    ``gaze_px`` (scene-camera gaze), ``table_xy_m`` (gaze on the table), or both (scene
    gaze mapped onto the table: the table points make the fixation program).

    Attributes:
        t_s: sample times, shape ``(N,)``, seconds from the recording's start, strictly
            increasing.
        confidence: per sample, shape ``(N,)``, 0..1 (1 where the tracker gives none).
        source: the file or folder read.
        source_format: the format's name (``"pupil-surface"``, ``"neon"``, ...).
        device: the tracker (``"Neon"``, ``"Pupil Invisible"``, ``"Tobii Pro Glasses 2"``).
        nominal_rate_hz: the rate the tracker states (None if it states none).
        n_read: samples in the file(s) before dropping.
        dropped: samples dropped, by reason (``"low confidence"``, ``"blink"``, ...).
        gaze_px: scene-camera pixels as recorded (distorted), shape ``(N, 2)``.
        camera: the scene camera's model (with ``gaze_px``).
        table_xy_m: gaze on the table, shape ``(N, 2)``, metres, table frame.
        rays: the vendor's own gaze rays in the scene camera frame (x right, y down,
            z forward), shape ``(N, 3)``, unit length (None: derive from pixels).
        vendor_fixations: the tracker software's fixations, if exported.
        start_unix_ns: the recording's start on the wall clock (None if unknown).
        clock: how the file's timestamps were turned into ``t_s``.
        viewing_distance_m: for surface gaze, the eye's assumed distance from the
            surface's centre, used to turn surface distances into angles.
        imu: the glasses' gyroscope on the same clock, if the recording has it (for
            the head-motion-compensated detector, ``fixations="vendor-like"``).
    """

    t_s: np.ndarray
    confidence: np.ndarray
    source: str
    source_format: str
    device: str
    nominal_rate_hz: float | None
    n_read: int
    dropped: dict[str, int] = field(default_factory=dict)
    gaze_px: np.ndarray | None = None
    camera: CameraModel | None = None
    table_xy_m: np.ndarray | None = None
    rays: np.ndarray | None = None
    vendor_fixations: VendorFixations | None = None
    start_unix_ns: int | None = None
    clock: str = ""
    viewing_distance_m: float | None = None
    imu: ImuSamples | None = None

    def __post_init__(self) -> None:
        n = self.t_s.shape[0]
        if self.gaze_px is None and self.table_xy_m is None:
            raise ValueError("a Recording needs gaze_px or table_xy_m")
        for name in ("confidence", "gaze_px", "table_xy_m", "rays"):
            value = getattr(self, name)
            if value is not None and value.shape[0] != n:
                raise ValueError(f"Recording.{name} has {value.shape[0]} rows for {n} samples")

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def measured_rate_hz(self) -> float:
        """The rate of the kept samples: 1 / median step (Hz; NaN below two samples)."""
        if self.t_s.shape[0] < 2:
            return math.nan
        return float(1.0 / np.median(np.diff(self.t_s)))

    def gaze_rays(self) -> np.ndarray:
        """Unit gaze rays, shape ``(N, 3)``, for angles between samples.

        The vendor's rays if it wrote them; else the camera model's rays through
        ``gaze_px``; for table gaze, rays from an eye ``viewing_distance_m`` above the
        centre of the gazed area (see :func:`perception.fixations.detection.rays_from_plane`).
        """
        from perception.fixations.detection import rays_from_plane

        if self.rays is not None:
            return self.rays
        if self.gaze_px is not None and self.camera is not None:
            return np.asarray(self.camera.pixels_to_rays(self.gaze_px))
        if self.table_xy_m is not None:
            return rays_from_plane(self.table_xy_m, self.viewing_distance_m or 0.6)
        raise ValueError("a Recording needs gaze_px with a camera, rays or table_xy_m")


def check_timestamps(
    t_s: np.ndarray, path: Path, first_row: int = 2, row_numbers: np.ndarray | None = None
) -> None:
    """Refuse timestamps that are not finite or not strictly increasing.

    Args:
        t_s: timestamps in file order, shape ``(N,)`` (any unit).
        path: the file, for the message.
        first_row: the file's row number of ``t_s[0]`` (2 below a one-line header).
        row_numbers: the file's row number of each timestamp, shape ``(N,)``, when they
            are not consecutive (a selection of rows); overrides ``first_row``.

    Raises:
        InputFileError: a missing timestamp, or one not after the one before, naming the row.
    """
    rows = np.arange(len(t_s)) + first_row if row_numbers is None else row_numbers
    bad = ~np.isfinite(t_s)
    if bad.any():
        raise InputFileError(f"row {int(rows[int(np.argmax(bad))])}: timestamp is missing", path)
    steps = np.diff(t_s)
    if (steps <= 0).any():
        i = int(np.argmax(steps <= 0))
        what = "duplicated" if steps[i] == 0 else "not increasing"
        raise InputFileError(
            f"timestamps {what} at row {int(rows[i + 1])} ({t_s[i + 1].item()!r} after "
            f"{t_s[i].item()!r}); "
            "samples are not reordered",
            path,
        )


def keep_samples(
    keep_by_reason: dict[str, np.ndarray], n: int, path: Path
) -> tuple[np.ndarray, dict[str, int]]:
    """Combine drop reasons into one mask, counting each sample under its first reason.

    Args:
        keep_by_reason: reason -> boolean mask of the samples that pass, shape ``(N,)``,
            in the order reasons are applied.
        n: the number of samples.
        path: the file, for the message.

    Returns:
        The mask of kept samples and the count dropped per reason.

    Raises:
        InputFileError: no sample is kept (naming the reason that removed the last ones).
    """
    keep = np.ones(n, dtype=bool)
    dropped: dict[str, int] = {}
    for reason, ok in keep_by_reason.items():
        newly = keep & ~ok
        dropped[reason] = int(newly.sum())
        if keep.any() and not (keep & ok).any():
            raise InputFileError(
                f"no usable gaze sample: all {int(keep.sum())} remaining of {n} samples are "
                f"dropped as '{reason}'",
                path,
            )
        keep &= ok
    return keep, dropped


class DetectorModel(BaseModel):
    """The fixation detector that made ``fixations.csv`` and its parameters."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: Literal["idt", "ivt", "vendor", "vendor-like", "vendor-like-flow", "none"]
    parameters: dict[str, float | str]
    n_fixations: int | None


class RecordingInfo(BaseModel):
    """``recording.json``: what a demo folder was imported from."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    source: str
    source_format: str
    device: str
    start_unix_ns: int | None
    clock: str
    duration_s: float
    nominal_rate_hz: float | None
    measured_rate_hz: float
    n_samples_read: int
    n_samples_kept: int
    dropped: dict[str, int]
    gaze_frame: Literal["table", "scene_camera"]
    surface: dict[str, float] | None
    viewing_distance_m: float | None
    fixation_detector: DetectorModel
    files: list[str]


def _rows(header: str, columns: list[np.ndarray], fmt: list[str]) -> str:
    lines = [header]
    for values in zip(*(c.tolist() for c in columns), strict=True):
        lines.append(",".join(f.format(v) for f, v in zip(fmt, values, strict=True)))
    return "\n".join(lines) + "\n"


def _ideal_pixels(camera: CameraModel | None, rays: np.ndarray) -> np.ndarray:
    """Undistorted pixels (the camera's matrix, no lens distortion) of rays; NaN without one."""
    if camera is None:
        return np.full((rays.shape[0], 2), np.nan)
    uvw = rays @ camera.camera_matrix.T
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray(uvw[:, :2] / uvw[:, 2:3])


def demo_files(
    recording: Recording,
    events: FixationEvents | None,
    detector: DetectorModel,
    surface: SurfacePlacement | None = None,
) -> dict[str, str]:
    """The text of every file of a demo folder (see the module docstring).

    Args:
        recording: the samples.
        events: fixations over the recording's samples (None: ``fixations="none"``).
        detector: the detector and its parameters, for ``recording.json``.
        surface: the surface placement (surface imports), for ``recording.json``.

    Returns:
        file name -> content.
    """
    files: dict[str, str] = {}
    if recording.table_xy_m is not None:
        xy = recording.table_xy_m
        if events is None:
            t, pts, dur = recording.t_s, xy, np.zeros(len(recording))
        else:
            t = events.start_t_s
            pts = np.array(
                [
                    xy[a : b + 1].mean(axis=0)
                    for a, b in zip(events.start_index, events.end_index, strict=True)
                ]
            ).reshape(-1, 2)
            dur = events.end_t_s - events.start_t_s
        files["fixations.csv"] = _rows(
            "t,x,y,duration",
            [t, pts[:, 0], pts[:, 1], dur],
            ["{:.4f}", "{:.5f}", "{:.5f}", "{:.4f}"],
        )
    if recording.camera is not None or recording.rays is not None:
        rays = recording.gaze_rays()
        cam = recording.camera
        px = _ideal_pixels(cam, rays)
        files["gaze_camera.csv"] = _rows(
            "t,x_px,y_px,ray_x,ray_y,ray_z,confidence",
            [
                recording.t_s,
                px[:, 0],
                px[:, 1],
                rays[:, 0],
                rays[:, 1],
                rays[:, 2],
                recording.confidence,
            ],
            ["{:.4f}", "{:.2f}", "{:.2f}", "{:.6f}", "{:.6f}", "{:.6f}", "{:.3f}"],
        )
        if events is not None:
            mean = events.mean_ray
            mpx = _ideal_pixels(cam, mean)
            files["fixations_camera.csv"] = _rows(
                "t_start,t_end,x_px,y_px,ray_x,ray_y,ray_z",
                [
                    events.start_t_s,
                    events.end_t_s,
                    mpx[:, 0],
                    mpx[:, 1],
                    mean[:, 0],
                    mean[:, 1],
                    mean[:, 2],
                ],
                ["{:.4f}", "{:.4f}", "{:.2f}", "{:.2f}", "{:.6f}", "{:.6f}", "{:.6f}"],
            )
    info = RecordingInfo(
        source=recording.source,
        source_format=recording.source_format,
        device=recording.device,
        start_unix_ns=recording.start_unix_ns,
        clock=recording.clock,
        duration_s=float(recording.t_s[-1] - recording.t_s[0]) if len(recording) else 0.0,
        nominal_rate_hz=recording.nominal_rate_hz,
        measured_rate_hz=round(recording.measured_rate_hz, 3),
        n_samples_read=recording.n_read,
        n_samples_kept=len(recording),
        dropped=recording.dropped,
        gaze_frame="table" if recording.table_xy_m is not None else "scene_camera",
        surface=None
        if surface is None
        else {
            "width_m": surface.width_m,
            "height_m": surface.height_m,
            "origin_x_m": surface.origin_xy_m[0],
            "origin_y_m": surface.origin_xy_m[1],
            "angle_deg": surface.angle_deg,
        },
        viewing_distance_m=recording.viewing_distance_m
        if recording.table_xy_m is not None
        else None,
        fixation_detector=detector,
        files=sorted([*files, "recording.json"]),
    )
    files["recording.json"] = info.model_dump_json(indent=2) + "\n"
    return files


def write_folder(out_dir: str | Path, files: Mapping[str, str | bytes]) -> None:
    """Write ``files`` as the folder ``out_dir``, as a unit.

    The files go to a temporary sibling folder which is then renamed into place; an
    existing folder is swapped out only once the new one is complete (atomically where
    the system can exchange two paths), so a kill leaves the old folder or the new one.

    Raises:
        OptionError: ``out_dir`` is a file, or a folder holding files a demo folder does
            not (it is not replaced).
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OptionError(f"{{param}} {out} is a file, not a folder", parameter="out_dir")
    if out.is_dir():
        foreign = sorted(p.name for p in out.iterdir() if p.name not in DEMO_FILES)
        if foreign:
            raise OptionError(
                f"{{param}} {out} exists and holds files an imported demo folder does not "
                f"({', '.join(foreign[:3])}); choose a new folder",
                parameter="out_dir",
            )
    # a locked temporary sibling folder renamed into place (perception.io.output_files): a
    # killed run's folder is removed by the next write beside it, whatever its pid
    with staged_folder(out, replaces=DEMO_FILES) as tmp:
        for name, text in files.items():
            if isinstance(text, bytes):
                atomic_write_bytes(tmp / name, text)
            else:
                atomic_write_text(tmp / name, text)


def write_demo_folder(
    out_dir: str | Path,
    recording: Recording,
    events: FixationEvents | None,
    detector: DetectorModel,
    surface: SurfacePlacement | None = None,
) -> list[str]:
    """Write the demo folder of a recording (see the module docstring).

    Args:
        out_dir: the folder to write (replaced as a unit if it is an earlier import).
        recording: the samples.
        events: fixations over the samples (None: ``fixations="none"``).
        detector: the detector and its parameters, for ``recording.json``.
        surface: the surface placement (surface imports).

    Returns:
        The names of the files written.
    """
    files = demo_files(recording, events, detector, surface)
    write_folder(out_dir, files)
    logger.info("wrote %s: %s", out_dir, ", ".join(sorted(files)))
    return sorted(files)
