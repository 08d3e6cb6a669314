"""The crop classifier of the learned backend's second look: metric windows, the training loop on
synthetic views, the evidence rules and the shipped weights (no simulator)."""
from __future__ import annotations

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from perception.camera import View  # noqa: E402
from perception.relevancy.crops import (  # noqa: E402
    INPUT_PX, NONE, WEIGHTS_PATH, CropClassifier, CropNet, half_window_px, load_weights, save_weights, window_at,
    window_of)
from perception.verify import EVIDENCE_RULES, SecondLook, evidence  # noqa: E402

K = np.array([[60.0, 0, 40], [0, 60.0, 32], [0, 0, 1]])


def _view(rgb, depth, k=K):
    return View(rgb=rgb, depth=depth, K=k, world_from_camera=np.eye(4))


def test_window_is_metric_centred_and_padded():
    """The window's pixel size follows depth; its centre is the point's colour; beyond the image
    the RGB repeats its border and the depth reads invalid (+1)."""
    assert half_window_px(K, 1.0) == pytest.approx(2 * half_window_px(K, 2.0))
    rgb = np.zeros((64, 80, 3), np.uint8)
    rgb[28:36, 36:44] = (255, 0, 0)
    depth = np.full((64, 80), 1.5, np.float32)
    depth[28:36, 36:44] = 1.4
    w = window_at(rgb, depth, (40, 32), 8, 1.4)
    assert w.shape == (INPUT_PX, INPUT_PX, 4) and w.dtype == np.float32
    c = INPUT_PX // 2
    assert w[c, c, 0] > 2.0 and w[c, c, 1] < -1.5  # red, ImageNet-normalised
    assert w[c, c, 3] == pytest.approx(0.0) and w[0, 0, 3] == pytest.approx(1.0)  # 10 cm behind: clipped to 1
    corner = window_at(rgb, depth, (1, 1), 6, 1.5)
    assert corner[0, 0, 3] == 1.0 and np.isfinite(corner).all()
    with pytest.raises(ValueError, match="outside"):
        window_at(rgb, depth, (200, 200), 4, 1.5)


def test_window_of_a_world_point_and_points_off_the_view():
    rgb, depth = np.zeros((64, 80, 3), np.uint8), np.full((64, 80), 1.5, np.float32)
    v = _view(rgb, depth)
    assert window_of(v, [0.0, 0.0, 1.5]).shape == (INPUT_PX, INPUT_PX, 4)
    assert window_of(v, [0.0, 0.0, -1.0]) is None  # behind the camera
    assert window_of(v, [5.0, 0.0, 1.0]) is None  # off the image


def _scenes(path, n, seed):
    """Grey scenes with a red disc ("apple") and a blue square ("mug") at random places, RGB-D with
    a real camera, written with the datasets' one writer."""
    from policies.datasets.schema import ViewSample, ViewsWriter

    rng = np.random.default_rng(seed)
    H, W = 64, 80
    yy, xx = np.mgrid[:H, :W]
    with ViewsWriter(path, W, H, ["other", "apple", "mug"], ["apple", "mug"], source="test") as w:
        for i in range(n):
            rgb = np.full((H, W, 3), rng.integers(90, 170), np.uint8)
            lab = np.zeros((H, W), np.uint8)
            depth = np.full((H, W), 1.5, np.float32)
            cy, cx = rng.integers(8, 28), rng.integers(8, W - 8)
            disc = (yy - cy) ** 2 + (xx - cx) ** 2 < 16
            y0, x0 = rng.integers(36, H - 8), rng.integers(4, W - 10)
            box = np.zeros((H, W), bool)
            box[y0:y0 + 6, x0:x0 + 6] = True
            rgb[disc], rgb[box] = (200, 30, 30), (40, 80, 210)
            lab[disc], lab[box] = 1, 2
            depth[disc | box] = 1.45
            w.append(ViewSample(rgb=rgb, depth=depth, label=lab, segmentation=lab.astype(np.int32), K=K,
                                world_from_camera=np.eye(4), layout_seed=1000 + i % 5, labels={1: "apple", 2: "mug"}))


def test_training_learns_synthetic_objects_and_the_background(tmp_path):
    """The real training loop tells the planted objects and the background apart on held-out
    layouts, and the classifier it writes says so at a world point."""
    from perception.relevancy.train_crops import CropTrainConfig, train

    _scenes(tmp_path / "v.h5", 60, 0)
    cfg = CropTrainConfig(epochs=6, batch=32, lr=3e-3, val_every=5, threads=1)
    res = train(tmp_path / "v.h5", tmp_path / "c.pt", cfg, plot=tmp_path / "loss.png")
    assert res["classes"] == ["apple", "mug", NONE] and (tmp_path / "loss.png").exists()
    assert res["val_windows"] > 0 and res["val_accuracy"] > 0.9, res
    clf = CropClassifier(tmp_path / "c.pt")
    rgb = np.full((64, 80, 3), 130, np.uint8)
    depth = np.full((64, 80), 1.5, np.float32)
    rgb[30:36, 37:43], depth[30:36, 37:43] = (40, 80, 210), 1.45
    v = _view(rgb, depth)
    at_mug = np.array([(40 - 40) / 60 * 1.45, (33 - 32) / 60 * 1.45, 1.45])
    assert clf.probability(v, at_mug, "mug") > 0.5 > clf.probability(v, at_mug, "apple")
    assert clf.probability(v, at_mug, "phone") is None  # not one of its classes
    assert clf.probability(v, [9.0, 0.0, 1.0], "mug") is None  # off the view
    # bench crops: the same classifier on scenes it never saw, with its confusion table
    _scenes(tmp_path / "new.h5", 10, 7)
    from scripts.cli import main

    assert main(["bench", "crops", "--data", str(tmp_path / "new.h5"), "--weights", str(tmp_path / "c.pt"),
                 "--json", str(tmp_path / "b.json")]) == 0
    b = json.loads((tmp_path / "b.json").read_text())
    assert b["accuracy"] > 0.9 and set(b["per_class"]) == {"apple", "mug", NONE}
    total = sum(sum(row.values()) for row in b["confusion"].values())
    assert total == b["windows"] and b["confusion"]["mug"]["mug"] >= 0.9 * b["per_class"]["mug"]["n"]


def test_the_crop_classifier_on_the_backbone_learns_and_round_trips(tmp_path):
    """arch pretrained: a head on the frozen NanoDet features of 96 px windows learns the planted
    objects on held-out layouts; the file holds the head alone (the backbone is the shipped
    conversion, checked by its hash) and the classifier reads its windows at its own size."""
    from perception.relevancy.crops import BACKBONE_INPUT_PX, BackboneCropNet
    from perception.relevancy.train_crops import CropTrainConfig, evaluate, train

    _scenes(tmp_path / "v.h5", 40, 0)
    cfg = CropTrainConfig(epochs=30, batch=32, lr=3e-3, val_every=5, threads=1, arch="pretrained")
    res = train(tmp_path / "v.h5", tmp_path / "c.pt", cfg)
    assert res["val_windows"] > 0 and res["val_accuracy"] > 0.85, res
    model, _ = load_weights(tmp_path / "c.pt")
    assert isinstance(model, BackboneCropNet) and model.input_px == BACKBONE_INPUT_PX
    blob = torch.load(tmp_path / "c.pt", weights_only=False)
    assert all(k.startswith("head.") for k in blob["state_dict"]) and blob["input_px"] == BACKBONE_INPUT_PX
    assert (tmp_path / "c.pt").stat().st_size < 1_000_000
    clf = CropClassifier(tmp_path / "c.pt")
    rgb = np.full((64, 80, 3), 130, np.uint8)
    depth = np.full((64, 80), 1.5, np.float32)
    rgb[30:36, 37:43], depth[30:36, 37:43] = (40, 80, 210), 1.45
    at_mug = np.array([0.0, (33 - 32) / 60 * 1.45, 1.45])
    assert clf.probability(_view(rgb, depth), at_mug, "mug") > clf.probability(_view(rgb, depth), at_mug, "apple")
    _scenes(tmp_path / "new.h5", 6, 7)
    assert evaluate(model, [tmp_path / "new.h5"])["accuracy"] > 0.8
    blob["config"]["backbone_sha256"] = "0" * 64
    torch.save(blob, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="SHA-256"):
        load_weights(tmp_path / "other.pt")
    with pytest.raises(ValueError, match="arch"):
        CropTrainConfig(arch="vit")


def test_recoloured_windows_change_the_objects_colour_only(tmp_path):
    """`recolour`: the windows are cut where they were, with the objects' pixels in another colour
    and the background and depth as they were; at chance 0 they are the plain ones, bit for bit."""
    from perception.relevancy.train_crops import CropTrainConfig, extract

    _scenes(tmp_path / "v.h5", 8, 0)
    plain = extract([tmp_path / "v.h5"], CropTrainConfig())
    assert np.array_equal(plain["x"], extract([tmp_path / "v.h5"], CropTrainConfig(recolour=0.0))["x"])
    turned = extract([tmp_path / "v.h5"], CropTrainConfig(recolour=1.0))
    assert np.array_equal(plain["y"], turned["y"])
    assert np.array_equal(plain["x"][..., 3], turned["x"][..., 3])  # depth
    changed = np.any(plain["x"][..., :3] != turned["x"][..., :3], axis=-1)  # (N, S, S)
    none = plain["y"] == 2
    assert changed[~none].mean() > 0.05  # the objects' pixels
    assert changed[none].mean() < changed[~none].mean() / 2  # background windows: only objects near them
    with pytest.raises(ValueError, match="recolour"):
        CropTrainConfig(recolour=1.5)


def test_bad_training_input_is_a_clear_error(tmp_path):
    from perception.relevancy.train_crops import CropTrainConfig, train

    with pytest.raises(FileNotFoundError, match="dataset views"):
        train(tmp_path / "missing.h5", tmp_path / "c.pt", CropTrainConfig(epochs=1))
    with pytest.raises(ValueError, match="epochs"):
        CropTrainConfig(epochs=0)


def test_weights_round_trip_and_wrong_files(tmp_path):
    m = CropNet(["apple", NONE], widths=(4, 4, 8))
    save_weights(tmp_path / "c.pt", m, {"note": "x"})
    back, meta = load_weights(tmp_path / "c.pt")
    assert back.classes == ["apple", NONE] and meta == {"note": "x"}
    torch.save({"format": "other"}, tmp_path / "bad.pt")
    with pytest.raises(ValueError, match="not a crop classifier"):
        load_weights(tmp_path / "bad.pt")
    with pytest.raises(FileNotFoundError, match="train crops"):
        load_weights(tmp_path / "none.pt")


def test_evidence_rules():
    look = SecondLook("keys", 0.6, True, 50, "keys", 0.9, classifier=0.9)
    assert evidence(0.8, look, "relevancy") == pytest.approx(0.6)
    assert evidence(0.8, look, "classifier") == pytest.approx(0.9)
    assert evidence(0.8, look, "geometric") == pytest.approx(np.sqrt(0.54))
    assert evidence(0.8, look.to_json(), "classifier") == pytest.approx(0.9)  # a record's JSON
    no_clf = SecondLook("keys", 0.6, True, 50, "keys", 0.9)
    assert [evidence(0.8, no_clf, r) for r in EVIDENCE_RULES] == pytest.approx([0.6] * len(EVIDENCE_RULES))
    assert evidence(0.7, None) == 0.7
    with pytest.raises(ValueError, match="unknown evidence rule"):
        evidence(0.7, look, "mean")


@pytest.mark.skipif(not WEIGHTS_PATH.exists(), reason="no shipped crop classifier")
def test_shipped_classifier_is_small_and_knows_every_object():
    from tasks.objects import OBJECT_NAMES

    assert WEIGHTS_PATH.stat().st_size < 2_000_000
    clf = CropClassifier(WEIGHTS_PATH)
    assert set(clf.classes) == {*OBJECT_NAMES, NONE} and clf.classes[-1] == NONE


def test_the_pretrained_backends_second_look_is_the_shipped_backbone_head(monkeypatch):
    """The pretrained backend's default crop classifier reads the same backbone: the shipped head
    (recipe stage crops-p1), under 1 MB, over every object; $HIDESEEK_CROP_WEIGHTS still wins."""
    from perception.relevancy.crops import BACKBONE_WEIGHTS_PATH, WEIGHTS_ENV, BackboneCropNet
    from perception.relevancy.pretrained import PretrainedRelevancy
    from tasks.objects import OBJECT_NAMES

    monkeypatch.delenv(WEIGHTS_ENV, raising=False)
    assert BACKBONE_WEIGHTS_PATH.stat().st_size < 1_000_000
    clf = PretrainedRelevancy._default_crops()
    assert isinstance(clf.model, BackboneCropNet) and clf.weights == BACKBONE_WEIGHTS_PATH
    assert set(clf.classes) == {*OBJECT_NAMES, NONE} and clf.classes[-1] == NONE
    monkeypatch.setenv(WEIGHTS_ENV, str(WEIGHTS_PATH))
    assert isinstance(PretrainedRelevancy._default_crops().model, CropNet)
