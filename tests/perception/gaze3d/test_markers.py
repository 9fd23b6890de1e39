from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from perception.errors import InputFileError
from perception.gaze3d.markers import read_markers, tag_corners_table_m

MINIMAL = 'family = "tag36h11"\nsize_m = 0.06\n[tags]\n0 = [0.05, 0.05, 0.0]\n'


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "markers.toml"
    path.write_text(text)
    return path


def test_minimal_file_works_and_keeps_a_margin(tmp_path: Path) -> None:
    layout = read_markers(_write(tmp_path, MINIMAL))
    assert layout.ids.tolist() == [0] and layout.size_m == 0.06
    assert layout.outline_xy_m is None
    # the default margin is 0.10 m around the tag's corners (0.02..0.08)
    pts = np.array(
        [[0.05, 0.05], [-0.079, 0.05], [-0.081, 0.05], [0.179, 0.179], [0.181, 0.05], [np.nan, 0]]
    )
    assert layout.on_table(pts).tolist() == [True, True, False, True, False, False]


def test_outline_polygon(tmp_path: Path) -> None:
    text = MINIMAL.replace("[tags]", "outline_xy_m = [[0, 0], [1, 0], [1, 0.5], [0, 0.5]]\n[tags]")
    layout = read_markers(_write(tmp_path, text))
    inside = layout.on_table(np.array([[0.5, 0.25], [1.01, 0.25], [0.5, -0.01], [0.99, 0.49]]))
    assert inside.tolist() == [True, False, False, True]


def test_corners_at_yaw_and_size() -> None:
    c = tag_corners_table_m(1.0, 2.0, 0.0, 0.1)
    np.testing.assert_allclose(c[:, :2], [[0.95, 2.05], [1.05, 2.05], [1.05, 1.95], [0.95, 1.95]])
    turned = tag_corners_table_m(1.0, 2.0, 90.0, 0.1)
    # turned a quarter counter-clockwise: the top-left corner goes to bottom-left
    np.testing.assert_allclose(turned[0, :2], [0.95, 1.95], atol=1e-12)
    assert np.all(c[:, 2] == 0)


def test_corner_order_is_the_detectors() -> None:
    """A tag drawn as the table seen from straight above (x right, y up) is detected
    with its corners in the order the layout lists them."""
    m_per_px = 0.001
    yaw = 30.0
    corners = tag_corners_table_m(0.1, 0.1, yaw, 0.06)[:, :2]
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    tag = cv2.aruco.generateImageMarker(dictionary, 5, 240, borderBits=1)
    # image of the table from above: column = x / m_per_px, row = (0.2 - y) / m_per_px
    dst = np.column_stack([corners[:, 0] / m_per_px, (0.2 - corners[:, 1]) / m_per_px]).astype(
        np.float32
    )
    src = np.array([[0, 0], [240, 0], [240, 240], [0, 240]], np.float32)
    img = cv2.warpPerspective(
        tag, cv2.getPerspectiveTransform(src, dst), (200, 200), borderValue=255
    )
    found, ids, _ = cv2.aruco.ArucoDetector(dictionary).detectMarkers(img)
    assert ids is not None and ids.ravel().tolist() == [5]
    np.testing.assert_allclose(found[0].reshape(4, 2), dst, atol=1.5)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (MINIMAL + "0 = [0.1, 0.1, 0.0]\n", "duplicate tag id 0"),
        (MINIMAL + '"00" = [0.1, 0.1, 0.0]\n', r"duplicate tag id 0 \('0' and '00'\)"),
        (MINIMAL.replace("0.06", "0"), "size_m must be a positive number of metres, got 0.0"),
        (MINIMAL.replace("0.06", "-0.06"), "size_m must be a positive"),
        (MINIMAL.replace("tag36h11", "tag99h9"), "unknown tag family 'tag99h9' \\(known: tag36h11"),
        (MINIMAL.replace('family = "tag36h11"\n', ""), "missing key 'family'"),
        ('family = "tag36h11"\nsize_m = 0.06\n', "missing key 'tags'"),
        (MINIMAL + "[extra]\n", "unknown key 'extra'"),
        (
            MINIMAL.replace("0 = [0.05, 0.05, 0.0]", "9999 = [0.05, 0.05, 0.0]"),
            "tag id 9999 is not in tag36h11",
        ),
        (
            MINIMAL.replace("0 = [0.05, 0.05, 0.0]", "x = [0.05, 0.05, 0.0]"),
            "tag id 'x' is not a whole number",
        ),
        (MINIMAL.replace("[0.05, 0.05, 0.0]", "[0.05, 0.05]"), "tags.0"),
        (MINIMAL.replace("[tags]", "outline_xy_m = [[0, 0], [1, 0]]\n[tags]"), "at least 3"),
        ("family = ", "not valid TOML"),
    ],
)
def test_bad_markers_files(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(InputFileError, match=message) as info:
        read_markers(_write(tmp_path, text))
    assert str(info.value).startswith(str(tmp_path / "markers.toml")) and "\n" not in str(
        info.value
    )


def test_missing_markers_file(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match="markers file not found"):
        read_markers(tmp_path / "nope.toml")
