"""The second look (perception.verify) on ray-cast views: no simulator."""
import numpy as np
import pytest

from perception.camera import intrinsics_from_fov, look_at, project
from perception.relevancy import get_backend
from perception.synthetic import SceneBox, cabinet_scene, render_boxes
from perception.verify import best_view, crop_view, projects_into, second_look, verify_threshold

W, H = 160, 120
K = intrinsics_from_fov(W, H, np.deg2rad(50))
APPLE = np.array([1.5, 0.0, 0.45])


def _view(eye=(0.3, 0.0, 0.9), target=APPLE, decoy=None):
    boxes, _ = cabinet_scene(decoy_color=decoy)
    return render_boxes(boxes, K, look_at(np.array(eye), np.asarray(target)), W, H)


class LabelBackend:
    """Relevancy 1 on the pixels of a segmentation label (the 'apple' phrase may light the ball too)."""

    name = "test"

    def __init__(self, also=None):
        self.also = also or {}

    def relevancy(self, rgb, phrases, view=None):
        out = np.zeros((len(phrases), *rgb.shape[:2]), np.float32)
        for i, p in enumerate(phrases):
            for sid, lab in view.labels.items():
                if lab == p or lab in self.also.get(p, ()):
                    out[i][view.segmentation == sid] = 0.9 if lab != p else 1.0
        return out


def test_crop_keeps_the_world_geometry():
    v = _view()
    (u, vv), = project(APPLE[None], v.K, v.world_from_camera)[0]
    c = crop_view(v, (u, vv), zoom=2.0)
    assert (c.width, c.height) == (W // 2, H // 2)
    (u2, v2), = project(APPLE[None], c.K, c.world_from_camera)[0]
    x0, y0 = c.metadata["crop"][:2]
    assert u2 + x0 == pytest.approx(u) and v2 + y0 == pytest.approx(vv)
    pts, idx = c.points_world(c.segmentation == 3)
    assert len(pts) and np.linalg.norm(pts.mean(0) - APPLE) < 0.06  # the apple's visible face
    with pytest.raises(ValueError):
        crop_view(v, (u, vv), zoom=0.5)


def test_second_look_confirms_the_object_and_refuses_elsewhere():
    v = _view()
    ok = second_look(v, APPLE, "apple", ["ball"], LabelBackend())
    assert ok.visible and ok.score == pytest.approx(1.0, abs=1e-3) and ok.winner == "apple"
    # a point on the empty shelf: visible, but the apple's relevancy is not there
    empty = second_look(v, APPLE + [0.0, 0.3, 0.0], "apple", [], LabelBackend())
    assert empty.visible and empty.score == pytest.approx(0.0, abs=1e-3)
    # behind the camera: no evidence
    assert not second_look(v, [-1.0, 0.0, 0.9], "apple", [], LabelBackend()).visible


def test_a_look_alike_that_another_label_explains_is_not_evidence():
    decoy = np.array([1.0, 0.3, 0.05])
    v = _view(target=(1.2, 0.15, 0.3), decoy=(200, 30, 30))
    backend = LabelBackend(also={"apple": ["ball"]})  # "apple" lights the red ball at 0.9
    alone = second_look(v, decoy, "apple", [], backend)
    assert alone.score == pytest.approx(0.9)  # nothing to compare with: the look-alike passes
    judged = second_look(v, decoy, "apple", ["ball"], backend)
    assert judged.score == pytest.approx(0.0, abs=1e-3) and judged.winner == "ball"


def test_best_view_prefers_the_centred_one():
    a, b = _view(target=APPLE + [0, 0.35, 0]), _view()
    assert best_view([a, b], APPLE) is b
    assert projects_into(b, APPLE) < projects_into(a, APPLE)
    assert best_view([a], [-5.0, 0.0, 0.0]) is None


def test_thresholds_per_backend():
    assert 0 < verify_threshold(get_backend("groundtruth").name) <= 1
    assert verify_threshold(LabelBackend().name) > 0


class TwoHigh:
    """Both phrases high on the apple's pixels; which is higher decides (as a learned model does)."""

    name = "test"

    def __init__(self, apple, ball):
        self.v = {"apple": apple, "ball": ball}

    def relevancy(self, rgb, phrases, view=None):
        out = np.zeros((len(phrases), *rgb.shape[:2]), np.float32)
        sid = next(k for k, lab in view.labels.items() if lab == "apple")
        for i, p in enumerate(phrases):
            out[i][view.segmentation == sid] = self.v[p]
        return out


def test_the_margin_is_taken_in_logits_where_near_one_relevancies_differ():
    v = _view()
    right = second_look(v, APPLE, "apple", ["ball"], TwoHigh(0.999, 0.99)).score
    wrong = second_look(v, APPLE, "apple", ["ball"], TwoHigh(0.99, 0.999)).score
    assert right > 0.85 and wrong < 0.15  # a relevancy difference of 0.009 either way
