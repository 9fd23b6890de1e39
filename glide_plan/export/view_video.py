"""A scene-camera recording's video as view frames: the gaze drawn on each, JPEG-encoded.

A demo folder imported from a scene-camera recording (``glide import neon``,
``pupil-player`` or ``tobii``) names it in ``recording.json`` (``source``,
``source_format``). :func:`scene_frames` reads that recording again for its gaze in the
scene camera's pixels, opens its scene video with the frame times the import used
(:func:`perception.gaze3d.import_on_table.locate_scene_video`: the recording's clock,
which is the demo clock), and yields one frame per ``1 / fps`` seconds: the gaze
sample nearest the frame's time drawn as a ring, scaled to ``width_px`` and encoded as
JPEG, for :func:`glide_plan.export.foxglove_view.write_view`.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from glide_plan.export.foxglove_view import VideoFrame, first_per_bin
from perception.errors import InputFileError, OptionError
from perception.recordings.recording import Recording, RecordingInfo

if TYPE_CHECKING:  # OpenCV and the video readers load only when a video is read
    from perception.gaze3d.import_on_table import SceneVideoSource
    from perception.gaze3d.scene_video import SceneVideo

#: The scene-camera formats whose video the view reads, by ``recording.json``'s
#: ``source_format``.
VIDEO_FORMATS = ("neon", "pupil-player", "tobii")
#: Frames per second the view keeps by default, their width (px) and JPEG quality.
VIDEO_FPS, VIDEO_WIDTH_PX, JPEG_QUALITY = 5.0, 480, 75
#: A gaze sample further than this from a frame's time (s) is not drawn on it.
MAX_GAZE_GAP_S = 0.05
#: The ring's colour (BGR): the gaze trail's magenta in the 3D view.
GAZE_BGR = (230, 77, 255)


def read_scene_recording(source: str | Path, source_format: str) -> Recording:
    """Read a scene-camera recording with the reader of its format.

    Args:
        source: the recording's folder or file, as ``recording.json`` names it.
        source_format: one of :data:`VIDEO_FORMATS`.

    Raises:
        OptionError: a format without scene video.
        InputFileError: the recording cannot be read.
    """
    if source_format == "neon":
        from perception.recordings.neon import read_cloud_timeseries

        return read_cloud_timeseries(source)
    if source_format == "pupil-player":
        from perception.recordings.pupil_core import read_player_export

        return read_player_export(source)
    if source_format == "tobii":
        from perception.recordings.tobii import read_tobii

        return read_tobii(source)
    raise OptionError(
        f"{{param}} needs a scene-camera recording ({', '.join(VIDEO_FORMATS)}), not "
        f"{source_format}",
        parameter="recording",
    )


def recording_of_demo(demo: Path) -> RecordingInfo | None:
    """``recording.json`` of a demo folder, or None when it has none.

    Raises:
        InputFileError: a ``recording.json`` that does not parse.
    """
    path = demo / "recording.json"
    if not path.is_file():
        return None
    try:
        return RecordingInfo.model_validate_json(path.read_text(encoding="utf-8"))
    except ValueError as err:
        first = str(err).splitlines()[0]
        raise InputFileError(f"not a recording.json: {first}", path) from None


def scene_frames(
    recording: Recording,
    source: str | Path,
    *,
    fps: float = VIDEO_FPS,
    width_px: int = VIDEO_WIDTH_PX,
    quality: int = JPEG_QUALITY,
) -> Iterator[VideoFrame]:
    """The recording's scene video at ``fps``, the gaze drawn on each frame.

    The options, the gaze and the video are checked when this is called; the frames are
    decoded as the returned iterator is read.

    Args:
        recording: the scene-camera recording (``gaze_px`` set).
        source: the folder or file it was read from (to find its video).
        fps: frames kept per second (the first of each ``1 / fps`` bin), positive.
        width_px: frames wider than this are scaled down to it (aspect kept).
        quality: JPEG quality, 1-100.

    Yields:
        the kept frames in time order; times (s) on the recording's clock.

    Raises:
        OptionError: a bad ``fps``, ``width_px`` or ``quality``; a recording without
            scene-camera gaze.
        InputFileError: no scene video or frame times, or a video that does not
            decode to its frame count.
    """
    if not fps > 0:
        raise OptionError(f"{{param}} must be positive, got {fps:g}", parameter="video_fps")
    if width_px < 16:
        raise OptionError(f"{{param}} must be 16 or more, got {width_px}", parameter="video_width")
    if not 1 <= quality <= 100:
        raise OptionError(f"{{param}} must be 1-100, got {quality}", parameter="jpeg_quality")
    if recording.gaze_px is None:
        raise OptionError(
            f"{{param}}: this {recording.source_format} recording has no scene-camera gaze",
            parameter="recording",
        )
    from perception.gaze3d.import_on_table import locate_scene_video
    from perception.gaze3d.scene_video import SceneVideo

    try:
        where = locate_scene_video(recording, source)
    except (InputFileError, OptionError) as err:  # named for the view's option, not import's
        raise type(err)(err.template, err.path, parameter="video") from None
    video = SceneVideo(where.video, len(where.frame_t_s), where.timestamps)
    return _frames(recording, where, video, fps, width_px, quality)


def _frames(
    recording: Recording,
    where: SceneVideoSource,
    video: SceneVideo,
    fps: float,
    width_px: int,
    quality: int,
) -> Iterator[VideoFrame]:
    import cv2

    assert recording.gaze_px is not None
    keep = set(first_per_bin(where.frame_t_s, fps, with_last=False).tolist())
    t_s, gaze_px = recording.t_s, recording.gaze_px
    ok = np.isfinite(gaze_px).all(axis=1)
    t_s, gaze_px = t_s[ok], gaze_px[ok]
    scale = min(1.0, width_px / video.width_px)
    radius = max(4, round(0.03 * video.width_px))
    for i, frame in enumerate(video.frames(gray=False)):
        if i not in keep:
            continue
        t = float(where.frame_t_s[i])
        j = int(np.searchsorted(t_s, t))
        near = [k for k in (j - 1, j) if 0 <= k < len(t_s)]
        if near:
            k = min(near, key=lambda k: abs(t_s[k] - t))
            if abs(t_s[k] - t) <= MAX_GAZE_GAP_S:
                u, v = (round(float(c)) for c in gaze_px[k])
                cv2.circle(frame, (u, v), radius, GAZE_BGR, max(2, radius // 4), cv2.LINE_AA)
        if scale < 1.0:
            size = (round(video.width_px * scale), round(video.height_px * scale))
            frame = cv2.resize(frame, size, interpolation=cv2.INTER_AREA)
        done, jpeg = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, quality])
        if not done:
            raise InputFileError(f"cannot encode frame {i} as JPEG", where.video)
        yield VideoFrame(t, jpeg.tobytes())
