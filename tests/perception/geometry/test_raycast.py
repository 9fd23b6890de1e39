from __future__ import annotations

import numpy as np

from perception.geometry.raycast import cast_to_table


def _looking_down(x: float, y: float, z: float) -> np.ndarray:
    pose = np.eye(4)
    # camera x -> table x, camera y (image down) -> table -y, camera z (forward) -> table -z
    pose[:3, :3] = np.diag([1.0, -1.0, -1.0])
    pose[:3, 3] = (x, y, z)
    return pose


def test_rays_from_above_hit_where_expected() -> None:
    pose = _looking_down(0.3, 0.2, 0.5)
    rays = np.array([[0.0, 0.0, 1.0], [0.2, 0.0, 1.0], [0.0, 0.1, 2.0]])
    hits = cast_to_table(rays, pose)
    np.testing.assert_allclose(hits.table_xy_m, [[0.3, 0.2], [0.4, 0.2], [0.3, 0.175]])
    assert hits.hit.all()
    np.testing.assert_allclose(hits.range_m[0], 0.5)


def test_rays_away_from_the_table_nan_rays_and_nan_poses_miss() -> None:
    pose = np.stack([_looking_down(0, 0, 0.5)] * 4)
    pose[3] = np.nan
    rays = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [np.nan, 0.0, 1.0], [0.0, 0.0, 1.0]])
    hits = cast_to_table(rays, pose)
    assert hits.hit.tolist() == [False, False, False, False]
    assert np.all(np.isnan(hits.table_xy_m))


def test_oblique_camera_per_sample_poses() -> None:
    rng = np.random.default_rng(0)
    points = np.column_stack([rng.uniform(0, 1, 50), rng.uniform(0, 0.8, 50), np.zeros(50)])
    poses = []
    rays = []
    for p in points:
        eye = np.array([0.5, -0.3, 0.45]) + rng.normal(0, 0.02, 3)
        z = (p - eye) / np.linalg.norm(p - eye)
        x = np.cross(z, [0, 0, 1.0])
        x /= np.linalg.norm(x)
        pose = np.eye(4)
        pose[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        pose[:3, 3] = eye
        poses.append(pose)
        rays.append(pose[:3, :3].T @ (p - eye) * 3.0)  # any length
    hits = cast_to_table(np.array(rays), np.array(poses))
    np.testing.assert_allclose(hits.table_xy_m, points[:, :2], atol=1e-12)
