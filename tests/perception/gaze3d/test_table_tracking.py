"""Head poses tracked on the table's texture between tag sightings, on rendered frames."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from perception.gaze3d.head_pose import (
    NO_TAGS,
    POSE_OK,
    TRACKED,
    FramePoses,
    estimate_frame_poses,
    poses_at,
)
from perception.gaze3d.table_tracking import TableTracker, TrackingOptions
from perception.geometry.camera import CameraModel

sys.path.insert(0, str(Path(__file__).resolve().parent))
import render_neon

WIDTH_PX = 480


@pytest.fixture(scope="module")
def scene() -> tuple[CameraModel, np.ndarray, np.ndarray, np.ndarray]:
    """Neon's lens at 480x360, the table with tags, the same table with every tag covered."""
    cam = render_neon.neon_camera(WIDTH_PX)
    layout = render_neon.layout()
    rng = np.random.default_rng(3)
    tex = render_neon.table_texture(rng, layout, detail_rng=np.random.default_rng(4))
    covered = render_neon.cover_tags(tex, np.random.default_rng(5), layout, (0.0, 0.0))
    eye = np.array([0.60, -0.30, 0.45])
    aims = [(0.55, 0.40), (0.58, 0.42), (0.62, 0.45), (0.66, 0.47), (0.70, 0.50)]
    poses = np.stack([render_neon.look_at(eye, np.array([x, y, 0.0])) for x, y in aims])
    return cam, tex, covered, poses


def _centre_error_m(got: np.ndarray, true: np.ndarray, cam: CameraModel) -> float:
    """Distance between the table points the image centre sees under two poses."""
    ray = cam.pixels_to_rays(np.array([[cam.width_px / 2, cam.height_px / 2]]))[0]
    hits = []
    for pose in (got, true):
        d, o = pose[:3, :3] @ ray, pose[:3, 3]
        hits.append(o[:2] + d[:2] * (-o[2] / d[2]))
    return float(np.linalg.norm(hits[0] - hits[1]))


@pytest.mark.slow  # renders 480x360 frames: seconds
def test_covered_tags_frames_are_tracked_on_the_texture(
    scene: tuple[CameraModel, np.ndarray, np.ndarray, np.ndarray],
) -> None:
    cam, tex, covered, poses = scene
    layout = render_neon.layout()
    frames = [render_neon.render_frame(tex, cam, poses[0])]
    frames += [render_neon.render_frame(covered, cam, p) for p in poses[1:]]
    got = estimate_frame_poses(frames, np.arange(5) / 30.0, layout, cam, tracking=TrackingOptions())
    assert got.status[0] == POSE_OK
    assert np.all(got.status[1:] == TRACKED), got.status
    assert np.all(got.inliers[1:] >= TrackingOptions().min_inliers)
    assert np.all(got.reproj_px[1:] <= TrackingOptions().max_reproj_px)
    for i in range(1, 5):
        assert _centre_error_m(got.table_from_camera[i], poses[i], cam) < 0.005
    # without tracking: tag poses only
    tags_only = estimate_frame_poses(frames, np.arange(5) / 30.0, layout, cam)
    assert tags_only.status.tolist() == [POSE_OK, NO_TAGS, NO_TAGS, NO_TAGS, NO_TAGS]
    assert tags_only.n_inliers is None


@pytest.mark.slow  # renders 480x360 frames: seconds
def test_an_untrusted_frame_is_dropped_not_guessed(
    scene: tuple[CameraModel, np.ndarray, np.ndarray, np.ndarray],
) -> None:
    cam, tex, _, poses = scene
    layout = render_neon.layout()
    tracker = TableTracker(layout, cam)
    tracker.add_view(render_neon.render_frame(tex, cam, poses[0]), poses[0], anchored=True)
    assert tracker.n_points > 100
    blank = np.full((cam.height_px, cam.width_px), 128, dtype=np.uint8)
    assert tracker.track(blank, poses[0]) is None
    # another table's texture: no consistent set of matches
    other = render_neon.table_texture(
        np.random.default_rng(11), layout, detail_rng=np.random.default_rng(12)
    )
    # the tags are part of the map: cover them so only the foreign texture is seen
    other = render_neon.cover_tags(other, np.random.default_rng(13), layout, (0.0, 0.0))
    assert tracker.track(render_neon.render_frame(other, cam, poses[2]), poses[0]) is None
    # the real table again, with no prior pose (after a look-away): found from the map
    again = tracker.track(render_neon.render_frame(tex, cam, poses[3]), None)
    assert again is not None
    assert _centre_error_m(again.table_from_camera, poses[3], cam) < 0.005


def test_samples_between_tracked_frames_say_so() -> None:
    n = 6
    t = np.arange(n) * 0.1
    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, 2, 3] = 0.5
    status = np.array([POSE_OK, POSE_OK, TRACKED, TRACKED, NO_TAGS, POSE_OK])
    poses[4] = np.nan
    ones = np.ones(n, dtype=np.int64)
    frames = FramePoses(t, poses, ones, ones, np.zeros(n), status, np.array([0, 0, 90, 80, 0, 0]))
    got = poses_at(np.array([0.05, 0.15, 0.25, 0.45]), frames, max_gap_frames=1)
    assert got.source.tolist() == ["tags", "tracked", "tracked", "bridged"]
    assert frames.has_pose.tolist() == [True, True, True, True, False, True]
    assert frames.has_tag_pose.tolist() == [True, True, False, False, False, True]
