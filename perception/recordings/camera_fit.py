"""Whether a scene-camera model can belong to the recording it is used with.

Every importer that takes a camera model (Neon's ``scene_camera.json`` or
``calibration.bin``, Pupil's ``world.intrinsics``, Tobii's ``recording.g3`` or a given
intrinsics file) checks it here against what the recording itself states:

- **resolution**: the model's image shape against the scene video's
  (:func:`video_size`) and against a scene size the recording declares (Pupil's own
  ``world.intrinsics``, Pro Lab's ``Recording media width/height``). The same aspect at
  another size is the same lens scaled (accepted); another aspect is another camera.
- **device**: the serial number the camera file names against the recording's, where
  both are known (Neon / Invisible ``scene_camera.json`` ``serial_number`` against
  ``info.json``; Neon ``calibration.bin`` against ``info.json``).

A model that cannot belong is refused in one line naming its file, unless the user
insists (``any_intrinsics``): then it is used with a one-line warning.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from perception.errors import InputFileError
from perception.geometry.camera import CameraModel

logger = logging.getLogger(__name__)

#: Relative difference of aspect ratios still taken as the same shape.
ASPECT_TOLERANCE = 0.01


@dataclass(frozen=True)
class SceneSize:
    """An image size the recording states, and where it states it.

    Attributes:
        width_px: image width (pixels).
        height_px: image height (pixels).
        source: where the size comes from, in words (``"the scene video world.mp4"``).
    """

    width_px: int
    height_px: int
    source: str


@dataclass(frozen=True)
class Serials:
    """The scene camera's serial number in the camera file and in the recording.

    Attributes:
        camera: the serial the camera file names.
        camera_key: where the camera file names it (``"serial_number"``).
        recording: the serial the recording names.
        recording_key: where (``"info.json module_serial_number"``).
    """

    camera: str
    camera_key: str
    recording: str
    recording_key: str


def video_size(path: Path) -> SceneSize | None:
    """The frame size of a video file (None if it is missing or OpenCV cannot read it)."""
    import cv2

    if not path.is_file():
        return None
    cap = cv2.VideoCapture(str(path))
    try:
        w = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        h = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
    finally:
        cap.release()
    if w <= 0 or h <= 0:
        return None
    return SceneSize(w, h, f"the scene video {path.name}")


def same_shape(camera: CameraModel, size: SceneSize) -> bool:
    """Whether the model's image has the aspect of ``size`` (a scaled model counts)."""
    a = size.width_px * camera.height_px
    b = size.height_px * camera.width_px
    return abs(a - b) <= ASPECT_TOLERANCE * a


def check_camera_fits(
    camera: CameraModel,
    camera_path: Path,
    own_file: str,
    sizes: Sequence[SceneSize | None] = (),
    serials: Serials | None = None,
    any_intrinsics: bool = False,
) -> None:
    """Refuse a camera model that cannot be the recording's scene camera.

    Args:
        camera: the model.
        camera_path: its file (named in the message).
        own_file: what the recording's own camera file is called, for the advice
            (``"world.intrinsics"``).
        sizes: scene sizes the recording states (None entries are skipped).
        serials: the serial numbers, when both the file and the recording name one.
        any_intrinsics: use a model that does not fit, with a warning, instead of
            refusing it.

    Raises:
        InputFileError: the model does not fit and ``any_intrinsics`` is False; the
            message names ``camera_path`` and the parameter ``any_intrinsics``.
    """
    problems = []
    if serials is not None and serials.camera.strip() != serials.recording.strip():
        problems.append(
            f"the camera model is of scene camera {serials.camera!r} ({serials.camera_key}) "
            f"but the recording's is {serials.recording!r} ({serials.recording_key})"
        )
    for size in sizes:
        if size is not None and not same_shape(camera, size):
            problems.append(
                f"the camera model is for {camera.width_px}x{camera.height_px} images but "
                f"{size.source} is {size.width_px}x{size.height_px}"
            )
            break
    if not problems:
        return
    text = f"{problems[0]}, so it is not this recording's camera"
    if any_intrinsics:
        logger.warning("%s: %s; used anyway (the gaze rays will be wrong)", camera_path, text)
        return
    raise InputFileError(
        f"{text}; give the recording's own {own_file}, or {{param}} to use it anyway",
        camera_path,
        parameter="any_intrinsics",
    )
