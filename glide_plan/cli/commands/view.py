"""``glide view``: a demonstration on its own clock for Foxglove, as a file or served live."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from glide_plan.cli.support import command_app, reports_errors

if TYPE_CHECKING:
    from glide_plan.export.foxglove_view import VideoFrame

app = command_app()


def _video(
    demo: Path, recording: Path | None, video: bool | None, fps: float, width: int
) -> Iterable[VideoFrame] | None:
    """The scene video's frames: of ``--recording``, else of the demo's recording.json."""
    from glide_plan.export.view_video import (
        VIDEO_FORMATS,
        read_scene_recording,
        recording_of_demo,
        scene_frames,
    )
    from perception.errors import OptionError

    if video is False:
        return None
    info = recording_of_demo(demo)
    if recording is None:
        if info is None or info.source_format not in VIDEO_FORMATS:
            if video:
                raise OptionError(
                    f"{{param}}: {demo} has no recording.json naming a scene-camera recording "
                    "(glide import neon, pupil-player or tobii writes one)",
                    parameter="video",
                )
            return None
        recording = Path(info.source)
        if not recording.exists() and not video:
            typer.echo(
                f"note: the demo's recording {recording} is not there: the view has no video "
                "(give --recording)",
                err=True,
            )
            return None
    if info is None:
        raise OptionError(
            f"{{param}} needs {demo / 'recording.json'} (the recording's format)",
            parameter="recording",
        )
    rec = read_scene_recording(recording, info.source_format)
    return scene_frames(rec, recording, fps=fps, width_px=width)


@app.command("view")
@reports_errors
def view(
    source: Annotated[
        Path,
        typer.Argument(help="Grounded plan JSON, or a demo folder holding grounded.json."),
    ],
    out: Annotated[
        Path | None, typer.Option("--out", help="The MCAP file to write (or give --serve).")
    ] = None,
    fixations: Annotated[
        Path | None,
        typer.Option(
            "--fixations",
            help="The demo's fixations.csv (default: fixations.csv beside the grounded plan).",
        ),
    ] = None,
    gaze_hz: Annotated[
        float,
        typer.Option(
            "--gaze-hz",
            help="The rate (Hz) the gaze trail is drawn at (a slower recording: its own).",
        ),
    ] = 30.0,
    video: Annotated[
        bool | None,
        typer.Option(
            "--video/--no-video",
            help="The scene video's frames, with the gaze drawn on them (default: when the "
            "demo's recording.json names a scene-camera recording that is there).",
        ),
    ] = None,
    recording: Annotated[
        Path | None,
        typer.Option(
            "--recording",
            help="The scene-camera recording the demo was imported from, if it has moved.",
        ),
    ] = None,
    video_fps: Annotated[
        float, typer.Option("--video-fps", help="Video frames kept per second.")
    ] = 5.0,
    video_width: Annotated[
        int, typer.Option("--video-width", help="Frames wider than this (px) are scaled down.")
    ] = 480,
    layout: Annotated[
        Path | None,
        typer.Option(
            "--layout",
            help="Write the Foxglove layout (JSON) that opens the view's panels here (alone, "
            "or with --out).",
        ),
    ] = None,
    serve: Annotated[
        bool,
        typer.Option(
            "--serve",
            help="Stream the view live on Foxglove's WebSocket protocol instead of writing it.",
        ),
    ] = False,
    host: Annotated[str, typer.Option("--host", help="The address --serve listens on.")] = (
        "127.0.0.1"
    ),
    port: Annotated[int, typer.Option("--port", help="The port --serve listens on.")] = 8765,
    speed: Annotated[
        float, typer.Option("--speed", help="--serve's playback speed (1: real time).")
    ] = 1.0,
) -> None:
    """Show a demonstration in Foxglove: gaze, steps, instances, targets, scene video."""
    from glide_plan.export.foxglove_view import LAYOUT_FILE, serve_view, write_view
    from glide_plan.jobs.ground_demo import load_fixations
    from grounding.report.grounded_plan import read_grounded
    from perception.errors import OptionError
    from perception.geometry.table import CircleTable, RectTable

    if (out is not None and serve) or (out is None and not serve and layout is None):
        raise OptionError("give --out FILE.mcap or --serve (one of them)", parameter="out")
    if serve and layout is not None:
        raise OptionError(
            "--layout with --serve would appear only when the serving ends: write it first "
            "(glide view SOURCE --layout FILE)",
            parameter="layout",
        )
    grounded_path = source / "grounded.json" if source.is_dir() else source
    plan_file = read_grounded(grounded_path)
    demo = grounded_path.parent
    csv = fixations or demo / "fixations.csv"
    options: dict[str, Any] = {"gaze_hz": gaze_hz}
    if csv.exists() or fixations is not None:
        radius = plan_file.table.get("radius_m")
        table = (
            CircleTable(radius)
            if radius is not None
            else RectTable(tuple(plan_file.table["rect_m"]))
        )
        program = load_fixations(csv, table)
        options.update(gaze_t_s=program.t_s, gaze_xy_m=program.table_xy_m)
    else:
        typer.echo(f"note: no {csv}: the view has no gaze trail (give --fixations)", err=True)
    if layout is not None:
        from perception.io.output_files import atomic_write_bytes

        atomic_write_bytes(layout, LAYOUT_FILE.read_bytes())
        typer.echo(f"wrote {layout} (Foxglove: Layouts > Import from file)", err=True)
        if out is None:
            return
    if out is not None:
        frames = _video(demo, recording, video, video_fps, video_width)
        summary = write_view(plan_file, out, frames=frames, **options)
        counts = ", ".join(f"{n} {topic}" for topic, n in summary.counts.items())
        typer.echo(
            f"wrote {out} ({summary.size_bytes / 1024:.0f} KiB, {summary.t_start_s:.1f}-"
            f"{summary.t_end_s:.1f} s): {counts}",
            err=True,
        )
    if serve:

        def listening(url: str) -> None:
            typer.echo(
                f"serving on {url}: open it in Foxglove (Open connection > Foxglove WebSocket); "
                "it plays when a client subscribes",
                err=True,
            )

        frames = _video(demo, recording, video, video_fps, video_width)
        try:
            done = serve_view(
                plan_file,
                host=host,
                port=port,
                speed=speed,
                on_listening=listening,
                frames=frames,
                **options,
            )
        except KeyboardInterrupt:
            typer.echo("stopped", err=True)
            raise typer.Exit(130) from None
        counts = ", ".join(f"{n} {topic}" for topic, n in done.counts.items())
        typer.echo(f"served {done.url} in {done.wall_s:.1f} s: {counts}", err=True)
