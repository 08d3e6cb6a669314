"""Camera geometry: the View record, back-projection round trips."""
import numpy as np
import pytest

from perception.camera import View, backproject, intrinsics_from_fov, invert_pose, look_at, project


def _pose():
    return look_at([0.3, -0.4, 1.3], [1.5, 0.2, 0.5])


def test_view_rejects_bad_shapes():
    with pytest.raises(ValueError):
        View(np.zeros((4, 5, 3), np.uint8), np.zeros((4, 6)), np.eye(3), np.eye(4))
    with pytest.raises(ValueError):
        View(np.zeros((4, 5, 3), np.float32), np.zeros((4, 5)), np.eye(3), np.eye(4))
    with pytest.raises(ValueError):
        View(np.zeros((4, 5, 3), np.uint8), np.zeros((4, 5)), np.eye(3), np.eye(4)[:3])


def test_backproject_project_round_trip():
    H, W = 48, 64
    K = intrinsics_from_fov(W, H, np.deg2rad(60))
    T = _pose()
    rng = np.random.default_rng(1)
    depth = rng.uniform(0.5, 3.0, (H, W)).astype(np.float32)
    depth[5, 7] = 0.0
    depth[6, 8] = np.nan
    pts, idx = backproject(depth, K, T)
    assert pts.shape == (H * W - 2, 3) and pts.dtype == np.float32
    assert 5 * W + 7 not in idx and 6 * W + 8 not in idx
    uv, z = project(pts, K, T)
    v, u = np.divmod(idx, W)
    np.testing.assert_allclose(uv[:, 0], u, atol=1e-3)
    np.testing.assert_allclose(uv[:, 1], v, atol=1e-3)
    np.testing.assert_allclose(z, depth.reshape(-1)[idx], rtol=1e-5)


def test_backproject_known_point_and_axes():
    # camera at origin looking along +x (world), so camera z = world x, camera x = world -y
    T = look_at([0, 0, 0], [1, 0, 0])
    K = np.array([[100.0, 0, 10], [0, 100.0, 10], [0, 0, 1]])
    depth = np.zeros((21, 21), np.float32)
    depth[10, 20] = 2.0  # 10 px right of centre, 2 m away: camera x = 0.2
    depth[0, 10] = 1.0   # 10 px above centre, 1 m: camera y = -0.1 -> world z = +0.1
    pts, idx = backproject(depth, K, T)
    got = dict(zip(idx.tolist(), pts.tolist()))
    np.testing.assert_allclose(got[10 * 21 + 20], [2.0, -0.2, 0.0], atol=1e-6)
    np.testing.assert_allclose(got[10], [1.0, 0.0, 0.1], atol=1e-6)


def test_backproject_mask_and_stride():
    depth = np.ones((10, 10), np.float32)
    mask = np.zeros((10, 10), bool)
    mask[:5] = True
    assert backproject(depth, np.eye(3), np.eye(4), mask=mask)[0].shape[0] == 50
    assert backproject(depth, np.eye(3), np.eye(4), stride=2)[0].shape[0] == 25
