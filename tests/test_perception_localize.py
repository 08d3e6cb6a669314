"""Localisation: robust position, receptacle by box, not found below threshold."""
import numpy as np
import pytest

from memory.boxes import Box
from perception.camera import intrinsics_from_fov, look_at
from perception.fusion import VoxelGrid, fuse_views
from perception.localize import containing_receptacle, localize
from perception.relevancy import get_backend
from perception.synthetic import cabinet_scene, render_boxes

APPLE = np.array([1.45, -0.1, 0.45])


def _receptacles():
    _, rec = cabinet_scene()
    return [Box(k, c, h) for k, (c, h) in rec.items()]


def _grid(noise=None, seed=0, decoy=None):
    boxes, _ = cabinet_scene(apple_center=tuple(APPLE), decoy_color=decoy)
    W, H = 200, 150
    K = intrinsics_from_fov(W, H, np.deg2rad(55))
    views = [render_boxes(boxes, K, look_at(eye, APPLE), W, H)
             for eye in ([0.2, 0.5, 1.1], [0.3, -0.6, 0.9])]
    gt = get_backend("groundtruth", noise=noise, seed=seed)
    rels = [gt.relevancy(v.rgb, ["apple", "banana"], view=v) for v in views]
    return fuse_views(views, rels, ["apple", "banana"])


def test_containing_receptacle_prefers_smallest_and_falls_back_to_support():
    big = Box("room", (0, 0, 1), (5, 5, 1))
    small = Box("drawer_0", (1, 0, 0.5), (0.2, 0.2, 0.1))
    assert containing_receptacle(np.array([1.0, 0.0, 0.5]), [big, small]) == "drawer_0"
    assert containing_receptacle(np.array([9.0, 0.0, 0.5]), [big, small]) is None
    support = np.array([[1.0, 0.1, 0.5], [1.1, 0.1, 0.55]])
    assert containing_receptacle(np.array([1.0, 0.5, 0.5]), [small], support=support) == "drawer_0"


def test_localize_exact_groundtruth():
    det = localize(_grid(), "apple", receptacles=_receptacles())
    assert det.found and det.label == "apple"
    assert np.linalg.norm(det.position - APPLE) < 0.05
    assert det.receptacle == "cabinet_0_upper"
    assert det.score > 0.9 and det.n_voxels > 5
    d = det.to_dict()
    assert isinstance(d["position"], list) and d["receptacle"] == "cabinet_0_upper"


def test_not_found_below_threshold():
    det = localize(_grid(), "banana", receptacles=_receptacles())
    assert not det.found and det.position is None and det.receptacle is None
    assert localize(VoxelGrid(["apple"]), "apple").found is False


def test_robust_to_a_stray_bright_voxel():
    g = _grid()
    # one stray voxel brighter than the apple, far away: argmax would pick it, the cluster mode not
    g.integrate(np.array([[0.2, 1.5, 0.3]]), np.array([[5.0, 0.0]]))
    det = localize(g, "apple", receptacles=_receptacles(), relative=0.15)
    assert np.linalg.norm(det.position - APPLE) < 0.05


def test_localize_with_default_noise_and_lookalike():
    errs = []
    for seed in range(3):
        det = localize(_grid(noise="default", seed=seed, decoy=(205, 35, 30)), "apple",
                       receptacles=_receptacles())
        assert det.found
        errs.append(np.linalg.norm(det.position - APPLE))
        assert det.receptacle == "cabinet_0_upper"
    assert np.median(errs) < 0.05


def test_unknown_label():
    with pytest.raises(KeyError):
        localize(_grid(), "pear")


def test_within_looks_only_inside_the_given_boxes():
    """A brighter look-alike elsewhere wins the whole grid but not the question "is it in here"."""
    g = _grid()
    g.integrate(np.array([[0.2, 1.5, 0.3]] * 20), np.array([[5.0, 0.0]] * 20))  # a bright blob outside
    boxes = _receptacles()
    assert np.linalg.norm(localize(g, "apple", receptacles=boxes).position - [0.2, 1.5, 0.3]) < 0.05
    upper = [b for b in boxes if b.id == "cabinet_0_upper"]
    det = localize(g, "apple", receptacles=boxes, within=upper)
    assert det.found and det.receptacle == "cabinet_0_upper" and np.linalg.norm(det.position - APPLE) < 0.05
    empty = [Box("far", (9.0, 9.0, 1.0), (0.2, 0.2, 0.2))]
    assert not localize(g, "apple", receptacles=boxes, within=empty).found


def test_clusters_rank_the_heaviest_first_and_keep_fainter_ones():
    """Beside a brighter look-alike, the object is the next cluster, even below relative * peak."""
    from perception.localize import clusters

    g = _grid()
    bright = np.array([1.45, 0.1, 0.45]) + np.array([[dx, 0.0, 0.0] for dx in (-0.02, 0.0, 0.02)] * 8)
    g.integrate(bright, np.array([[40.0, 0.0]] * len(bright)))  # brighter and heavier than the apple
    boxes = _receptacles()
    found = clusters(g, "apple", receptacles=boxes, within=boxes, top=3)
    assert len(found) == 2 and all(d.found for d in found)
    assert np.linalg.norm(found[0].position - [1.45, 0.1, 0.45]) < 0.03
    assert np.linalg.norm(found[1].position - APPLE) < 0.05 and found[1].score < found[0].score
    assert localize(g, "apple", receptacles=boxes).position == pytest.approx(found[0].position)
    assert len(clusters(g, "apple", receptacles=boxes, top=1)) == 1
    none = clusters(g, "banana", receptacles=boxes)
    assert len(none) == 1 and not none[0].found


class _Faint:
    """Ground-truth relevancy scaled down: the apple at 0.3, as a learned model sees a small object."""

    name = "faint"

    def __init__(self):
        self.gt = get_backend("groundtruth")

    def relevancy(self, rgb, phrases, view=None):
        return 0.3 * self.gt.relevancy(rgb, phrases, view=view)


def test_locate_takes_a_detection_threshold_per_label():
    from perception.pipeline import locate

    boxes, _ = cabinet_scene(apple_center=tuple(APPLE))
    W, H = 200, 150
    K = intrinsics_from_fov(W, H, np.deg2rad(55))
    views = [render_boxes(boxes, K, look_at([0.2, 0.5, 1.1], APPLE), W, H)]
    labels = ["apple", "banana"]
    assert not locate(views, labels, _Faint(), _receptacles(), threshold=0.5).detections["apple"].found
    found = locate(views, labels, _Faint(), _receptacles(), threshold={"apple": 0.2, "banana": 0.5}).detections
    assert found["apple"].found and found["apple"].receptacle == "cabinet_0_upper" and not found["banana"].found
    with pytest.raises(ValueError, match="no detection threshold for banana"):
        locate(views, labels, _Faint(), _receptacles(), threshold={"apple": 0.2})
