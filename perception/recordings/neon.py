"""Readers of Pupil Labs Neon and Pupil Invisible recordings.

Three forms, each read into a :class:`~perception.recordings.recording.Recording`:

- **Marker Mapper** enrichment export (Pupil Cloud): ``gaze.csv`` with ``timestamp
  [ns]``, ``gaze detected on surface``, ``gaze position on surface x/y [normalized]``
  (origin at the surface's top-left corner, y down), optionally ``fixations.csv``
  (``start/end timestamp [ns]``, ``fixation detected on surface``) and
  ``surface_positions.csv`` (one row per scene frame, ``detected markers``). Gaze ends
  up on the table through a :class:`~perception.recordings.recording.SurfacePlacement`.
- **Cloud timeseries** export: ``gaze.csv`` (``timestamp [ns]``, ``gaze x [px]``,
  ``gaze y [px]``, ``worn``, ``blink id``), ``fixations.csv``, ``world_timestamps.csv``,
  ``scene_camera.json`` (the scene camera's intrinsics) and ``info.json``.
- **Native recording** folder as the Companion app writes it: ``info.json``,
  ``gaze_200hz.raw``/``gaze_200hz.time`` (or the real-time ``gaze ps1.raw``/``.time``),
  ``worn_200hz.raw``, ``blinks ps1.raw``/``.time``, ``fixations ps1.raw``/``.time`` and
  ``calibration.bin`` (the scene camera's intrinsics). ``.time`` files are little-endian
  int64 nanoseconds; ``.raw`` files are records of the layout in the ``.dtype`` files.

Where the recording has its IMU (``imu.csv`` in a Cloud export, ``imu ps1.raw``/``.time``
in a native recording), its gyroscope comes with the recording
(:class:`~perception.fixations.imu.ImuSamples`, in the scene camera's axes through the documented
IMU-to-camera rotation) for the head-motion-compensated fixation detector
(:mod:`perception.fixations.head_motion`).

Timestamps are UTC nanoseconds; ``t_s`` counts from the recording's start
(``info.json`` ``start_time``, else the section start or the first sample).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np

from perception.errors import InputFileError, OptionError
from perception.fixations.imu import INVISIBLE_CAMERA_FROM_IMU, NEON_CAMERA_FROM_IMU, ImuSamples
from perception.geometry.camera import CameraModel, read_neon_scene_camera
from perception.io.input_files import check_input_file
from perception.io.json_toml import read_json_object
from perception.recordings.camera_fit import Serials, check_camera_fits, video_size
from perception.recordings.recording import (
    Recording,
    SurfacePlacement,
    VendorFixations,
    check_timestamps,
    keep_samples,
)
from perception.recordings.vendor_files import (
    bool_column,
    describe_folder,
    export_folder,
    float_column,
    int_column,
    read_csv_table,
    require_file,
)

logger = logging.getLogger(__name__)

CLOUD = "Pupil Cloud"
MAPPER_GAZE_COLUMNS = [
    "timestamp [ns]",
    "gaze detected on surface",
    "gaze position on surface x [normalized]",
    "gaze position on surface y [normalized]",
]
MAPPER_FIXATION_COLUMNS = [
    "start timestamp [ns]",
    "end timestamp [ns]",
    "fixation detected on surface",
]
CLOUD_GAZE_COLUMNS = ["timestamp [ns]", "gaze x [px]", "gaze y [px]"]
CLOUD_FIXATION_COLUMNS = ["start timestamp [ns]", "end timestamp [ns]"]
CLOUD_IMU_COLUMNS = ["timestamp [ns]", "gyro x [deg/s]", "gyro y [deg/s]", "gyro z [deg/s]"]
#: ``imu ps1.raw`` records (the layout of the native recording's ``imu.dtype``).
IMU_DTYPE = np.dtype(
    [
        ("timestamp_ns", "<i8"),
        *[(name, "<f4") for name in (
            "gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z",
            "quaternion_w", "quaternion_x", "quaternion_y", "quaternion_z",
        )],
    ]
)  # fmt: skip
#: Pupil Invisible's scene camera image (Neon's is perception.geometry.camera.NEON_SCENE_SIZE_PX).
INVISIBLE_SCENE_SIZE_PX = (1088, 1080)
NEON_SCENE_SIZE_PX = (1600, 1200)

#: ``calibration.bin`` version 1 (the layout the Neon recording package documents).
CALIBRATION_DTYPE = np.dtype(
    [
        ("version", "u1"),
        ("serial", "S6"),
        ("scene_camera_matrix", "<f8", (3, 3)),
        ("scene_distortion_coefficients", "<f8", (8,)),
        ("scene_extrinsics_affine_matrix", "<f8", (4, 4)),
        ("right_camera_matrix", "<f8", (3, 3)),
        ("right_distortion_coefficients", "<f8", (8,)),
        ("right_extrinsics_affine_matrix", "<f8", (4, 4)),
        ("left_camera_matrix", "<f8", (3, 3)),
        ("left_distortion_coefficients", "<f8", (8,)),
        ("left_extrinsics_affine_matrix", "<f8", (4, 4)),
        ("crc", "<u4"),
    ]
)
FIXATION_EVENT_DTYPE = np.dtype(
    [
        ("event_type", "<i4"),
        ("start_timestamp_ns", "<i8"),
        ("end_timestamp_ns", "<i8"),
        *[(name, "<f4") for name in (
            "start_gaze_x", "start_gaze_y", "end_gaze_x", "end_gaze_y", "mean_gaze_x",
            "mean_gaze_y", "amplitude_pixels", "amplitude_angle_deg", "mean_velocity",
            "max_velocity",
        )],
    ]
)  # fmt: skip
BLINK_EVENT_DTYPE = np.dtype(
    [("event_type", "<i4"), ("start_timestamp_ns", "<i8"), ("end_timestamp_ns", "<i8")]
)


#: ``info.json`` keys that name a Neon module, resp. a Pupil Invisible's glasses or camera.
NEON_SERIAL_KEYS = ("module_serial_number",)
INVISIBLE_SERIAL_KEYS = ("scene_camera_serial_number", "glasses_serial_number")


def _device(info: dict[str, Any]) -> str:
    """Neon or Pupil Invisible, from ``info.json`` (Neon writes a module serial number)."""
    return "Neon" if "module_serial_number" in info or "frame_name" in info else "Pupil Invisible"


def _in_intervals(t_ns: np.ndarray, start_ns: np.ndarray, end_ns: np.ndarray) -> np.ndarray:
    """Which timestamps fall inside any ``[start, end]`` interval (intervals sorted)."""
    inside = np.zeros(t_ns.shape, dtype=bool)
    for a, b in zip(start_ns.tolist(), end_ns.tolist(), strict=True):
        inside |= (t_ns >= a) & (t_ns <= b)
    return inside


def _pixels_in_image(gaze_px: np.ndarray, camera: CameraModel, path: Path) -> np.ndarray:
    """Mask of finite pixels inside the image; refuse a file whose gaze mostly lies outside.

    Raises:
        InputFileError: more than half the samples lie outside the image (wrong camera,
            or not pixels).
    """
    finite = np.isfinite(gaze_px).all(axis=1)
    x, y = gaze_px[:, 0], gaze_px[:, 1]
    with np.errstate(invalid="ignore"):
        inside = finite & (x >= 0) & (x < camera.width_px) & (y >= 0) & (y < camera.height_px)
    n_out = int((finite & ~inside).sum())
    if finite.any() and n_out > 0.5 * int(finite.sum()):
        raise InputFileError(
            f"{n_out} of {int(finite.sum())} gaze samples lie outside the "
            f"{camera.width_px}x{camera.height_px} scene image (gaze x from {np.nanmin(x):g} "
            f"to {np.nanmax(x):g} px): not scene pixels, or another camera's",
            path,
        )
    return inside


def read_marker_mapper(
    folder: str | Path, surface: SurfacePlacement, section: str | None = None
) -> Recording:
    """Read a Neon / Invisible Marker Mapper enrichment export onto the table.

    An enrichment export holds every section (recording) it was run on; with more than
    one, ``section`` chooses which.

    Args:
        folder: the enrichment folder (``gaze.csv``, optionally ``fixations.csv``,
            ``surface_positions.csv``, ``sections.csv``).
        surface: where the surface lies on the table.
        section: the ``section id`` to read (needed if the export has several).

    Returns:
        A table-frame recording: gaze off the surface dropped (``"off surface"``, or
        ``"surface not detected"`` where the surface was not localised), the
        enrichment's on-surface fixations as vendor fixations.

    Raises:
        InputFileError: wrong kind of folder, a missing file, a header of another
            version, timestamps not increasing, or a surface never detected.
        OptionError: several sections and none (or an unknown one) chosen.
    """
    expected = "a Marker Mapper export (gaze.csv with 'gaze detected on surface')"
    root = export_folder(folder, expected)
    gaze_path = root / "gaze.csv"
    require_file(gaze_path, expected)
    kind = describe_folder(root)
    if not kind.startswith("a Marker Mapper"):
        raise InputFileError(f"expected {expected}, found {kind}", root)
    cols = read_csv_table(gaze_path, MAPPER_GAZE_COLUMNS, "the Marker Mapper export")
    rows = _section_rows(cols, section, gaze_path)
    cols = {k: [v[i] for i in rows] for k, v in cols.items()}
    t_ns = int_column(cols["timestamp [ns]"], "timestamp [ns]", gaze_path)
    check_timestamps(t_ns, gaze_path, row_numbers=rows + 2)
    on = bool_column(cols["gaze detected on surface"], "gaze detected on surface", gaze_path)
    xn = float_column(cols[MAPPER_GAZE_COLUMNS[2]], MAPPER_GAZE_COLUMNS[2], gaze_path)
    yn = float_column(cols[MAPPER_GAZE_COLUMNS[3]], MAPPER_GAZE_COLUMNS[3], gaze_path)
    located = np.isfinite(xn) & np.isfinite(yn)
    if not located.any():
        raise InputFileError(
            f"the surface was never detected: all {len(t_ns)} gaze positions on the surface "
            "are empty (are the markers visible in the scene video?)",
            gaze_path,
        )
    if not (on & located).any():
        raise InputFileError(
            f"gaze never on the surface: 'gaze detected on surface' is False in all "
            f"{len(t_ns)} rows",
            gaze_path,
        )
    keep, dropped = keep_samples(
        {"surface not detected": located, "off surface": on}, len(t_ns), gaze_path
    )
    chosen = cols["section id"][0] if "section id" in cols else None
    start_ns = _section_start(root, chosen) or int(t_ns[0])
    # Marker Mapper's origin is the surface's top-left corner, y down; ours bottom-left, y up
    norm = np.column_stack([xn[keep], 1.0 - yn[keep]])
    fix = _mapper_fixations(root / "fixations.csv", start_ns, chosen)
    return Recording(
        t_s=(t_ns[keep] - start_ns) / 1e9,
        confidence=np.ones(int(keep.sum())),
        source=str(root) if chosen is None else f"{root} (section {chosen})",
        source_format="neon-surface",
        device="Neon/Invisible",
        nominal_rate_hz=None,
        n_read=len(t_ns),
        dropped=dropped,
        table_xy_m=surface.to_table(norm),
        vendor_fixations=fix,
        start_unix_ns=start_ns,
        clock="UTC ns - section start" if start_ns != int(t_ns[0]) else "UTC ns - first sample",
    )


def _section_rows(cols: dict[str, list[str]], section: str | None, path: Path) -> np.ndarray:
    """Indices of the rows of the chosen section (all rows if the file has one).

    Raises:
        OptionError: several sections and none chosen, or an unknown one.
    """
    n = len(next(iter(cols.values())))
    ids = cols.get("section id")
    if ids is None:
        if section is not None:
            raise OptionError(
                f"{{param}} {section}: {path} has no 'section id' column", parameter="section"
            )
        return np.arange(n)
    unique = list(dict.fromkeys(ids))
    if section is None:
        if len(unique) > 1:
            raise OptionError(
                f"{path} holds {len(unique)} sections ({', '.join(unique[:4])}"
                f"{', ...' if len(unique) > 4 else ''}): choose one with {{param}} ID",
                parameter="section",
            )
        return np.arange(n)
    if section not in unique:
        raise OptionError(
            f"{{param}} {section} is not in {path} (sections: {', '.join(unique[:4])}"
            f"{', ...' if len(unique) > 4 else ''})",
            parameter="section",
        )
    return np.array([i for i, v in enumerate(ids) if v == section], dtype=np.int64)


def _section_start(root: Path, section: str | None) -> int | None:
    path = root / "sections.csv"
    if not path.is_file():
        return None
    cols = read_csv_table(path, ["section start time [ns]"], "the Marker Mapper export")
    starts = int_column(cols["section start time [ns]"], "section start time [ns]", path)
    ids = cols.get("section id")
    if section is not None and ids is not None:
        hits = [i for i, v in enumerate(ids) if v == section]
        return int(starts[hits[0]]) if hits else None
    return int(starts[0])


def _mapper_fixations(path: Path, start_ns: int, section: str | None) -> VendorFixations | None:
    if not path.is_file():
        return None
    cols = read_csv_table(path, MAPPER_FIXATION_COLUMNS, "the Marker Mapper export")
    a = int_column(cols["start timestamp [ns]"], "start timestamp [ns]", path)
    b = int_column(cols["end timestamp [ns]"], "end timestamp [ns]", path)
    on = bool_column(cols["fixation detected on surface"], "fixation detected on surface", path)
    if section is not None and "section id" in cols:
        on &= np.array([v == section for v in cols["section id"]])
    return VendorFixations((a[on] - start_ns) / 1e9, (b[on] - start_ns) / 1e9, "Pupil Cloud")


def _cloud_serials(root: Path, info: dict[str, Any]) -> Serials | None:
    """The scene camera's serial in ``scene_camera.json`` and in ``info.json``, if both."""
    camera = read_json_object(root / "scene_camera.json").get("serial_number")
    for key in ("module_serial_number", "scene_camera_serial_number"):
        if key in info:
            if camera is None or info[key] is None:
                return None
            return Serials(str(camera), "serial_number", str(info[key]), f"info.json {key}")
    return None


def _one_scene_video(root: Path, pattern: str) -> Path | None:
    """The folder's one scene video matching ``pattern`` (None if none or several)."""
    videos = sorted(p for p in root.glob(pattern) if not p.name.startswith("."))
    return videos[0] if len(videos) == 1 else None


def read_cloud_timeseries(folder: str | Path, any_intrinsics: bool = False) -> Recording:
    """Read a Neon / Invisible Cloud timeseries export (gaze in scene-camera pixels).

    Args:
        folder: the export folder (``gaze.csv``, ``scene_camera.json``, ``info.json``,
            optionally ``fixations.csv``, ``blinks.csv``), or any file in it.
        any_intrinsics: use a ``scene_camera.json`` that cannot be this recording's
            (another serial number than ``info.json``'s, or a model of another image
            shape than the scene video's) with a warning instead of refusing it.

    Returns:
        A scene-camera recording: samples not worn, in a blink, or outside the image
        dropped and counted; the Cloud's fixations as vendor fixations.

    Raises:
        InputFileError: wrong kind of folder, a missing file, a header of another
            version, timestamps not increasing, gaze outside the image, or a camera
            model that cannot be the recording's.
    """
    expected = "a Cloud timeseries export (gaze.csv in pixels, scene_camera.json, info.json)"
    root = export_folder(folder, expected)
    for name in ("gaze.csv", "info.json", "scene_camera.json"):
        require_file(root / name, expected)
    kind = describe_folder(root)
    if not kind.startswith("a Neon/Invisible Cloud"):
        raise InputFileError(f"expected {expected}, found {kind}", root)
    info = read_json_object(root / "info.json")
    device = _device(info)
    size = NEON_SCENE_SIZE_PX if device == "Neon" else INVISIBLE_SCENE_SIZE_PX
    camera = read_neon_scene_camera(root / "scene_camera.json", size)
    # scene_camera.json states no image size: its shape is the device's, when info.json
    # names the device by a serial number (an export without one is not compared)
    named = any(k in info for k in (*NEON_SERIAL_KEYS, *INVISIBLE_SERIAL_KEYS))
    video = _one_scene_video(root, "*.mp4") if named else None
    check_camera_fits(
        camera,
        root / "scene_camera.json",
        "scene_camera.json",
        [None if video is None else video_size(video)],
        _cloud_serials(root, info),
        any_intrinsics,
    )
    gaze_path = root / "gaze.csv"
    cols = read_csv_table(gaze_path, CLOUD_GAZE_COLUMNS, CLOUD)
    t_ns = int_column(cols["timestamp [ns]"], "timestamp [ns]", gaze_path)
    check_timestamps(t_ns, gaze_path)
    px = np.column_stack(
        [
            float_column(cols["gaze x [px]"], "gaze x [px]", gaze_path),
            float_column(cols["gaze y [px]"], "gaze y [px]", gaze_path),
        ]
    )
    reasons: dict[str, np.ndarray] = {"missing": np.asarray(np.isfinite(px).all(axis=1))}
    if "worn" in cols:
        worn = [c.lower() not in ("0", "0.0", "false") for c in cols["worn"]]
        reasons["not worn"] = np.array(worn, dtype=bool)
    if "blink id" in cols:
        reasons["blink"] = np.array([c == "" for c in cols["blink id"]])
    reasons["outside image"] = _pixels_in_image(px, camera, gaze_path)
    keep, dropped = keep_samples(reasons, len(t_ns), gaze_path)
    start_ns = int(info.get("start_time", t_ns[0]))
    fix = None
    fix_path = root / "fixations.csv"
    if fix_path.is_file():
        fc = read_csv_table(fix_path, CLOUD_FIXATION_COLUMNS, CLOUD)
        a = int_column(fc["start timestamp [ns]"], "start timestamp [ns]", fix_path)
        b = int_column(fc["end timestamp [ns]"], "end timestamp [ns]", fix_path)
        fix = VendorFixations((a - start_ns) / 1e9, (b - start_ns) / 1e9, CLOUD)
    rate = info.get("gaze_frequency")
    imu_path = root / "imu.csv"
    imu = read_cloud_imu(imu_path, start_ns, device) if imu_path.is_file() else None
    return Recording(
        t_s=(t_ns[keep] - start_ns) / 1e9,
        confidence=np.ones(int(keep.sum())),
        source=str(root),
        source_format="neon",
        device=device,
        nominal_rate_hz=float(rate) if rate else None,
        n_read=len(t_ns),
        dropped=dropped,
        gaze_px=px[keep],
        camera=camera,
        vendor_fixations=fix,
        start_unix_ns=start_ns,
        clock="UTC ns - info.json start_time",
        imu=imu,
    )


def _camera_from_imu(device: str) -> np.ndarray:
    return NEON_CAMERA_FROM_IMU if device == "Neon" else INVISIBLE_CAMERA_FROM_IMU


def _imu_samples(
    t_ns: np.ndarray, gyro_deg_s: np.ndarray, start_ns: int, device: str, path: Path
) -> ImuSamples:
    """Gyroscope samples with a finite reading, times from the recording's start."""
    ok = np.isfinite(gyro_deg_s).all(axis=1)
    if not ok.any():
        raise InputFileError(f"no finite gyroscope reading in {len(t_ns)} IMU samples", path)
    return ImuSamples(
        (t_ns[ok] - start_ns) / 1e9, gyro_deg_s[ok], _camera_from_imu(device), str(path)
    )


def read_cloud_imu(path: str | Path, start_ns: int, device: str) -> ImuSamples:
    """The gyroscope of a Cloud export's ``imu.csv`` (Neon or Pupil Invisible).

    Args:
        path: the file (``timestamp [ns]``, ``gyro x/y/z [deg/s]``, ...).
        start_ns: the recording's start (UTC ns), so that times match the gaze's.
        device: ``"Neon"`` or ``"Pupil Invisible"`` (which IMU-to-camera rotation).

    Returns:
        The gyroscope samples (rows without a reading left out).

    Raises:
        InputFileError: a header of another version, a cell that is not a number,
            timestamps not increasing, or no reading at all.
    """
    p = Path(path)
    cols = read_csv_table(p, CLOUD_IMU_COLUMNS, CLOUD)
    t_ns = int_column(cols["timestamp [ns]"], "timestamp [ns]", p)
    check_timestamps(t_ns, p)
    gyro = np.column_stack([float_column(cols[c], c, p) for c in CLOUD_IMU_COLUMNS[1:]])
    return _imu_samples(t_ns, gyro, start_ns, device, p)


def read_native_imu(root: Path, start_ns: int) -> ImuSamples | None:
    """The gyroscope of a Neon native recording (``imu ps1.raw``/``.time``, ...), if any.

    Only the fixed-record layout of ``imu.dtype`` is read; a recording of an older app
    with only ``extimu ps1.raw`` (protobuf) gives None.

    Raises:
        InputFileError: a truncated file, record and time counts that differ, or
            timestamps not increasing.
    """
    parts = _parts(root, "imu", ".raw")
    if not parts:
        if _parts(root, "extimu", ".raw"):
            logger.info("%s: only the older protobuf IMU (extimu) is present; not read", root)
        return None
    times = []
    records = []
    for raw in parts:
        time_path = raw.with_suffix(".time")
        require_file(time_path, "a Neon native recording's IMU ('imu ps1.raw' and .time)")
        t = _time_file(time_path)
        times.append(t)
        records.append(_records(raw, IMU_DTYPE, len(t)))
    t_ns = np.concatenate(times)
    check_timestamps(t_ns, parts[0].with_suffix(".time"), first_row=1)
    rec = np.concatenate(records)
    gyro = np.column_stack([rec["gyro_x"], rec["gyro_y"], rec["gyro_z"]]).astype(np.float64)
    return _imu_samples(t_ns, gyro, start_ns, "Neon", parts[0])


def _time_file(path: Path) -> np.ndarray:
    raw = check_input_file(path, "file").read_bytes()
    if len(raw) % 8:
        raise InputFileError(
            f"{len(raw)} bytes is not a whole number of int64 timestamps (truncated?)", path
        )
    return np.frombuffer(raw, dtype="<i8").astype(np.int64)


def _records(path: Path, dtype: np.dtype, n: int | None = None) -> np.ndarray:
    raw = check_input_file(path, "file").read_bytes()
    if len(raw) % dtype.itemsize:
        raise InputFileError(
            f"{len(raw)} bytes is not a whole number of {dtype.itemsize}-byte records "
            "(truncated, or another data format version?)",
            path,
        )
    rec = np.frombuffer(raw, dtype=dtype)
    if n is not None and len(rec) != n:
        raise InputFileError(f"{len(rec)} records but its .time file has {n}", path)
    return rec


def read_neon_calibration(path: str | Path) -> CameraModel:
    """The scene camera of a Neon native recording's ``calibration.bin``.

    Args:
        path: the file (version 1: camera matrix and 8 radial-tangential coefficients).

    Returns:
        The scene camera's model (1600x1200 pixels).

    Raises:
        InputFileError: missing, of another size, or of an unknown version.
    """
    p = Path(path)
    if not p.is_file():
        raise InputFileError("file not found", p)
    raw = p.read_bytes()
    if len(raw) != CALIBRATION_DTYPE.itemsize:
        raise InputFileError(
            f"{len(raw)} bytes, expected {CALIBRATION_DTYPE.itemsize} (calibration version 1)",
            p,
        )
    rec = np.frombuffer(raw, dtype=CALIBRATION_DTYPE)[0]
    if int(rec["version"]) != 1:
        raise InputFileError(f"calibration version {int(rec['version'])}, expected 1", p)
    return CameraModel(
        NEON_SCENE_SIZE_PX[0],
        NEON_SCENE_SIZE_PX[1],
        np.array(rec["scene_camera_matrix"], dtype=np.float64),
        np.array(rec["scene_distortion_coefficients"], dtype=np.float64),
        "radial",
    )


def read_neon_calibration_serial(path: str | Path) -> str:
    """The module serial number a Neon ``calibration.bin`` names ("" if none).

    Raises:
        InputFileError: missing, or of another size than version 1's.
    """
    p = Path(path)
    raw = check_input_file(p, "file").read_bytes()
    if len(raw) != CALIBRATION_DTYPE.itemsize:
        raise InputFileError(
            f"{len(raw)} bytes, expected {CALIBRATION_DTYPE.itemsize} (calibration version 1)",
            p,
        )
    serial = bytes(np.frombuffer(raw, dtype=CALIBRATION_DTYPE)[0]["serial"])
    return serial.rstrip(b"\0").decode("ascii", errors="replace").strip()


def _parts(root: Path, stem: str, suffix: str) -> list[Path]:
    """The parts ``<stem> ps1<suffix>``, ``<stem> ps2<suffix>``, ... in part order."""
    found = []
    for p in root.glob(f"{stem} ps*{suffix}"):
        number = p.name[len(stem) + 3 : -len(suffix)]
        if number.isdigit():
            found.append((int(number), p))
    return [p for _, p in sorted(found)]


def read_neon_native(folder: str | Path, any_intrinsics: bool = False) -> Recording:
    """Read a Neon native recording folder (as the Companion app writes it).

    Uses the 200 Hz gaze (``gaze_200hz.raw``) when present, else the real-time parts
    ``gaze ps1.raw``, ``gaze ps2.raw``, ... (a recording the app split) in order; drops
    samples not worn, inside blinks or outside the image.

    Args:
        folder: the recording folder, or any file in it.
        any_intrinsics: use a ``calibration.bin`` that cannot be this recording's
            (another serial number than ``info.json``'s ``module_serial_number``, or a
            model of another image shape than the scene video's) with a warning
            instead of refusing it.

    Returns:
        A scene-camera recording with the Companion's fixations as vendor fixations.

    Raises:
        InputFileError: wrong kind of folder, a missing or truncated file, timestamps
            not increasing, gaze outside the image, or a camera model that cannot be
            the recording's.
    """
    expected = "a Neon native recording (info.json, gaze ps1.raw/.time, calibration.bin)"
    root = export_folder(folder, expected)
    require_file(root / "info.json", expected)
    kind = describe_folder(root)
    if not kind.startswith("a Neon native"):
        raise InputFileError(f"expected {expected}, found {kind}", root)
    info = read_json_object(root / "info.json")
    hz200 = (root / "gaze_200hz.raw").is_file()
    gaze_files = [root / "gaze_200hz.raw"] if hz200 else _parts(root, "gaze", ".raw")
    if not gaze_files:
        raise InputFileError(f"no gaze_200hz.raw or 'gaze ps1.raw': expected {expected}", root)
    gaze_raw = gaze_files[0]
    time_files = (
        [root / "gaze_200hz.time"] if hz200 else [p.with_suffix(".time") for p in gaze_files]
    )
    for path in time_files:
        require_file(path, expected)
    require_file(root / "calibration.bin", expected)
    camera = read_neon_calibration(root / "calibration.bin")
    video = _one_scene_video(root, "Neon Scene Camera*ps1.mp4")
    serial = read_neon_calibration_serial(root / "calibration.bin")
    module = info.get("module_serial_number")
    check_camera_fits(
        camera,
        root / "calibration.bin",
        "calibration.bin",
        [None if video is None else video_size(video)],
        None
        if module is None or not serial
        else Serials(serial, "its serial", str(module), "info.json module_serial_number"),
        any_intrinsics,
    )
    times = [_time_file(p) for p in time_files]
    t_ns = np.concatenate(times)
    check_timestamps(t_ns, time_files[0], first_row=1)
    xy = np.dtype([("x", "<f4"), ("y", "<f4")])
    gaze = np.concatenate([_records(g, xy, len(t)) for g, t in zip(gaze_files, times, strict=True)])
    px = np.column_stack([gaze["x"], gaze["y"]]).astype(np.float64)
    reasons: dict[str, np.ndarray] = {"missing": np.asarray(np.isfinite(px).all(axis=1))}
    worn_files = [root / "worn_200hz.raw"] if hz200 else _parts(root, "worn", ".raw")
    if all(p.is_file() for p in worn_files) and len(worn_files) == len(times):
        one = np.dtype([("worn", "u1")])
        worn = np.concatenate(
            [_records(w, one, len(t))["worn"] for w, t in zip(worn_files, times, strict=True)]
        )
        reasons["not worn"] = worn != 0
    blink_files = _parts(root, "blinks", ".raw")
    if blink_files:
        b = np.concatenate([_records(p, BLINK_EVENT_DTYPE) for p in blink_files])
        reasons["blink"] = ~_in_intervals(t_ns, b["start_timestamp_ns"], b["end_timestamp_ns"])
    reasons["outside image"] = _pixels_in_image(px, camera, gaze_raw)
    keep, dropped = keep_samples(reasons, len(t_ns), gaze_raw)
    start_ns = int(info.get("start_time", t_ns[0]))
    fix = None
    fix_files = _parts(root, "fixations", ".raw")
    if fix_files:
        ev = np.concatenate([_records(p, FIXATION_EVENT_DTYPE) for p in fix_files])
        ev = ev[ev["event_type"] == 1]  # 1: fixation, 0: saccade
        fix = VendorFixations(
            (ev["start_timestamp_ns"] - start_ns) / 1e9,
            (ev["end_timestamp_ns"] - start_ns) / 1e9,
            "Neon Companion",
        )
    rate = info.get("gaze_frequency")
    imu = read_native_imu(root, start_ns)
    return Recording(
        t_s=(t_ns[keep] - start_ns) / 1e9,
        confidence=np.ones(int(keep.sum())),
        source=str(root),
        source_format="neon-native",
        device="Neon",
        nominal_rate_hz=float(rate) if rate else None,
        n_read=len(t_ns),
        dropped=dropped,
        gaze_px=px[keep],
        camera=camera,
        vendor_fixations=fix,
        start_unix_ns=start_ns,
        clock="UTC ns - info.json start_time",
        imu=imu,
    )
