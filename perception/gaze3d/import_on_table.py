"""Import a scene-camera recording onto the table by the tags in its scene video (``markers=``).

For a recording read by a vendor reader (gaze in scene pixels), this finds its scene
video and per-frame timestamps, maps every gaze sample to the table frame
(:func:`perception.gaze3d.gaze_on_table.gaze_on_table_from_video`), keeps the samples placed on
the table, detects fixations on them (angles from the camera rays, as without
markers) and writes the demo folder with ``fixations.csv`` in table metres, the
per-sample diagnostics (:data:`perception.gaze3d.gaze_on_table.DIAGNOSTICS_FILE`) and, if asked,
a figure of the gaze on the table with the tags drawn.

Scene video and frame times per format:

- Neon / Invisible Cloud export: the folder's one ``.mp4`` and ``world_timestamps.csv``
  (ns, the clock of ``info.json`` ``start_time``).
- Pupil Player raw export: ``world.mp4`` and ``world_timestamps.csv`` (or ``.npy``;
  Pupil time, s) in the export folder.
- Tobii Glasses 3: ``scenevideo.mp4`` beside ``recording.g3``; frame times are the
  video's own presentation times (the gaze clock starts with the video).
- Tobii Pro Lab export of a Glasses recording: the scene video ``src`` names (the
  recording's, or the one given); frame times are the video's own presentation times
  (Pro Lab's recording clock starts with the video's first frame).
"""

from __future__ import annotations

import io
import json
import logging
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from perception.errors import InputFileError, OptionError
from perception.gaze3d.gaze_on_table import (
    DIAGNOSTICS_FILE,
    GazeOnTableOptions,
    TableGaze,
    gaze_on_table_from_video,
)
from perception.gaze3d.head_pose import POSE_OK, TRACKED
from perception.gaze3d.markers import TagLayout, read_markers
from perception.gaze3d.scene_video import (
    read_neon_world_timestamps,
    read_pupil_world_timestamps,
    video_frame_times_s,
)
from perception.gaze3d.slam_poses import read_pose_file
from perception.recordings.recording import Recording, RecordingInfo, demo_files, write_folder

logger = logging.getLogger(__name__)

#: The figure's file name in a demo folder.
FIGURE_FILE = "gaze_table.png"


@dataclass(frozen=True)
class SceneVideoSource:
    """Where a recording's scene video and its frame times are.

    Attributes:
        video: the video file.
        frame_t_s: frame times, shape ``(F,)``, seconds on the recording's ``t_s`` clock.
        timestamps: the file the frame times came from (for messages).
    """

    video: Path
    frame_t_s: np.ndarray
    timestamps: Path


def _one_video(folder: Path, names: tuple[str, ...] = ()) -> Path:
    for name in names:
        if (folder / name).is_file():
            return folder / name
    videos = sorted(p for p in folder.glob("*.mp4") if not p.name.startswith("."))
    if not videos:
        raise InputFileError(
            "no scene video (.mp4) in the folder; {param} needs it", folder, parameter="markers"
        )
    if len(videos) > 1:
        listed = ", ".join(p.name for p in videos[:3])
        raise InputFileError(f"several .mp4 files ({listed}); keep only the scene video", folder)
    return videos[0]


def locate_scene_video(recording: Recording, src: str | Path) -> SceneVideoSource:
    """The scene video and frame times of a recording read from ``src``.

    Raises:
        InputFileError: no video or timestamps file, or a format without a scene video.
    """
    root = Path(src)
    fmt = recording.source_format
    if fmt == "tobii-pro-lab-glasses":
        if root.suffix.lower() != ".mp4" or not root.is_file():
            raise InputFileError(
                "no scene video for the Pro Lab export: give it with {param}, or the Glasses "
                "recording it was exported from",
                root,
                parameter="video",
            )
        return SceneVideoSource(root, video_frame_times_s(root), root)
    if root.is_file() and not fmt.startswith("tobii"):
        root = root.parent  # a file of the export stands for its folder
    if fmt == "neon":
        ts_path = root / "world_timestamps.csv"
        if not ts_path.is_file():
            raise InputFileError(
                "no world_timestamps.csv; {param} needs it", root, parameter="markers"
            )
        ts_ns = read_neon_world_timestamps(ts_path)
        start = recording.start_unix_ns if recording.start_unix_ns is not None else int(ts_ns[0])
        return SceneVideoSource(_one_video(root), (ts_ns - start) / 1e9, ts_path)
    if fmt == "pupil-player":
        ts, ts_path = read_pupil_world_timestamps(root)
        return SceneVideoSource(
            _one_video(root, ("world.mp4",)), ts - _pupil_t0(recording, root, ts), ts_path
        )
    if fmt.startswith("tobii"):
        folder = root if root.is_dir() else root.parent
        video = _one_video(folder, ("scenevideo.mp4",))
        if "Glasses 2" in recording.device:
            raise InputFileError(
                "{param} supports Tobii Glasses 3 recordings (Glasses 2 gaze is synchronised "
                "to its video by vts packets, not read here)",
                folder,
                parameter="markers",
            )
        return SceneVideoSource(video, video_frame_times_s(video), video)
    raise OptionError(
        f"{{param}} is for scene-camera recordings, not {fmt} exports", parameter="markers"
    )


def _pupil_t0(recording: Recording, root: Path, world_ts: np.ndarray) -> float:
    """The Pupil time the reader subtracted from its timestamps (see its ``clock``)."""
    if "first scene frame" in recording.clock:
        return float(world_ts[0])
    if "start_time_synced_s" in recording.clock:
        for folder in (root, root.parent.parent):
            info = folder / "info.player.json"
            if info.is_file():
                try:
                    return float(
                        json.loads(info.read_text(encoding="utf-8"))["start_time_synced_s"]
                    )
                except (OSError, ValueError, KeyError, TypeError) as err:
                    raise InputFileError(f"cannot read start_time_synced_s ({err})", info) from err
    raise InputFileError(f"cannot put the scene video on the gaze clock ({recording.clock})", root)


def placed_recording(recording: Recording, table: TableGaze) -> Recording:
    """The samples placed on the table, with their table points (a new recording).

    The scene pixels and camera are kept, so fixation detection measures angles from the
    camera rays; samples without a table point are counted in ``dropped`` by reason.
    """
    keep = table.placed
    if not np.any(keep):
        raise InputFileError(
            "no gaze sample lands on the table (" + _status_summary(table) + ")",
            recording.source,
        )
    dropped = dict(recording.dropped)
    for status, n in table.counts.items():
        if status in ("off table", "ray misses the table", "no head pose", "no gaze ray") and n:
            dropped[status] = n
    return replace(
        recording,
        t_s=recording.t_s[keep],
        confidence=recording.confidence[keep],
        gaze_px=None if recording.gaze_px is None else recording.gaze_px[keep],
        rays=None if recording.rays is None else recording.rays[keep],
        table_xy_m=table.table_xy_m[keep],
        dropped=dropped,
    )


def _status_summary(table: TableGaze) -> str:
    parts = [f"{n} {s}" for s, n in table.counts.items() if n and s != "placed"]
    return ", ".join(parts[:6])


def _pose_strip(ax: Any, table: TableGaze) -> None:
    """Each frame's pose source as a coloured bar over time."""
    frames = table.frames
    t = frames.t_s
    if t.shape[0] == 0:
        return
    step = float(np.median(np.diff(t))) if t.shape[0] > 1 else 1.0
    width = np.diff(t, append=t[-1] + step)
    kinds = (
        ("tags", frames.status == POSE_OK, "tab:green"),
        ("tracked", frames.status == TRACKED, "tab:blue"),
        ("dropped", ~frames.has_pose, "tab:red"),
    )
    for name, mask, colour in kinds:
        n = int(mask.sum())
        ax.bar(t[mask], 1.0, width=width[mask], align="edge", color=colour, label=f"{name} ({n})")
    ax.set_yticks([])
    ax.set_xlim(t[0], t[-1] + step)
    ax.set_xlabel("t (s): head pose of each video frame")
    ax.legend(loc="upper center", ncol=3, fontsize=7, bbox_to_anchor=(0.5, -0.6))


def figure_png(table: TableGaze, layout: TagLayout) -> bytes:
    """A figure of the placed gaze on the table with the tags drawn (PNG bytes).

    Below it, a strip over the recording's time shows where each frame's head pose came
    from: the tags, tracking on the table's texture, or none (dropped).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, strip) = plt.subplots(
        2, 1, figsize=(7, 6), dpi=110, gridspec_kw={"height_ratios": [5, 1]}
    )
    try:
        _pose_strip(strip, table)
        lo, hi = layout.extent_xy_m()
        if layout.outline_xy_m is not None:
            poly = np.vstack([layout.outline_xy_m, layout.outline_xy_m[:1]])
            ax.plot(poly[:, 0], poly[:, 1], color="0.4", lw=1, label="table outline")
        else:
            box = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]], lo])
            ax.plot(box[:, 0], box[:, 1], color="0.6", lw=1, ls="--", label="kept area")
        for tag_id, corners in zip(layout.ids, layout.corners_table_m, strict=True):
            quad = np.vstack([corners[:, :2], corners[:1, :2]])
            ax.fill(quad[:, 0], quad[:, 1], color="black", alpha=0.8)
            ax.plot(quad[:2, 0], quad[:2, 1], color="red", lw=1.5)  # the tag's top edge
            c = corners[:, :2].mean(axis=0)
            ax.annotate(str(tag_id), c, color="white", ha="center", va="center", fontsize=7)
        xy = table.table_xy_m[table.placed]
        sc = ax.scatter(xy[:, 0], xy[:, 1], c=table.t_s[table.placed], s=3, cmap="viridis")
        fig.colorbar(sc, ax=ax, label="t (s)")
        ax.set_aspect("equal")
        ax.set_xlabel("x (m, table frame)")
        ax.set_ylabel("y (m)")
        ax.set_title(f"{int(table.placed.sum())} gaze samples on the table")
        ax.legend(loc="upper right", fontsize=7)
        buf = io.BytesIO()
        fig.tight_layout()
        fig.savefig(buf, format="png")
        return buf.getvalue()
    finally:
        plt.close(fig)


@dataclass(frozen=True)
class TableImportResult:
    """What an import onto the table wrote.

    Attributes:
        out_dir: the demo folder.
        files: the files in it.
        n_samples: samples read (before mapping to the table).
        n_placed: samples placed on the table.
        n_fixations: fixations written (None with ``fixations="none"``).
        counts: the mapping's counts (samples per status, frames with a pose, ...).
    """

    out_dir: Path
    files: list[str]
    n_samples: int
    n_placed: int
    n_fixations: int | None
    counts: dict[str, int]


def import_on_table(
    recording: Recording,
    src: str | Path,
    out_dir: str | Path,
    markers: str | Path,
    fixations: str = "idt",
    options: GazeOnTableOptions | None = None,
    poses: str | Path | None = None,
    figure: bool = True,
    progress: Callable[[int, int], None] | None = None,
) -> TableImportResult:
    """Map a scene-camera recording to the table and write its demo folder.

    Args:
        recording: a scene-camera recording (``gaze_px`` and ``camera`` set).
        src: the folder or file it was read from (to find the scene video).
        out_dir: the demo folder (replaced as a unit).
        markers: the markers TOML.
        fixations: ``idt``, ``ivt``, ``vendor`` or ``none``.
        options: gap and reprojection-gate settings.
        poses: an optional SLAM trajectory (TUM or EuRoC) of the scene camera.
        figure: also write :data:`FIGURE_FILE`.
        progress: ``(frames done, total)`` while the video is decoded.

    Returns:
        what was written.

    Raises:
        InputFileError: a bad markers, video, timestamps, camera or pose file, no tag in
            the whole recording, or no sample on the table.
        OptionError: a recording without scene-camera gaze, or bad options.
    """
    from perception.recordings.import_demo import detect_fixations

    opts = options or GazeOnTableOptions()
    if opts.max_gap_frames < 0:
        raise OptionError(
            f"{{param}} must be 0 or more, got {opts.max_gap_frames}", parameter="max_gap_frames"
        )
    if not opts.max_reproj_px > 0:
        raise OptionError(
            f"{{param}} must be positive, got {opts.max_reproj_px}", parameter="max_reproj_px"
        )
    if recording.gaze_px is None or recording.camera is None:
        raise OptionError(
            f"{{param}} needs gaze in scene-camera pixels; this {recording.source_format} "
            "recording has none",
            parameter="markers",
        )
    layout = read_markers(markers)
    source = locate_scene_video(recording, src)
    slam = None
    if poses is not None:
        duration = float(source.frame_t_s[-1]) if source.frame_t_s.size else None
        start_s = (recording.start_unix_ns or 0) / 1e9
        slam = read_pose_file(poses, start_s, duration)
    rays = recording.camera.pixels_to_rays(recording.gaze_px)
    table = gaze_on_table_from_video(
        recording.t_s,
        rays,
        source.frame_t_s,
        source.video,
        layout,
        recording.camera,
        opts,
        slam,
        progress,
        source.timestamps,
    )
    placed = placed_recording(recording, table)
    events, detector = detect_fixations(placed, fixations)
    if events is not None and len(events) == 0:
        raise InputFileError(
            f"no fixation found in the {len(placed)} samples on the table by {{param}} "
            f"{fixations}; try another detector or {{param}} none",
            recording.source,
            parameter="fixations",
        )
    files: dict[str, str | bytes] = dict(demo_files(placed, events, detector))
    files[DIAGNOSTICS_FILE] = table.diagnostics_csv()
    if figure:
        files[FIGURE_FILE] = figure_png(table, layout)
    info = RecordingInfo.model_validate_json(files["recording.json"])
    files["recording.json"] = info.model_copy(update={"files": sorted(files)}).model_dump_json(
        indent=2
    )
    files["recording.json"] = str(files["recording.json"]) + "\n"
    write_folder(out_dir, files)
    logger.info("wrote %s: %s", out_dir, ", ".join(sorted(files)))
    return TableImportResult(
        Path(out_dir),
        sorted(files),
        len(recording),
        int(table.placed.sum()),
        None if events is None else len(events),
        table.counts,
    )
