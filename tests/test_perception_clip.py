"""`clip` relevancy on a tiny randomly initialised open_clip ViT: shapes, flips, crops, gradients.

Needs the optional extra (open_clip imports torchvision); skipped where it is not installed.
"""
import copy

import numpy as np
import pytest

open_clip = pytest.importorskip("open_clip")
torch = pytest.importorskip("torch")

from perception.relevancy import get_backend  # noqa: E402
from perception.relevancy.clip import ClipRelevancy, ClipWeightsError, crop_boxes, tiny_model  # noqa: E402


@pytest.fixture(scope="module")
def model():
    return tiny_model(seed=0)


def _rgb(H=96, W=128, seed=0):
    return np.random.default_rng(seed).integers(0, 256, (H, W, 3), dtype=np.uint8)


def test_crop_boxes_cover_every_pixel_at_every_scale():
    for H, W in [(480, 640), (120, 160), (97, 131), (64, 64)]:
        boxes = crop_boxes(H, W)
        assert [s for s, _ in boxes] == [int(min(H, W) * f) for f in (1, 2 / 3, 0.5, 0.25)]
        for s, offsets in boxes:
            cover = np.zeros((H, W), int)
            for y, x in offsets:
                assert 0 <= y <= H - s and 0 <= x <= W - s
                cover[y : y + s, x : x + s] += 1
            assert cover.min() >= 1, (H, W, s)
            ys = sorted({y for y, _ in offsets})
            xs = sorted({x for _, x in offsets})
            assert max(np.diff(xs), default=0) <= max(s // 4, 1)  # stride of a quarter crop
            assert max(np.diff(ys), default=0) <= max(s // 4, 1)
            assert xs == sorted(W - s - x for x in xs)  # mirror-symmetric
    # Semantic Abstraction's pass at 640x480: about 300 crops
    assert sum(len(o) for _, o in crop_boxes(480, 640)) == 305


def test_shapes_and_registry(model):
    b = get_backend("clip", model=model)
    assert isinstance(b, ClipRelevancy)
    out = b.relevancy(_rgb(), ["apple", "mug", "fork"])
    assert out.shape == (3, 96, 128) and out.dtype == np.float32 and np.isfinite(out).all()
    np.testing.assert_allclose(out.sum(axis=0), 0.0, atol=1e-5)  # per-label mean subtracted
    assert np.abs(out).max() > 0
    raw = ClipRelevancy(model=model, subtract_mean=False).relevancy(_rgb(), ["apple"])
    assert raw.shape == (1, 96, 128) and raw.min() >= 0  # positive attention only
    one = ClipRelevancy(model=model, distractors=("wall",)).relevancy(_rgb(), ["apple"])
    both = ClipRelevancy(model=model, subtract_mean=False).relevancy(_rgb(), ["apple", "wall"])
    assert one.shape == (1, 96, 128)
    np.testing.assert_allclose(one[0], (both[0] - both[1]) / 2, atol=1e-6)
    assert b.relevancy(_rgb(), []).shape == (0, 96, 128)
    with pytest.raises(ValueError):
        b.relevancy(_rgb().astype(np.float32), ["apple"])


def test_flip_equivariance(model):
    b = ClipRelevancy(model=model, flip=True, jitter=1, subtract_mean=False)
    img = _rgb(seed=2)
    r = b.relevancy(img, ["apple"])
    rf = b.relevancy(img[:, ::-1].copy(), ["apple"])
    np.testing.assert_allclose(rf[:, :, ::-1], r, atol=1e-5 * np.abs(r).max() + 1e-7)
    # without flip averaging the random model is not symmetric: the test can fail
    nb = ClipRelevancy(model=model, flip=False, subtract_mean=False)
    r2, rf2 = nb.relevancy(img, ["apple"]), nb.relevancy(img[:, ::-1].copy(), ["apple"])
    assert np.abs(rf2[:, :, ::-1] - r2).max() > 1e-3 * np.abs(r2).max()


def test_relevancy_follows_a_planted_gradient(model, monkeypatch):
    """Stitching: a per-crop scorer that returns each patch's brightness must give back the
    image's planted left-to-right ramp and a planted bright square, through all four scales."""
    b = ClipRelevancy(model=model, subtract_mean=False)
    H, W = 96, 128
    ramp = np.tile(np.linspace(0, 255, W), (H, 1))
    img = np.repeat(ramp[..., None], 3, axis=2).astype(np.uint8)

    def brightness(x, text):  # (n,3,R,R) normalised -> (n,Q,4,4) mean brightness per patch
        g = torch.nn.functional.avg_pool2d(x.mean(dim=1, keepdim=True), x.shape[-1] // 4)
        return (g - g.min()).expand(-1, text.shape[0], -1, -1) + 0 * g.min()

    monkeypatch.setattr(b, "crop_relevancy", brightness)
    r = b.relevancy(img, ["apple"])[0]
    cols = r.mean(axis=0)
    assert np.corrcoef(cols, np.arange(W))[0, 1] > 0.95
    square = np.zeros((H, W, 3), np.uint8)
    square[30:60, 80:110] = 255
    r = b.relevancy(square, ["apple"])[0]
    y, x = np.unravel_index(np.argmax(r), r.shape)
    assert 30 <= y < 60 and 80 <= x < 110
    assert r[30:60, 80:110].mean() > 2 * r[:, :40].mean()


def test_gradient_weighted_attention_is_the_first_order_effect(model):
    """Chefer relevance of patch j (without the positive clamp) is the derivative of the logit
    along the class token's attention to j: check it against a finite difference."""
    b = ClipRelevancy(model=copy.deepcopy(model).double(), positive_only=False)
    R = b.input_size
    x = torch.randn(2, 3, R, R, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    with torch.no_grad():
        tok = b.tokenizer(["a photo of an apple."])
        text = b.model.encode_text(tok)
        text = text / text.norm(dim=-1, keepdim=True)
    rel = b.crop_relevancy(x, text)[:, 0].reshape(2, -1)  # (n, patches)
    heads = b.model.visual.transformer.resblocks[-1].attn.num_heads

    def logit(edit=None):
        b._edits["probs"] = edit
        try:
            with torch.no_grad():
                f = b.model.encode_image(x)
                f = f / f.norm(dim=-1, keepdim=True)
                return (100.0 * f @ text.T)[:, 0]
        finally:
            b._edits["probs"] = None
            b._probs.clear()

    base = logit()
    eps = 1e-5
    for j in [0, 5, 15]:
        def bump(p, j=j):
            p = p.clone()
            p[:, :, 0, j + 1] *= 1 + eps
            return p
        fd = (logit(bump) - base) / eps  # = sum_h A_h0j dlogit/dA_h0j
        np.testing.assert_allclose((fd / heads).numpy(), rel[:, j].numpy(), rtol=1e-3, atol=1e-9)


def test_missing_weights_say_how_to_provide_them(tmp_path, monkeypatch):
    monkeypatch.delenv("HIDESEEK_CLIP_CHECKPOINT", raising=False)
    with pytest.raises(ClipWeightsError, match="HIDESEEK_CLIP_CHECKPOINT") as e:
        ClipRelevancy("ViT-B-32", checkpoint=tmp_path / "nope.pt")
    assert "checkpoint" in str(e.value) and "random_weights" in str(e.value)
    with pytest.raises(ClipWeightsError):
        ClipRelevancy("ViT-B-32", pretrained=None)
    bad = tmp_path / "junk.pt"
    bad.write_bytes(b"not a checkpoint")
    monkeypatch.setenv("HIDESEEK_CLIP_CHECKPOINT", str(bad))
    with pytest.raises(ClipWeightsError, match="junk.pt"):
        ClipRelevancy("ViT-B-32")
