"""The `learned` relevancy backend: the model and training loop on synthetic data (no simulator),
the shipped weights, and (marked sim) rendered views of a held-out kitchen."""
from __future__ import annotations

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from perception.relevancy import DEFAULT_BACKEND, available, get_backend  # noqa: E402
from perception.relevancy import phrases as P  # noqa: E402
from perception.relevancy.learned import (  # noqa: E402
    INPUT_SIZE, WEIGHTS_PATH, LearnedRelevancy, RelevancyNet, average_weights, load_soup, load_weights, normalise_images,
    save_weights)

TINY = dict(widths=(8, 8, 16, 16, 16), decoder=8, embed=8, depth=(1, 1, 1, 1))


def _fake_text(phrases):
    rng = np.random.default_rng(0)
    return {p: (lambda v: v / np.linalg.norm(v))(rng.standard_normal(384).astype(np.float32)) for p in phrases}


def test_learned_is_the_default_backend():
    assert DEFAULT_BACKEND == "learned"
    assert "learned" in available()


def test_tiny_model_shapes_and_range():
    torch.manual_seed(0)
    b = LearnedRelevancy(model=RelevancyNet(**TINY), input_size=(64, 48), text_cache=_fake_text(["a", "b", "c"]))
    rgb = np.random.default_rng(1).integers(0, 255, (70, 90, 3), dtype=np.uint8)
    out = b.relevancy(rgb, ["a", "b", "c"])
    assert out.shape == (3, 70, 90) and out.dtype == np.float32
    assert np.all((out >= 0) & (out <= 1))
    assert b.relevancy(rgb, []).shape == (0, 70, 90)
    with pytest.raises(ValueError):
        b.relevancy(rgb[..., 0], ["a"])


def test_weights_round_trip(tmp_path):
    torch.manual_seed(0)
    model = RelevancyNet(**TINY).eval()
    cache = _fake_text(["apple", "mug"])
    path = save_weights(tmp_path / "w.pt", model, cache, {"input_size": [64, 48]})
    m2, cache2, meta = load_weights(path)
    assert meta["input_size"] == [64, 48] and set(cache2) == {"apple", "mug"}
    rgb = np.random.default_rng(2).integers(0, 255, (48, 64, 3), dtype=np.uint8)
    a = LearnedRelevancy(model=model, input_size=(64, 48), text_cache=cache).relevancy(rgb, ["apple", "mug"])
    b = LearnedRelevancy(weights=path, input_size=(64, 48)).relevancy(rgb, ["apple", "mug"])
    assert np.abs(a - b).max() < 2e-2  # fp16 storage
    assert LearnedRelevancy(weights=path).input_size == INPUT_SIZE  # the inference size, not the training one


def test_calibrated_weights_carry_their_own_thresholds(tmp_path):
    """`bench verify --calibrate`: the copy's network is the same, and the loop's thresholds for a
    backend loaded from it are the copy's; the name "learned" and the original weights keep the table's."""
    from perception import verify
    from perception.relevancy.learned import calibrate_weights

    torch.manual_seed(0)
    cache = _fake_text(["apple", "mug"])
    path = save_weights(tmp_path / "w.pt", RelevancyNet(**TINY).eval(), cache, {"vocabulary": ["apple", "mug"]})
    out = calibrate_weights(path, tmp_path / "c.pt", {"apple": 0.7, "mug": 0.55}, {"apple": 0.2, "mug": 0.1},
                            {"layouts": [0, 1]})
    own, plain = LearnedRelevancy(weights=out, crops=None), LearnedRelevancy(weights=path, crops=None)
    assert own.weights == out and own.meta["thresholds"]["chosen_by"] == {"layouts": [0, 1]}
    assert verify.verify_threshold(own, "apple") == 0.7 and verify.detection_threshold(own, "mug") == 0.1
    assert verify.detection_thresholds(own, ["apple", "mug"]) == {"apple": 0.2, "mug": 0.1}
    assert verify.verify_threshold(plain, "fork") == verify.verify_threshold("learned", "fork")
    import hashlib

    from perception.relevancy import weights_used

    used = weights_used(own)["relevancy"]
    assert {k: used[k] for k in ("path", "sha256")} == {"path": str(out), "sha256": hashlib.sha256(out.read_bytes()).hexdigest()}
    assert used["network_sha256"] == weights_used(plain)["relevancy"]["network_sha256"]  # the copy's network is the file's
    assert weights_used(get_backend("groundtruth")) == {}
    with pytest.raises(ValueError, match="no verification threshold for 'fork'"):
        verify.verify_threshold(own, "fork")
    a, b = load_weights(path)[0].state_dict(), load_weights(out)[0].state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    with pytest.raises(ValueError, match="not a learned relevancy"):
        calibrate_weights(_crop_weights(tmp_path), tmp_path / "x.pt", {}, {}, {})


def test_calibrated_weights_refuse_another_crop_classifier(tmp_path, monkeypatch):
    """Thresholds chosen with one crop classifier are its probabilities: weights calibrated with it
    load with it, and are refused with another, with none, or with a HIDESEEK_CROP_WEIGHTS naming no file."""
    from perception.relevancy import crops, file_sha256
    from perception.relevancy.learned import calibrate_weights

    torch.manual_seed(0)
    path = save_weights(tmp_path / "w.pt", RelevancyNet(**TINY).eval(), _fake_text(["apple"]), {"vocabulary": ["apple"]})
    c1 = _crop_weights(tmp_path)
    torch.manual_seed(1)
    c2 = crops.save_weights(tmp_path / "other.pt", crops.CropNet(classes=["apple", "none"]))
    out = calibrate_weights(path, tmp_path / "c.pt", {"apple": 0.7}, {"apple": 0.2},
                            {"crops": {"path": str(c1), "sha256": file_sha256(c1)}})
    assert LearnedRelevancy(weights=out, crops=str(c1)).thresholds["verification"] == {"apple": 0.7}
    for other in (str(c2), None):
        with pytest.raises(ValueError, match="thresholds chosen with"):
            LearnedRelevancy(weights=out, crops=other)
    # relevancy maps alone (bench relevancy, bench fit) take no second look: nothing to refuse
    maps_only = LearnedRelevancy(weights=out, crops=False)
    assert maps_only.crops is None and maps_only.thresholds["verification"] == {"apple": 0.7}
    monkeypatch.setenv(crops.WEIGHTS_ENV, str(tmp_path / "missing.pt"))
    with pytest.raises(FileNotFoundError, match="names no file"):
        LearnedRelevancy(weights=path)


def _crop_weights(tmp_path):
    from perception.relevancy import crops

    return crops.save_weights(tmp_path / "crops.pt", crops.CropNet(classes=["apple", "none"]))


def test_averaged_weights_are_the_mean_of_the_files(tmp_path):
    """`train average` (a model soup): every float parameter and buffer is the mean of the files',
    the training kitchens span the lineage's, and files of another network are refused."""
    cache = _fake_text(["apple", "mug"])
    paths = []
    for seed, seeds in ((0, [1000, 1099]), (1, [1500, 1599])):
        torch.manual_seed(seed)
        paths.append(save_weights(tmp_path / f"w{seed}.pt", RelevancyNet(**TINY), cache,
                                  {"vocabulary": ["apple", "mug"], "train_layout_seeds": seeds,
                                   "init_meta": {"train_layout_seeds": [900, 950]}}))
    model, cache2, meta = load_weights(average_weights(load_soup(paths), tmp_path / "soup.pt"))
    a, b = (load_weights(p)[0].state_dict() for p in paths)
    for k, v in model.state_dict().items():
        if v.is_floating_point():
            assert torch.allclose(v, (a[k] + b[k]) / 2, atol=2e-3), k  # fp16 storage
    assert meta["train_layout_seeds"] == [900, 1599] and meta["vocabulary"] == ["apple", "mug"]
    assert set(cache2) == {"apple", "mug"}
    other = save_weights(tmp_path / "other.pt", RelevancyNet(**{**TINY, "embed": 16}), cache, {})
    with pytest.raises(ValueError, match="config"):
        load_soup([paths[0], other])
    with pytest.raises(ValueError, match="two"):
        load_soup(paths[:1])


def test_inference_network_gives_the_models_own_logits():
    """The backend's fused, channels-last image side computes what the model's forward does, at any
    input size (batch norms with non-trivial statistics, so that folding them is exercised)."""
    torch.manual_seed(0)
    model = RelevancyNet(**TINY)
    for m in model.modules():
        if isinstance(m, torch.nn.BatchNorm2d):
            m.running_mean.uniform_(-0.5, 0.5)
            m.running_var.uniform_(0.5, 2.0)
            m.weight.data.uniform_(0.5, 1.5)
            m.bias.data.uniform_(-0.3, 0.3)
    model.eval()
    cache = _fake_text(["a", "b", "c"])
    b = LearnedRelevancy(model=model, input_size=(96, 72), text_cache=cache)
    rgb = np.random.default_rng(3).integers(0, 255, (60, 80, 3), dtype=np.uint8)
    x = torch.nn.functional.interpolate(normalise_images(torch.from_numpy(rgb)[None]), size=(72, 96),
                                        mode="bilinear", align_corners=False)
    with torch.inference_mode():
        ref = torch.sigmoid(torch.nn.functional.interpolate(model.logits(x, b.text_embeddings(["a", "b", "c"]),
                                                                         projected=True),
                                                            size=(60, 80), mode="bilinear", align_corners=False))[0]
        emb = model.pixel_embeddings(x)
    np.testing.assert_allclose(b.relevancy(rgb, ["a", "b", "c"]), ref.numpy(), atol=1e-5)
    assert emb.shape == (1, 8, 36, 48)
    np.testing.assert_allclose(emb.norm(dim=1).numpy(), 1.0, atol=1e-5)


def test_unseen_phrases_take_their_trained_neighbours_embedding():
    torch.manual_seed(0)
    cache = _fake_text(["apple", "mug"])
    rng = np.random.default_rng(3)
    other = rng.standard_normal(384).astype(np.float32)
    other -= (other @ cache["mug"]) * cache["mug"] + (other @ cache["apple"]) * cache["apple"]
    near_mug = 0.6 * cache["mug"] + 0.8 * other / np.linalg.norm(other)  # cos 0.6 to "mug", 0 to "apple"
    cache["beaker"] = (near_mug / np.linalg.norm(near_mug)).astype(np.float32)
    model = RelevancyNet(**TINY)
    rgb = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
    kw = dict(model=model, input_size=(64, 48), text_cache=cache, vocabulary=["apple", "mug"])
    anchored = LearnedRelevancy(**kw).relevancy(rgb, ["apple", "mug", "beaker"])
    plain = LearnedRelevancy(**kw, anchor_temperature=0).relevancy(rgb, ["apple", "mug", "beaker"])
    np.testing.assert_allclose(anchored[:2], plain[:2], atol=1e-6)  # trained phrasings as they are
    np.testing.assert_allclose(anchored[2], anchored[1], atol=1e-4)  # the unseen one: its neighbour's map
    assert np.abs(plain[2] - plain[1]).max() > 1e-3  # the projection alone puts it elsewhere
    with pytest.raises(ValueError, match="anchor_temperature"):
        LearnedRelevancy(**kw, anchor_temperature=-1)


def _synthetic_views(path, n=48, H=64, W=80, seed=0):
    """Grey scenes with a red disc ("apple") and a blue box ("mug") at random places, written with
    the datasets' one writer."""
    from policies.datasets.schema import ViewSample, ViewsWriter

    rng = np.random.default_rng(seed)
    rgb = np.zeros((n, H, W, 3), np.uint8)
    lab = np.zeros((n, H, W), np.uint8)
    yy, xx = np.mgrid[:H, :W]
    with ViewsWriter(path, W, H, ["other", "apple", "mug"], ["apple", "mug"], source="test") as w:
        for i in range(n):
            rgb[i] = rng.integers(90, 170)
            cy, cx = rng.integers(10, H - 10), rng.integers(10, W - 10)
            disc = (yy - cy) ** 2 + (xx - cx) ** 2 < rng.integers(25, 64)
            y0, x0 = rng.integers(0, H - 12), rng.integers(0, W - 12)
            box = np.zeros((H, W), bool)
            box[y0:y0 + 10, x0:x0 + 8] = True
            box &= ~disc
            rgb[i][disc] = (200, 30, 30)
            rgb[i][box] = (40, 80, 210)
            lab[i][disc], lab[i][box] = 1, 2
            w.append(ViewSample(rgb=rgb[i], depth=np.full((H, W), 1.5, np.float32), label=lab[i],
                                segmentation=lab[i].astype(np.int32), K=np.eye(3), world_from_camera=np.eye(4),
                                layout_seed=1000, labels={1: "apple", 2: "mug"}))
    return rgb, lab


def test_training_loop_learns_synthetic_objects(tmp_path):
    """A few dozen steps of the real training loop on planted objects find them (loads MiniLM)."""
    from policies.evaluation.relevancy_bench import PixelAP  # pure numpy
    from perception.relevancy.train import TrainConfig, train

    _synthetic_views(tmp_path / "a.h5", n=24, seed=0)  # two files, concatenated
    _synthetic_views(tmp_path / "b.h5", n=24, seed=2)
    cfg = TrainConfig(steps=80, batch=8, crop=(48, 64), lr=5e-3, warmup=5, distractors=2, model=TINY, seed=0,
                      ce_weight=0.5)
    res = train([tmp_path / "a.h5", tmp_path / "b.h5"], tmp_path / "w.pt", cfg, plot=tmp_path / "loss.png",
                progress=False)
    assert (tmp_path / "loss.png").exists() and res["steps_done"] == 80 and res["views"] == 48
    b = LearnedRelevancy(weights=tmp_path / "w.pt", input_size=(80, 64))
    test_rgb, test_lab = _synthetic_views(tmp_path / "test.h5", n=8, seed=1)
    for k, name in ((1, "apple"), (2, "mug")):
        acc = PixelAP()
        for im, lb in zip(test_rgb, test_lab):
            acc.add(b.relevancy(im, [name])[0], lb == k)
        assert acc.ap() > 0.8, (name, acc.ap())


def test_recolour_augmentation_turns_objects_hue_and_keeps_the_rest():
    from perception.relevancy.train import recolour_objects

    rng = np.random.default_rng(0)
    rgb = np.zeros((2, 8, 8, 3), np.uint8)
    rgb[..., 0], rgb[..., 1], rgb[..., 2] = 200, 40, 30  # a red world
    label = np.zeros((2, 8, 8), np.uint8)
    label[:, 2:5, 2:5] = 1  # an object
    label[:, 6:, 6:] = 9  # furniture: not an object id
    out = recolour_objects(rgb, label, [1], 1.0, rng)
    obj = label == 1
    assert np.array_equal(out[~obj], rgb[~obj])  # background and furniture untouched
    assert np.abs(out[obj].astype(int) - rgb[obj]).max() > 20  # the object in another colour
    luma = np.array([0.299, 0.587, 0.114])
    assert np.abs(out[obj] @ luma - rgb[obj] @ luma).max() < 25  # its brightness kept, up to clipping
    assert recolour_objects(rgb, label, [1], 0.0, rng) is rgb
    again = recolour_objects(rgb, label, [1], 1.0, np.random.default_rng(0))
    assert np.array_equal(again, out)  # a seed, the same colours


def test_stop_at_replays_a_run_cut_short(tmp_path):
    """--stop-at N stops where --max-minutes once did, on the same schedule: the same weights."""
    from perception.relevancy.train import TrainConfig, train

    _synthetic_views(tmp_path / "v.h5", n=16)
    out = {}
    for name, stop in (("cut", 6), ("replay", 6), ("longer", None)):
        cfg = TrainConfig(steps=10, batch=4, crop=(48, 64), warmup=2, distractors=2, model=TINY, seed=0, stop_at=stop,
                          checkpoint_every=0)
        res = train(tmp_path / "v.h5", tmp_path / f"{name}.pt", cfg, progress=False)
        out[name] = load_weights(tmp_path / f"{name}.pt")[0].state_dict()
        assert res["steps_done"] == (stop or 10) and res["stopped_early_at"] == stop
    same = all(torch.equal(out["cut"][k], out["replay"][k]) for k in out["cut"])
    assert same and not all(torch.equal(out["cut"][k], out["longer"][k]) for k in out["cut"])


def test_too_few_views_for_a_batch_is_a_clear_error(tmp_path):
    from perception.relevancy.train import TrainConfig, train

    _synthetic_views(tmp_path / "v.h5", n=4)
    with pytest.raises(ValueError, match="dataset has 4"):
        train(tmp_path / "v.h5", tmp_path / "w.pt", TrainConfig(steps=2, batch=8, model=TINY), progress=False)


def test_views_files_must_agree(tmp_path):
    import h5py

    from perception.relevancy.train import load_views

    _synthetic_views(tmp_path / "a.h5", n=4)
    _synthetic_views(tmp_path / "b.h5", n=4)
    with h5py.File(tmp_path / "b.h5", "a") as f:
        f.attrs["class_names"] = json.dumps(["other", "apple", "bowl"])
    assert load_views([tmp_path / "a.h5"])[0].shape[0] == 4
    with pytest.raises(ValueError, match="class names or image size differ"):
        load_views([tmp_path / "a.h5", tmp_path / "b.h5"])


def test_views_schema_round_trip(tmp_path):
    """What the one writer stores, its reader gives back, and training's loader reads the file."""
    from perception.relevancy.train import load_views
    from policies.datasets.schema import ViewSample, ViewsWriter, iter_views
    rng = np.random.default_rng(0)
    rows = [ViewSample(rgb=rng.integers(0, 255, (6, 8, 3), dtype=np.uint8),
                       depth=rng.uniform(0, 4, (6, 8)).astype(np.float32), label=np.full((6, 8), k, np.uint8),
                       segmentation=np.full((6, 8), 7 + k, np.int32), K=np.eye(3) * (k + 1),
                       world_from_camera=np.eye(4), layout_seed=seed, labels={7 + k: f"thing{seed}"},
                       joints={"drawer_0_joint": 0.1 * k}, ground_truth={"apple": {"position": np.zeros(3)}},
                       metadata={"opened": bool(k)}, episode=k - 1, trajectory_step=10 * k)
            for k, seed in enumerate((3, 3, 5))]
    with ViewsWriter(tmp_path / "v.h5", 8, 6, ["other", "apple"], ["apple"], source="test") as w:
        for r in rows:
            w.append(r)
        with pytest.raises(ValueError, match="a view of 9x6 in a file of 8x6"):
            w.append(ViewSample(**{**rows[0].__dict__, "rgb": np.zeros((6, 9, 3), np.uint8)}))
        w.close(layout_seeds=[3, 5])
    back = list(iter_views(tmp_path / "v.h5"))
    assert len(back) == 3
    for a, b in zip(rows, back):
        for name in ("rgb", "depth", "label", "segmentation", "K", "world_from_camera"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
        assert (b.layout_seed, b.episode, b.trajectory_step, b.joints, b.metadata) == \
            (a.layout_seed, a.episode, a.trajectory_step, a.joints, a.metadata)
        assert b.ground_truth == {"apple": {"position": [0.0, 0.0, 0.0]}}
    assert back[1].labels == {7: "thing3"} and back[2].labels == {9: "thing5"}  # each layout's own
    rgb, label, names, seeds = load_views(tmp_path / "v.h5")
    assert rgb.shape == (3, 6, 8, 3) and names == ["other", "apple"] and list(seeds) == [3, 3, 5]


def test_views_of_another_schema_are_a_clear_error(tmp_path):
    import h5py

    from perception.relevancy.train import load_views
    from policies.datasets.schema import iter_views

    with h5py.File(tmp_path / "old.h5", "w") as f:
        f["rgb"] = np.zeros((1, 4, 4, 3), np.uint8)
        f.attrs["schema"] = "hideseek-views-v1"
    for read in (load_views, lambda p: list(iter_views(p))):
        with pytest.raises(ValueError, match=r"old\.h5: views schema 'hideseek-views-v1'.*hideseek dataset views"):
            read(tmp_path / "old.h5")


def test_pixel_ap_accumulator():
    from policies.evaluation.relevancy_bench import PixelAP

    acc = PixelAP()
    mask = np.zeros((10, 10), bool)
    mask[:3] = True
    acc.add(mask.astype(np.float32) * 0.9, mask)
    assert acc.ap() == pytest.approx(1.0) and acc.iou() == pytest.approx(1.0)
    acc2 = PixelAP()
    acc2.add(np.full((10, 10), 0.5, np.float32), mask)
    assert acc2.ap() == pytest.approx(0.3)


def test_layout_bootstrap_of_pooled_ap():
    """Resampling layouts: identical layouts give no spread; a perfect and a chance layout give an
    interval from about chance to 1 that holds the pooled AP."""
    from policies.evaluation.relevancy_bench import PixelAP, bootstrap_mean_ap, interval

    rng = np.random.default_rng(0)
    mask = np.zeros((20, 20), bool)
    mask[:5] = True

    def layout(perfect: bool) -> dict:
        acc = {"a": PixelAP(), "b": PixelAP()}
        for acc_ in acc.values():
            acc_.add(mask * 0.9 if perfect else rng.random((20, 20)), mask)
        return acc

    same = [layout(True) for _ in range(4)]
    assert interval(bootstrap_mean_ap(same, n_boot=200)) == pytest.approx([1.0, 1.0])
    mixed = [layout(True), layout(False), layout(True), layout(False)]
    lo, hi = interval(bootstrap_mean_ap(mixed, n_boot=500))
    pooled = PixelAP()
    for acc in mixed:
        pooled.pos += acc["a"].pos
        pooled.neg += acc["a"].neg
    assert lo < 0.5 < pooled.ap() < hi <= 1.0
    # one seed, the same resamples: a statistic minus itself is exactly zero
    assert np.all(bootstrap_mean_ap(mixed, n_boot=50, seed=3) - bootstrap_mean_ap(mixed, n_boot=50, seed=3) == 0)


def test_recolour_keeps_the_pattern_and_takes_the_farthest_plausible_colour():
    import cv2

    from tasks.recolour import PLAUSIBLE, other_colour, tinted
    from tasks.objects import OBJECT_NAMES

    assert set(OBJECT_NAMES) <= set(PLAUSIBLE)
    assert other_colour("apple", (0.45, 0.72, 0.2)) != (0.45, 0.72, 0.2)  # a green apple turns another colour
    assert other_colour("mug", (0.92, 0.92, 0.9)) == (0.15, 0.15, 0.15)  # a white mug: the black one
    with pytest.raises(KeyError, match="PLAUSIBLE"):
        other_colour("teapot", (0.5, 0.5, 0.5))
    rng = np.random.default_rng(0)
    red = np.zeros((32, 32, 4), np.uint8)
    red[..., 0] = rng.integers(120, 230, (32, 32))  # a red with a pattern in it
    red[..., 1:3] = 20
    red[..., 3] = 200
    green = tinted(red, (0.45, 0.72, 0.2))
    assert green.dtype == np.uint8 and np.all(green[..., 3] == 200)
    assert green[..., 1].mean() > green[..., 0].mean() > green[..., 2].mean()
    v_old = cv2.cvtColor(red[..., :3], cv2.COLOR_RGB2HSV)[..., 2].astype(float).ravel()
    v_new = cv2.cvtColor(green[..., :3], cv2.COLOR_RGB2HSV)[..., 2].astype(float).ravel()
    assert np.corrcoef(v_old, v_new)[0, 1] > 0.95  # the texture's pattern survives


# ----------------------------------------------------------------------------------- shipped weights
def test_shipped_weights_load_small_and_cache_every_phrase():
    assert WEIGHTS_PATH.exists(), "train with `hideseek train relevancy` (README: Learned relevancy)"
    assert WEIGHTS_PATH.stat().st_size <= 20 * 1024 * 1024
    model, cache, meta = load_weights()
    assert set(P.all_phrases()) <= set(cache)
    assert meta["train_layout_seeds"][0] >= 1000  # evaluation kitchens are 0..999
    b = get_backend("learned")
    rgb = np.zeros((480, 640, 3), np.uint8)
    out = b.relevancy(rgb, ["apple", "mug", "fork", "bread"])
    assert out.shape == (4, 480, 640) and out.min() >= 0 and out.max() <= 1


def test_heldout_phrases_never_trained():
    trained = {p for v in P.TRAIN.values() for p in v}
    held = {p for v in P.HELDOUT.values() for p in v}
    assert not trained & held
    assert {"cellphone", "the red fruit", "my keys"} <= held
    assert not set(P.ABSENT) & (trained | held | set(P.DISTRACTORS))


# ----------------------------------------------------------------------------------- rendered views
# Layout seed 0 is held out (training used 1000+). Apple and mug in plain sight on the table.
SIM_PLACEMENT = {"apple": {"receptacle": "table_0", "local": [0.0, -0.12]},
                 "mug": {"receptacle": "table_0", "local": [0.05, 0.15]}}
MIN_AP = {"apple": 0.8, "mug": 0.8}  # measured 0.98 and 0.99 (6 views, 2026-12)


@pytest.fixture(scope="module")
def table_views(camera_env):
    from tasks.camera import capture_view
    from tasks.staging import aim_head

    env = camera_env
    env.reset(seed=0, options={"layout_seed": 0, "placement": SIM_PLACEMENT})
    u = env.unwrapped
    table = u.receptacle("table_0").box
    views = []
    for ang in (-0.6, 0.0, 0.7):
        for dist in (1.1, 1.5):
            xy = table.center[:2] + dist * np.array([np.cos(ang + np.pi / 2), np.sin(ang + np.pi / 2)])
            if not u.floorplan.is_free(xy):
                xy = table.center[:2] - dist * np.array([np.cos(ang + np.pi / 2), np.sin(ang + np.pi / 2)])
            if not u.floorplan.is_free(xy):
                continue
            yaw = float(np.arctan2(*(table.center[:2] - xy)[::-1]))
            aim_head(env, float(xy[0]), float(xy[1]), yaw, table.center + [0, 0, 0.2], torso=0.3)
            views.append(capture_view(env))
    env.reset(seed=0, options={"layout_seed": 0})
    assert len(views) >= 3
    return views


@pytest.mark.sim
def test_learned_finds_apple_and_mug_on_heldout_views(table_views):
    from policies.evaluation.relevancy_bench import PixelAP

    b = get_backend("learned")
    acc = {n: PixelAP() for n in MIN_AP}
    for v in table_views:
        maps = b.relevancy(v.rgb, list(MIN_AP))
        for i, n in enumerate(MIN_AP):
            ids = [k for k, lab in v.labels.items() if lab == n]
            acc[n].add(maps[i], np.isin(v.segmentation, ids))
    print({n: round(a.ap(), 3) for n, a in acc.items()}, len(table_views), "views")
    for n, a in acc.items():
        assert a.positives > 100, n
        assert a.ap() >= MIN_AP[n], (n, a.ap())


@pytest.mark.sim
def test_absent_objects_get_low_relevancy_everywhere(table_views):
    b = get_backend("learned")
    for v in table_views:
        maps = b.relevancy(v.rgb, list(P.ABSENT))
        assert np.percentile(maps, 99.9) < 0.3, [float(m.max()) for m in maps]
        assert maps.mean() < 0.05


def test_train_refuses_a_batch_larger_than_the_views_before_it_starts(tmp_path, capsys):
    from scripts.cli import main

    _synthetic_views(tmp_path / "a.h5", n=4, seed=0)
    code = main(["train", "relevancy", "--data", str(tmp_path / "a.h5"), "--out", str(tmp_path / "w.pt"),
                 "--batch", "8", "--steps", "1"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "hold 4" in err and "--batch" in err, err
    assert not (tmp_path / "w.pt").exists()


def test_every_category_has_its_own_phrasings():
    """Each label class of the views (the 13 objects, the catalogue's other categories, furniture) is
    trained on phrasings of its own: its query phrase among them, none shared with another class or a
    distractor, and its held-out and validation phrasings never trained."""
    from policies.datasets.views import class_names
    from policies.evaluation.relevancy_bench import query_phrase

    classes = class_names()[1:]
    assert set(classes) == set(P.TRAIN)
    owner: dict[str, str] = {}
    for c in classes:
        assert query_phrase(c) in P.TRAIN[c], c
        for p in P.TRAIN[c]:
            assert owner.setdefault(p, c) == c, (p, c, owner[p])
    assert not set(owner) & set(P.DISTRACTORS)
    for d in (P.HELDOUT, P.VALIDATION):
        assert not {p for v in d.values() for p in v} & set(owner)


def test_groundtruth_names_a_distractor_by_its_category():
    from perception.relevancy.groundtruth import normalize_label

    assert normalize_label("clutter_3_cutting_board") == normalize_label("cutting board") == "cutting board"
    assert normalize_label("clutter_12_can") == "can" and normalize_label("Apple_0") == "apple"


def test_the_object_list_is_the_tasks_and_new_held_out_phrasings_point_home():
    """phrases.OBJECTS is the tasks' 13 objects; each held-out phrasing of a category added with the
    catalogue is nearest (in the cached MiniLM embeddings) to a trained phrasing of its own class, and
    is not a near copy of one (cosine under 0.9)."""
    from tasks.objects import OBJECT_NAMES

    assert P.OBJECTS == tuple(OBJECT_NAMES)
    _, cache, _ = load_weights()
    train = [(c, p) for c, v in P.TRAIN.items() for p in v]
    E = np.stack([cache[p] for _, p in train])
    E /= np.linalg.norm(E, axis=1, keepdims=True)
    for c, held in P.HELDOUT.items():
        if c in P.OBJECTS:
            continue  # the objects' held-out phrasings are the issue's, some hard on purpose ("tuber")
        for p in held:
            e = cache[p] / np.linalg.norm(cache[p])
            sims = E @ e
            assert train[int(sims.argmax())][0] == c, (c, p, train[int(sims.argmax())])
            assert sims.max() < 0.9, (c, p, float(sims.max()))


def test_bench_fit_pools_each_category_over_the_views(tmp_path, capsys):
    """`bench fit` scores the views of views files (no simulator): each category's pooled pixel AP is
    the one PixelAP gives over the same views; furniture apart; a missing file is one line."""
    from policies.evaluation.fit_bench import views_fit
    from policies.evaluation.relevancy_bench import PixelAP
    from scripts.cli import main

    torch.manual_seed(0)
    rgb, lab = _synthetic_views(tmp_path / "v.h5", n=6)
    path = save_weights(tmp_path / "w.pt", RelevancyNet(**TINY).eval(), _fake_text(["apple", "mug"]),
                        {"vocabulary": ["apple", "mug"]})
    b = LearnedRelevancy(weights=path, input_size=(80, 64), crops=None)
    res = views_fit(b, [tmp_path / "v.h5"], views=10)
    assert res["views"] == 6 and res["categories"] == 2 and res["furniture_mean_ap"] is None
    for k, name in ((1, "apple"), (2, "mug")):
        acc = PixelAP()
        for im, lb in zip(rgb, lab):
            acc.add(b.relevancy(im, [name])[0], lb == k)
        assert res["per_class"][name] == pytest.approx(acc.ap(), abs=1e-4)
    assert res["objects_mean_ap"] == pytest.approx(np.mean(list(res["per_class"].values())), abs=1e-4)
    for k, name in ((1, "apple"), (2, "mug")):  # the share of the views showing it whose map peaks on it
        shown = [(im, lb) for im, lb in zip(rgb, lab) if (lb == k).any()]
        on = sum(bool((lb == k).flat[int(np.argmax(b.relevancy(im, [name])[0]))]) for im, lb in shown)
        assert res["views_showing"][name] == len(shown) and res["peak_on_class"][name] == pytest.approx(on / len(shown), abs=1e-4)
    sizes = {b["pixels_from"]: b["views"] for b in res["objects_peak_by_size"]}
    disc = [int((lb == 1).sum()) for lb in lab if (lb == 1).any()]  # discs of 25-64 px, boxes of 80 less the overlap
    assert sum(sizes.values()) == sum(res["views_showing"].values()) and sizes[1] >= sum(n < 64 for n in disc)
    assert views_fit(b, [tmp_path / "v.h5"], views=3, seed=1)["views"] == 3
    assert main(["bench", "fit", "--data", str(tmp_path / "nope.h5")]) == 2
    assert "no views file" in capsys.readouterr().err
    assert main(["bench", "fit", "--data", str(tmp_path / "v.h5"), "--views", "0"]) == 2


def test_the_benches_hand_a_backend_its_view(tmp_path):
    """`bench fit` and the speed bench pass the view (its depth and camera) beside the RGB, as the
    loop does, so a backend that reads the depth is measured as it runs."""
    from policies.datasets.schema import ViewSample, ViewsWriter
    from policies.evaluation.fit_bench import views_fit
    from policies.evaluation.relevancy_bench import speed

    class NearIsApple:  # relevancy 1 where the depth is under a metre
        name = "near"

        def relevancy(self, rgb, phrases, view=None):
            if view is None or view.depth.shape != rgb.shape[:2]:
                raise ValueError("no view")
            return np.stack([(view.depth < 1.0).astype(np.float32)] * len(phrases))

    rng = np.random.default_rng(0)
    with ViewsWriter(tmp_path / "v.h5", 32, 24, ["other", "apple"], ["apple"], source="test") as w:
        for _ in range(4):
            lab = np.zeros((24, 32), np.uint8)
            y, x = rng.integers(0, 18), rng.integers(0, 26)
            lab[y:y + 6, x:x + 6] = 1
            w.append(ViewSample(rgb=np.full((24, 32, 3), 128, np.uint8), depth=np.where(lab == 1, 0.8, 2.0).astype(np.float32),
                                label=lab, segmentation=lab.astype(np.int32), K=np.eye(3), world_from_camera=np.eye(4),
                                layout_seed=1000, labels={1: "apple"}))
    assert views_fit(NearIsApple(), [tmp_path / "v.h5"])["per_class"]["apple"] == 1.0
    assert speed(NearIsApple(), repeats=1)["ms_per_view_13_phrases_320x240"] >= 0
