"""``glide import <format>``: eye-tracker recordings in, demo folders out.

Each command parses its options, reads the recording with its vendor's reader and
calls :func:`perception.recordings.import_demo.import_recording`, which detects fixations
(``--fixations idt|ivt|vendor|vendor-like|vendor-like-flow|none``) and writes the demo
folder ``--out DEMO_DIR`` (``fixations.csv`` on the table for surface exports,
``gaze_camera.csv`` in the scene camera otherwise, and ``recording.json``).

Commands:

- ``pupil-surface``: Pupil Player Surface Tracker export (gaze on a surface).
- ``neon-surface``: Neon / Invisible Marker Mapper enrichment (gaze on a surface).
- ``neon``: Neon / Invisible Pupil Cloud timeseries export (scene camera).
- ``neon-native``: Neon native recording folder from the Companion app (scene camera).
- ``pupil-player``: Pupil Player raw data export (scene camera).
- ``tobii``: Tobii Pro Glasses 3 or 2 recording (scene camera).
- ``tobii-pro-lab``: Tobii Pro Lab data export of a Glasses 3 or 2 recording (scene camera).

Every command that reads a camera model refuses one that cannot be the recording's (its
image shape against the scene video's, its serial number against the recording's);
``--any-intrinsics`` uses it with a warning.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from glide_plan.cli.support import command_app, progress_bar, reports_errors

if TYPE_CHECKING:
    from perception.recordings.recording import Recording

SrcArg = Annotated[Path, typer.Argument(help="The export or recording folder (or file).")]
OutOpt = Annotated[Path, typer.Option("--out", help="Demo folder to write (replaced as a unit).")]
FixationsOpt = Annotated[
    str,
    typer.Option(
        "--fixations",
        help="Fixation detector: idt (Pupil Player's I-DT), ivt (Tobii's I-VT), vendor "
        "(the export's own fixations), vendor-like (the device software's algorithm: for "
        "Neon / Invisible Pupil Labs' velocity threshold, head motion compensated from "
        "the IMU), vendor-like-flow (the same, head motion from the scene video's optic "
        "flow: Pupil Cloud exports) or none (every sample).",
    ),
]
SurfaceFixationsOpt = Annotated[
    str,
    typer.Option(
        "--fixations",
        help="What fixations.csv holds: every sample (none, the default: grounding "
        "models the sample stream, saccades included), or one row per fixation of idt, "
        "ivt or vendor.",
    ),
]
SceneFixationsOpt = Annotated[
    str | None,
    typer.Option(
        "--fixations",
        help="Fixation detector: idt (Pupil Player's I-DT), ivt (Tobii's I-VT), vendor "
        "(the export's own fixations), vendor-like (the device software's algorithm: for "
        "Neon / Invisible Pupil Labs' velocity threshold, head motion compensated from "
        "the IMU), vendor-like-flow (the same, head motion from the scene video's optic "
        "flow: Pupil Cloud exports) or none (every sample). Default: idt (ivt for tobii "
        "and tobii-pro-lab); with --markers none, so fixations.csv holds every sample on "
        "the table (grounding models the sample stream, as for surface imports).",
    ),
]
SizeOpt = Annotated[
    str, typer.Option("--surface-size", help="Surface width,height in metres (W,H).")
]
OriginOpt = Annotated[
    str,
    typer.Option(
        "--surface-origin",
        help="Table-frame X,Y (metres) of the surface's bottom-left corner.",
    ),
]
AngleOpt = Annotated[
    float,
    typer.Option("--surface-angle", help="Surface x axis from table x axis, degrees CCW."),
]
ViewingOpt = Annotated[
    float,
    typer.Option(
        "--viewing-distance",
        help="Eye-to-surface distance (m) used to turn surface distances into angles.",
    ),
]
ConfidenceOpt = Annotated[
    float, typer.Option("--min-confidence", help="Drop samples below this confidence (0..1).")
]
AnyIntrinsicsOpt = Annotated[
    bool,
    typer.Option(
        "--any-intrinsics",
        help="Use a camera model that cannot be this recording's (another image shape "
        "than the scene video's, another serial number than the recording's) with a "
        "warning instead of refusing it.",
    ),
]
# --markers and its companions: scene-camera gaze mapped onto the table
MarkersOpt = Annotated[
    Path | None,
    typer.Option(
        "--markers",
        help="AprilTags on the table (TOML: family, size_m, [tags] id = [x_m, y_m, yaw_deg]): "
        "map gaze onto the table through the scene video; fixations.csv in table metres.",
    ),
]
MaxGapOpt = Annotated[
    int,
    typer.Option("--max-gap-frames", help="Bridge at most this many frames without a tag pose."),
]
MaxReprojOpt = Annotated[
    float,
    typer.Option("--max-reproj-px", help="Refuse a frame's tag pose above this RMS error (px)."),
]
PosesOpt = Annotated[
    Path | None,
    typer.Option(
        "--poses",
        help="SLAM trajectory of the scene camera (TUM or EuRoC), aligned by the tags and "
        "used where no tag is in view.",
    ),
]
FigureOpt = Annotated[
    bool, typer.Option("--figure/--no-figure", help="With --markers: write gaze_table.png.")
]
TrackingOpt = Annotated[
    bool,
    typer.Option(
        "--tracking/--no-tracking",
        help="With --markers: between tag sightings, pose the head from the table's texture "
        "(anchored by the tags); --no-tracking: tag poses only.",
    ),
]


def _report(result: object) -> None:
    from perception.recordings.import_demo import ImportResult

    assert isinstance(result, ImportResult)
    dropped = ", ".join(f"{n} {why}" for why, n in result.dropped.items() if n) or "none"
    fix = "" if result.n_fixations is None else f", {result.n_fixations} fixations"
    typer.echo(
        f"imported {result.n_samples} samples{fix} (dropped: {dropped}) -> {result.out_dir} "
        f"({', '.join(result.files)})",
        err=True,
    )


def _with_flow(rec: Recording, src: Path, fixations: str | None) -> Recording:
    """``--fixations vendor-like-flow``: the recording with its scene video's head rotation."""
    if fixations != "vendor-like-flow":
        return rec
    from perception.gaze3d.video_head_motion import with_video_head_rotation

    with progress_bar("optic flow of the scene video") as progress:
        return with_video_head_rotation(rec, src, progress=progress)


def _scene_import(
    rec: object,
    src: Path,
    out: Path,
    fixations: str | None,
    detector: str,
    markers: Path | None,
    max_gap_frames: int,
    max_reproj_px: float,
    poses: Path | None,
    figure: bool,
    tracking: bool = True,
) -> None:
    """A scene-camera recording: onto the table with ``--markers``, else as camera gaze.

    ``detector``: the fixation detector without ``--markers`` when none is asked for
    (with markers, ``fixations.csv`` holds every placed sample unless one is).
    """
    from perception.recordings.recording import Recording

    assert isinstance(rec, Recording)
    rec = _with_flow(rec, src, fixations)
    if markers is not None:
        args = (max_gap_frames, max_reproj_px, poses, figure, tracking)
        _on_table(rec, src, out, markers, fixations or "none", *args)
        return
    from perception.recordings.import_demo import import_recording

    _report(import_recording(rec, out, fixations or detector))


def _on_table(
    rec: object,
    src: Path,
    out: Path,
    markers: Path,
    fixations: str,
    max_gap_frames: int,
    max_reproj_px: float,
    poses: Path | None,
    figure: bool,
    tracking: bool,
) -> None:
    """``--markers``: map the recording onto the table, write the folder, report."""
    from perception.gaze3d.gaze_on_table import GazeOnTableOptions
    from perception.gaze3d.import_on_table import import_on_table
    from perception.gaze3d.table_tracking import TrackingOptions
    from perception.recordings.recording import Recording

    assert isinstance(rec, Recording)
    opts = GazeOnTableOptions(
        max_gap_frames=max_gap_frames,
        max_reproj_px=max_reproj_px,
        tracking=TrackingOptions() if tracking else None,
    )
    with progress_bar("decoding the scene video") as progress:
        res = import_on_table(rec, src, out, markers, fixations, opts, poses, figure, progress)
    fix = "" if res.n_fixations is None else f", {res.n_fixations} fixations"
    c = res.counts
    typer.echo(
        f"placed {res.n_placed} of {res.n_samples} samples on the table{fix}; head pose in "
        f"{c['frames with a pose']} of {c['frames']} frames ({c['frames posed by tags']} by "
        f"tags, {c['frames tracked']} tracked on the table), {c['samples bridged']} samples "
        f"bridged -> {res.out_dir} ({', '.join(res.files)})",
        err=True,
    )


def register(import_app: typer.Typer) -> None:
    """Add the vendor import commands to the ``glide import`` sub-app."""

    @import_app.command("pupil-surface")
    @reports_errors
    def pupil_surface(
        src: SrcArg,
        out: OutOpt,
        surface_size: SizeOpt,
        surface_origin: OriginOpt = "0,0",
        surface_angle: AngleOpt = 0.0,
        surface: Annotated[
            str | None, typer.Option("--surface", help="Surface name, if the export has several.")
        ] = None,
        min_confidence: ConfidenceOpt = 0.6,
        viewing_distance: ViewingOpt = 0.6,
        fixations: SurfaceFixationsOpt = "none",
    ) -> None:
        """Pupil Player Surface Tracker export (gaze_positions_on_surface_<name>.csv)."""
        from perception.recordings.import_demo import import_recording
        from perception.recordings.pupil_core import read_surface_export
        from perception.recordings.recording import parse_surface_placement

        placement = parse_surface_placement(surface_size, surface_origin, surface_angle)
        rec = read_surface_export(src, placement, surface, min_confidence)
        _report(import_recording(rec, out, fixations, placement, viewing_distance))

    @import_app.command("neon-surface")
    @reports_errors
    def neon_surface(
        src: SrcArg,
        out: OutOpt,
        surface_size: SizeOpt,
        surface_origin: OriginOpt = "0,0",
        surface_angle: AngleOpt = 0.0,
        section: Annotated[
            str | None,
            typer.Option("--section", help="Section id, if the enrichment has several."),
        ] = None,
        viewing_distance: ViewingOpt = 0.6,
        fixations: SurfaceFixationsOpt = "none",
    ) -> None:
        """Neon / Invisible Marker Mapper enrichment export (gaze.csv on a surface)."""
        from perception.recordings.import_demo import import_recording
        from perception.recordings.neon import read_marker_mapper
        from perception.recordings.recording import parse_surface_placement

        placement = parse_surface_placement(surface_size, surface_origin, surface_angle)
        rec = read_marker_mapper(src, placement, section)
        _report(import_recording(rec, out, fixations, placement, viewing_distance))

    @import_app.command("neon")
    @reports_errors
    def neon_cloud(
        src: SrcArg,
        out: OutOpt,
        fixations: SceneFixationsOpt = None,
        markers: MarkersOpt = None,
        max_gap_frames: MaxGapOpt = 3,
        max_reproj_px: MaxReprojOpt = 2.0,
        poses: PosesOpt = None,
        figure: FigureOpt = True,
        tracking: TrackingOpt = True,
        any_intrinsics: AnyIntrinsicsOpt = False,
    ) -> None:
        """Neon / Invisible Pupil Cloud timeseries export (gaze in scene pixels)."""
        from perception.recordings.neon import read_cloud_timeseries

        rec = read_cloud_timeseries(src, any_intrinsics)
        _scene_import(
            rec,
            src,
            out,
            fixations,
            "idt",
            markers,
            max_gap_frames,
            max_reproj_px,
            poses,
            figure,
            tracking,
        )

    @import_app.command("neon-native")
    @reports_errors
    def neon_native(
        src: SrcArg,
        out: OutOpt,
        fixations: FixationsOpt = "idt",
        any_intrinsics: AnyIntrinsicsOpt = False,
    ) -> None:
        """Neon native recording folder, as the Companion app writes it."""
        from perception.recordings.import_demo import import_recording
        from perception.recordings.neon import read_neon_native

        rec = _with_flow(read_neon_native(src, any_intrinsics), src, fixations)
        _report(import_recording(rec, out, fixations))

    @import_app.command("pupil-player")
    @reports_errors
    def pupil_player(
        src: SrcArg,
        out: OutOpt,
        intrinsics: Annotated[
            Path | None,
            typer.Option("--intrinsics", help="world.intrinsics (default: found beside SRC)."),
        ] = None,
        any_intrinsics: AnyIntrinsicsOpt = False,
        min_confidence: ConfidenceOpt = 0.6,
        fixations: SceneFixationsOpt = None,
        markers: MarkersOpt = None,
        max_gap_frames: MaxGapOpt = 3,
        max_reproj_px: MaxReprojOpt = 2.0,
        poses: PosesOpt = None,
        figure: FigureOpt = True,
        tracking: TrackingOpt = True,
    ) -> None:
        """Pupil Player raw data export (gaze_positions.csv, in the scene camera)."""
        from perception.recordings.pupil_core import read_player_export

        rec = read_player_export(src, intrinsics, min_confidence, any_intrinsics)
        _scene_import(
            rec,
            src,
            out,
            fixations,
            "idt",
            markers,
            max_gap_frames,
            max_reproj_px,
            poses,
            figure,
            tracking,
        )

    @import_app.command("tobii")
    @reports_errors
    def tobii(
        src: SrcArg,
        out: OutOpt,
        fixations: SceneFixationsOpt = None,
        markers: MarkersOpt = None,
        max_gap_frames: MaxGapOpt = 3,
        max_reproj_px: MaxReprojOpt = 2.0,
        poses: PosesOpt = None,
        figure: FigureOpt = True,
        tracking: TrackingOpt = True,
        any_intrinsics: AnyIntrinsicsOpt = False,
    ) -> None:
        """Tobii Pro Glasses 3 (gazedata.gz) or Glasses 2 (livedata.json.gz) recording."""
        from perception.recordings.tobii import read_tobii

        rec = read_tobii(src, any_intrinsics)
        _scene_import(
            rec,
            src,
            out,
            fixations,
            "ivt",
            markers,
            max_gap_frames,
            max_reproj_px,
            poses,
            figure,
            tracking,
        )

    @import_app.command("tobii-pro-lab")
    @reports_errors
    def tobii_pro_lab(
        src: Annotated[
            Path,
            typer.Argument(
                help="The export folder (or file): a Pro Lab data export (.tsv) of a "
                "Glasses recording, or a folder holding only it."
            ),
        ],
        out: OutOpt,
        recording: Annotated[
            Path | None,
            typer.Option(
                "--recording",
                help="The Glasses recording the export was made from (Glasses 3: "
                "recording.g3 and scenevideo.mp4; Glasses 2: fullstream.mp4).",
            ),
        ] = None,
        camera: Annotated[
            Path | None,
            typer.Option(
                "--camera",
                help="The scene camera model (recording.g3, scene_camera.json or "
                "world.intrinsics) instead of the recording's.",
            ),
        ] = None,
        video: Annotated[
            Path | None,
            typer.Option("--video", help="The scene video (.mp4) instead of the recording's."),
        ] = None,
        fixations: SceneFixationsOpt = None,
        markers: MarkersOpt = None,
        max_gap_frames: MaxGapOpt = 3,
        max_reproj_px: MaxReprojOpt = 2.0,
        poses: PosesOpt = None,
        figure: FigureOpt = True,
        tracking: TrackingOpt = True,
        any_intrinsics: AnyIntrinsicsOpt = False,
    ) -> None:
        """Tobii Pro Lab data export of a Glasses 3 or 2 recording (gaze in scene pixels)."""
        from perception.recordings.tobii_pro_lab import glasses_sources, read_pro_lab_glasses_tsv

        sources = glasses_sources(src, recording, camera, video)
        rec = read_pro_lab_glasses_tsv(sources, any_intrinsics)
        _scene_import(
            rec,
            sources.video or sources.export,
            out,
            fixations,
            "ivt",
            markers,
            max_gap_frames,
            max_reproj_px,
            poses,
            figure,
            tracking,
        )


#: A stand-alone sub-app holding only these commands (``glide import`` registers them too).
import_app = command_app(help="Import eye-tracker recordings as GLIDE demo folders.")
register(import_app)
