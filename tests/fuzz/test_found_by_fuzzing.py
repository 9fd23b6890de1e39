"""Failures the fuzz run of the second-wave readers found, each pinned to its one line."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np
import pytest

from perception.errors import InputFileError


def test_an_image_that_is_a_fifo_is_named_not_opened(tmp_path: Path) -> None:
    from perception.appearance.static_camera import read_image

    fifo = tmp_path / "scene.png"
    os.mkfifo(fifo)  # cv2.imread waited on it for ever
    with pytest.raises(InputFileError, match=r"scene\.png: image is a FIFO \(named pipe\)"):
        read_image(fifo)


def test_a_broken_png_is_one_line_without_libpngs_own(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    from perception.appearance.static_camera import read_image

    path = tmp_path / "scene.png"
    cv2.imwrite(str(path), np.full((32, 32, 3), 90, np.uint8))
    data = bytearray(path.read_bytes())
    data[60] ^= 0xFF  # inside the IDAT chunk: "libpng error: IDAT: incorrect data check"
    path.write_bytes(bytes(data))
    with pytest.raises(InputFileError, match=r"scene\.png: image cannot be read"):
        read_image(path)
    assert "libpng" not in capfd.readouterr().err


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[a]\nxy_m = [1e300, 0]\nsigma_m = 0.1\n", r"\[a\] xy_m\.0: Input should be less than"),
        ("[a]\nxy_m = [0, 0]\nsigma_m = 1e300\n", r"\[a\] sigma_m: Input should be less than"),
    ],
)
def test_a_place_beyond_any_table_is_refused(tmp_path: Path, text: str, message: str) -> None:
    # a traceback before: 1e300 squared overflowed in the grounded plan's covariance
    from grounding.priors.known_places import read_places

    path = tmp_path / "places.toml"
    path.write_text(text)
    with pytest.raises(InputFileError, match=message):
        read_places(path)


def test_a_pose_file_with_a_huge_quaternion_is_one_line(tmp_path: Path) -> None:
    # its norm overflowed to inf, the normalised quaternion was zero: scipy's ValueError
    from perception.gaze3d.slam_poses import read_pose_file

    path = tmp_path / "poses.txt"
    path.write_text("0.0 0 0 0 0 0 0 1\n0.1 0 0 0 1.3e154 0 0 1\n")
    with pytest.raises(InputFileError, match="a quaternion component beyond 1e6"):
        read_pose_file(path)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('[color]\nblue-1 = "blue"\n', "unknown key 'color' \\(it holds a \\[colour\\] table\\)"),
        ('[colour]\n"" = ""\n', "'' is not a plan symbol"),
        ('[colour]\nblue-1 = "sky"\n', "'blue-1' is declared 'sky', not a colour class"),
    ],
)
def test_attributes_file_refuses_what_it_would_ignore(
    tmp_path: Path, text: str, message: str
) -> None:
    # a misspelt [color] table was read as no declaration at all, exit 0
    from glide_plan.learning.learnt_file import read_declared_colours

    path = tmp_path / "attributes.toml"
    path.write_text(text)
    with pytest.raises(InputFileError, match=message):
        read_declared_colours(path)


def test_a_msgpack_map_used_as_a_key_is_one_line(tmp_path: Path) -> None:
    # msgpack raised TypeError (unhashable dict) out of read_pupil_intrinsics
    from perception.geometry.camera import read_pupil_intrinsics

    path = tmp_path / "world.intrinsics"
    path.write_bytes(b"\x81\x80\x00")  # {{}: 0}
    with pytest.raises(InputFileError, match=r"world\.intrinsics: not a msgpack intrinsics file"):
        read_pupil_intrinsics(path)


@pytest.mark.parametrize(
    ("intrinsic", "message"),
    [
        ("-9223372036854775809", "intrinsics.width_px must be a number of pixels up to 1e"),
        ("1e300", "intrinsics.width_px must be a number of pixels up to 1e"),
    ],
)
def test_a_camera_file_with_an_absurd_intrinsic_is_one_line(
    tmp_path: Path, intrinsic: str, message: str
) -> None:
    # numpy's isfinite raised TypeError on an integer beyond int64
    from perception.appearance.static_camera import read_camera_file

    path = tmp_path / "camera.toml"
    path.write_text(
        f"[intrinsics]\nwidth_px = {intrinsic}\nheight_px = 480\nfx_px = 500\nfy_px = 500\n"
        "cx_px = 320\ncy_px = 240\ndist_coeffs = [[1], 2]\n[pose]\n"
        "table_from_camera = [[1, 0, 0, 0], [0, 1, 0, -0.8], [0, 0, 1, 1.2], [0, 0, 0, 1]]\n"
    )
    with pytest.raises(InputFileError, match=message):
        read_camera_file(path)
