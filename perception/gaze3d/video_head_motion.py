"""Head rotation of a recording from its scene video, for ``fixations="vendor-like-flow"``.

Finds the recording's scene video and frame times (as ``markers=`` does:
:func:`perception.gaze3d.import_on_table.locate_scene_video`), measures the scene
camera's rotation between consecutive frames from the optic flow
(:func:`perception.fixations.scene_flow.scene_flow`) and returns the recording with that
rotation as its head-motion signal, for Pupil Labs' velocity threshold
(:func:`perception.fixations.head_motion.detect_ivat`) to subtract from the gaze's
velocity as it subtracts a gyroscope's.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from perception.errors import GlideError, InputFileError, OptionError
from perception.fixations.scene_flow import FlowOptions, SceneFlow, scene_flow
from perception.gaze3d.gaze_on_table import camera_for_video
from perception.gaze3d.import_on_table import locate_scene_video
from perception.gaze3d.scene_video import SceneVideo
from perception.recordings.recording import Recording

logger = logging.getLogger(__name__)

#: The fixation method this module serves (the ``fixations`` parameter's value).
METHOD = "vendor-like-flow"
#: Devices whose software's detector (Pupil Labs') the method runs.
DEVICES = ("Neon", "Pupil Invisible")
#: Below this share of measured frame pairs the import warns.
WARN_MEASURED_SHARE = 0.8


def _for_fixations(err: GlideError) -> GlideError:
    """The same problem, said of ``fixations=vendor-like-flow`` instead of ``markers=``."""
    template = err.template.replace("{param}", f"{{param}} {METHOD}")
    if "{param}" not in template:
        template = f"{template} ({{param}} {METHOD} needs the scene video)"
    return type(err)(template, err.path, parameter="fixations")


def recording_scene_flow(
    recording: Recording,
    src: str | Path,
    options: FlowOptions | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SceneFlow:
    """The scene camera's rotation rate between the frames of a recording's video.

    Args:
        recording: a Neon / Pupil Invisible scene-camera recording (``gaze_px`` and
            ``camera`` set).
        src: the folder or file it was read from (to find the scene video).
        options: the flow's settings.
        progress: ``(frames done, total)`` while the video is decoded.

    Returns:
        The :class:`~perception.fixations.scene_flow.SceneFlow`, on the recording's clock.

    Raises:
        OptionError: another device, or a recording without scene-camera gaze.
        InputFileError: no scene video or frame timestamps, a video OpenCV cannot read
            or whose frames disagree with the timestamps, a camera model for another
            image size, or not one frame pair with trackable texture.
    """
    if recording.device not in DEVICES or recording.gaze_px is None or recording.camera is None:
        raise OptionError(
            f"{{param}} {METHOD} runs Pupil Labs' detector on Neon / Pupil Invisible "
            f"scene-camera gaze; this is a {recording.device} {recording.source_format} "
            "recording (use vendor-like, idt or ivt)",
            parameter="fixations",
        )
    if recording.source_format != "neon":
        raise OptionError(
            f"{{param}} {METHOD} reads the scene video of Pupil Cloud exports (glide import "
            f"neon), not of {recording.source_format} recordings (a native Neon recording "
            "has an IMU: use vendor-like)",
            parameter="fixations",
        )
    try:
        source = locate_scene_video(recording, src)
        video = SceneVideo(source.video, int(source.frame_t_s.shape[0]), source.timestamps)
        camera = camera_for_video(recording.camera, video.width_px, video.height_px, source.video)
        flow = scene_flow(
            video.frames(progress, gray=True),
            source.frame_t_s,
            camera,
            options,
            str(source.video),
        )
    except GlideError as err:
        raise _for_fixations(err) from None
    measured = flow.measured
    if not measured.any():
        raise InputFileError(
            f"no pair of the {measured.size + 1} frames shows texture to track; {{param}} "
            f"{METHOD} cannot measure the head's rotation (use vendor-like, idt or ivt)",
            source.video,
            parameter="fixations",
        )
    share = float(measured.mean())
    if share < WARN_MEASURED_SHARE:
        logger.warning(
            "%s: head rotation measured in %.0f%% of the frame pairs only; elsewhere the "
            "gaze velocity is not corrected", source.video, 100 * share,
        )  # fmt: skip
    return flow


def with_video_head_rotation(
    recording: Recording,
    src: str | Path,
    options: FlowOptions | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Recording:
    """The recording with its scene video's rotation as the head-motion signal.

    ``recording.imu`` is replaced by the flow's rates
    (:meth:`~perception.fixations.scene_flow.SceneFlow.head_rotation`, sensor
    :data:`~perception.fixations.scene_flow.OPTIC_FLOW_SENSOR`); detect its fixations
    with ``fixations="vendor-like-flow"``.

    Args:
        recording: see :func:`recording_scene_flow`.
        src: see :func:`recording_scene_flow`.
        options: see :func:`recording_scene_flow`.
        progress: see :func:`recording_scene_flow`.

    Returns:
        A new :class:`Recording`.

    Raises:
        OptionError: see :func:`recording_scene_flow`.
        InputFileError: see :func:`recording_scene_flow`.
    """
    flow = recording_scene_flow(recording, src, options, progress)
    return replace(recording, imu=flow.head_rotation())
