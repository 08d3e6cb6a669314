"""The `pretrained` relevancy backend (NanoDet's backbone, a decoder, the learned phrase side), the
household's exemplars and their matching (no simulator)."""
from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from perception.exemplars import Exemplar, ExemplarSet, beside  # noqa: E402
from perception.relevancy import available, get_backend  # noqa: E402
from perception.relevancy.learned import load_weights, save_weights  # noqa: E402
from perception.relevancy.matching import (HUE_BINS, SAT_BINS, Fusion, colour_evidence, colour_model,  # noqa: E402
                                           fit_fusion, phrase_labels, prototypes, similarity)
from perception.relevancy.pretrained import PretrainedRelevancy, PretrainedRelevancyNet  # noqa: E402


def _fake_text(phrases):
    rng = np.random.default_rng(0)
    return {p: (lambda v: v / np.linalg.norm(v))(rng.standard_normal(384).astype(np.float32)) for p in phrases}


@pytest.fixture(scope="module")
def net():
    torch.manual_seed(0)
    return PretrainedRelevancyNet(decoder=16, embed=8).eval()


def _scene(seed=0, H=96, W=128):
    """A grey table with a red-and-white striped object (the one to find) and a blue box."""
    rng = np.random.default_rng(seed)
    rgb = np.full((H, W, 3), 150, np.uint8) + rng.integers(0, 10, (H, W, 3), dtype=np.uint8)
    y, x = int(rng.integers(10, H - 40)), int(rng.integers(10, W - 40))
    obj = np.zeros((H, W), bool)
    obj[y:y + 28, x:x + 28] = True
    stripes = (np.arange(W)[None, :] // 4) % 2 == 0
    rgb[obj & stripes] = (220, 30, 30)
    rgb[obj & ~stripes] = (250, 250, 250)
    by, bx = (y + 40) % (H - 20), (x + 50) % (W - 20)
    rgb[by:by + 16, bx:bx + 16] = (30, 60, 200)
    return rgb, obj


def test_pretrained_is_registered():
    assert "pretrained" in available()


def test_network_shapes_and_what_it_stores(net):
    x = torch.randn(2, 3, 100, 130)
    emb = net.pixel_features(x)
    assert emb.shape == (2, 25, 33, 8)  # stride 4, the unpadded size rounded up
    stored = net.stored_state()
    assert stored and not any(k.startswith("backbone.") for k in stored)  # a frozen backbone is the shipped file
    assert not any(p.requires_grad for p in net.backbone.parameters())
    assert net.config["backbone_sha256"] and net.config["arch"] == "pretrained"


def test_random_init_control_draws_the_backbone_afresh(net):
    torch.manual_seed(1)
    frozen = PretrainedRelevancyNet(decoder=16, embed=8, pretrained=False)
    assert not frozen.finetune and not any(p.requires_grad for p in frozen.backbone.parameters())
    assert any(k.startswith("backbone.") for k in frozen.stored_state())  # random features: stored
    assert len(frozen.trainable_groups(0.1)) == 1
    ctl = PretrainedRelevancyNet(decoder=16, embed=8, pretrained=False, finetune=True)
    assert ctl.finetune and all(p.requires_grad for p in ctl.backbone.parameters())
    a = dict(net.backbone.named_parameters())
    b = dict(ctl.backbone.named_parameters())
    assert a.keys() == b.keys()
    assert all(not torch.equal(a[k], b[k]) for k in a if a[k].dim() == 4)
    assert any(k.startswith("backbone.") for k in ctl.stored_state())  # its backbone is its own: stored
    groups = ctl.trainable_groups(0.1)
    assert [g["lr_scale"] for g in groups] == [1.0, 0.1]


def test_weights_round_trip_and_backend_maps(net, tmp_path):
    path = save_weights(tmp_path / "p.pt", net, _fake_text(["apple", "mug"]), {"input_size": [128, 96]})
    m2, _, _ = load_weights(path)
    assert isinstance(m2, PretrainedRelevancyNet)
    rgb, _ = _scene()
    b = PretrainedRelevancy(weights=path, input_size=(128, 96), crops=None)
    out = b.relevancy(rgb, ["apple", "mug"])
    assert out.shape == (2, 96, 128) and np.all((out >= 0) & (out <= 1))
    ref = PretrainedRelevancy(model=net, input_size=(128, 96), text_cache=_fake_text(["apple", "mug"])).relevancy(
        rgb, ["apple", "mug"])
    assert np.abs(out - ref).max() < 2e-2  # fp16 storage of the decoder


def test_backend_refuses_the_scratch_networks_weights(tmp_path):
    from perception.relevancy.learned import RelevancyNet

    path = save_weights(tmp_path / "s.pt", RelevancyNet(widths=(8, 8, 16, 16, 16), decoder=8, embed=8,
                                                        depth=(1, 1, 1, 1)), _fake_text(["apple"]))
    with pytest.raises(ValueError, match="not the pretrained"):
        PretrainedRelevancy(weights=path, crops=None)


def test_backbone_file_of_another_conversion_is_refused(net, tmp_path):
    cfg = dict(net.config, backbone_sha256="0" * 64)
    with pytest.raises(ValueError, match="SHA-256"):
        PretrainedRelevancyNet(**{k: v for k, v in cfg.items() if k != "arch"})


def test_prototypes_and_similarity():
    feats = torch.zeros(1, 4, 4, 3)
    feats[..., 0] = 1.0
    feats[0, 1:3, 1:3] = torch.tensor([0.0, 1.0, 0.0])  # the object's cells
    mask = torch.zeros(1, 16, 16, dtype=torch.bool)
    mask[0, 4:12, 4:12] = True
    p = prototypes(feats, mask)
    assert torch.allclose(p, torch.tensor([[0.0, 1.0, 0.0]]), atol=1e-6)
    sim = similarity(feats, p)
    assert sim.shape == (1, 4, 4)
    assert torch.allclose(sim[0, 1:3, 1:3], torch.ones(2, 2)) and float(sim[0, 0, 0]) == pytest.approx(0.0)
    tiny = torch.zeros(1, 16, 16, dtype=torch.bool)
    tiny[0, 5, 5] = True  # covers no cell by MIN_COVER: the best-covered one stands in
    assert torch.allclose(prototypes(feats, tiny), p, atol=1e-6)


def test_contrast_discounts_what_looks_like_the_photographs_background():
    from perception.relevancy.matching import contrast

    feats = torch.zeros(1, 1, 3, 3)
    feats[0, 0, 0] = torch.tensor([1.0, 0.0, 0.0])  # the object
    feats[0, 0, 1] = torch.tensor([0.7, 0.7, 0.0])  # half object, half the studio's grey
    feats[0, 0, 2] = torch.tensor([0.0, 1.0, 0.0])  # the grey itself
    obj, grey = torch.tensor([[0.8, 0.6, 0.0]]), torch.tensor([[0.0, 1.0, 0.0]])
    obj = obj / obj.norm()
    plain = similarity(feats, obj)[0, 0]
    assert plain[1] > plain[0]  # alone, the mixed cell wins
    c = contrast(feats, obj, grey)[0, 0]
    assert c[0] > c[1] > c[2]


def test_fusion_learns_to_trust_the_score_that_predicts():
    rng = np.random.default_rng(0)
    y = rng.random(20000) < 0.05
    cat = rng.standard_normal(20000)  # uninformative
    sim = np.where(y, 0.8, 0.3) + 0.05 * rng.standard_normal(20000)
    colour = rng.random(20000)  # uninformative
    fusion, summary = fit_fusion(cat, sim, colour, y)
    assert fusion.b > 5 * abs(fusion.a) and fusion.b > 5 * abs(fusion.d)
    assert summary["ap_similarity"] > 0.9 and summary["ap_category"] < 0.2 and summary["ap_fused"] > 0.9
    assert summary["ap_colour"] < 0.2
    with pytest.raises(ValueError):
        fit_fusion(cat, sim, colour, np.zeros_like(y))
    assert Fusion().to_json() == {"a": 1.0, "b": 0.0, "c": 0.0, "d": 0.0}
    # a fusion fitted before the colour term (no `d` in the weights' metadata) ignores the colour
    old = Fusion(**{"a": 2.0, "b": 1.0, "c": 0.5})
    t = torch.ones(1, 2, 2)
    assert torch.equal(old.logits(t, t, 100 * t), old.logits(t, t))


def test_colour_evidence_finds_the_exemplars_colour_rare_in_the_view():
    """Histogram backprojection: the pixels of the enrolled object's colour score above the view's
    other colours, most of all above a colour the view is full of even when the object has some."""
    ex = np.zeros((40, 40, 3), np.uint8)
    ex[:] = (200, 40, 40)  # a red object ...
    ex[30:] = (128, 128, 128)  # ... on a grey table, its mask the red part
    mask = np.zeros((40, 40), bool)
    mask[:30] = True
    model = colour_model([ex], [mask])
    assert model.shape == (HUE_BINS, SAT_BINS) and model.sum() == pytest.approx(1.0)
    view = np.zeros((60, 80, 3), np.uint8)
    view[:] = (40, 160, 40)  # a green kitchen
    view[20:30, 30:40] = (200, 40, 40)  # the red object
    ev = colour_evidence(view, model)
    assert ev.shape == (60, 80) and ev.min() >= 0
    assert ev[25, 35] > 1.0 and ev[5, 5] == pytest.approx(0.0, abs=1e-6)
    with pytest.raises(ValueError, match="masked pixels"):
        colour_model([ex], [np.zeros_like(mask)])


def test_phrase_labels_name_enrolled_objects_by_label_or_phrasing():
    labels = phrase_labels(["Keys ", "a set of keys", "mug", "wallet"], ["keys", "wallet"],
                           {"keys": ["a set of keys"]})
    assert labels == ["keys", "keys", None, "wallet"]


def test_exemplars_round_trip_beside_the_memory(tmp_path):
    rgb, obj = _scene()
    s = ExemplarSet()
    s.add("Keys", [Exemplar(rgb, obj, "keys_steel"), Exemplar(rgb[::-1].copy(), obj[::-1].copy(), "keys_steel")])
    folder = beside(tmp_path / "kitchen0.sqlite")
    assert folder.name == "kitchen0.enroll"
    s.save(folder)
    back = ExemplarSet.load(folder)
    assert back.labels == ["keys"] and back.summary() == {"keys": {"views": 2, "sources": ["keys_steel"]}}
    assert np.array_equal(back.views["keys"][1].rgb, rgb[::-1]) and np.array_equal(back.views["keys"][0].mask, obj)
    with pytest.raises(FileNotFoundError, match="hideseek enroll"):
        ExemplarSet.load(tmp_path / "nowhere")
    with pytest.raises(ValueError, match="mask"):
        Exemplar(rgb, np.zeros(rgb.shape[:2], bool))
    with pytest.raises(ValueError, match="HxWx3"):
        Exemplar(rgb[..., 0], obj)


def test_enrolled_object_is_found_by_its_exemplars(net):
    """With a fusion that trusts the similarity, the enrolled object's pixels outscore the rest of a
    new view of it; without a fusion enrolling is refused; enrolling nothing restores the category."""
    b = PretrainedRelevancy(model=net, input_size=(128, 96), text_cache=_fake_text(["keys"]))
    ex_rgb, ex_mask = _scene(seed=1)
    s = ExemplarSet()
    s.add("keys", [Exemplar(ex_rgb, ex_mask, "test")])
    with pytest.raises(ValueError, match="fusion"):
        b.enroll(s)
    b.enroll(s, fusion=Fusion(a=0.0, b=20.0, c=0.0))
    assert b.enrolled == {"keys": {"views": 1, "sources": ["test"]}}
    rgb, obj = _scene(seed=2)
    rel = b.relevancy(rgb, ["keys"])[0]
    assert rel[obj].mean() > 2 * rel[~obj].mean()
    b.enroll(s, fusion=Fusion(a=0.0, b=0.0, c=-3.0, d=4.0))  # colour alone: the red stripes, not the blue box
    rel = b.relevancy(rgb, ["keys"])[0]
    red = obj & (rgb[..., 0] > 200) & (rgb[..., 1] < 100)
    box = (rgb[..., 2] > 180) & (rgb[..., 0] < 60)
    assert rel[red].mean() > 0.5 > 0.1 > rel[box].mean()
    b.enroll(None)
    assert b.enrolled == {} and not b._protos and not b._colours


def test_fusion_pixels_label_the_output_grid_and_weights_carry_the_fit(net, tmp_path):
    """`train fusion`'s samples: one logit, similarity and label per output cell and enrolled object;
    the weights copy with the fitted fusion enrols without being handed one."""
    from perception.relevancy.pretrained import fusion_pixels, with_fusion

    path = save_weights(tmp_path / "p.pt", net, _fake_text(["keys", "mug"]))
    b = PretrainedRelevancy(weights=path, input_size=(128, 96), crops=None)
    ex_rgb, ex_mask = _scene(seed=1)
    s = ExemplarSet()
    s.add("keys", [Exemplar(ex_rgb, ex_mask, "test")])
    s.add("mug", [Exemplar(ex_rgb[::-1].copy(), ex_mask[::-1].copy(), "test")])
    b.enroll(s, fusion=Fusion())
    rgb, obj = _scene(seed=2)
    label = obj.astype(np.int32)  # class 1: keys; no mug in the view
    logit, sim, colour, pos = fusion_pixels(b, rgb, label, ["other", "keys", "mug"], ["keys", "mug"])
    assert logit.shape == sim.shape == colour.shape == pos.shape == (2 * 24 * 32,)
    assert np.isfinite(colour).all() and colour.min() >= 0
    assert pos[:768].sum() == pytest.approx(obj.sum() / 16, rel=0.3) and not pos[768:].any()
    with pytest.raises(ValueError, match="not enrolled"):
        b.category_and_similarity(rgb, ["wallet"])
    out = with_fusion(path, tmp_path / "f.pt", Fusion(0.5, 3.0, -1.0), {"kitchens": [1000]})
    b2 = PretrainedRelevancy(weights=out, input_size=(128, 96), crops=None, exemplars=s)
    assert b2.fusion == Fusion(0.5, 3.0, -1.0) and set(b2.enrolled) == {"keys", "mug"}
    with pytest.raises(ValueError, match="not a pretrained"):
        from perception.relevancy.learned import RelevancyNet

        with_fusion(save_weights(tmp_path / "s.pt", RelevancyNet(widths=(8, 8, 16, 16, 16), decoder=8, embed=8,
                                                                 depth=(1, 1, 1, 1)), {}), tmp_path / "x.pt", Fusion(), {})


def test_enrolled_objects_take_the_thresholds_chosen_with_enrollment(net, tmp_path):
    """`bench verify --enroll N --calibrate` writes thresholds for enrolled searches beside the
    category ones: an enrolled object takes its enrolled pair, every other object its category pair
    (the weights', else perception.verify's table), and forgetting the exemplars restores them."""
    from perception.relevancy.learned import calibrate_weights
    from perception.relevancy.pretrained import with_fusion
    from perception.verify import EVIDENCE_RULE, detection_threshold, evidence_rule, verify_threshold

    path = with_fusion(save_weights(tmp_path / "p.pt", net, _fake_text(["keys", "mug"])), tmp_path / "f.pt",
                       Fusion(), {})
    cat = calibrate_weights(path, tmp_path / "c.pt", {"keys": 0.6, "mug": 0.5}, {"keys": 0.3, "mug": 0.2},
                            {"crops": None})
    both = calibrate_weights(cat, tmp_path / "e.pt", {"keys": 0.9}, {"keys": 0.15}, {"crops": None, "enroll": 8},
                             enrolled=True, evidence_rule="geometric")
    with pytest.raises(ValueError, match="enrolled thresholds only"):
        calibrate_weights(cat, tmp_path / "r.pt", {"keys": 0.9}, {"keys": 0.15}, {}, evidence_rule="geometric")
    assert load_weights(both)[2]["thresholds"]["verification"] == {"keys": 0.6, "mug": 0.5}
    b = PretrainedRelevancy(weights=both, input_size=(128, 96), crops=None)
    assert verify_threshold(b, "keys") == 0.6 and detection_threshold(b, "keys") == 0.3
    ex_rgb, ex_mask = _scene(seed=1)
    s = ExemplarSet()
    s.add("keys", [Exemplar(ex_rgb, ex_mask, "test")])
    b.enroll(s)
    assert verify_threshold(b, "keys") == 0.9 and detection_threshold(b, "keys") == 0.15
    assert verify_threshold(b, "mug") == 0.5 and detection_threshold(b, "mug") == 0.2  # not enrolled
    assert verify_threshold(b, "apple") == verify_threshold("pretrained", "apple")  # in neither: the table
    assert evidence_rule(b, "keys") == "geometric" and evidence_rule(b, "mug") == EVIDENCE_RULE  # the pair's rule
    b.enroll(None)
    assert verify_threshold(b, "keys") == 0.6 and evidence_rule(b, "keys") == EVIDENCE_RULE
    with pytest.raises(ValueError, match="crop classifier"):  # chosen with no crop classifier, loaded with one
        PretrainedRelevancy(weights=calibrate_weights(path, tmp_path / "x.pt", {"keys": 0.9}, {"keys": 0.1},
                                                      {"crops": {"path": "c.pt", "sha256": "0" * 64}}, enrolled=True),
                            input_size=(128, 96), crops=None)
