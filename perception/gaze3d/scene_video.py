"""The scene video: frames decoded with OpenCV, checked against the frame timestamps.

A head-mounted tracker's scene video has one timestamp per frame in a separate file
(Neon / Invisible ``world_timestamps.csv``, Pupil ``world_timestamps.npy``, Tobii's
per-frame presentation times). :class:`SceneVideo` opens the video, refuses it if the
frame count the container states disagrees with the timestamps, and yields the frames
in order with a ``(done, total)`` progress callback.
"""

from __future__ import annotations

import csv
import logging
from collections.abc import Callable, Iterator
from pathlib import Path

import cv2
import numpy as np

from perception.errors import InputFileError
from perception.io.input_files import check_input_file

logger = logging.getLogger(__name__)


class SceneVideo:
    """A scene video opened for reading.

    Args:
        path: the video file (``.mp4``).
        n_timestamps: frames the timestamps file lists; the video must have as many.
        timestamps_source: the timestamps file, named in the mismatch message.

    Raises:
        InputFileError: the video is missing or cannot be decoded, or its frame count
            disagrees with ``n_timestamps``.
    """

    def __init__(
        self, path: str | Path, n_timestamps: int, timestamps_source: str | Path = ""
    ) -> None:
        self.path = Path(path)
        self.n_timestamps = int(n_timestamps)
        self._ts_source = str(timestamps_source) or "the frame timestamps"
        if not self.path.is_file():
            raise InputFileError("scene video not found", self.path)
        cap = cv2.VideoCapture(str(self.path))
        try:
            if not cap.isOpened():
                raise InputFileError(
                    "cannot open the scene video (not a video OpenCV reads)", self.path
                )
            self.n_frames = round(cap.get(cv2.CAP_PROP_FRAME_COUNT))
            self.width_px = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
            self.height_px = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
            ok, _ = cap.read()
            if not ok:
                raise InputFileError("cannot decode the scene video's first frame", self.path)
        finally:
            cap.release()
        if self.n_frames != self.n_timestamps:
            raise InputFileError(
                f"the video has {self.n_frames} frames but {self._ts_source} lists "
                f"{self.n_timestamps} timestamps",
                self.path,
            )

    def frames(
        self, progress: Callable[[int, int], None] | None = None, gray: bool = True
    ) -> Iterator[np.ndarray]:
        """Decode the frames in order.

        Args:
            progress: called with ``(frames done, total)`` after each frame.
            gray: yield ``(H, W)`` grey frames (else ``(H, W, 3)`` BGR), uint8.

        Yields:
            each frame.

        Raises:
            InputFileError: the video ends before (or runs past) its stated frame count.
        """
        cap = cv2.VideoCapture(str(self.path))
        done = 0
        try:
            while True:
                ok, frame = cap.read()
                if not ok:
                    break
                if done >= self.n_frames:
                    raise InputFileError(
                        f"the video decodes to more frames than the {self.n_frames} it states",
                        self.path,
                    )
                yield cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if gray else frame
                done += 1
                if progress is not None:
                    progress(done, self.n_frames)
        finally:
            cap.release()
        if done != self.n_frames:
            raise InputFileError(
                f"the video decodes to {done} frames but states {self.n_frames} "
                f"({self._ts_source} lists {self.n_timestamps})",
                self.path,
            )


def read_neon_world_timestamps(path: str | Path) -> np.ndarray:
    """Read a Neon / Invisible export's ``world_timestamps.csv``.

    Args:
        path: the CSV (column ``timestamp [ns]``, one row per scene video frame).

    Returns:
        shape ``(F,)`` int64 UTC nanoseconds, strictly increasing.

    Raises:
        InputFileError: missing file or column, a non-number, or timestamps not increasing.
    """
    path = check_input_file(path, "file")
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            reader = csv.reader(handle)
            header = next(reader, None)
            if header is None:
                raise InputFileError("empty file (no header)", path)
            names = [h.strip() for h in header]
            if "timestamp [ns]" not in names:
                raise InputFileError("no 'timestamp [ns]' column", path)
            col = names.index("timestamp [ns]")
            values: list[int] = []
            for row_no, row in enumerate(reader, start=2):
                if not row:
                    continue
                try:
                    values.append(int(row[col].strip()))
                except (ValueError, IndexError):
                    raise InputFileError(
                        f"row {row_no}: timestamp [ns] is not a whole number", path
                    ) from None
    except FileNotFoundError as err:
        raise InputFileError("file not found", path) from err
    except (OSError, UnicodeDecodeError) as err:
        raise InputFileError(f"cannot read ({err})", path) from err
    ts = np.asarray(values, dtype=np.int64)
    if ts.shape[0] == 0:
        raise InputFileError("no frame timestamps", path)
    steps = np.diff(ts)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise InputFileError(f"timestamps not increasing at row {i + 3}", path)
    return ts


def video_frame_times_s(path: str | Path) -> np.ndarray:
    """Presentation time of every frame, from the video itself (one decoding pass).

    For recordings whose frames have no timestamps file (Tobii Glasses 3: the gaze clock
    starts with ``scenevideo.mp4``).

    Args:
        path: the video.

    Returns:
        shape ``(F,)``, seconds from the video's start, increasing.

    Raises:
        InputFileError: the video cannot be opened or has no frame.
    """
    path = Path(path)
    if not path.is_file():
        raise InputFileError("scene video not found", path)
    cap = cv2.VideoCapture(str(path))
    times: list[float] = []
    try:
        if not cap.isOpened():
            raise InputFileError("cannot open the scene video (not a video OpenCV reads)", path)
        while cap.grab():
            times.append(cap.get(cv2.CAP_PROP_POS_MSEC) / 1000.0)
    finally:
        cap.release()
    if not times:
        raise InputFileError("the scene video has no frame", path)
    t = np.asarray(times, dtype=np.float64)
    if np.any(np.diff(t) <= 0):
        # a container without usable timestamps: fall back on the nominal rate
        fps = cv2.VideoCapture(str(path)).get(cv2.CAP_PROP_FPS) or 25.0
        logger.warning("%s: frame times not increasing; using %.3f fps", path, fps)
        t = np.arange(t.shape[0]) / fps
    return t


def read_pupil_world_timestamps(folder: str | Path) -> tuple[np.ndarray, Path]:
    """Read a Pupil Player export's scene frame times (Pupil time, seconds).

    ``world_timestamps.csv`` (first column ``# timestamps [seconds]``) or, failing
    that, ``world_timestamps.npy``.

    Returns:
        the times, shape ``(F,)``, increasing, and the file read.

    Raises:
        InputFileError: neither file, a non-number, or times not increasing.
    """
    folder = Path(folder)
    csv_path, npy_path = folder / "world_timestamps.csv", folder / "world_timestamps.npy"
    if csv_path.is_file():
        path = csv_path
        try:
            with csv_path.open(newline="", encoding="utf-8") as handle:
                rows = list(csv.reader(handle))
            values = [float(r[0]) for r in rows[1:] if r]
        except (OSError, UnicodeDecodeError) as err:
            raise InputFileError(f"cannot read ({err})", csv_path) from err
        except (ValueError, IndexError):
            raise InputFileError("a frame time is not a number", csv_path) from None
        ts = np.asarray(values, dtype=np.float64)
    elif npy_path.is_file():
        path = npy_path
        try:
            ts = np.asarray(np.load(npy_path, allow_pickle=False), dtype=np.float64).reshape(-1)
        except (OSError, ValueError) as err:
            raise InputFileError(f"cannot read ({err})", npy_path) from err
    else:
        raise InputFileError(
            "no world_timestamps.csv or .npy; {param} needs them", folder, parameter="markers"
        )
    if ts.shape[0] == 0 or not np.all(np.isfinite(ts)) or np.any(np.diff(ts) <= 0):
        raise InputFileError("frame times are missing, not numbers or not increasing", path)
    return ts, path
