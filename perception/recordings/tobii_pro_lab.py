"""Reader of a Tobii Pro Lab "Data export" TSV (screen-based trackers), with Tobii's fixations.

Tobii Pro Lab's *Data export* (Analyze > Data export, "Single standard file (.tsv)") writes
one tab-separated row per sample of each sensor and per event, with the columns the user
ticked. Column names carry their unit or coordinate system in brackets (Pro Lab 1.1xx
and later): ``Recording timestamp [ms]``, ``Eyetracker timestamp [μs]``, ``Sensor``
(``Eye Tracker``, ``Mouse``, ... ; event rows have none), ``Validity left/right``
(``Valid``/``Invalid``), ``Eye position left X [DACS mm]`` (and Y, Z, right), ``Gaze point
left X [DACS mm]`` (and Y, right), ``Gaze point X [DACS px]``, and the fixation filter's
classification of every sample: ``Eye movement type`` (``Fixation``, ``Saccade``,
``Unclassified``, ``EyesNotFound``), ``Eye movement type index`` (numbered per type),
``Eye movement event duration [ms]``, with the filter's name in ``Recording Fixation
filter name`` (``Tobii I-VT (Fixation)`` for the default). Numbers are written in the
exporting computer's locale: a decimal comma (``559,9``) is read as a decimal point.

DACS, the display area coordinate system: origin at the display area's top-left corner,
x right, y down, z towards the viewer, millimetres. A gaze ray goes from the eye position
to the gaze point on the display (z = 0), which is how Tobii's I-VT measures the visual
angle between samples. Eyes are combined as the filter's default eye selection
("Average"): the mean of both eyes where both are valid, else the valid one. Samples
with neither eye valid are dropped as ``"invalid"``.

A screen-based recording's gaze is on a display, not in a scene camera or on a table,
so it is read for the fixation detectors and their agreement with Tobii's own
classification (``benchmarks/bench_fixation_detection.py``), not imported into a demo
folder.

**Glasses projects** (Tobii Pro Glasses 2 and 3 recordings opened in Pro Lab) export
the gaze in the scene video: ``Gaze point X/Y [MCS px]`` (the media coordinate system:
pixels of the recording's scene video, origin top-left, y down; empty where there is
no gaze), the 3D gaze point ``Gaze point 3D X/Y/Z [HUCS mm]`` (the head unit
coordinate system, read in the Glasses 2 convention: x to the wearer's left, y up, z
forward), ``Validity left/right``, the scene video's size in ``Recording media
width/height [px]`` and ``Sensor`` rows of ``Eye Tracker``, ``Gyroscope``,
``Accelerometer`` (and ``Magnetometer``). ``Recording timestamp`` (``[ms]`` or
``[μs]``, as chosen at export) counts from the recording's start, which is the scene
video's first frame. :func:`read_pro_lab_glasses_tsv` reads them as a scene-camera
recording.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.errors import InputFileError
from perception.geometry.camera import read_camera_file
from perception.io.input_files import check_input_file
from perception.io.json_toml import read_json_object
from perception.recordings.camera_fit import SceneSize, Serials, check_camera_fits, video_size
from perception.recordings.recording import (
    Recording,
    VendorFixations,
    check_timestamps,
    keep_samples,
)
from perception.recordings.vendor_files import describe_folder, read_csv_table, tsv_header

logger = logging.getLogger(__name__)

SOFTWARE = "Tobii Pro Lab (Data export, .tsv)"
T_MS = "Recording timestamp [ms]"
T_US = "Eyetracker timestamp [μs]"
MOVEMENT = "Eye movement type"
MOVEMENT_INDEX = "Eye movement type index"
FILTER = "Recording Fixation filter name"
#: The latest first-sample time accepted (ms; 10^10 ms is about 116 days).
MAX_START_MS = 1e10


def _eye_columns(eye: str) -> list[str]:
    return [
        f"Validity {eye}",
        *(f"Eye position {eye} {c} [DACS mm]" for c in "XYZ"),
        *(f"Gaze point {eye} {c} [DACS mm]" for c in "XY"),
    ]


REQUIRED = [
    T_MS,
    T_US,
    "Gaze point X [DACS px]",
    "Gaze point Y [DACS px]",
    *_eye_columns("left"),
    *_eye_columns("right"),
]


def _numbers(cells: list[str], name: str, path: Path, rows: np.ndarray) -> np.ndarray:
    """A column of decimal numbers in either locale (``559,9`` or ``559.9``; empty: NaN).

    Raises:
        InputFileError: a cell that is not a number, naming its row (``rows``) and column.
    """
    out = np.full(len(cells), np.nan)
    for i, cell in enumerate(cells):
        if cell:
            try:
                out[i] = float(cell.replace(",", "."))
            except ValueError:
                raise InputFileError(
                    f"row {int(rows[i])}, column '{name}': '{cell}' is not a number", path
                ) from None
    return out


def _integers(cells: list[str], name: str, path: Path, rows: np.ndarray) -> np.ndarray:
    """A column of integers (microsecond timestamps, kept exact).

    Raises:
        InputFileError: a cell that is not an integer, naming its row and column.
    """
    out = np.empty(len(cells), dtype=np.int64)
    for i, cell in enumerate(cells):
        try:
            out[i] = int(cell)
        except (ValueError, OverflowError):
            raise InputFileError(
                f"row {int(rows[i])}, column '{name}': '{cell}' is not an integer", path
            ) from None
    return out


def _eye(
    columns: dict[str, list[str]], eye: str, path: Path, rows: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """One eye's validity and its unit gaze ray in DACS, shape ``(N,)`` and ``(N, 3)``."""
    validity = columns[f"Validity {eye}"]
    bad = sorted({v for v in validity if v not in ("Valid", "Invalid", "")})
    if bad:
        raise InputFileError(
            f"column 'Validity {eye}' holds {bad[0]!r} (expected Valid or Invalid)", path
        )
    valid = np.array([v == "Valid" for v in validity])
    eye_names = [f"Eye position {eye} {c} [DACS mm]" for c in "XYZ"]
    gaze_names = [f"Gaze point {eye} {c} [DACS mm]" for c in "XY"]
    eye_mm = np.column_stack([_numbers(columns[k], k, path, rows) for k in eye_names])
    gaze_xy = np.column_stack([_numbers(columns[k], k, path, rows) for k in gaze_names])
    gaze_mm = np.column_stack([gaze_xy, np.zeros(len(gaze_xy))])
    ray = gaze_mm - eye_mm
    with np.errstate(over="ignore", invalid="ignore"):
        length = np.linalg.norm(ray, axis=1)
    valid &= np.isfinite(length) & (length > 0)
    return valid, ray


def _vendor_fixations(
    columns: dict[str, list[str]], t_s: np.ndarray, path: Path, rows: np.ndarray
) -> VendorFixations | None:
    """Tobii's fixations: first to last sample of each ``Fixation`` index."""
    if MOVEMENT not in columns or MOVEMENT_INDEX not in columns:
        return None
    kinds = columns[MOVEMENT]
    is_fix = np.array([k == "Fixation" for k in kinds])
    if not is_fix.any():
        return VendorFixations(np.zeros(0), np.zeros(0), _filter_name(columns))
    cells = [c for c, f in zip(columns[MOVEMENT_INDEX], is_fix, strict=True) if f]
    index = _integers(cells, MOVEMENT_INDEX, path, rows[is_fix])
    t_fix = t_s[is_fix]
    # per fixation index its first and last sample time, in one sort (not a pass per index)
    _, group = np.unique(index, return_inverse=True)
    by_index = np.lexsort((t_fix, group))
    first = np.flatnonzero(np.diff(group[by_index], prepend=-1))
    last = np.append(first[1:] - 1, by_index.size - 1)
    start = t_fix[by_index[first]]
    end = t_fix[by_index[last]]
    if (np.diff(start) <= 0).any():
        raise InputFileError(f"column '{MOVEMENT_INDEX}': fixations not numbered in time", path)
    return VendorFixations(start, end, _filter_name(columns))


def _filter_name(columns: dict[str, list[str]]) -> str:
    names = {n for n in columns.get(FILTER, []) if n}
    return "Tobii Pro Lab: " + (", ".join(sorted(names)) if names else "filter not exported")


def _one_tsv(p: Path) -> Path:
    """The export a path names: the file, or the one ``.tsv`` of a folder.

    Raises:
        InputFileError: a folder without exactly one ``.tsv``.
    """
    if not p.is_dir():
        return p
    found = sorted(p.glob("*.tsv"))
    if len(found) != 1:
        raise InputFileError(
            f"expected one Tobii Pro Lab data export (.tsv), found {len(found)}", p
        )
    return found[0]


def read_pro_lab_tsv(path: str | Path) -> Recording:
    """Read the eye-tracker samples and Tobii's classification of a Pro Lab data export.

    Args:
        path: the ``.tsv`` file, or a folder holding exactly one.

    Returns:
        A recording with ``gaze_px`` in display pixels (``Gaze point X/Y [DACS px]``; NaN
        where the export has none),
        ``rays`` from the (averaged) eye position to the gaze point in DACS (x right, y
        down, z towards the viewer), times in seconds on Pro Lab's recording clock, and
        ``vendor_fixations`` from ``Eye movement type`` (None if not exported). Rows of
        other sensors and events are skipped; eye-tracker samples without a valid eye
        are dropped as ``"invalid"``.

    Raises:
        InputFileError: not a file, empty, missing columns (naming them and the ones
            found), a cell that is not a number, eye-tracker timestamps not increasing,
            or no valid sample.
    """
    file = check_input_file(_one_tsv(Path(path)), "Tobii Pro Lab data export")
    all_columns = read_csv_table(file, REQUIRED, SOFTWARE, delimiter="\t")
    stamps = all_columns[T_US]
    is_sample = np.array([s != "" for s in stamps])
    if "Sensor" in all_columns:
        is_sample &= np.array([s == "Eye Tracker" for s in all_columns["Sensor"]])
    if not is_sample.any():
        raise InputFileError(f"no eye-tracker rows (no '{T_US}' values)", file)
    rows = np.flatnonzero(is_sample) + 2
    columns = {
        k: [c for c, s in zip(v, is_sample, strict=True) if s] for k, v in all_columns.items()
    }
    t_us = _integers(columns[T_US], T_US, file, rows)
    check_timestamps(t_us, file, row_numbers=rows)
    t0_ms = _numbers(columns[T_MS][:1], T_MS, file, rows[:1])[0]
    if not np.isfinite(t0_ms):
        t0_ms = 0.0
    if not 0.0 <= t0_ms <= MAX_START_MS:
        raise InputFileError(
            f"row {int(rows[0])}, column '{T_MS}': {t0_ms!r} ms is not a time in a recording", file
        )
    t_s = (t_us - t_us[0]) / 1e6 + t0_ms / 1e3
    check_timestamps(t_s, file, row_numbers=rows)  # ints too far apart to stay distinct as s
    valid_l, ray_l = _eye(columns, "left", file, rows)
    valid_r, ray_r = _eye(columns, "right", file, rows)
    n = len(t_s)
    keep, dropped = keep_samples({"invalid": valid_l | valid_r}, n, file)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        # rows without a valid eye become NaN here and are not kept
        unit_l = ray_l / np.linalg.norm(ray_l, axis=1, keepdims=True)
        unit_r = ray_r / np.linalg.norm(ray_r, axis=1, keepdims=True)
    both = valid_l & valid_r
    rays = np.where(valid_l[:, None], unit_l, unit_r)
    rays[both] = unit_l[both] + unit_r[both]
    rays = rays[keep] / np.linalg.norm(rays[keep], axis=1, keepdims=True)
    px_names = [f"Gaze point {c} [DACS px]" for c in "XY"]
    gaze_px = np.column_stack([_numbers(columns[k], k, file, rows) for k in px_names])[keep]
    gaze_px[~np.isfinite(gaze_px)] = np.nan
    vendor = _vendor_fixations(columns, t_s, file, rows)
    logger.info(
        "%s: %d eye-tracker samples, %d kept, %s Tobii fixations",
        file, n, int(keep.sum()), "no" if vendor is None else len(vendor.start_t_s),
    )  # fmt: skip
    steps = np.diff(t_us) / 1e6
    return Recording(
        t_s=t_s[keep],
        confidence=np.ones(int(keep.sum())),
        source=str(file),
        source_format="tobii-pro-lab",
        device="Tobii screen-based tracker (Pro Lab export)",
        nominal_rate_hz=float(round(1.0 / np.median(steps))) if steps.size else None,
        n_read=n,
        dropped=dropped,
        gaze_px=gaze_px,
        rays=rays,
        vendor_fixations=vendor,
        clock=f"Pro Lab '{T_US}' from the first sample's '{T_MS}'",
    )


# --- Glasses projects ---------------------------------------------------------------

GLASSES_SOFTWARE = "Tobii Pro Lab (Data export of a Glasses recording, .tsv)"
MCS_PX = ["Gaze point X [MCS px]", "Gaze point Y [MCS px]"]
HUCS_MM = [f"Gaze point 3D {c} [HUCS mm]" for c in "XYZ"]
#: The recording timestamp's column names and their unit in seconds.
RECORDING_T = {"Recording timestamp [μs]": 1e-6, "Recording timestamp [ms]": 1e-3}
MEDIA_SIZE = (
    ("Recording media width [px]", "Recording media width"),
    ("Recording media height [px]", "Recording media height"),
)


@dataclass(frozen=True)
class GlassesSources:
    """Where a Pro Lab Glasses export's scene camera model and scene video are.

    Attributes:
        export: the ``.tsv`` file.
        camera_path: the camera model's file (None: no model).
        video: the scene video (None: none found).
        device: the glasses, as far as the sources tell.
        serials: the glasses' serial number (Glasses 3 ``meta/HuSerial``) of the
            camera file's recording and of the export's, when both are known.
    """

    export: Path
    camera_path: Path | None
    video: Path | None
    device: str
    serials: Serials | None = None


def glasses3_serial(folder: Path) -> tuple[str, Path] | None:
    """A Glasses 3 recording's glasses serial number and its file (``<meta>/HuSerial``).

    Returns:
        ``(serial, file)``, or None when the recording has none.
    """
    g3 = folder / "recording.g3"
    if not g3.is_file():
        return None
    path = folder / str(read_json_object(g3).get("meta-folder", "meta")) / "HuSerial"
    if not path.is_file():
        return None
    try:
        serial = path.read_text(encoding="utf-8").strip()
    except (OSError, UnicodeDecodeError):
        return None
    return (serial, path) if serial else None


def _glasses_recording(recording: Path) -> tuple[Path | None, Path | None, str]:
    """Camera file, scene video and device of a Glasses 3 or 2 recording folder.

    Raises:
        InputFileError: not a Glasses recording folder (naming what was found).
    """
    if not recording.is_dir():
        found = "a file" if recording.exists() else "nothing"
        raise InputFileError(
            f"{{param}} expects a Tobii Pro Glasses 3 or 2 recording folder, found {found}",
            recording,
            parameter="recording",
        )
    if (recording / "recording.g3").is_file() or (recording / "gazedata.gz").is_file():
        g3 = recording / "recording.g3"
        video = recording / "scenevideo.mp4"
        return (g3 if g3.is_file() else None), (video if video.is_file() else None), "3"
    segments = sorted((recording / "segments").glob("*/fullstream.mp4"))
    if (recording / "fullstream.mp4").is_file():
        segments = [recording / "fullstream.mp4"]
    if segments or (recording / "segments").is_dir() or (recording / "livedata.json.gz").is_file():
        return None, (segments[0] if len(segments) == 1 else None), "2"
    raise InputFileError(
        f"{{param}} expects a Tobii Pro Glasses 3 or 2 recording folder, found "
        f"{describe_folder(recording)}",
        recording,
        parameter="recording",
    )


def glasses_sources(
    export: str | Path,
    recording: str | Path | None = None,
    camera: str | Path | None = None,
    video: str | Path | None = None,
) -> GlassesSources:
    """Find the camera model and scene video of a Pro Lab Glasses export.

    Args:
        export: the ``.tsv`` file, or a folder holding exactly one.
        recording: the Glasses recording it was made from: a Glasses 3 folder
            (``recording.g3``, ``scenevideo.mp4``) or a Glasses 2 recording or segment
            folder (``fullstream.mp4``; Glasses 2 stores no camera model).
        camera: a camera file (``recording.g3``, ``scene_camera.json``,
            ``world.intrinsics``) instead of the recording's.
        video: the scene video instead of the recording's.

    Returns:
        The sources: given ones first, then the recording's, then a ``recording.g3`` and
        the one ``.mp4`` beside the export.

    Raises:
        InputFileError: ``recording`` is not a Glasses recording, or a given file is
            missing.
    """
    file = _one_tsv(Path(export))
    camera_path = None if camera is None else Path(camera)
    video_path = None if video is None else Path(video)
    for given, name in ((camera_path, "camera"), (video_path, "video")):
        if given is not None and not given.exists():
            raise InputFileError("not found (given with {param})", given, parameter=name)
    device = "Tobii Pro Glasses (Pro Lab export)"
    if recording is not None:
        rec_camera, rec_video, generation = _glasses_recording(Path(recording))
        camera_path = camera_path or rec_camera
        video_path = video_path or rec_video
        device = f"Tobii Pro Glasses {generation} (Pro Lab export)"
    beside = file.parent
    if camera_path is None and (beside / "recording.g3").is_file():
        camera_path = beside / "recording.g3"
    serials = None
    if recording is not None and camera_path is not None:
        folder = camera_path if camera_path.is_dir() else camera_path.parent
        theirs, ours = glasses3_serial(folder), glasses3_serial(Path(recording))
        if theirs is not None and ours is not None:
            serials = Serials(theirs[0], str(theirs[1]), ours[0], str(ours[1]))
    if video_path is None:
        videos = sorted(p for p in beside.glob("*.mp4") if not p.name.startswith("."))
        video_path = videos[0] if len(videos) == 1 else None
    return GlassesSources(file, camera_path, video_path, device, serials)


def _media_size(columns: dict[str, list[str]], path: Path) -> SceneSize | None:
    """The scene video size the export states (``Recording media width/height``)."""
    values = []
    for names in MEDIA_SIZE:
        name = next((n for n in names if n in columns), None)
        cells = sorted({c for c in columns[name] if c}) if name is not None else []
        if not cells:
            return None
        if len(cells) > 1:
            raise InputFileError(
                f"column '{name}' holds several sizes ({', '.join(cells[:3])}): export one "
                "recording per file",
                path,
            )
        try:
            values.append(int(float(cells[0].replace(",", "."))))
        except ValueError:
            raise InputFileError(f"column '{name}': '{cells[0]}' is not a size", path) from None
    if min(values) <= 0:
        return None
    return SceneSize(
        values[0], values[1], "the export's scene video size ('Recording media width/height')"
    )


def read_pro_lab_glasses_tsv(sources: GlassesSources, any_intrinsics: bool = False) -> Recording:
    """Read the gaze of a Pro Lab data export of a Glasses 2 or 3 recording.

    Args:
        sources: the export and its camera model and scene video
            (:func:`glasses_sources`).
        any_intrinsics: use a camera model that cannot be the recording's (its image
            shape not the scene video's or the export's media size) with a warning
            instead of refusing it.

    Returns:
        A scene-camera recording: ``gaze_px`` from ``Gaze point X/Y [MCS px]`` (scaled
        to the camera model's image if it is the same shape at another size), the
        camera model if one was found, else ``rays`` from ``Gaze point 3D [HUCS mm]``;
        times in seconds from the recording's start; Tobii's fixations from ``Eye
        movement type`` if exported. Eye-tracker rows without gaze are dropped as
        ``"missing"``, with neither eye valid as ``"invalid"``, outside the scene image
        as ``"outside image"``; rows of the other sensors and events are skipped.

    Raises:
        InputFileError: not a Glasses export (a screen-based one is named as such),
            missing columns, a cell that is not a number, timestamps not increasing,
            gaze mostly outside the scene image, no camera model and no 3D gaze, a
            camera model that cannot be the recording's, or no usable sample.
    """
    file = check_input_file(sources.export, "Tobii Pro Lab data export")
    t_name = next((n for n in RECORDING_T if n in tsv_header(file)), "Recording timestamp [ms]")
    all_columns = read_csv_table(file, [t_name, *MCS_PX], GLASSES_SOFTWARE, delimiter="\t")
    if "Eye position left X [DACS mm]" in all_columns:
        raise InputFileError(
            "a screen-based recording's export (gaze on a display, 'DACS' columns), not a "
            "Glasses recording's; it has no scene video to import",
            file,
        )
    is_sample = np.array([t != "" for t in all_columns[t_name]])
    if "Sensor" in all_columns:
        is_sample &= np.array([s == "Eye Tracker" for s in all_columns["Sensor"]])
    if not is_sample.any():
        raise InputFileError("no 'Eye Tracker' rows with a recording timestamp", file)
    rows = np.flatnonzero(is_sample) + 2
    columns = {
        k: [c for c, s in zip(v, is_sample, strict=True) if s] for k, v in all_columns.items()
    }
    t_s = _numbers(columns[t_name], t_name, file, rows) * RECORDING_T[t_name]
    check_timestamps(t_s, file, row_numbers=rows)
    media = _media_size(all_columns, file)
    video = None if sources.video is None else video_size(sources.video)
    camera = None
    if sources.camera_path is not None:
        size = video or media
        camera = read_camera_file(
            sources.camera_path, None if size is None else (size.width_px, size.height_px)
        )
        check_camera_fits(
            camera,
            sources.camera_path,
            "recording.g3 (or its Glasses 3 recording)",
            [video, media],
            sources.serials,
            any_intrinsics,
        )
    px = np.column_stack([_numbers(columns[k], k, file, rows) for k in MCS_PX])
    n = len(t_s)
    reasons: dict[str, np.ndarray] = {"missing": np.asarray(np.isfinite(px).all(axis=1))}
    left, right = columns.get("Validity left"), columns.get("Validity right")
    if left is not None and right is not None:
        reasons["invalid"] = np.array(
            [a != "Invalid" or b != "Invalid" for a, b in zip(left, right, strict=True)]
        )
    has_3d = all(k in columns for k in HUCS_MM)
    g3d = (
        np.column_stack([_numbers(columns[k], k, file, rows) for k in HUCS_MM])
        if has_3d
        else np.full((n, 3), np.nan)
    )
    if camera is None:
        if not has_3d:
            raise InputFileError(
                "no scene camera model and no 'Gaze point 3D X/Y/Z [HUCS mm]' columns: give "
                "{param} (a recording.g3, scene_camera.json or world.intrinsics), or the "
                "Glasses 3 recording it was exported from, or export the 3D gaze point",
                file,
                parameter="camera",
            )
        with np.errstate(invalid="ignore"):
            reasons["missing"] &= np.isfinite(g3d).all(axis=1) & (g3d[:, 2] > 0)
    # the pixels' frame: the media size the export states, else the video's, else the model's
    frame = media or video
    if frame is None and camera is not None:
        frame = SceneSize(camera.width_px, camera.height_px, "the camera model")
    if frame is not None:
        finite = reasons["missing"]
        with np.errstate(invalid="ignore"):
            frame_px = np.array([frame.width_px, frame.height_px], dtype=float)
            inside = np.asarray((px >= 0).all(axis=1) & (px < frame_px).all(axis=1))
        n_out = int((finite & ~inside).sum())
        if finite.any() and n_out > 0.5 * int(finite.sum()):
            raise InputFileError(
                f"{n_out} of {int(finite.sum())} gaze samples lie outside the "
                f"{frame.width_px}x{frame.height_px} scene image: not scene pixels",
                file,
            )
        reasons["outside image"] = inside
    keep, dropped = keep_samples(reasons, n, file)
    gaze_px = px[keep]
    if camera is not None and frame is not None and frame.width_px != camera.width_px:
        gaze_px = (gaze_px + 0.5) * (camera.width_px / frame.width_px) - 0.5
    rays = None
    if camera is None:
        rays = g3d[keep] * np.array([-1.0, -1.0, 1.0])  # x left, y up -> x right, y down
        rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    vendor = _vendor_fixations(columns, t_s, file, rows)
    steps = np.diff(t_s)
    logger.info("%s: %d eye-tracker samples, %d kept", file, n, int(keep.sum()))
    return Recording(
        t_s=t_s[keep],
        confidence=np.ones(int(keep.sum())),
        source=str(file),
        source_format="tobii-pro-lab-glasses",
        device=sources.device,
        nominal_rate_hz=float(round(1.0 / np.median(steps))) if steps.size else None,
        n_read=n,
        dropped=dropped,
        gaze_px=gaze_px,
        camera=camera,
        rays=rays,
        vendor_fixations=vendor,
        clock=f"Pro Lab '{t_name}' (from the recording's start)",
    )
