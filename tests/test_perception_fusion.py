"""Lifting and fusion on synthetic views: a planted box seen from two poses lands where it is."""

import numpy as np
import pytest

from perception.camera import intrinsics_from_fov, look_at
from perception.fusion import VoxelGrid, fuse_views, lift, open_minus_closed
from perception.relevancy import get_backend
from perception.synthetic import cabinet_scene, render_boxes

APPLE = np.array([1.5, 0.05, 0.45])
POSES = [look_at([0.2, 0.5, 1.1], APPLE), look_at([0.3, -0.6, 0.9], APPLE)]


def _views(W=160, H=120, door_open=True):
    boxes, _ = cabinet_scene(apple_center=tuple(APPLE), door_open=door_open)
    K = intrinsics_from_fov(W, H, np.deg2rad(55))
    return [render_boxes(boxes, K, T, W, H) for T in POSES]


def test_lift_points_of_the_object_are_on_its_surface():
    view = _views()[0]
    rel = get_backend("groundtruth").relevancy(view.rgb, ["apple"], view=view)
    cloud = lift(view, rel, ["apple"])
    assert len(cloud) == int(view.valid_mask().sum())
    assert cloud.relevancy.shape == (len(cloud), 1) and cloud.rgb.shape == (len(cloud), 3)
    on = cloud.xyz[cloud.relevancy[:, 0] > 0.5]
    assert len(on) > 20
    # every apple point is on the 8 cm cube's surface
    assert np.abs(on - APPLE).max() <= 0.04 + 1e-4
    assert np.isclose(np.abs(on - APPLE).max(axis=1), 0.04, atol=1e-3).all()


def test_grid_mean_matches_brute_force():
    rng = np.random.default_rng(0)
    xyz = rng.uniform(-0.1, 0.1, (5000, 3))
    val = rng.random((5000, 2))
    g = VoxelGrid(["a", "b"], voxel_size=0.02)
    g.integrate(xyz[:2500], val[:2500]).integrate(xyz[2500:], val[2500:])
    keys = np.floor(xyz / 0.02).astype(int)
    uniq, inv = np.unique(keys, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    assert len(g) == len(uniq)
    brute = np.stack([np.bincount(inv, val[:, q]) / np.bincount(inv) for q in range(2)], 1)
    # match voxels by centre
    order = np.lexsort(np.floor(g.voxel_centers() / 0.02).astype(int).T[::-1])
    np.testing.assert_allclose(g.relevancy()[order], brute, rtol=1e-9)
    np.testing.assert_allclose(g.voxel_centers()[order], (uniq + 0.5) * 0.02, atol=1e-12)
    np.testing.assert_allclose(g.relevancy("b")[order], brute[:, 1])
    assert g.count_.sum() == 5000 and g.views_ == 2


def test_bounds_drop_points_outside():
    g = VoxelGrid(["a"], voxel_size=0.1, bounds=[[0, 0, 0], [1, 1, 1]])
    g.integrate(np.array([[0.5, 0.5, 0.5], [1.5, 0.5, 0.5], [-0.01, 0.2, 0.2]]), np.ones(3))
    assert len(g) == 1 and g.count_[0] == 1
    with pytest.raises(ValueError):
        VoxelGrid(["a"], bounds=[[0, 0, 0], [0, 1, 1]])


def test_two_views_fuse_to_the_planted_box():
    views = _views()
    gt = get_backend("groundtruth")
    rels = [gt.relevancy(v.rgb, ["apple"], view=v) for v in views]
    grid = fuse_views(views, rels, ["apple"], voxel_size=0.02, bounds=[[-1, -2, -0.1], [3, 2, 2]])
    hot = grid.relevancy("apple") > 0.5
    pts = grid.positions()[hot]
    assert np.abs(pts - APPLE).max() <= 0.045
    # both poses saw different faces: more apple voxels than either view alone
    singles = [int((fuse_views([v], [r], ["apple"]).relevancy(0) > 0.5).sum()) for v, r in zip(views, rels)]
    assert hot.sum() > max(singles)


def test_open_minus_closed_removes_what_did_not_change():
    opened = _views(door_open=True)[0]
    closed = _views(door_open=False)[0]
    cab = get_backend("groundtruth")
    # a "relevancy" that also lights the floor seen in both views (a look-alike that does not
    # move); floor that only opening reveals (under the open-fronted shelf) changes legitimately
    floor = (opened.segmentation == 1) & (closed.segmentation == 1)
    r_open = cab.relevancy(opened.rgb, ["apple"], view=opened) + 0.8 * floor
    r_closed = cab.relevancy(closed.rgb, ["apple"], view=closed) + 0.8 * floor
    assert (r_open[0] > 0.5).sum() > 10 * (opened.segmentation == 3).sum()
    diff = open_minus_closed(r_open, r_closed)
    assert diff[0][opened.segmentation == 3].min() > 0.99
    assert diff[0][floor].max() < 1e-6
    g = VoxelGrid(["apple"]).integrate_view(opened, r_open, closed_relevancy=r_closed)
    hot = g.positions()[g.relevancy(0) > 0.5]
    assert len(hot) and np.abs(hot - APPLE).max() <= 0.045
    with pytest.raises(ValueError):
        open_minus_closed(r_open, r_closed[:, :10])


