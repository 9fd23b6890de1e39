"""Write the two surface-export fixtures from real gaze (run from the repository root).

No real Marker Mapper or Pupil Player Surface Tracker export of a table-top task was
reachable, so these are written with the vendors' documented headers from the real
scene-camera gaze of two other fixtures: the Pupil Invisible Cloud export
(``invisible-cloud/``, for the Marker Mapper) and the Pupil Player export
(``pupil-player/``, for the Surface Tracker). The "surface" is a rectangle of the
undistorted scene image (as if a sheet of paper filled that part of the view, facing
the camera); gaze outside it is marked off the surface, and for a stretch of frames the
surface is "not detected" (empty positions), as happens when the markers leave the view.
The gaze's timing, noise, saccades and blinks are the real recordings'.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from perception.recordings.neon import read_cloud_timeseries
from perception.recordings.pupil_core import read_player_export

ROOT = Path("tests/data/recordings")


def _surface_norm(px_undist: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
    x0, y0, x1, y1 = box  # pixels: top-left and bottom-right corners of the surface
    return np.column_stack([(px_undist[:, 0] - x0) / (x1 - x0), (px_undist[:, 1] - y0) / (y1 - y0)])


def marker_mapper() -> None:
    src = ROOT / "invisible-cloud"
    rec = read_cloud_timeseries(src)
    assert rec.camera is not None and rec.gaze_px is not None and rec.start_unix_ns is not None
    box = (300.0, 300.0, 800.0, 800.0)
    norm_top_left = _surface_norm(rec.camera.undistort_px(rec.gaze_px), box)
    t_ns = rec.start_unix_ns + np.round(rec.t_s * 1e9).astype(np.int64)
    lost = (rec.t_s > 5.0) & (rec.t_s < 5.4)  # markers out of view
    inside = (norm_top_left >= 0).all(axis=1) & (norm_top_left <= 1).all(axis=1) & ~lost
    rows = list(csv.reader((src / "gaze.csv").open()))
    section, recording = rows[1][0], rows[1][1]
    out = ROOT / "neon-surface"
    with (out / "gaze.csv").open("w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(
            [
                "section id",
                "recording id",
                "timestamp [ns]",
                "gaze detected on surface",
                "gaze position on surface x [normalized]",
                "gaze position on surface y [normalized]",
            ]
        )
        for t, ok, (x, y), gone in zip(t_ns, inside, norm_top_left, lost, strict=True):
            w.writerow(
                [
                    section,
                    recording,
                    int(t),
                    str(bool(ok)),
                    "" if gone else f"{x:.6f}",
                    "" if gone else f"{y:.6f}",
                ]
            )
    fix = list(csv.DictReader((src / "fixations.csv").open()))
    with (out / "fixations.csv").open("w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(
            [
                "section id",
                "recording id",
                "fixation id",
                "start timestamp [ns]",
                "end timestamp [ns]",
                "duration [ms]",
                "fixation detected on surface",
                "fixation x [normalized]",
                "fixation y [normalized]",
            ]
        )
        for f in fix:
            px = np.array([[float(f["fixation x [px]"]), float(f["fixation y [px]"])]])
            ((x, y),) = _surface_norm(rec.camera.undistort_px(px), box)
            ok = 0 <= x <= 1 and 0 <= y <= 1
            w.writerow(
                [
                    section,
                    recording,
                    f["fixation id"],
                    f["start timestamp [ns]"],
                    f["end timestamp [ns]"],
                    f["duration [ms]"],
                    str(ok),
                    f"{x:.6f}",
                    f"{y:.6f}",
                ]
            )
    frames = list(csv.DictReader((src / "world_timestamps.csv").open()))
    ideal = np.array(
        [[box[0], box[1], 1], [box[2], box[1], 1], [box[2], box[3], 1], [box[0], box[3], 1]]
    )
    corners = rec.camera.rays_to_pixels(
        ideal @ np.linalg.inv(rec.camera.camera_matrix).T
    )  # distorted
    with (out / "surface_positions.csv").open("w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(
            [
                "section id",
                "timestamp [ns]",
                "detected markers",
                "tl x [px]",
                "tl y [px]",
                "tr x [px]",
                "tr y [px]",
                "br x [px]",
                "br y [px]",
                "bl x [px]",
                "bl y [px]",
            ]
        )
        for fr in frames:
            t = (int(fr["timestamp [ns]"]) - rec.start_unix_ns) / 1e9
            if 5.0 < t < 5.4:
                w.writerow([section, fr["timestamp [ns]"], "", *[""] * 8])
            else:
                w.writerow(
                    [
                        section,
                        fr["timestamp [ns]"],
                        "0;1;2;3",
                        *[f"{v:.2f}" for v in corners.reshape(-1)],
                    ]
                )
    with (out / "sections.csv").open("w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(
            [
                "section id",
                "recording id",
                "recording name",
                "wearer id",
                "section start time [ns]",
                "section end time [ns]",
                "start event name",
                "end event name",
            ]
        )
        w.writerow(
            [
                section,
                recording,
                "2023-05-26_10:13:32",
                "653362fb-23aa-4107-a353-d56c7814a9dd",
                rec.start_unix_ns,
                int(t_ns[-1]),
                "recording.begin",
                "recording.end",
            ]
        )


def surface_tracker() -> None:
    src = ROOT / "pupil-player"
    rec = read_player_export(src)
    assert rec.camera is not None and rec.gaze_px is not None
    box = (350.0, 350.0, 850.0, 850.0)
    norm_top_left = _surface_norm(rec.camera.undistort_px(rec.gaze_px), box)
    norm = np.column_stack([norm_top_left[:, 0], 1.0 - norm_top_left[:, 1]])  # y up
    inside = [bool(v) for v in np.asarray((norm >= 0).all(axis=1) & (norm <= 1).all(axis=1))]
    raw = list(csv.DictReader((src / "gaze_positions.csv").open()))
    frames = [
        float(r["# timestamps [seconds]"])
        for r in csv.DictReader((src / "world_timestamps.csv").open())
    ]
    out = ROOT / "pupil-surface" / "surfaces"
    with (out / "gaze_positions_on_surface_Table.csv").open("w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(
            [
                "world_timestamp",
                "world_index",
                "gaze_timestamp",
                "x_norm",
                "y_norm",
                "x_scaled",
                "y_scaled",
                "on_surf",
                "confidence",
            ]
        )
        for r, (x, y), ok in zip(raw, norm, inside, strict=True):
            wi = int(r["world_index"]) - 1910  # the export starts at frame 1910
            wt = frames[min(max(wi, 0), len(frames) - 1)]
            w.writerow(
                [
                    f"{wt:.6f}",
                    r["world_index"],
                    r["gaze_timestamp"],
                    f"{x:.6f}",
                    f"{y:.6f}",
                    f"{x * 0.5:.6f}",
                    f"{y * 0.5:.6f}",
                    str(bool(ok)),
                    r["confidence"],
                ]
            )


def surface_tracker_fixations() -> None:
    """Pupil Player's real fixations of the export, one row per fixation and frame."""
    src = ROOT / "pupil-player"
    fix = list(csv.DictReader((src / "fixations.csv").open()))
    frames = [
        float(r["# timestamps [seconds]"])
        for r in csv.DictReader((src / "world_timestamps.csv").open())
    ]
    out = ROOT / "pupil-surface" / "surfaces" / "fixations_on_surface_Table.csv"
    with out.open("w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(
            [
                "world_timestamp",
                "world_index",
                "fixation_id",
                "start_timestamp",
                "duration",
                "dispersion",
                "norm_pos_x",
                "norm_pos_y",
                "x_scaled",
                "y_scaled",
                "on_surf",
            ]
        )
        for f in fix:
            for wi in range(int(f["start_frame_index"]), int(f["end_frame_index"]) + 1):
                wt = frames[min(max(wi - 1910, 0), len(frames) - 1)]
                w.writerow(
                    [
                        f"{wt:.6f}",
                        wi,
                        f["id"],
                        f["start_timestamp"],
                        f["duration"],
                        f["dispersion"],
                        "",
                        "",
                        "",
                        "",
                        "True",
                    ]
                )


if __name__ == "__main__":
    marker_mapper()
    surface_tracker()
    surface_tracker_fixations()
