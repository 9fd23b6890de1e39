from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from perception.errors import InputFileError
from perception.gaze3d.head_pose import (
    NO_TAGS,
    POSE_OK,
    DetectedTags,
    FramePoses,
    detect_tags,
    estimate_frame_poses,
    estimate_pose,
    poses_at,
)
from perception.gaze3d.scene_video import SceneVideo
from perception.gaze3d.slam_poses import fill_from_slam, read_pose_file

sys.path.insert(0, str(Path(__file__).resolve().parent))
import render_neon


def _pose(angle_rad: float, xyz: tuple[float, float, float]) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = Rotation.from_rotvec([0.2 * angle_rad, 0.0, angle_rad]).as_matrix()
    out[:3, 3] = xyz
    return out


def _frames(n: int, missing: list[int], dt: float = 0.1) -> tuple[FramePoses, np.ndarray]:
    """Frames turning at a constant rate about a fixed axis, some without a pose."""
    t = np.arange(n) * dt
    true = np.stack([_pose(0.5 * ti, (0.1 * ti, 0.0, 0.5)) for ti in t])
    poses = true.copy()
    status = np.full(n, POSE_OK)
    poses[missing] = np.nan
    status[missing] = NO_TAGS
    ones = np.ones(n, dtype=np.int64)
    return FramePoses(t, poses, ones, ones, np.zeros(n), status), true


def test_slerp_between_frames_is_exact_for_a_constant_turn() -> None:
    frames, _ = _frames(10, [])
    t = np.array([0.05, 0.123, 0.5, 0.899])
    got = poses_at(t, frames)
    assert got.valid.all() and not got.bridged.any()
    for ti, pose in zip(t, got.table_from_camera, strict=True):
        np.testing.assert_allclose(pose, _pose(0.5 * ti, (0.1 * ti, 0.0, 0.5)), atol=1e-12)


def test_gaps_bridged_up_to_max_gap_frames_else_dropped_and_counted() -> None:
    frames, _ = _frames(30, [3, 4, 5, 10, 11, 12, 13, 14])
    t = np.array([0.45, 1.2, 0.15, 2.95, 2.9, 3.05, 3.2, -0.05, -0.2])
    got = poses_at(t, frames, max_gap_frames=3)
    # 0.45 s: inside a 3-frame gap -> bridged; 1.2 s: inside a 5-frame gap -> dropped
    # edges: within one frame interval of the first / last frame
    assert got.valid.tolist() == [True, False, True, True, True, False, False, True, False]
    assert got.bridged.tolist()[:3] == [True, False, False]
    assert got.source.tolist()[:3] == ["bridged", "none", "tags"]
    assert got.gap_frames[0] == 3
    np.testing.assert_allclose(
        got.table_from_camera[0], _pose(0.225, (0.045, 0.0, 0.5)), atol=1e-12
    )
    strict = poses_at(t, frames, max_gap_frames=2)
    assert not strict.valid[0]


@pytest.fixture(scope="module")
def export(tmp_path_factory: pytest.TempPathFactory) -> render_neon.RenderedExport:
    return render_neon.render_export(
        tmp_path_factory.mktemp("render") / "export",
        duration_s=0.7,
        size_px=(480, 360),
        seed=5,
        away_at_s=(),
        supersample=1,
    )


def test_frame_poses_from_rendered_video_match_the_truth(
    export: render_neon.RenderedExport,
) -> None:
    layout = render_neon.layout()
    video = SceneVideo(next(export.folder.glob("*.mp4")), export.frame_t_s.shape[0])
    frames = estimate_frame_poses(video.frames(), export.frame_t_s, layout, export.camera)
    assert frames.has_pose.all()
    true = export.frame_table_from_camera
    pos_err = np.linalg.norm(frames.table_from_camera[:, :3, 3] - true[:, :3, 3], axis=1)
    rel = (
        Rotation.from_matrix(frames.table_from_camera[:, :3, :3])
        * Rotation.from_matrix(true[:, :3, :3]).inv()
    )
    assert np.median(pos_err) < 0.005 and pos_err.max() < 0.02
    assert np.degrees(rel.magnitude()).max() < 1.0
    assert np.nanmedian(frames.reproj_px) < 1.5


def test_reprojection_gate_drops_a_misplaced_tag_first(export: render_neon.RenderedExport) -> None:
    layout = render_neon.layout()
    frame = next(SceneVideo(next(export.folder.glob("*.mp4")), export.frame_t_s.shape[0]).frames())
    tags = detect_tags(frame, layout)
    assert tags.ids.shape[0] >= 3
    good = estimate_pose(tags, layout, export.camera)
    assert good is not None and good.n_tags == tags.ids.shape[0]
    # one tag's corners 15 px off: its fit fails the gate, the others still give the pose
    moved = tags.corners_px.copy()
    moved[0] += 15.0
    est = estimate_pose(DetectedTags(tags.ids, moved), layout, export.camera)
    assert est is not None and est.n_tags == tags.ids.shape[0] - 1
    assert (
        np.linalg.norm(est.table_from_camera[:3, 3] - export.frame_table_from_camera[0, :3, 3])
        < 0.01
    )
    # a lone tag with all corners scrambled is refused
    lone = DetectedTags(tags.ids[:1], moved[:1, ::-1] + [[[0, 0], [9, 0], [0, 7], [3, 3]]])
    assert estimate_pose(lone, layout, export.camera, max_reproj_px=0.5) is None


def _similarity_world(true: np.ndarray, scale: float) -> np.ndarray:
    """SLAM-world poses of the true table poses: world = S^-1 table, scaled by 1/scale."""
    rot = Rotation.from_rotvec([0.3, -1.1, 0.4]).as_matrix()
    trans = np.array([0.7, -0.2, 1.5])
    world = true.copy()
    world[:, :3, :3] = rot.T @ true[:, :3, :3]
    world[:, :3, 3] = ((true[:, :3, 3] - trans) @ rot) / scale
    return world


def test_slam_trajectory_aligned_by_tags_fills_a_long_gap(tmp_path: Path) -> None:
    frames, true = _frames(60, list(range(25, 40)))
    # move the head in all three directions so the similarity is defined
    t = frames.t_s
    true[:, :3, 3] += np.column_stack(
        [0.05 * np.sin(3 * t), 0.04 * np.cos(2 * t), 0.03 * np.sin(5 * t)]
    )
    poses = true.copy()
    poses[25:40] = np.nan
    frames = FramePoses(
        t, poses, frames.n_tags_seen, frames.n_tags_used, frames.reproj_px, frames.status
    )
    world = _similarity_world(true, 0.37)
    q = Rotation.from_matrix(world[:, :3, :3]).as_quat()  # x y z w
    tum = tmp_path / "poses.txt"
    tum.write_text(
        "# t tx ty tz qx qy qz qw\n"
        + "\n".join(
            " ".join(f"{v:.12f}" for v in [ti, *p[:3, 3], *qi])
            for ti, p, qi in zip(t, world, q, strict=True)
        )
    )
    euroc = tmp_path / "poses.csv"
    euroc.write_text(
        "#timestamp [ns],p_x [m],p_y [m],p_z [m],q_w [],q_x [],q_y [],q_z []\n"
        + "\n".join(
            f"{round(ti * 1e9)}," + ",".join(f"{v:.12f}" for v in [*p[:3, 3], qi[3], *qi[:3]])
            for ti, p, qi in zip(t, world, q, strict=True)
        )
    )
    samples = np.array([1.0, 3.0, 3.3, 5.0])  # on frames 10, 30, 33, 50
    for path in (tum, euroc):
        slam = read_pose_file(path)
        assert slam.file_format == ("tum" if path == tum else "euroc")
        tags_only = poses_at(samples, frames)
        assert tags_only.valid.tolist() == [True, False, False, True]
        filled = fill_from_slam(samples, tags_only, frames, slam)
        assert filled.valid.all() and filled.source.tolist() == ["tags", "slam", "slam", "tags"]
        for i, k in ((1, 30), (2, 33)):
            assert abs(samples[i] - t[k]) < 1e-9
            np.testing.assert_allclose(filled.table_from_camera[i], true[k], atol=1e-6)
        assert not tags_only.valid[1]  # the input is not changed


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("1 2 3\n4 5 6\n", "neither a TUM trajectory"),
        ("a,b,c\n", "neither a TUM trajectory"),
        ("0 0 0 0 0 0 0 0\n", "zero quaternion"),
        ("1 0 0 0 0 0 0 1\n0.5 0 0 0 0 0 0 1\n", "increasing time"),
        ("", "no poses"),
    ],
)
def test_bad_pose_files(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "poses.txt"
    path.write_text(text)
    with pytest.raises(InputFileError, match=message) as info:
        read_pose_file(path)
    assert "poses.txt" in str(info.value)
