"""Readers of Tobii Pro Glasses 2 and 3 recordings (gaze in the scene camera).

- **Glasses 3**: ``gazedata.gz``, gzip'd JSON lines ``{"type": "gaze", "timestamp": s,
  "data": {"gaze2d": [x, y], "gaze3d": [x, y, z], "eyeleft": {...}, "eyeright":
  {...}}}``; ``timestamp`` in seconds from the recording's start, ``gaze2d`` normalised
  scene-video coordinates (origin top-left, y down), ``gaze3d`` in mm; a sample without
  gaze has ``"data": {}``. The scene camera is in ``recording.g3``
  (``scenecamera.camera-calibration``) beside it; rays then come from the camera model
  through the ``gaze2d`` pixels. Without ``recording.g3`` they come from ``gaze3d``,
  read in the Glasses 2 convention (x to the wearer's left, y up); that convention is
  assumed for Glasses 3 (it only matters for ``gaze_camera.csv``'s ray signs, not for
  the detectors' angles).
- **Glasses 2**: ``segments/<n>/livedata.json.gz``, gzip'd JSON lines, one value per
  line keyed by a gaze index ``gidx`` and a timestamp ``ts`` in microseconds:
  ``gp`` (normalised scene-video position), ``gp3`` (3D gaze point, mm, in the scene
  camera frame with x to the wearer's left and y up), per-eye ``pc``/``pd``/``gd``;
  ``s`` is the status (non-zero: invalid). ``vts`` lines sync the scene video; the one
  with ``vts == 0`` marks the video's first frame and is taken as the start. Glasses 2
  stores no scene-camera calibration: gaze rays come from ``gp3`` (flipped to x right,
  y down), and no undistorted pixels are written.
"""

from __future__ import annotations

import gzip
import json
import logging
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from perception.errors import InputFileError
from perception.geometry.camera import CameraModel, read_tobii_g3_calibration
from perception.io.input_files import check_input_file
from perception.recordings.camera_fit import check_camera_fits, video_size
from perception.recordings.recording import Recording, check_timestamps, keep_samples
from perception.recordings.vendor_files import describe_folder, require_folder

logger = logging.getLogger(__name__)

#: Glasses 2 scene video size (pixels): gp is normalised to it.
G2_SCENE_SIZE_PX = (1920, 1080)


def _json_lines(path: Path) -> list[dict[str, Any]]:
    """The JSON objects of a gzip'd JSON-lines file.

    Raises:
        InputFileError: not gzip, not UTF-8, or a line that is not a JSON object.
    """
    check_input_file(path, "file")
    try:
        with gzip.open(path, "rt", encoding="utf-8") as handle:
            lines = handle.read().splitlines()
    except (OSError, EOFError, zlib.error) as err:
        raise InputFileError(f"not a gzip file ({err})", path) from err
    except UnicodeDecodeError as err:
        raise InputFileError("not UTF-8 JSON lines", path) from err
    out: list[dict[str, Any]] = []
    for i, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            obj = json.loads(line)
        except json.JSONDecodeError as err:
            raise InputFileError(f"line {i} is not JSON ({err.msg})", path) from err
        if not isinstance(obj, dict):
            raise InputFileError(f"line {i} is not a JSON object", path)
        out.append(obj)
    if not out:
        raise InputFileError("holds no JSON lines", path)
    return out


def _g2_file(path: Path) -> Path:
    if path.is_file():
        return path
    expected = "a Tobii Pro Glasses 2 recording or segment (segments/<n>/livedata.json.gz)"
    require_folder(path, expected)
    if (path / "livedata.json.gz").is_file():
        return path / "livedata.json.gz"
    segments = sorted((path / "segments").glob("*/livedata.json.gz"))
    if len(segments) == 1:
        return segments[0]
    if len(segments) > 1:
        names = ", ".join(p.parent.name for p in segments)
        raise InputFileError(
            f"{len(segments)} segments ({names}): give one segment folder", path / "segments"
        )
    raise InputFileError(f"expected {expected}, found {describe_folder(path)}", path)


def read_glasses2(path: str | Path) -> Recording:
    """Read a Tobii Pro Glasses 2 recording (``livedata.json.gz``).

    Args:
        path: the recording folder (one segment), a segment folder, or the file.

    Returns:
        A scene-camera recording with Tobii's ``gp3`` rays; invalid samples (status
        not 0, or without ``gp``/``gp3``) dropped as ``"invalid"``, samples before the
        scene video's first frame as ``"before scene video"``.

    Raises:
        InputFileError: wrong kind of folder, a missing or malformed file, timestamps
            not increasing, or no valid sample.
    """
    file = _g2_file(Path(path))
    entries = _json_lines(file)
    samples: dict[int, dict[str, Any]] = {}
    video_start_us: int | None = None
    for obj in entries:
        if "ts" not in obj:
            continue
        if "vts" in obj and obj.get("vts") == 0 and obj.get("s", 0) == 0:
            video_start_us = int(obj["ts"]) if video_start_us is None else video_start_us
        if "gidx" not in obj or ("gp" not in obj and "gp3" not in obj):
            continue
        rec = samples.setdefault(int(obj["gidx"]), {"ts": int(obj["ts"]), "ok": True})
        rec["ok"] = rec["ok"] and obj.get("s", 1) == 0
        for key in ("gp", "gp3"):
            if key in obj:
                rec[key] = obj[key]
    if not samples:
        raise InputFileError(
            "no gaze samples (lines with 'gidx' and 'gp'/'gp3'): not a Glasses 2 livedata file?",
            file,
        )
    order = sorted(samples)
    ts = np.array([samples[g]["ts"] for g in order], dtype=np.int64)
    check_timestamps(ts, file, first_row=1)
    n = len(order)
    gp = np.full((n, 2), np.nan)
    gp3 = np.full((n, 3), np.nan)
    ok = np.zeros(n, dtype=bool)
    for i, g in enumerate(order):
        rec = samples[g]
        if "gp" in rec and "gp3" in rec and rec["ok"]:
            gp[i], gp3[i], ok[i] = rec["gp"], rec["gp3"], True
    start_us = video_start_us if video_start_us is not None else int(ts[0])
    keep, dropped = keep_samples(
        {"invalid": ok & np.isfinite(gp3).all(axis=1), "before scene video": ts >= start_us},
        n,
        file,
    )
    rays = gp3[keep] * np.array([-1.0, -1.0, 1.0])  # x left, y up -> x right, y down
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    px = gp[keep] * np.array(G2_SCENE_SIZE_PX, dtype=float)
    return Recording(
        t_s=(ts[keep] - start_us) / 1e6,
        confidence=np.ones(int(keep.sum())),
        source=str(file),
        source_format="tobii",
        device="Tobii Pro Glasses 2",
        nominal_rate_hz=None,
        n_read=n,
        dropped=dropped,
        gaze_px=px,
        rays=rays,
        clock="Tobii us - scene video start (vts 0)"
        if video_start_us is not None
        else "Tobii us - first sample",
    )


def read_glasses3(path: str | Path, any_intrinsics: bool = False) -> Recording:
    """Read a Tobii Pro Glasses 3 recording (``gazedata.gz``).

    Args:
        path: the recording folder (``gazedata.gz``, ``recording.g3``) or the file.
        any_intrinsics: use a ``recording.g3`` camera model of another image shape
            than ``scenevideo.mp4`` with a warning instead of refusing it.

    Returns:
        A scene-camera recording; samples without gaze dropped as ``"missing"``.

    Raises:
        InputFileError: wrong kind of folder, a missing or malformed file, timestamps
            not increasing, gaze outside the image, no sample with gaze, or a camera
            model of another shape than the scene video.
    """
    p = Path(path)
    if p.is_dir():
        expected = "a Tobii Pro Glasses 3 recording (gazedata.gz)"
        if not (p / "gazedata.gz").is_file():
            raise InputFileError(f"expected {expected}, found {describe_folder(p)}", p)
        file = p / "gazedata.gz"
    else:
        if not p.exists():
            raise InputFileError("file not found (expected gazedata.gz)", p)
        file = p
    g3 = file.parent / "recording.g3"
    camera: CameraModel | None = read_tobii_g3_calibration(g3) if g3.is_file() else None
    if camera is not None:
        video = video_size(file.parent / "scenevideo.mp4")
        check_camera_fits(camera, g3, "recording.g3", [video], None, any_intrinsics)
    entries = [e for e in _json_lines(file) if e.get("type") == "gaze"]
    if not entries:
        raise InputFileError("no lines of type 'gaze': not a Glasses 3 gazedata file?", file)
    try:
        t = np.array([float(e["timestamp"]) for e in entries])
    except (KeyError, TypeError, ValueError) as err:
        raise InputFileError(f"a gaze line without a numeric 'timestamp' ({err})", file) from err
    check_timestamps(t, file, first_row=1)
    n = len(entries)
    g2 = np.full((n, 2), np.nan)
    g3d = np.full((n, 3), np.nan)
    for i, e in enumerate(entries):
        data = e.get("data") or {}
        if "gaze2d" in data and "gaze3d" in data:
            g2[i], g3d[i] = data["gaze2d"], data["gaze3d"]
    has = np.isfinite(g2).all(axis=1)
    with np.errstate(invalid="ignore"):
        inside = has & (g2 >= 0).all(axis=1) & (g2 <= 1).all(axis=1)
    if has.any() and (has & ~inside).sum() > 0.5 * has.sum():
        raise InputFileError(
            f"{int((has & ~inside).sum())} of {int(has.sum())} gaze2d values lie outside the "
            "scene image (expected 0..1)",
            file,
        )
    keep, dropped = keep_samples({"missing": has, "outside image": inside}, n, file)
    size = (camera.width_px, camera.height_px) if camera is not None else G2_SCENE_SIZE_PX
    px = g2[keep] * np.array(size, dtype=float)
    rays = None
    if camera is None:
        rays = g3d[keep] * np.array([-1.0, -1.0, 1.0])
        rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    return Recording(
        t_s=t[keep],
        confidence=np.ones(int(keep.sum())),
        source=str(file),
        source_format="tobii",
        device="Tobii Pro Glasses 3",
        nominal_rate_hz=None,
        n_read=n,
        dropped=dropped,
        gaze_px=px,
        camera=camera,
        rays=rays,
        clock="Tobii s from the recording's start",
    )


def read_tobii(path: str | Path, any_intrinsics: bool = False) -> Recording:
    """Read a Tobii Pro Glasses 3 (``gazedata.gz``) or 2 (``livedata.json.gz``) recording.

    ``path`` is the recording (or segment) folder or any file in it (``recording.g3``,
    ``recording.json``, ``segment.json``, ...): a file other than the gaze file stands
    for its folder. ``any_intrinsics``: see :func:`read_glasses3` (Glasses 2 stores no
    camera model).

    Raises:
        InputFileError: neither kind (naming what was found), or any error of the reader.
    """
    p = Path(path)
    if p.is_file() and p.name not in ("gazedata.gz", "livedata.json.gz"):
        p = p.parent  # a file of the recording stands for its folder
    if p.name == "gazedata.gz" or (p.is_dir() and (p / "gazedata.gz").is_file()):
        return read_glasses3(p, any_intrinsics)
    if p.name == "livedata.json.gz" or p.is_dir():
        if p.is_dir() and not ((p / "livedata.json.gz").is_file() or (p / "segments").is_dir()):
            raise InputFileError(
                "expected a Tobii Pro Glasses 3 recording (gazedata.gz) or Glasses 2 "
                f"recording (segments/<n>/livedata.json.gz), found {describe_folder(p)}",
                p,
            )
        return read_glasses2(p)
    if not p.exists():
        raise InputFileError("not found (expected a Tobii recording folder)", p)
    raise InputFileError(
        "expected gazedata.gz (Glasses 3) or livedata.json.gz (Glasses 2) or their folder", p
    )
