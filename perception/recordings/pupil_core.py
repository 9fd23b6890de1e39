"""Readers of Pupil Core / Pupil Player exports.

Two exports, each read into a :class:`~perception.recordings.recording.Recording`:

- **Surface Tracker** export, ``exports/<n>/surfaces/gaze_positions_on_surface_<name>.csv``:
  ``world_timestamp``, ``world_index``, ``gaze_timestamp``, ``x_norm``, ``y_norm``,
  ``x_scaled``, ``y_scaled``, ``on_surf``, ``confidence``; surface coordinates are
  normalised with the origin at the surface's bottom-left corner, y up. The surface's
  size and placement on the table come from the user (``surface=``, a
  :class:`~perception.recordings.recording.SurfacePlacement`).
- **Raw data** export, ``exports/<n>/gaze_positions.csv``: ``gaze_timestamp``,
  ``confidence``, ``norm_pos_x``, ``norm_pos_y`` (normalised scene image coordinates,
  origin bottom-left, y up), and where 3D gaze was mapped ``gaze_point_3d_x/y/z`` (mm,
  scene camera frame); with ``fixations.csv`` (Pupil Player's fixations: ``start_timestamp``
  in Pupil time, ``duration`` in ms) and ``world_timestamps.csv``. The scene camera is
  ``world.intrinsics`` (msgpack) in the export folder or the recording folder two levels up.

Timestamps are Pupil time (seconds of a monotonic clock); ``t_s`` counts from the
recording's start, ``start_time_synced_s`` in ``info.player.json`` when found, else the
first scene frame (``world_timestamps.csv``), else the first sample.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from perception.errors import InputFileError
from perception.geometry.camera import CameraModel, read_pupil_intrinsics
from perception.io.json_toml import read_json_object
from perception.recordings.camera_fit import SceneSize, check_camera_fits, video_size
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
    read_csv_table,
    require_file,
    require_folder,
)

logger = logging.getLogger(__name__)

PLAYER = "Pupil Player"
SURFACE_COLUMNS = ["gaze_timestamp", "x_norm", "y_norm", "on_surf", "confidence"]
RAW_GAZE_COLUMNS = ["gaze_timestamp", "confidence", "norm_pos_x", "norm_pos_y"]
FIXATION_COLUMNS = ["start_timestamp", "duration"]
SURFACE_PREFIX = "gaze_positions_on_surface_"


def _surface_csv(path: Path, surface_name: str | None) -> Path:
    """The surface gaze CSV from a file, an export folder or its ``surfaces`` folder."""
    if path.is_file():
        return path
    expected = f"a Pupil Player surface export ({SURFACE_PREFIX}<name>.csv)"
    require_folder(path, expected)
    folder = path / "surfaces" if (path / "surfaces").is_dir() else path
    found = sorted(folder.glob(f"{SURFACE_PREFIX}*.csv"))
    if not found:
        raise InputFileError(f"expected {expected}, found {describe_folder(path)}", path)
    names = [p.stem.removeprefix(SURFACE_PREFIX) for p in found]
    if surface_name is not None:
        if surface_name not in names:
            raise InputFileError(
                f"no surface '{surface_name}' (surfaces: {', '.join(names)})", folder
            )
        return found[names.index(surface_name)]
    if len(found) > 1:
        raise InputFileError(
            f"{len(found)} surfaces ({', '.join(names)}): choose one with {{param}} NAME",
            folder,
            parameter="surface_name",
        )
    return found[0]


def _info_start(folders: list[Path]) -> tuple[float | None, int | None]:
    """``start_time_synced_s`` (Pupil time) and the wall-clock start (ns) from info.player.json."""
    for folder in folders:
        path = folder / "info.player.json"
        if not path.is_file():
            continue
        info = read_json_object(path)
        synced = info.get("start_time_synced_s")
        if synced is None:
            raise InputFileError("no 'start_time_synced_s' (the Pupil time offset)", path)
        system = info.get("start_time_system_s")
        return float(synced), None if system is None else round(float(system) * 1e9)
    return None, None


def _world_start(folder: Path) -> float | None:
    path = folder / "world_timestamps.csv"
    if not path.is_file():
        return None
    cols = read_csv_table(path, [], PLAYER)
    first = next(iter(cols))  # '# timestamps [seconds]' in Pupil Player's export
    values = float_column(cols[first], first, path)
    return float(values[0]) if values.size and np.isfinite(values[0]) else None


def read_surface_export(
    path: str | Path,
    surface: SurfacePlacement,
    surface_name: str | None = None,
    min_confidence: float = 0.6,
) -> Recording:
    """Read a Pupil Player Surface Tracker export onto the table.

    Args:
        path: ``gaze_positions_on_surface_<name>.csv``, or the export folder holding it
            (directly or in ``surfaces/``).
        surface: where the surface lies on the table (its size in metres).
        surface_name: which surface, if the export holds several.
        min_confidence: samples below it are dropped (``"low confidence"``).

    Returns:
        A table-frame recording; samples off the surface dropped (``"off surface"``);
        ``fixations_on_surface_<name>.csv`` beside it, if there, as vendor fixations.

    Raises:
        InputFileError: wrong kind of folder, a missing file, a header of another
            version, timestamps not increasing, all samples below the confidence
            threshold, or a surface never detected.
    """
    csv_path = _surface_csv(Path(path), surface_name)
    cols = read_csv_table(csv_path, SURFACE_COLUMNS, PLAYER)
    t = float_column(cols["gaze_timestamp"], "gaze_timestamp", csv_path)
    check_timestamps(t, csv_path)
    xn = float_column(cols["x_norm"], "x_norm", csv_path)
    yn = float_column(cols["y_norm"], "y_norm", csv_path)
    on = bool_column(cols["on_surf"], "on_surf", csv_path)
    conf = float_column(cols["confidence"], "confidence", csv_path)
    located = np.isfinite(xn) & np.isfinite(yn)
    if not (on & located).any():
        raise InputFileError(
            f"the surface was never detected under the gaze: 'on_surf' is False in all "
            f"{len(t)} rows",
            csv_path,
        )
    keep, dropped = keep_samples(
        {"low confidence": conf >= min_confidence, "off surface": on & located},
        len(t),
        csv_path,
    )
    export = csv_path.parent.parent if csv_path.parent.name == "surfaces" else csv_path.parent
    t0, start_ns = _info_start([export, export.parent.parent])
    clock = "Pupil time - info.player.json start_time_synced_s"
    if t0 is None:
        t0, clock = float(t[0]), "Pupil time - first sample"
    return Recording(
        t_s=t[keep] - t0,
        confidence=conf[keep],
        source=str(csv_path),
        source_format="pupil-surface",
        device="Pupil Core",
        nominal_rate_hz=None,
        n_read=len(t),
        dropped=dropped,
        table_xy_m=surface.to_table(np.column_stack([xn[keep], yn[keep]])),
        vendor_fixations=_surface_fixations(csv_path, t0),
        start_unix_ns=start_ns,
        clock=clock,
    )


def _surface_fixations(gaze_csv: Path, t0: float) -> VendorFixations | None:
    """Pupil Player's fixations on the surface (``fixations_on_surface_<name>.csv``).

    The file has one row per fixation and scene frame; a fixation counts if it is on
    the surface in any of its frames.
    """
    name = gaze_csv.name.removeprefix(SURFACE_PREFIX)
    path = gaze_csv.parent / f"fixations_on_surface_{name}"
    if not path.is_file():
        return None
    cols = read_csv_table(path, ["fixation_id", "start_timestamp", "duration", "on_surf"], PLAYER)
    start = float_column(cols["start_timestamp"], "start_timestamp", path)
    dur_ms = float_column(cols["duration"], "duration", path)
    on = bool_column(cols["on_surf"], "on_surf", path)
    seen: dict[str, tuple[float, float]] = {}
    for i, fid in enumerate(cols["fixation_id"]):
        if on[i] and fid not in seen:
            seen[fid] = (float(start[i]), float(start[i] + dur_ms[i] / 1000.0))
    spans = sorted(seen.values())
    return VendorFixations(
        np.array([a for a, _ in spans]) - t0, np.array([b for _, b in spans]) - t0, PLAYER
    )


def _find_intrinsics(export: Path, intrinsics: Path | None) -> tuple[CameraModel, Path]:
    if intrinsics is not None:
        return read_pupil_intrinsics(intrinsics), intrinsics
    candidates = [export / "world.intrinsics", export.parent.parent / "world.intrinsics"]
    for c in candidates:
        if c.is_file():
            return read_pupil_intrinsics(c), c
    raise InputFileError(
        "no world.intrinsics here or in the recording folder two levels up "
        "(give the scene camera with {param} PATH)",
        export,
        parameter="intrinsics",
    )


def _fit_intrinsics(
    camera: CameraModel, camera_path: Path, export: Path, any_intrinsics: bool
) -> None:
    """Refuse a camera model that cannot be the recording's scene camera.

    Checked against the scene video (``world.mp4`` beside the export or in its
    recording folder) and, when ``--intrinsics`` names another file, against the
    recording's own ``world.intrinsics``. ``world.intrinsics`` names no camera (Pupil
    names the file after it), so there is no serial number to compare.

    Raises:
        InputFileError: the shapes disagree and ``any_intrinsics`` is False.
    """
    sizes = [video_size(v) for v in (export / "world.mp4", export.parent.parent / "world.mp4")]
    for own in (export / "world.intrinsics", export.parent.parent / "world.intrinsics"):
        if own.is_file():
            if own.resolve() != camera_path.resolve():
                theirs = read_pupil_intrinsics(own)
                sizes.append(
                    SceneSize(
                        theirs.width_px,
                        theirs.height_px,
                        f"the recording's own {own}",
                    )
                )
            break
    check_camera_fits(camera, camera_path, "world.intrinsics", sizes, None, any_intrinsics)


def read_player_export(
    folder: str | Path,
    intrinsics: str | Path | None = None,
    min_confidence: float = 0.6,
    any_intrinsics: bool = False,
) -> Recording:
    """Read a Pupil Player raw data export (gaze in the scene camera).

    Args:
        folder: the export folder (``exports/<n>``) holding ``gaze_positions.csv``.
        intrinsics: the scene camera's ``world.intrinsics`` (default: found beside the
            export or in its recording folder).
        min_confidence: samples below it are dropped (``"low confidence"``).
        any_intrinsics: use a camera model whose image shape cannot be the scene
            video's (``world.mp4`` beside the export or in its recording folder) or
            that of the recording's own ``world.intrinsics``, with a warning, instead
            of refusing it.

    Returns:
        A scene-camera recording (pixels from ``norm_pos``; Pupil's own 3D gaze rays
        where exported), Pupil Player's fixations as vendor fixations.

    Raises:
        InputFileError: wrong kind of folder, a missing file, a header of another
            version, timestamps not increasing, all samples below the confidence
            threshold, gaze outside the image, or a camera model that cannot be the
            recording's.
    """
    expected = "a Pupil Player raw data export (gaze_positions.csv)"
    root = export_folder(folder, expected)
    gaze_path = root / "gaze_positions.csv"
    require_file(gaze_path, expected)
    camera, camera_path = _find_intrinsics(root, None if intrinsics is None else Path(intrinsics))
    _fit_intrinsics(camera, camera_path, root, any_intrinsics)
    cols = read_csv_table(gaze_path, RAW_GAZE_COLUMNS, PLAYER)
    t = float_column(cols["gaze_timestamp"], "gaze_timestamp", gaze_path)
    check_timestamps(t, gaze_path)
    conf = float_column(cols["confidence"], "confidence", gaze_path)
    nx = float_column(cols["norm_pos_x"], "norm_pos_x", gaze_path)
    ny = float_column(cols["norm_pos_y"], "norm_pos_y", gaze_path)
    # norm_pos: origin bottom-left, y up; pixels: origin top-left, y down
    px = np.column_stack([nx * camera.width_px, (1.0 - ny) * camera.height_px])
    finite = np.isfinite(px).all(axis=1)
    with np.errstate(invalid="ignore"):
        inside = finite & (nx >= 0) & (nx <= 1) & (ny >= 0) & (ny <= 1)
    if finite.any() and (finite & ~inside).sum() > 0.5 * finite.sum():
        raise InputFileError(
            f"{int((finite & ~inside).sum())} of {int(finite.sum())} gaze samples lie outside "
            f"the scene image (norm_pos_x from {np.nanmin(nx):g} to {np.nanmax(nx):g}; "
            "expected 0..1)",
            gaze_path,
        )
    keep, dropped = keep_samples(
        {"missing": finite, "low confidence": conf >= min_confidence, "outside image": inside},
        len(t),
        gaze_path,
    )
    rays = None
    names = ("gaze_point_3d_x", "gaze_point_3d_y", "gaze_point_3d_z")
    if all(n in cols for n in names):
        p3 = np.column_stack([float_column(cols[n], n, gaze_path) for n in names])[keep]
        if np.isfinite(p3).all():
            rays = p3 / np.linalg.norm(p3, axis=1, keepdims=True)
    t0, start_ns = _info_start([root, root.parent.parent])
    clock = "Pupil time - info.player.json start_time_synced_s"
    if t0 is None:
        t0 = _world_start(root)
        clock = "Pupil time - first scene frame"
    if t0 is None:
        t0, clock = float(t[0]), "Pupil time - first sample"
    fix = None
    fix_path = root / "fixations.csv"
    if fix_path.is_file():
        fc = read_csv_table(fix_path, FIXATION_COLUMNS, PLAYER)
        start = float_column(fc["start_timestamp"], "start_timestamp", fix_path)
        dur_ms = float_column(fc["duration"], "duration", fix_path)
        fix = VendorFixations(start - t0, start + dur_ms / 1000.0 - t0, PLAYER)
    return Recording(
        t_s=t[keep] - t0,
        confidence=conf[keep],
        source=str(root),
        source_format="pupil-player",
        device="Pupil Core",
        nominal_rate_hz=None,
        n_read=len(t),
        dropped=dropped,
        gaze_px=px[keep],
        camera=camera,
        rays=rays,
        vendor_fixations=fix,
        start_unix_ns=start_ns,
        clock=clock,
    )
