"""Relevancy registry and the `groundtruth` oracle (exact and with its noise model)."""
import numpy as np
import pytest

from perception.camera import View, intrinsics_from_fov, look_at
from perception.relevancy import available, get_backend, register
from perception.relevancy.groundtruth import GroundTruthRelevancy, NoiseModel, normalize_label
from perception.synthetic import cabinet_scene, render_boxes


def _view(decoy=None):
    boxes, _ = cabinet_scene(decoy_color=decoy)
    W, H = 160, 120
    return render_boxes(boxes, intrinsics_from_fov(W, H, np.deg2rad(55)),
                        look_at([0.2, 0.3, 1.0], [1.5, 0.0, 0.45]), W, H)


def test_registry_lists_builtins_and_rejects_unknown():
    assert {"groundtruth", "clip"} <= set(available())
    with pytest.raises(ValueError, match="unknown relevancy backend"):
        get_backend("nope")


def test_register_new_backend():
    @register("constant-test")
    class Constant:
        name = "constant-test"

        def __init__(self, level=0.5):
            self.level = level

        def relevancy(self, rgb, phrases, view=None):
            return np.full((len(phrases),) + rgb.shape[:2], self.level, np.float32)

    b = get_backend("constant-test", level=0.25)
    out = b.relevancy(np.zeros((3, 4, 3), np.uint8), ["a", "b"])
    assert out.shape == (2, 3, 4) and np.all(out == 0.25)
    assert "constant-test" in available()
    with pytest.raises(ValueError):
        register("constant-test")(type("Other", (), {}))


def test_normalize_label():
    assert normalize_label("Apple_0") == "apple"
    assert normalize_label("the red-mug 2") == "red mug"


def test_groundtruth_exact_is_the_mask():
    view = _view()
    gt = get_backend("groundtruth")
    rel = gt.relevancy(view.rgb, ["apple", "banana", "cabinet"], view=view)
    assert rel.shape == (3, view.height, view.width) and rel.dtype == np.float32
    apple = view.segmentation == 3
    assert apple.sum() > 20
    np.testing.assert_array_equal(rel[0], apple.astype(np.float32))
    assert rel[1].max() == 0.0  # not in the scene
    assert rel[2].sum() == (view.segmentation == 2).sum()


def test_groundtruth_needs_segmentation():
    view = _view()
    bare = View(view.rgb, view.depth, view.K, view.world_from_camera)
    with pytest.raises(ValueError, match="segmentation"):
        GroundTruthRelevancy().relevancy(bare.rgb, ["apple"], view=bare)
    with pytest.raises(ValueError):
        GroundTruthRelevancy().relevancy(bare.rgb, ["apple"])


def test_groundtruth_noise_degrades_but_keeps_the_object_on_top():
    view = _view(decoy=(205, 35, 30))  # a red ball that looks like the apple
    gt = get_backend("groundtruth", noise="default", seed=3)
    rel = gt.relevancy(view.rgb, ["apple"], view=view)[0]
    apple = view.segmentation == 3
    ball = view.segmentation == 5
    floor_px = view.segmentation == 1
    assert 0.0 <= rel.min() and rel.max() <= 1.0
    assert not np.array_equal(rel, apple.astype(np.float32))
    assert rel[apple].mean() > rel[ball].mean() > rel[floor_px].mean() + 0.1  # look-alike lit up
    assert abs(np.median(rel[floor_px]) - 0.05) < 0.03  # the floor
    assert rel[apple].max() < 1.0  # blurred (a small object loses its peak)
    # same seed, same noise
    again = get_backend("groundtruth", noise="default", seed=3).relevancy(view.rgb, ["apple"], view=view)[0]
    np.testing.assert_array_equal(rel, again)


def test_missed_pixels_come_in_the_asked_fraction():
    view = _view()
    apple = view.segmentation == 3
    gt = GroundTruthRelevancy(noise=NoiseModel(miss_rate=0.25, miss_blob_px=2.0), seed=1)
    rel = gt.relevancy(view.rgb, ["apple"], view=view)[0]
    assert abs((rel[apple] == 0).mean() - 0.25) < 0.05
    assert rel[~apple].max() == 0.0


def test_noise_presets_and_overrides():
    assert NoiseModel.none().is_exact and not NoiseModel.default().is_exact
    g = GroundTruthRelevancy(noise="default", floor=0.2)
    assert g.noise.floor == 0.2 and g.noise.blur_sigma == NoiseModel.default().blur_sigma
    with pytest.raises(ValueError):
        GroundTruthRelevancy(noise="loud")
