"""From a read recording to a demo folder: fixation detection, then the folder's files.

``glide import <format>`` reads a recording with its vendor's reader and hands it to
:func:`import_recording`, which detects fixations (``idt``, ``ivt``, the vendor's own,
``vendor-like``, ``vendor-like-flow`` or ``none``) and writes the demo folder
(:func:`perception.recordings.recording.write_demo_folder`).

``vendor-like`` runs the algorithm the device's own software runs, with its published
parameters: for Neon and Pupil Invisible scene-camera gaze, Pupil Labs' velocity
threshold with head rotation compensated from the recording's IMU gyroscope
(:mod:`perception.fixations.head_motion`; uncompensated where the recording has no IMU,
as Pupil Labs' detector without optic flow); for Pupil Core, Pupil Player's I-DT; for
Tobii, Tobii's I-VT filter.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

from perception.errors import InputFileError, OptionError
from perception.fixations.detection import (
    FixationEvents,
    detect_idt,
    detect_ivt,
    events_from_intervals,
)
from perception.fixations.head_motion import detect_ivat, parameters_for
from perception.fixations.scene_flow import OPTIC_FLOW_SENSOR
from perception.recordings.recording import (
    DetectorModel,
    Recording,
    SurfacePlacement,
    write_demo_folder,
)

logger = logging.getLogger(__name__)

FixationMethod = Literal["idt", "ivt", "vendor", "vendor-like", "vendor-like-flow", "none"]
FIXATION_METHODS: tuple[FixationMethod, ...] = (
    "idt", "ivt", "vendor", "vendor-like", "vendor-like-flow", "none",
)  # fmt: skip

#: I-DT as in Pupil Player (its defaults).
IDT_PARAMETERS: dict[str, float] = {
    "max_dispersion_deg": 1.5,
    "min_duration_s": 0.080,
    "max_duration_s": 0.220,
    "min_confidence": 0.6,
}
#: I-VT as in Tobii's I-VT (fixation) filter (its defaults).
IVT_PARAMETERS: dict[str, float] = {
    "velocity_threshold_deg_s": 30.0,
    "window_s": 0.020,
    "max_gap_fill_s": 0.075,
    "merge_max_gap_s": 0.075,
    "merge_max_angle_deg": 0.5,
    "min_duration_s": 0.060,
}


@dataclass(frozen=True)
class ImportResult:
    """What an import wrote.

    Attributes:
        out_dir: the demo folder.
        files: the files in it.
        n_samples: samples kept.
        n_fixations: fixations written (None with ``fixations="none"``).
        dropped: samples dropped, by reason.
    """

    out_dir: Path
    files: list[str]
    n_samples: int
    n_fixations: int | None
    dropped: dict[str, int]


def detect_fixations(
    recording: Recording, method: str
) -> tuple[FixationEvents | None, DetectorModel]:
    """Fixations of a recording by the named method, and the record of how.

    Args:
        recording: the samples.
        method: ``idt``, ``ivt``, ``vendor``, ``vendor-like``, ``vendor-like-flow`` or
            ``none``. ``vendor-like-flow`` is ``vendor-like`` with the head's rotation
            from the scene video: the recording's ``imu`` must hold it
            (:func:`perception.gaze3d.video_head_motion.with_video_head_rotation`).

    Returns:
        The events (None for ``none``) and the detector's description.

    Raises:
        OptionError: an unknown method, ``vendor`` for an export without fixations,
            ``vendor-like`` for Neon / Invisible gaze already on a surface, or
            ``vendor-like-flow`` without the video's rotation.
    """
    if method not in FIXATION_METHODS:
        raise OptionError(
            f"{{param}} must be one of {', '.join(FIXATION_METHODS)}, got '{method}'",
            parameter="fixations",
        )
    params: dict[str, float | str]
    if method == "none":
        return None, DetectorModel(name="none", parameters={}, n_fixations=None)
    if method == "vendor-like-flow" and (
        recording.imu is None or recording.imu.sensor != OPTIC_FLOW_SENSOR
    ):
        raise OptionError(
            "{param} vendor-like-flow needs the head's rotation measured in the scene video "
            "(perception.gaze3d.video_head_motion.with_video_head_rotation)",
            parameter="fixations",
        )
    if method in ("vendor-like", "vendor-like-flow"):
        asked = method
        method, ivat = _vendor_like(recording)
        if ivat is not None:
            return ivat, DetectorModel(
                name=asked, parameters=_ivat_parameters(recording), n_fixations=len(ivat)
            )
    rays = recording.gaze_rays()
    angles = (
        "rays from a viewing distance above the surface"
        if recording.table_xy_m is not None
        else "vendor gaze rays"
        if recording.rays is not None
        else "camera model rays through the gaze pixels"
    )
    if method == "idt":
        events = detect_idt(recording.t_s, rays, recording.confidence, **IDT_PARAMETERS)
        params = {**IDT_PARAMETERS, "angles": angles}
    elif method == "ivt":
        events = detect_ivt(recording.t_s, rays, **IVT_PARAMETERS)
        params = {**IVT_PARAMETERS, "angles": angles}
    else:
        vendor = recording.vendor_fixations
        if vendor is None:
            raise OptionError(
                f"{{param}} vendor: this {recording.source_format} export holds no fixations "
                "of the tracker's software; use idt or ivt",
                parameter="fixations",
            )
        events = events_from_intervals(recording.t_s, rays, vendor.start_t_s, vendor.end_t_s)
        params = {"vendor_detector": vendor.detector}
    if recording.table_xy_m is not None and method != "vendor":
        params["viewing_distance_m"] = recording.viewing_distance_m or 0.6
    model = DetectorModel(name=method, parameters=params, n_fixations=len(events))
    return events, model


def _vendor_like(recording: Recording) -> tuple[str, FixationEvents | None]:
    """The device's own algorithm: Pupil Labs' (run here), else ``idt`` or ``ivt``.

    Raises:
        OptionError: Neon / Invisible gaze on a surface (no scene pixels to run on).
    """
    if recording.device.startswith("Tobii"):
        return "ivt", None
    if recording.device == "Pupil Core":
        return "idt", None
    if recording.gaze_px is None or recording.camera is None:
        raise OptionError(
            f"{{param}} vendor-like needs scene-camera gaze in pixels; this "
            f"{recording.source_format} export has gaze on a surface only (use vendor: the "
            "export's own fixations, idt or ivt)",
            parameter="fixations",
        )
    events = detect_ivat(
        recording.t_s,
        recording.gaze_px,
        recording.camera,
        recording.imu,
        parameters_for(recording.device, recording.source_format),
    )
    return "vendor-like", events


def _parameter_set(recording: Recording) -> str:
    """Whose parameters ``vendor-like`` runs with, in words."""
    if recording.device == "Neon" and recording.source_format == "neon-native":
        return "Neon Companion"
    return recording.device


def _ivat_parameters(recording: Recording) -> dict[str, float | str]:
    params: dict[str, float | str] = {
        "algorithm": f"Pupil Labs I-VT ({_parameter_set(recording)} parameters)",
        **parameters_for(recording.device, recording.source_format).as_dict(),
    }
    if recording.imu is None:
        params["head_motion"] = "not compensated: the recording has no IMU"
    elif recording.imu.sensor == OPTIC_FLOW_SENSOR:
        params["head_motion"] = "scene video optic flow, a camera rotation per frame pair"
        params["flow_source"] = recording.imu.source
        params["flow_rate_hz"] = round(recording.imu.rate_hz, 3)
    else:
        params["head_motion"] = "IMU gyroscope, documented IMU-to-scene-camera rotation"
        params["imu_source"] = recording.imu.source
        params["imu_rate_hz"] = round(recording.imu.rate_hz, 3)
    return params


def import_recording(
    recording: Recording,
    out_dir: str | Path,
    fixations: str = "idt",
    surface: SurfacePlacement | None = None,
    viewing_distance_m: float = 0.6,
) -> ImportResult:
    """Detect fixations in a recording and write its demo folder.

    Args:
        recording: what a vendor reader returned.
        out_dir: the demo folder (replaced as a unit if it is an earlier import).
        fixations: ``idt``, ``ivt``, ``vendor``, ``vendor-like``, ``vendor-like-flow``
            or ``none`` (see :func:`detect_fixations`).
        surface: the surface placement, recorded in ``recording.json`` (surface imports).
        viewing_distance_m: for gaze on the table, the eye's distance from it, used for
            the detectors' angles (metres).

    Returns:
        The :class:`ImportResult`.

    Raises:
        OptionError: a bad ``fixations`` method or ``out_dir``.
        InputFileError: no fixation found in the recording.
    """
    if not viewing_distance_m > 0:
        raise OptionError(
            f"{{param}} must be positive metres, got {viewing_distance_m}",
            parameter="viewing_distance_m",
        )
    if recording.table_xy_m is not None:
        recording = replace(recording, viewing_distance_m=viewing_distance_m)
    events, detector = detect_fixations(recording, fixations)
    if events is not None and len(events) == 0:
        raise InputFileError(
            f"no fixation found in {len(recording)} samples by {{param}} {fixations}; "
            "try another detector or {param} none",
            recording.source,
            parameter="fixations",
        )
    files = write_demo_folder(out_dir, recording, events, detector, surface)
    return ImportResult(
        Path(out_dir),
        files,
        len(recording),
        None if events is None else len(events),
        recording.dropped,
    )
