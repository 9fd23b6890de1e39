"""The markers file: AprilTags lying flat on the table, at known poses in the table frame.

A TOML file a person writes once per table::

    family = "tag36h11"     # tag36h11 (default printouts), tag36h10, tag25h9 or tag16h5
    size_m = 0.06           # edge of the black square, metres (not the white border)
    [tags]                  # id = [x_m, y_m, yaw_deg], each tag's centre on the table (z = 0)
    0 = [0.05, 0.05, 0.0]
    1 = [0.95, 0.05, 90.0]

Only ``family``, ``size_m`` and ``[tags]`` are required. Two optional keys say which gaze
hits count as "on the table":

``outline_xy_m = [[x, y], ...]``
    the table top as a polygon (at least 3 corners, metres, table frame);
``margin_m = 0.10``
    without an outline: keep hits within this distance of the tags' bounding box
    (default :data:`DEFAULT_MARGIN_M`).

Table frame: x and y on the table top, z up, metres. A tag at yaw 0 is printed upright
when seen from above with +x to the right and +y up: its top edge faces +y. ``yaw_deg``
turns it counter-clockwise (seen from above) about its centre.
"""

from __future__ import annotations

import logging
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError, field_validator, model_validator

from perception.errors import InputFileError
from perception.io.input_files import check_input_file

logger = logging.getLogger(__name__)

#: Hits kept within this distance (metres) of the tags' bounding box when no outline is given.
DEFAULT_MARGIN_M = 0.10

#: Tag family name -> OpenCV predefined dictionary.
FAMILIES: dict[str, int] = {
    "tag36h11": cv2.aruco.DICT_APRILTAG_36h11,
    "tag36h10": cv2.aruco.DICT_APRILTAG_36h10,
    "tag25h9": cv2.aruco.DICT_APRILTAG_25h9,
    "tag16h5": cv2.aruco.DICT_APRILTAG_16h5,
}


class MarkersFile(BaseModel):
    """The markers TOML as written (see the module docstring)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    family: str
    size_m: float
    tags: dict[int, tuple[float, float, float]]
    outline_xy_m: list[tuple[float, float]] | None = None
    margin_m: float = DEFAULT_MARGIN_M

    @field_validator("tags", mode="before")
    @classmethod
    def _no_duplicate_ids(cls, value: object) -> object:
        if isinstance(value, dict):
            seen: dict[int, str] = {}
            for key in value:
                try:
                    tag_id = int(str(key).strip())
                except ValueError:
                    raise ValueError(f"tag id {key!r} is not a whole number") from None
                if tag_id in seen:
                    raise ValueError(f"duplicate tag id {tag_id} ({seen[tag_id]!r} and {key!r})")
                seen[tag_id] = str(key)
        return value

    @model_validator(mode="after")
    def _check(self) -> MarkersFile:
        if self.family not in FAMILIES:
            known = ", ".join(FAMILIES)
            raise ValueError(f"unknown tag family {self.family!r} (known: {known})")
        if not (math.isfinite(self.size_m) and self.size_m > 0):
            raise ValueError(f"size_m must be a positive number of metres, got {self.size_m}")
        if not self.tags:
            raise ValueError("[tags] lists no tag")
        n_ids = cv2.aruco.getPredefinedDictionary(FAMILIES[self.family]).bytesList.shape[0]
        for tag_id, pose in self.tags.items():
            if not 0 <= tag_id < n_ids:
                raise ValueError(f"tag id {tag_id} is not in {self.family} (ids 0..{n_ids - 1})")
            if not all(math.isfinite(v) for v in pose):
                raise ValueError(f"tag {tag_id}: [x_m, y_m, yaw_deg] must be finite numbers")
        if self.outline_xy_m is not None:
            pts = np.asarray(self.outline_xy_m, dtype=float).reshape(-1, 2)
            if pts.shape[0] < 3 or not np.all(np.isfinite(pts)):
                raise ValueError("outline_xy_m needs at least 3 finite [x, y] corners")
            if abs(_polygon_area(pts)) < 1e-9:
                raise ValueError("outline_xy_m encloses no area")
        if not (math.isfinite(self.margin_m) and self.margin_m >= 0):
            raise ValueError(f"margin_m must be a non-negative number, got {self.margin_m}")
        return self


def _polygon_area(xy: np.ndarray) -> float:
    x, y = xy[:, 0], xy[:, 1]
    return float(0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


@dataclass(frozen=True, eq=False)
class TagLayout:
    """The tags on the table, ready for pose estimation.

    Attributes:
        family: the tag family's name.
        dictionary: OpenCV's predefined dictionary id (``cv2.aruco.DICT_*``).
        size_m: black square edge, metres.
        ids: tag ids, shape ``(K,)``.
        corners_table_m: shape ``(K, 4, 3)``: each tag's corners in the table frame (z = 0),
            in the order OpenCV's ArUco detector returns them (the tag image's top-left,
            top-right, bottom-right, bottom-left).
        outline_xy_m: the table polygon, shape ``(M, 2)``, or None.
        margin_m: margin around the tags used when there is no outline.
        source: the file read (for messages).
    """

    family: str
    dictionary: int
    size_m: float
    ids: np.ndarray
    corners_table_m: np.ndarray
    outline_xy_m: np.ndarray | None
    margin_m: float
    source: str = ""

    def corners_of(self, tag_id: int) -> np.ndarray:
        """The corners of one tag, shape ``(4, 3)``, metres (see ``corners_table_m``)."""
        (index,) = np.flatnonzero(self.ids == tag_id)
        return np.asarray(self.corners_table_m[index])

    def on_table(self, table_xy_m: np.ndarray) -> np.ndarray:
        """Which points count as on the table.

        Inside ``outline_xy_m`` when the file gives one, else within ``margin_m`` of the
        bounding box of all tag corners.

        Args:
            table_xy_m: shape ``(N, 2)``, metres; NaN rows are not on the table.

        Returns:
            shape ``(N,)`` booleans.
        """
        xy = np.asarray(table_xy_m, dtype=float).reshape(-1, 2)
        finite = np.all(np.isfinite(xy), axis=1)
        if self.outline_xy_m is None:
            lo, hi = self.extent_xy_m()
            with np.errstate(invalid="ignore"):
                inside = np.all((xy >= lo) & (xy <= hi), axis=1)
            return np.asarray(finite & inside)
        poly = self.outline_xy_m
        x, y = xy[:, 0:1], xy[:, 1:2]
        x0, y0 = poly[:, 0], poly[:, 1]
        x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
        with np.errstate(invalid="ignore", divide="ignore"):
            crosses = ((y0 > y) != (y1 > y)) & (x < (x1 - x0) * (y - y0) / (y1 - y0) + x0)
        return np.asarray(finite & (np.count_nonzero(crosses, axis=1) % 2 == 1))

    def extent_xy_m(self) -> tuple[np.ndarray, np.ndarray]:
        """The table area: the outline's bounding box, or the tags' one grown by ``margin_m``.

        Returns:
            ``(lo, hi)``, each shape ``(2,)``, metres.
        """
        if self.outline_xy_m is not None:
            return self.outline_xy_m.min(axis=0), self.outline_xy_m.max(axis=0)
        xy = self.corners_table_m[:, :, :2].reshape(-1, 2)
        return xy.min(axis=0) - self.margin_m, xy.max(axis=0) + self.margin_m

    def describe(self) -> str:
        """One line saying which hits are kept, for logs and diagnostics."""
        if self.outline_xy_m is not None:
            return f"inside the outline of {len(self.outline_xy_m)} corners"
        return f"within {self.margin_m:.3f} m of the tags' bounding box"


def tag_corners_table_m(x_m: float, y_m: float, yaw_deg: float, size_m: float) -> np.ndarray:
    """Corners of one flat tag in the table frame.

    Args:
        x_m: centre x, metres.
        y_m: centre y, metres.
        yaw_deg: counter-clockwise turn seen from above; 0 puts the tag's top edge at +y.
        size_m: black square edge, metres.

    Returns:
        shape ``(4, 3)``: top-left, top-right, bottom-right, bottom-left of the tag image
        (OpenCV's detector order), z = 0.
    """
    h = size_m / 2
    local = np.array([[-h, h], [h, h], [h, -h], [-h, -h]])
    a = math.radians(yaw_deg)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    xy = local @ rot.T + np.array([x_m, y_m])
    return np.column_stack([xy, np.zeros(4)])


def layout_from_model(model: MarkersFile, source: str = "") -> TagLayout:
    """A :class:`TagLayout` from a validated markers model."""
    ids = np.array(sorted(model.tags), dtype=np.int64)
    corners = np.stack([tag_corners_table_m(*model.tags[int(i)], model.size_m) for i in ids])
    outline = None if model.outline_xy_m is None else np.asarray(model.outline_xy_m, dtype=float)
    return TagLayout(
        family=model.family,
        dictionary=FAMILIES[model.family],
        size_m=model.size_m,
        ids=ids,
        corners_table_m=corners,
        outline_xy_m=outline,
        margin_m=model.margin_m,
        source=source,
    )


def read_markers(path: str | Path) -> TagLayout:
    """Read and validate a markers TOML file (see the module docstring).

    Args:
        path: the ``.toml`` file.

    Returns:
        the tag layout.

    Raises:
        InputFileError: unreadable, not TOML, a duplicate id, a non-positive size, an
            unknown family, a missing key, or values of the wrong kind: one line naming
            the file.
    """
    path = check_input_file(path, "markers file")
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as err:
        raise InputFileError("markers file not found", path) from err
    except (OSError, UnicodeDecodeError) as err:
        raise InputFileError(f"cannot read the markers file ({err})", path) from err
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        dup = _duplicate_line_key(text)
        if dup is not None:
            raise InputFileError(f"duplicate tag id {dup}", path) from err
        raise InputFileError(f"not valid TOML ({err})", path) from err
    try:
        model = MarkersFile.model_validate(data)
    except ValidationError as err:
        first = err.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        msg = str(first["msg"]).removeprefix("Value error, ")
        if first["type"] == "missing":
            msg = f"missing key '{where}'"
        elif first["type"] == "extra_forbidden":
            msg = f"unknown key '{where}' (known: family, size_m, tags, outline_xy_m, margin_m)"
        elif where:
            msg = f"{where}: {msg}"
        raise InputFileError(msg, path) from err
    layout = layout_from_model(model, str(path))
    logger.info("%s: %d %s tags of %.3f m", path, len(layout.ids), model.family, model.size_m)
    return layout


def _duplicate_line_key(text: str) -> str | None:
    """The first key written twice under ``[tags]`` (TOML refuses such files)."""
    in_tags, seen = False, set()
    for line in text.splitlines():
        stripped = line.split("#", 1)[0].strip()
        if stripped.startswith("["):
            in_tags = stripped.strip("[] ") == "tags"
            continue
        m = re.match(r"^[\"']?([^\"'=\s]+)[\"']?\s*=", stripped)
        if in_tags and m:
            if m.group(1) in seen:
                return m.group(1)
            seen.add(m.group(1))
    return None
