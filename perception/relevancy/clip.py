"""`clip` relevancy: Semantic Abstraction's multi-scale relevancy on an open_clip ViT.

Per crop, the relevancy of each image patch to a phrase is Chefer et al.'s gradient-weighted
attention from the last attention block: mean over heads of clamp(dlogit/dA * A, 0), read off
the class token's row (R = I + cam, R[0, 1:]). The image is covered by square crops at 1, 2/3,
1/2 and 1/4 of its shorter side with a stride of a quarter crop; each crop's patch map is
resized back onto its pixels, averaged over the crops of a scale and then over scales.
Horizontally flipped crops (and optional colour-jittered copies of the image) are averaged in;
each phrase's map has the mean of all phrases' maps (and of any distractor labels) subtracted.

Needs the optional extra `clip` (open_clip_torch, which imports torchvision). Pretrained weights
come from a local checkpoint path or open_clip's own download; without them the error says how
to provide them. On a CPU the ViT-B/32 pass is slow (minutes per view): it is a GPU backend.
"""
from __future__ import annotations

import math
import os
import time
import warnings
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from perception.relevancy import check_output, register

if TYPE_CHECKING:
    from perception.camera import View

# Semantic Abstraction used "a render of a {} in a game engine." for its simulator renders.
DEFAULT_PROMPTS: tuple[str, ...] = ("a render of a {} in a game engine.",)
SCALES: tuple[float, ...] = (1.0, 2.0 / 3.0, 0.5, 0.25)
CHECKPOINT_ENV = "HIDESEEK_CLIP_CHECKPOINT"
_OPENAI_MEAN = (0.48145466, 0.4578275, 0.40821073)
_OPENAI_STD = (0.26862954, 0.26130258, 0.27577711)


class ClipWeightsError(RuntimeError):
    """No CLIP weights could be loaded; the message says how to provide them."""


def _weights_help(model_name: str, pretrained: str | None, why: str) -> str:
    return (
        f"no pretrained CLIP weights for {model_name!r} (tried pretrained={pretrained!r}: {why}). "
        "Provide them one of these ways: "
        f"(1) a local checkpoint: get_backend('clip', checkpoint=PATH), or set {CHECKPOINT_ENV}=PATH "
        "(the command line's --clip-checkpoint PATH). PATH is an open_clip state dict "
        "(e.g. open_clip_model.safetensors from the Hugging Face repo "
        "timm/vit_base_patch32_clip_224.openai, fetched on a machine with network access with "
        "`huggingface-cli download timm/vit_base_patch32_clip_224.openai open_clip_model.safetensors "
        "--local-dir clip-weights`) or OpenAI's original ViT-B-32.pt; "
        "(2) network access, so that open_clip downloads pretrained='openai' itself (cache: "
        "~/.cache/huggingface); "
        "(3) random_weights=True, for timing and plumbing checks only: the maps mean nothing."
    )


def _import_open_clip():
    try:
        import open_clip  # noqa: F401  (imports torchvision, which must match the torch build)
    except Exception as exc:  # ImportError, or torchvision failing beside this torch
        raise ImportError(
            "the clip relevancy backend needs open_clip: pip install -e '.[clip]' "
            "(open_clip_torch; it imports torchvision, whose build must match torch's, e.g. "
            f"torch==2.14.1 with torchvision==0.29.1). Import failed with: {exc!r}"
        ) from exc
    return open_clip


# --- crops ----------------------------------------------------------------------------------
def _positions(length: int, size: int, stride: int) -> list[int]:
    """Crop offsets along one axis: spaced at most `stride` apart, first at 0, last flush with
    the far edge, and mirror-symmetric (so that a flipped image gets the mirrored crops)."""
    if size >= length:
        return [0]
    span = length - size
    n = math.ceil(span / stride) + 1
    while True:
        half = [math.floor(i * span / (n - 1) + 0.5) for i in range((n + 1) // 2)]
        pos = sorted(set(half) | {span - p for p in half})
        if max(b - a for a, b in zip(pos, pos[1:])) <= stride:
            return pos
        n += 1


def crop_boxes(
    height: int, width: int, scales: Sequence[float] = SCALES, stride_fraction: float = 0.25
) -> list[tuple[int, list[tuple[int, int]]]]:
    """[(crop size, [(y, x), ...]), ...] per scale: square crops of scale * min(H, W) pixels,
    stride a `stride_fraction` of the crop; every pixel is covered at every scale."""
    short = min(height, width)
    out = []
    for sc in scales:
        s = max(int(short * sc), 1)
        stride = max(int(s * stride_fraction), 1)
        ys, xs = _positions(height, s, stride), _positions(width, s, stride)
        out.append((s, [(y, x) for y in ys for x in xs]))
    return out


# --- attention probe --------------------------------------------------------------------------
def _install_probe(block: Any, store: list, first: bool, edits: dict | None = None) -> None:
    """Replace `block.attention` by an explicit softmax attention that records its probabilities.

    The first probed block makes its probabilities a leaf that requires grad, so autograd records
    only what comes after it (the model's parameters are frozen): backward passes stay cheap.
    `edits["probs"]`, if set, maps the probabilities before use (tests perturb them with it).
    """
    import torch
    import torch.nn.functional as F

    attn = block.attn
    is_mha = isinstance(attn, torch.nn.MultiheadAttention)
    seq_first = is_mha and not attn.batch_first
    for flag in ("logit_scale", "head_scale"):
        if getattr(attn, flag, None) is not None:
            raise ValueError(f"clip relevancy does not support attention with {flag}")
    for norm in ("ln_q", "ln_k", "ln_inner"):
        if not isinstance(getattr(attn, norm, torch.nn.Identity()), torch.nn.Identity):
            raise ValueError(f"clip relevancy does not support attention with {norm}")
    if getattr(attn, "in_proj_weight", None) is None:
        raise ValueError("clip relevancy needs self-attention with a fused in_proj_weight")

    def attention(q_x, k_x=None, v_x=None, attn_mask=None):
        if k_x is not None or v_x is not None:
            raise ValueError("clip relevancy probes self-attention only")
        x = q_x.transpose(0, 1) if seq_first else q_x
        N, L, C = x.shape
        h = attn.num_heads
        q, k, v = F.linear(x, attn.in_proj_weight, attn.in_proj_bias).chunk(3, dim=-1)
        q, k, v = (t.reshape(N, L, h, C // h).transpose(1, 2) for t in (q, k, v))
        logits = (q * (C // h) ** -0.5) @ k.transpose(-1, -2)
        if attn_mask is not None:
            if attn_mask.dtype == torch.bool:
                logits = logits.masked_fill(~attn_mask, float("-inf"))
            else:
                logits = logits + attn_mask
        probs = logits.softmax(dim=-1)
        if first and not probs.requires_grad:
            probs = probs.detach().requires_grad_(True)
        store.append(probs)
        if edits and edits.get("probs") is not None:
            probs = edits["probs"](probs)
        out = (probs @ v).transpose(1, 2).reshape(N, L, C)
        out = attn.out_proj(out)
        return out.transpose(0, 1) if seq_first else out

    block.attention = attention


def _jitter(img, rng: np.random.Generator, brightness=0.6, contrast=0.6, saturation=0.6, hue=0.1):
    """Colour-jittered copy of a (3, H, W) float image in [0, 1] (Semantic Abstraction's ranges)."""
    import torch

    b = rng.uniform(1 - brightness, 1 + brightness)
    c = rng.uniform(1 - contrast, 1 + contrast)
    s = rng.uniform(1 - saturation, 1 + saturation)
    hshift = rng.uniform(-hue, hue)
    gray_w = torch.tensor([0.299, 0.587, 0.114], dtype=img.dtype)[:, None, None]
    x = (img * b).clamp(0, 1)
    x = ((x - (x * gray_w).sum(0).mean()) * c + (x * gray_w).sum(0).mean()).clamp(0, 1)
    g = (x * gray_w).sum(0, keepdim=True)
    x = ((x - g) * s + g).clamp(0, 1)
    # hue: rotate the chroma plane of YIQ by hshift turns
    yiq = torch.tensor([[0.299, 0.587, 0.114], [0.596, -0.274, -0.322], [0.211, -0.523, 0.312]],
                       dtype=img.dtype)
    th = 2 * math.pi * hshift
    rot = torch.tensor([[1, 0, 0], [0, math.cos(th), -math.sin(th)], [0, math.sin(th), math.cos(th)]],
                       dtype=img.dtype)
    M = torch.linalg.inv(yiq) @ rot @ yiq
    return torch.einsum("ij,jhw->ihw", M, x).clamp(0, 1)


@register("clip")
class ClipRelevancy:
    """Multi-scale gradient-weighted attention relevancy on an open_clip ViT.

    Weights: `checkpoint` (a file; or env HIDESEEK_CLIP_CHECKPOINT), else open_clip's download of
    `pretrained` (default "openai"), else ClipWeightsError. `random_weights=True` builds the
    architecture untrained (timing only). `model`/`tokenizer` take an already-built open_clip
    model (the tests build a tiny one). flip: average horizontally flipped crops; jitter: number
    of colour-jittered copies added; subtract_mean: per-label mean subtraction over the phrases
    and `distractors`; blocks: how many last attention blocks enter the relevance recurrence
    (Semantic Abstraction: 1); batch_size: crops per forward pass.
    """

    name = "clip"

    def __init__(
        self,
        model_name: str = "ViT-B-32",
        checkpoint: str | os.PathLike | None = None,
        pretrained: str | None = "openai",
        random_weights: bool = False,
        model: Any = None,
        tokenizer: Any = None,
        device: str | None = None,
        prompts: Sequence[str] = DEFAULT_PROMPTS,
        scales: Sequence[float] = SCALES,
        stride_fraction: float = 0.25,
        flip: bool = True,
        jitter: int = 0,
        seed: int = 0,
        subtract_mean: bool = True,
        distractors: Sequence[str] = (),
        positive_only: bool = True,
        blocks: int = 1,
        batch_size: int = 32,
        threads: int | None = None,
        quick_gelu: bool = True,
    ):
        open_clip = _import_open_clip()
        import torch

        if threads:
            torch.set_num_threads(int(threads))
        self.device = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
        self.model_name = model_name
        if model is None:
            model = self._load(open_clip, model_name, checkpoint, pretrained, random_weights, quick_gelu)
        self.model = model.to(self.device).eval().requires_grad_(False)
        self.tokenizer = tokenizer or open_clip.get_tokenizer(model_name)
        self.prompts = tuple(prompts)
        if not self.prompts or any("{}" not in p for p in self.prompts):
            raise ValueError("prompts must be templates containing '{}', e.g. 'a photo of a {}.'")
        self.scales = tuple(scales)
        self.stride_fraction = float(stride_fraction)
        self.flip = bool(flip)
        self.jitter = int(jitter)
        self.seed = int(seed)
        self.subtract_mean = bool(subtract_mean)
        self.distractors = tuple(distractors)
        self.positive_only = bool(positive_only)
        self.batch_size = int(batch_size)

        visual = self.model.visual
        blocks_list = getattr(getattr(visual, "transformer", None), "resblocks", None)
        if blocks_list is None:
            raise ValueError(f"clip relevancy needs an open_clip ViT; {model_name!r} has no visual transformer")
        if not 1 <= blocks <= len(blocks_list):
            raise ValueError(f"blocks must be in 1..{len(blocks_list)}")
        self._probs: list = []
        self._edits: dict = {}
        for i, blk in enumerate(list(blocks_list)[-blocks:]):
            _install_probe(blk, self._probs, first=(i == 0), edits=self._edits)
        size = getattr(visual, "image_size", 224)
        self.input_size = int(size[0] if isinstance(size, (tuple, list)) else size)
        cfg = getattr(visual, "preprocess_cfg", None) or {}
        self._mean = torch.tensor(cfg.get("mean", _OPENAI_MEAN), dtype=torch.float32)[:, None, None]
        self._std = torch.tensor(cfg.get("std", _OPENAI_STD), dtype=torch.float32)[:, None, None]
        self._text_cache: dict[str, Any] = {}
        self.last_timing: dict[str, float] = {}

    @staticmethod
    def _load(open_clip, model_name, checkpoint, pretrained, random_weights, quick_gelu):
        checkpoint = checkpoint or os.environ.get(CHECKPOINT_ENV) or None
        if checkpoint is not None:
            path = os.fspath(checkpoint)
            if not os.path.isfile(path):
                raise ClipWeightsError(_weights_help(model_name, path, "no such file"))
            try:
                return open_clip.create_model(model_name, pretrained=path, force_quick_gelu=quick_gelu)
            except Exception as exc:
                try:  # OpenAI's original TorchScript archive
                    return open_clip.load_openai_model(path, device="cpu", jit=False)
                except Exception:
                    raise ClipWeightsError(_weights_help(model_name, path, repr(exc))) from exc
        if random_weights:
            warnings.warn("clip relevancy with random weights: for timing and plumbing checks only")
            return open_clip.create_model(model_name, pretrained=None, force_quick_gelu=quick_gelu)
        if not pretrained:
            raise ClipWeightsError(_weights_help(model_name, pretrained, "no checkpoint and no pretrained tag"))
        try:
            return open_clip.create_model(model_name, pretrained=pretrained)
        except Exception as exc:
            raise ClipWeightsError(_weights_help(model_name, pretrained, repr(exc))) from exc

    # --- text -------------------------------------------------------------------------------
    def text_features(self, phrases: Sequence[str]):
        """(Q, D) unit text embeddings, prompt-ensembled (mean of unit template embeddings)."""
        import torch

        missing = [p for p in phrases if p not in self._text_cache]
        if missing:
            texts = [t.format(p) for p in missing for t in self.prompts]
            with torch.no_grad():
                tok = self.tokenizer(texts).to(self.device)
                f = self.model.encode_text(tok).float()
                f = f / f.norm(dim=-1, keepdim=True)
                f = f.view(len(missing), len(self.prompts), -1).mean(dim=1)
                f = f / f.norm(dim=-1, keepdim=True)
            for p, row in zip(missing, f):
                self._text_cache[p] = row
        return torch.stack([self._text_cache[p] for p in phrases])

    # --- per-crop relevance -----------------------------------------------------------------
    def crop_relevancy(self, x, text):
        """(n, Q, g, g) patch relevance of normalised crops x (n, 3, R, R) to text (Q, D)."""
        import torch

        self._probs.clear()
        with torch.enable_grad():
            feats = self.model.encode_image(x)
            feats = feats / feats.norm(dim=-1, keepdim=True)
            logits = 100.0 * feats @ text.T  # (n, Q), as Semantic Abstraction
            probs = list(self._probs)
            n, _, L, _ = probs[0].shape
            eye = torch.eye(L, dtype=probs[0].dtype, device=x.device).expand(n, L, L)
            out = []
            for q in range(text.shape[0]):
                grads = torch.autograd.grad(logits[:, q].sum(), probs, retain_graph=q < text.shape[0] - 1)
                R = eye
                for A, G in zip(probs, grads):
                    cam = G * A.detach()
                    if self.positive_only:
                        cam = cam.clamp(min=0)
                    R = R + torch.bmm(cam.mean(dim=1), R)
                out.append(R[:, 0, 1:])
        self._probs.clear()
        rel = torch.stack(out, dim=1)  # (n, Q, L-1)
        g = int(round(math.sqrt(rel.shape[-1])))
        if g * g != rel.shape[-1]:
            raise ValueError(f"{rel.shape[-1]} patch tokens do not form a square grid")
        return rel.reshape(n, text.shape[0], g, g)

    # --- multi-scale pass -------------------------------------------------------------------
    def _image_maps(self, img, text):
        """(Q, H, W) multi-scale relevancy of one (3, H, W) float image in [0, 1]."""
        import torch
        import torch.nn.functional as F

        _, H, W = img.shape
        Q = text.shape[0]
        R = self.input_size
        total = torch.zeros((Q, H, W), dtype=torch.float32)
        for s, offsets in crop_boxes(H, W, self.scales, self.stride_fraction):
            acc = torch.zeros((Q, H, W), dtype=torch.float32)
            cnt = torch.zeros((H, W), dtype=torch.float32)
            for b0 in range(0, len(offsets), self.batch_size):
                chunk = offsets[b0 : b0 + self.batch_size]
                crops = torch.stack([img[:, y : y + s, x : x + s] for y, x in chunk])
                crops = F.interpolate(crops, size=(R, R), mode="bilinear", align_corners=False,
                                      antialias=s > R)
                crops = ((crops - self._mean) / self._std).to(self.device)
                rel = self.crop_relevancy(crops, text)
                if self.flip:
                    rel_f = self.crop_relevancy(torch.flip(crops, dims=[-1]), text)
                    rel = 0.5 * (rel + torch.flip(rel_f, dims=[-1]))
                up = F.interpolate(rel.float().cpu(), size=(s, s), mode="bilinear", align_corners=False)
                for (y, x), m in zip(chunk, up):
                    acc[:, y : y + s, x : x + s] += m
                    cnt[y : y + s, x : x + s] += 1
            total += acc / cnt.clamp(min=1)
        return total / len(self.scales)

    def relevancy(
        self, rgb: np.ndarray, phrases: Sequence[str], view: "View | None" = None
    ) -> np.ndarray:
        """float32 (Q, H, W) relevancy of `rgb` (HxWx3 uint8) to each phrase (`view` unused)."""
        import torch

        rgb = np.asarray(rgb)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(f"rgb must be HxWx3 uint8, got {rgb.shape} {rgb.dtype}")
        phrases = list(phrases)
        if not phrases:
            return np.zeros((0,) + rgb.shape[:2], dtype=np.float32)
        t0 = time.perf_counter()
        labels = phrases + [d for d in self.distractors if d not in phrases]
        text = self.text_features(labels)
        img = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1).float() / 255.0
        rng = np.random.default_rng(self.seed)
        images = [img] + [_jitter(img, rng) for _ in range(self.jitter)]
        maps = sum(self._image_maps(im, text) for im in images) / len(images)
        if self.subtract_mean and len(labels) > 1:
            maps = maps - maps.mean(dim=0, keepdim=True)
        out = maps[: len(phrases)].numpy()
        n_crops = sum(len(o) for _, o in crop_boxes(*rgb.shape[:2], self.scales, self.stride_fraction))
        self.last_timing = {
            "seconds": time.perf_counter() - t0,
            "crops": n_crops * len(images) * (2 if self.flip else 1),
        }
        return check_output(out, rgb, phrases)


def bench_clip(
    height: int = 480, width: int = 640, phrases: Sequence[str] = ("apple",), tiny: bool = True,
    max_batches: int | None = None, threads: int | None = None, seed: int = 0,
) -> dict[str, Any]:
    """Time the multi-scale pass on a random image: the tiny test model (tiny=True) or ViT-B-32
    with random weights. max_batches (ViT-B-32) times that many crop batches and extrapolates."""
    import torch

    backend = ClipRelevancy(model=tiny_model(seed=seed), threads=threads) if tiny else \
        ClipRelevancy("ViT-B-32", random_weights=True, threads=threads)
    rgb = np.random.default_rng(seed).integers(0, 256, (height, width, 3), dtype=np.uint8)
    boxes = crop_boxes(height, width, backend.scales, backend.stride_fraction)
    n_crops = sum(len(o) for _, o in boxes) * (2 if backend.flip else 1)
    info: dict[str, Any] = {"model": "tiny" if tiny else "ViT-B-32 (random weights)",
                            "image": [height, width], "phrases": len(phrases), "crops": n_crops,
                            "torch_threads": torch.get_num_threads(), "flip": backend.flip}
    if max_batches is None:
        t = time.perf_counter()
        backend.relevancy(rgb, phrases)
        info["seconds_per_view"] = time.perf_counter() - t
        info["measured"] = "full pass"
        return info
    text = backend.text_features(list(phrases))
    R = backend.input_size
    x = torch.randn(backend.batch_size, 3, R, R)
    backend.crop_relevancy(x[:2], text)  # warm up
    t = time.perf_counter()
    for _ in range(max_batches):
        backend.crop_relevancy(x, text)
    per_crop = (time.perf_counter() - t) / (max_batches * backend.batch_size)
    info["seconds_per_crop"] = per_crop
    info["seconds_per_view"] = per_crop * n_crops
    info["measured"] = f"{max_batches} batches of {backend.batch_size} crops, extrapolated"
    return info


def tiny_model(seed: int = 0, image_size: int = 64, patch_size: int = 16, width: int = 64,
               layers: int = 2, embed_dim: int = 32):
    """A tiny randomly initialised open_clip CLIP (ViT, 4x4 patches at 64 px) for tests and timing."""
    open_clip = _import_open_clip()
    import torch

    torch.manual_seed(seed)
    vision = dict(image_size=image_size, patch_size=patch_size, width=width, layers=layers, head_width=32)
    text = dict(context_length=77, vocab_size=49408, width=width, heads=2, layers=layers)
    try:
        return open_clip.model.CLIP(embed_dim=embed_dim, vision_cfg=vision, text_cfg=text)
    except TypeError:  # older open_clip wanted config objects
        return open_clip.model.CLIP(embed_dim=embed_dim, vision_cfg=open_clip.model.CLIPVisionCfg(**vision),
                                    text_cfg=open_clip.model.CLIPTextCfg(**text))
