from __future__ import annotations

import numpy as np
import pytest

from perception.appearance.crops import (
    AppearanceError,
    associate,
    detect,
    learn_appearance,
    object_blobs,
)
from perception.geometry.camera import PinholeCamera


def scene() -> np.ndarray:
    """A brown table with a shading gradient, a blue and a red square, a white margin."""
    img = np.full((120, 200, 3), 255, np.uint8)
    shade = np.linspace(0, 30, 180).astype(np.uint8)
    img[10:110, 10:190] = np.stack([70 + shade, 100 + shade, 130 + shade], axis=1)[None, :, :]
    img[30:42, 40:52] = (200, 50, 20)  # blue (BGR), centre (45.5, 35.5)
    img[70:82, 140:152] = (20, 20, 200)  # red, centre (145.5, 75.5)
    return img


def test_learn_and_detect_an_instance() -> None:
    img = scene()
    blue = learn_appearance(img, [(50.0, 40.0), (44.0, 33.0)], radius_px=15, expected_area_px=144)
    assert np.allclose(blue.mean_bgr, (200, 50, 20), atol=1)
    assert blue.area_px == 144
    moved = img.copy()
    moved[30:42, 40:52] = moved[20, 20]
    moved[50:62, 90:102] = (200, 50, 20)
    assert detect(moved, blue, (80.0, 50.0), radius_px=30) == pytest.approx((95.5, 55.5))
    assert detect(moved, blue, (10.0, 100.0), radius_px=10) is None


def test_blobs_are_associated_one_per_instance() -> None:
    img = scene()
    blobs = object_blobs(img, expected_area_px=144)
    assert sorted(b.centroid_uv for b in blobs) == [(45.5, 35.5), (145.5, 75.5)]
    # two guesses near the blue square: the second must take the other blob, if close enough
    order = associate([(48.0, 37.0), (140.0, 70.0)], blobs, max_px=20)
    assert [blobs[k].centroid_uv for k in order if k is not None] == [(45.5, 35.5), (145.5, 75.5)]
    assert associate([(48.0, 37.0), (50.0, 40.0)], blobs, max_px=20).count(None) == 1
    ignore = np.zeros(img.shape[:2], bool)
    ignore[25:50, 35:60] = True
    assert len(object_blobs(img, 144, ignore=ignore)) == 1


def test_errors_and_camera_round_trip() -> None:
    with pytest.raises(AppearanceError, match=r"expected a BGR image of shape \(H, W, 3\)"):
        learn_appearance(np.zeros((10, 10)), [(5.0, 5.0)], 3)
    with pytest.raises(AppearanceError, match="no foreground object near the grounded location"):
        learn_appearance(np.full((50, 50, 3), 120, np.uint8), [(25.0, 25.0)], 10)
    cam = PinholeCamera.looking_down((0.1, -0.2), 2.0, 40.0, 256)
    pts = np.array([[0.1, -0.2, 0.0], [0.3, 0.1, 0.05]])
    uv = cam.project(pts)
    assert uv[0] == pytest.approx((128.0, 128.0))
    np.testing.assert_allclose(cam.ray_to_plane(uv, 0.05)[1], pts[1], atol=1e-9)


def test_a_blob_with_a_shaded_side_is_found_again_by_its_lit_colour() -> None:
    """A cup seen off-centre: its lit top (70%) and a dark side band; found again by colour."""
    from perception.appearance.crops import appearance_of

    img = scene()
    img[30:44, 100:120] = (30, 220, 240)  # the lit top (yellow, BGR)
    img[44:50, 100:120] = (10, 80, 90)  # the shaded side the camera sees
    (cup,) = [b for b in object_blobs(img, expected_area_px=280) if 90 < b.centroid_uv[0] < 130]
    assert np.allclose(cup.mean_bgr, (30, 220, 240), atol=1)
    found = detect(img, appearance_of(cup, img), (110.0, 40.0), radius_px=20)
    assert found == pytest.approx((109.5, 36.5))
