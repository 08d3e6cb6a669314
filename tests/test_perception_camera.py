"""Camera geometry: ManiSkill conversion, depth masking, back-projection round trips."""
import numpy as np
import pytest

from perception.camera import (
    GL_TO_CV, View, backproject, depth_from_mm, intrinsics_from_fov, invert_pose, look_at,
    project, view_from_maniskill, world_from_camera_from_cam2world_gl,
)


def _pose():
    return look_at([0.3, -0.4, 1.3], [1.5, 0.2, 0.5])


def test_depth_from_mm_masks_invalid_and_saturated():
    d = np.array([[0, 1500, -3], [32767, 250, 1000]], dtype=np.int16)
    m = depth_from_mm(d)
    assert m.dtype == np.float32
    np.testing.assert_allclose(m, [[0, 1.5, 0], [0, 0.25, 1.0]])
    assert depth_from_mm(d, max_depth_m=1.2)[0, 1] == 0.0
    assert depth_from_mm(d[..., None]).shape == (2, 3)  # HxWx1 as ManiSkill gives it


def test_extrinsic_cv_and_cam2world_gl_agree():
    T = _pose()  # world-from-camera, OpenCV axes
    extrinsic_cv = invert_pose(T)[:3, :]
    cam2world_gl = T @ np.linalg.inv(GL_TO_CV)
    rgb = np.zeros((4, 5, 3), np.uint8)
    depth = np.full((4, 5, 1), 1000, np.int16)
    K = intrinsics_from_fov(5, 4, 1.0)
    a = view_from_maniskill(rgb, depth, K, extrinsic_cv)
    b = view_from_maniskill(rgb, depth, K, cam2world_gl=cam2world_gl)
    np.testing.assert_allclose(a.world_from_camera, T, atol=1e-12)
    np.testing.assert_allclose(world_from_camera_from_cam2world_gl(cam2world_gl), T, atol=1e-12)
    np.testing.assert_allclose(b.world_from_camera, T, atol=1e-12)
    assert a.depth.shape == (4, 5) and a.depth.dtype == np.float32


def test_view_from_maniskill_segmentation_and_labels():
    rgb = np.random.default_rng(0).random((4, 5, 3)).astype(np.float32)  # float in [0, 1]
    seg = np.arange(20, dtype=np.int16).reshape(4, 5, 1)
    v = view_from_maniskill(rgb, np.ones((4, 5), np.int16) * 800, np.eye(3), np.eye(4)[:3],
                            segmentation=seg, labels={3: "apple"})
    assert v.rgb.dtype == np.uint8 and v.segmentation.shape == (4, 5)
    assert v.labels == {3: "apple"}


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
