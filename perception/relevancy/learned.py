"""`learned` relevancy: an LSeg-style model trained on the kitchen's own rendered views.

A small convolutional encoder-decoder (plain PyTorch) turns the image into per-pixel embeddings at
half the model's input resolution; a phrase becomes an embedding through the packaged sentence
model all-MiniLM-L6-v2 (`perception.text`, frozen, offline) and a learned linear projection.
Relevancy is sigmoid(scale * cos(pixel, phrase) + bias): in [0, 1], independent per phrase, so a
phrase naming nothing in view can be low everywhere.

A phrase the training never used is not sent through the linear projection directly: fitted on a
hundred-odd phrasings, the projection maps the other directions of the 384-d sentence space where it
happens to ("billfold", whose nearest trained phrasing is "wallet", lands nearest "tomato"). Instead
it becomes the softmax(cos / ANCHOR_TEMPERATURE)-weighted mean of the projected trained phrasings
(its neighbours in the sentence model's own space), so it inherits what its neighbours learned;
trained phrasings are used as they are.

The image runs at `input_size` (default INPUT_SIZE, 480x360, larger than the 320x240 it trained
on: small things such as the keys and the fork then cover enough of the stride-2 embeddings to be
told apart) whatever the view's size; the maps are upsampled bilinearly to the view. Inference uses
the network with its batch norms folded into the convolutions (`torch.fx`'s `fuse`) in channels-last
layout: the same maps, in half the time on a CPU. Shipped weights: `perception/relevancy/weights/learned.pt` (state dict,
config, and a cache of phrase embeddings so that known phrases need not load the text model).
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from perception.relevancy import check_output, register
from perception.text import TEXT_DIM, TextEncoder

if TYPE_CHECKING:
    from perception.camera import View
    from perception.relevancy.crops import CropClassifier

WEIGHTS_PATH = Path(__file__).resolve().parent / "weights" / "learned.pt"
WEIGHTS_ENV = "HIDESEEK_LEARNED_WEIGHTS"
FORMAT = "hideseek-learned-relevancy-v1"  # a weights file's "format" field
_MEAN = (0.485, 0.456, 0.406)
_STD = (0.229, 0.224, 0.225)
# Chosen on layouts 0-7 with phrases.VALIDATION (neither trained nor held out): pixel AP 0.590 with
# the projection, 0.654-0.659 anchored at 0.005-0.05 (best 0.02), 0.497 at 0.2 (docs/perception.md).
ANCHOR_TEMPERATURE = 0.02
# (width, height) the image is resized to before the network. Chosen on layouts 0-7 among sizes
# whose 13-phrase relevancy of a 320x240 view takes at most 60 ms on one thread (docs/perception.md).
INPUT_SIZE = (480, 360)


# ---------------------------------------------------------------------------------- image side
def _cbr(cin: int, cout: int, stride: int = 1, k: int = 3) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, k, stride, k // 2, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class _Block(nn.Module):
    """Inverted-residual block (expand 1x1, depthwise 3x3, project 1x1), MobileNetV2-style."""

    def __init__(self, cin: int, cout: int, stride: int = 1, expand: int = 3):
        super().__init__()
        mid = cin * expand
        self.body = nn.Sequential(
            nn.Conv2d(cin, mid, 1, bias=False), nn.BatchNorm2d(mid), nn.ReLU(inplace=True),
            nn.Conv2d(mid, mid, 3, stride, 1, groups=mid, bias=False), nn.BatchNorm2d(mid), nn.ReLU(inplace=True),
            nn.Conv2d(mid, cout, 1, bias=False), nn.BatchNorm2d(cout))
        self.skip = stride == 1 and cin == cout

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.body(x)
        return x + y if self.skip else y


class PhraseSpace(nn.Module):
    """The text side every relevancy network shares, and its logits.

    The text projection maps 384-d sentence embeddings into the image side's embedding space; scale
    and bias turn cosine similarity into a logit. A subclass gives `pixel_features(x)`: (B, 3, H, W)
    ImageNet-normalised images -> (B, H/stride, W/stride, embed), channels last, not yet
    L2-normalised, and sets `stride` and `config` (whose "arch" names it for `build_network`)."""

    stride: int = 2

    def _init_text(self, embed: int) -> None:
        """The text side's parameters; a subclass calls it last, after its image side (the order its
        parameters draw from the random generator, kept since the first weights)."""
        self.text_proj = nn.Linear(TEXT_DIM, embed)
        self.logit_scale = nn.Parameter(torch.tensor(10.0))
        self.logit_bias = nn.Parameter(torch.tensor(-4.0))

    def pixel_features(self, x: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def pixel_embeddings(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 3, H, W) normalised images -> (B, embed, H/stride, W/stride) L2-normalised embeddings."""
        return F.normalize(self.pixel_features(x), dim=-1).permute(0, 3, 1, 2)

    def text_embeddings(self, t: torch.Tensor) -> torch.Tensor:
        """(Q, 384) sentence embeddings -> (Q, embed) L2-normalised."""
        return F.normalize(self.text_proj(t), dim=-1)

    def anchored_text_embeddings(self, t: torch.Tensor, anchors: torch.Tensor, temperature: float) -> torch.Tensor:
        """(Q, 384) sentence embeddings of unseen phrases -> (Q, embed): the softmax(cos / temperature)
        weighted mean of the projected `anchors` (A, 384), the phrasings the model was trained on."""
        w = torch.softmax(t @ anchors.T / temperature, dim=-1)
        return F.normalize(w @ self.text_embeddings(anchors), dim=-1)

    def logits(self, x: torch.Tensor, t: torch.Tensor, projected: bool = False) -> torch.Tensor:
        """(B, Q, H/stride, W/stride) logits of every pixel for every phrase (t: (Q, 384) or (B, Q, 384)
        sentence embeddings, or with `projected` already the model's (Q, embed) text embeddings)."""
        return self.logits_of(self.pixel_features(x), t if projected else self.text_embeddings(t))

    def logits_of(self, feats: torch.Tensor, txt: torch.Tensor) -> torch.Tensor:
        """(B, Q, h, w) logits from `pixel_features` (B, h, w, embed) and the model's text embeddings
        (Q, embed) or (B, Q, embed). The cosine divides the Q dot products by the pixel's norm rather
        than normalising its embed channels first: the same number, a fraction of the memory traffic."""
        norm = torch.linalg.vector_norm(feats, dim=-1).clamp_min(1e-12)[:, None]
        if txt.dim() == 2:
            dots = torch.einsum("bhwc,qc->bqhw", feats, txt)
        else:
            dots = torch.einsum("bhwc,bqc->bqhw", feats, txt)
        return self.logit_scale * (dots / norm) + self.logit_bias

    def inference(self) -> nn.Module:
        """A module computing `pixel_features` for inference on channels-last images (default: this one)."""
        return _PixelFeatures(self)

    def stored_state(self) -> dict[str, torch.Tensor]:
        """The parameters and buffers a weights file holds (default: all of them)."""
        return self.state_dict()

    def load_stored_state(self, state: dict[str, torch.Tensor]) -> None:
        """Load what `stored_state` gave (float32)."""
        self.load_state_dict(state)


class RelevancyNet(PhraseSpace):
    """Encoder (strides 2..32) + FPN-style decoder; per-pixel embeddings of `embed` dims at stride 2,
    trained from scratch on the kitchen's views.

    widths: channels at strides 2, 4, 8, 16, 32. The decoder's 3x3 convolutions stop at stride 4;
    the stride-2 step adds the stem's features through 1x1 convolutions only (cheap at full width).
    """

    stride = 2

    def __init__(self, widths: Sequence[int] = (16, 32, 64, 96, 128), decoder: int = 48, embed: int = 64,
                 depth: Sequence[int] = (1, 2, 2, 2)):
        super().__init__()
        w = list(widths)
        self.config = dict(widths=w, decoder=decoder, embed=embed, depth=list(depth))
        self.stem = nn.Sequential(_cbr(3, w[0], 2), _cbr(w[0], w[0]))
        stages = []
        for i in range(4):
            blocks = [_Block(w[i], w[i + 1], 2)] + [_Block(w[i + 1], w[i + 1]) for _ in range(depth[i] - 1)]
            stages.append(nn.Sequential(*blocks))
        self.stages = nn.ModuleList(stages)
        self.context = nn.Sequential(nn.AdaptiveAvgPool2d(1), nn.Conv2d(w[4], w[4], 1), nn.ReLU(inplace=True))
        self.lateral = nn.ModuleList([nn.Conv2d(c, decoder, 1) for c in w])
        self.smooth = nn.ModuleList([_cbr(decoder, decoder) for _ in range(3)])  # strides 16, 8, 4
        self.head = nn.Sequential(nn.Conv2d(decoder, decoder, 1), nn.ReLU(inplace=True), nn.Conv2d(decoder, embed, 1))
        self._init_text(embed)

    def pixel_features(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 3, H, W) normalised images -> (B, H/2, W/2, embed) embeddings, channels last and not yet
        L2-normalised. The stride-2 step's 1x1 convolutions run as matrix products over the
        channels-last pixels: on a CPU that is a third of the time of a 1x1 convolution at this size."""
        feats = [self.stem(x)]
        for s in self.stages:
            feats.append(s(feats[-1]))
        top = feats[4] + self.context(feats[4])
        y = self.lateral[4](top)
        for i in (3, 2, 1):
            y = F.interpolate(y, size=feats[i].shape[-2:], mode="bilinear", align_corners=False)
            y = self.smooth[i - 1](y + self.lateral[i](feats[i]))
        y = F.interpolate(y, size=feats[0].shape[-2:], mode="bilinear", align_corners=False).permute(0, 2, 3, 1)
        y = F.relu(y + _pointwise(self.lateral[0], feats[0].permute(0, 2, 3, 1)))
        return _pointwise(self.head[2], F.relu(_pointwise(self.head[0], y)))

    def inference(self) -> nn.Module:
        """Batch norms folded into the convolutions (`torch.fx.experimental.optimization.fuse`) and
        channels-last weights: the same features to float rounding, in about 60% of the time."""
        import copy

        from torch.fx.experimental.optimization import fuse

        return fuse(_PixelFeatures(copy.deepcopy(self).eval())).to(memory_format=torch.channels_last)


def _pointwise(conv: nn.Conv2d, x: torch.Tensor) -> torch.Tensor:
    """A 1x1 convolution applied to channels-last pixels (B, H, W, C) as a matrix product."""
    return F.linear(x, conv.weight.flatten(1), conv.bias)


class _PixelFeatures(nn.Module):
    """`RelevancyNet.pixel_features` as a module's forward, so that torch.fx can trace it."""

    def __init__(self, net: RelevancyNet):
        super().__init__()
        self.net = net

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net.pixel_features(x)


def inference_network(model: PhraseSpace) -> nn.Module:
    """A copy of the model's image side for inference (`model.inference()`); it takes channels-last
    images and its features equal `model.pixel_features` to float rounding."""
    return model.inference()


def build_network(config: dict) -> PhraseSpace:
    """The network a weights file's `config` describes: its "arch" (absent: the from-scratch
    RelevancyNet; "pretrained": perception/relevancy/pretrained.py's), the rest its constructor's."""
    config = dict(config)
    arch = config.pop("arch", "scratch")
    if arch == "scratch":
        return RelevancyNet(**config)
    if arch == "pretrained":
        from perception.relevancy.pretrained import PretrainedRelevancyNet

        return PretrainedRelevancyNet(**config)
    raise ValueError(f"unknown network arch {arch!r} in a weights file")


def trained_vocabulary(classes: Sequence[str] | None = None) -> list[str]:
    """The phrasings training draws from: the TRAIN phrasings of `classes` (default: every class)
    and the distractors."""
    from perception.relevancy import phrases as P

    return sorted({p for c in (P.TRAIN if classes is None else classes) for p in P.TRAIN[c]} | set(P.DISTRACTORS))


def normalise_images(rgb: torch.Tensor) -> torch.Tensor:
    """(B, H, W, 3) uint8 -> (B, 3, H, W) float, ImageNet-normalised."""
    x = rgb.permute(0, 3, 1, 2).float() / 255.0
    mean = torch.tensor(_MEAN, dtype=x.dtype).view(1, 3, 1, 1)
    std = torch.tensor(_STD, dtype=x.dtype).view(1, 3, 1, 1)
    return (x - mean) / std


def save_weights(path: str | Path, model: PhraseSpace, text_cache: dict[str, np.ndarray],
                 meta: dict[str, Any] | None = None) -> Path:
    """Write the model (fp16 state dict of what it stores), its config and the phrase-embedding cache."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: (v.half() if v.is_floating_point() else v) for k, v in model.stored_state().items()}
    phrases = list(text_cache)
    emb = torch.from_numpy(np.stack([text_cache[p] for p in phrases])).half() if phrases else torch.zeros(0, TEXT_DIM)
    torch.save({"format": FORMAT, "config": model.config, "state_dict": state,
                "text_phrases": phrases, "text_embeddings": emb, "meta": dict(meta or {})}, path)
    return path


def weights_path(path: str | Path | None = None, default: str | Path | None = None, env: str = WEIGHTS_ENV) -> Path:
    """The weights file `path` names, else $`env` (HIDESEEK_LEARNED_WEIGHTS), else `default` (the shipped learned.pt)."""
    return Path(path or os.environ.get(env) or default or WEIGHTS_PATH)


def network_sha256(config: dict, state: dict[str, torch.Tensor]) -> str:
    """The hex SHA-256 of a network: its config and parameters as stored, not the file's metadata, so
    that a calibrated copy (`calibrate_weights`) is the same network as the file it copies (the phrase
    cache and vocabulary, which embed phrases it never trained on, are not part of it)."""
    import hashlib
    import json

    h = hashlib.sha256(json.dumps(config, sort_keys=True).encode())
    for k in sorted(state):
        h.update(k.encode())
        h.update(state[k].detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()


def weights_network_sha256(path: str | Path) -> str:
    """`network_sha256` of a weights file."""
    blob = torch.load(path, map_location="cpu", weights_only=False)
    return network_sha256(blob["config"], blob["state_dict"])


def load_weights(path: str | Path | None = None, default: str | Path | None = None,
                 env: str = WEIGHTS_ENV) -> tuple[PhraseSpace, dict[str, np.ndarray], dict]:
    """Model (eval mode, float32), phrase cache and metadata from a weights file (`path`, else $`env`,
    else `default`, else the shipped learned.pt); the metadata also gives the network's `network_sha256`."""
    path = weights_path(path, default, env)
    if not path.exists():
        raise FileNotFoundError(f"relevancy weights not found at {path}; train them with "
                                "`hideseek train relevancy --data DIR --out WEIGHTS` or set "
                                f"{env}=PATH")
    blob = torch.load(path, map_location="cpu", weights_only=False)
    if blob.get("format") != FORMAT:
        raise ValueError(f"{path}: not a relevancy weights file (format {blob.get('format')!r})")
    model = build_network(blob["config"])
    model.load_stored_state({k: v.float() if v.is_floating_point() else v for k, v in blob["state_dict"].items()})
    model.eval()
    emb = blob["text_embeddings"].float().numpy()
    cache = {p: emb[i] for i, p in enumerate(blob["text_phrases"])}
    return model, cache, {**blob.get("meta", {}), "network_sha256": network_sha256(blob["config"], blob["state_dict"])}


def calibrate_weights(path: str | Path, out: str | Path, verification: dict[str, float],
                      detection: dict[str, float], chosen_by: dict[str, Any], enrolled: bool = False,
                      evidence_rule: str | None = None) -> Path:
    """Copy the weights file `path` to `out` with the thresholds `bench verify` chose for it in its
    metadata (`chosen_by`: how, recorded beside them); the network and the phrase cache are unchanged.
    `enrolled`: chosen on enrolled searches, they go to `thresholds_enrolled` (what the pretrained
    backend applies to an enrolled object), with the `evidence_rule` they were chosen under, and
    those chosen without enrollment stay."""
    blob = torch.load(path, map_location="cpu", weights_only=False)
    if blob.get("format") != FORMAT:
        raise ValueError(f"{path} is not a learned relevancy weights file")
    key = "thresholds_enrolled" if enrolled else "thresholds"
    chosen = {"verification": dict(verification), "detection": dict(detection), "chosen_by": chosen_by}
    if evidence_rule is not None:
        if not enrolled:
            raise ValueError("an evidence rule is recorded with enrolled thresholds only (the category ones are "
                             "perception.verify.EVIDENCE_RULE's)")
        chosen["evidence_rule"] = evidence_rule
    blob["meta"] = {**blob.get("meta", {}), key: chosen}
    torch.save(blob, out)
    return Path(out)


def _check_calibrated_crops(weights: Path | None, thresholds: dict, crops: "CropClassifier | None") -> None:
    """Calibrated thresholds are the crop classifier's probabilities: refuse them with another one."""
    from perception.relevancy import file_sha256

    chosen = (thresholds.get("chosen_by") or {}).get("crops", "unrecorded")
    if chosen == "unrecorded":
        return
    have = None if crops is None or crops.weights is None else file_sha256(crops.weights)
    if (chosen or {}).get("sha256") != have:
        want = f"{chosen['path']} (sha256 {chosen['sha256'][:12]})" if chosen else "no crop classifier"
        raise ValueError(f"{weights} carries thresholds chosen with {want}, but the crop classifier loaded is "
                         f"{getattr(crops, 'weights', None) or 'none'}: set HIDESEEK_CROP_WEIGHTS to it, or "
                         "recalibrate with `hideseek bench verify --calibrate`")


def _lineage_seeds(meta: dict | None) -> list[list[int]]:
    """The training-layout ranges of a weights file and of the ones it was fine-tuned from."""
    if not isinstance(meta, dict):
        return []
    own = [meta["train_layout_seeds"]] if meta.get("train_layout_seeds") else []
    return own + _lineage_seeds(meta.get("init_meta"))


def load_soup(paths: Sequence[str | Path]) -> list[tuple[str, tuple]]:
    """The weights files to average, loaded and checked: at least two, one network config, one
    vocabulary (a ValueError naming the file otherwise)."""
    if len(paths) < 2:
        raise ValueError("averaging needs at least two weights files")
    loaded = [(str(p), load_weights(p)) for p in paths]
    first, (model, _, meta0) = loaded[0]
    for p, (m, _, meta) in loaded[1:]:
        if m.config != model.config:
            raise ValueError(f"{p}: network config {m.config} differs from {first}'s {model.config}")
        if meta.get("vocabulary") != meta0.get("vocabulary"):
            raise ValueError("the weights files were trained on different vocabularies")
    return loaded


def average_weights(soup: list[tuple[str, tuple]], out: str | Path) -> Path:
    """Write the mean of several weights files' parameters (a uniform "model soup", Wortsman et al.
    2022): fine-tunes of one starting point, averaged, often beat each of them at no inference cost.
    `soup` is `load_soup`'s; the first file's phrase cache is kept."""
    paths = [p for p, _ in soup]
    loaded = [w for _, w in soup]
    model, cache, _ = loaded[0]
    states = [m.state_dict() for m, _, _ in loaded]
    # integer buffers (BatchNorm's step counters) are not averaged: the first file's are kept
    model.load_state_dict({k: torch.stack([s[k] for s in states]).mean(0) if v.is_floating_point() else v
                           for k, v in states[0].items()})
    metas = [meta for _, _, meta in loaded]
    seeds = [r for m in metas for r in _lineage_seeds(m)]
    meta = {"vocabulary": metas[0].get("vocabulary"), "classes": metas[0].get("classes"), "averaged": [str(p) for p in paths],
            "averaged_meta": [{k: v for k, v in m.items() if k not in ("init_meta", "vocabulary")} for m in metas],
            "train_layout_seeds": [min(a for a, _ in seeds), max(b for _, b in seeds)] if seeds else None}
    return save_weights(out, model, cache, meta)


@register("learned")
class LearnedRelevancy:
    """Relevancy from the learned image encoder and the packaged sentence model.

    weights: path to a weights file (default: the shipped one, or $HIDESEEK_LEARNED_WEIGHTS).
    input_size: (width, height) the image is resized to before the network (default from the
    INPUT_SIZE). threads: torch intra-op threads (None: leave torch's setting).
    model: an already built RelevancyNet (tests), used instead of loading weights.
    anchor_temperature: how phrases the model never trained on are embedded (module docstring);
    None or 0: through the linear projection like the trained ones. vocabulary: the phrasings the
    model trained on, the anchors (default: from the weights' metadata; none for a given `model`).
    crops: the second look's crop classifier (`perception.relevancy.crops`; "default": the shipped
    one when its weights exist, none for a given `model`; None: none).
    """

    name = "learned"
    default_weights: Path = WEIGHTS_PATH
    weights_env: str = WEIGHTS_ENV
    default_input_size: tuple[int, int] = INPUT_SIZE

    def __init__(self, weights: str | Path | None = None, input_size: tuple[int, int] | None = None,
                 threads: int | None = None, model: RelevancyNet | None = None,
                 text_cache: dict[str, np.ndarray] | None = None,
                 anchor_temperature: float | None = ANCHOR_TEMPERATURE, vocabulary: Sequence[str] | None = None,
                 crops: "CropClassifier | str | None | bool" = "default"):
        from perception.relevancy.crops import CropClassifier

        pixels_only = crops is False  # relevancy maps alone (a bench of them): no second look to check
        if pixels_only:
            crops = None
        elif crops == "default":
            crops = self._default_crops() if model is None else None
        elif isinstance(crops, (str, Path)):
            crops = CropClassifier(crops)
        self.crops = crops
        self.weights = None if model is not None else weights_path(weights, self.default_weights, self.weights_env)
        if model is None:  # self.weights is what `bench verify --calibrate` copies
            model, cache, meta = load_weights(self.weights, env=self.weights_env)  # its variable in errors
            # older weights: the phrase lists they were trained with
            vocabulary = vocabulary or meta.get("vocabulary") or trained_vocabulary()
        else:
            cache, meta = {}, {}
        cache.update(text_cache or {})
        self.model = model.eval()
        self._pixels = inference_network(self.model)  # pixel_features, faster
        self.meta = meta
        self.network_sha256 = meta.get("network_sha256")  # which network a run used (weights_used)
        # {"verification": {object: t}, "detection": {object: t}} when `bench verify --calibrate` chose
        # them for these weights (perception.verify prefers them to its table for "learned")
        self.thresholds = meta.get("thresholds")
        for chosen in (self.thresholds, meta.get("thresholds_enrolled")):  # the pretrained backend's second pair
            if chosen and not pixels_only:
                _check_calibrated_crops(self.weights, chosen, crops)
        self.text = TextEncoder(cache)
        self.input_size = tuple(input_size or self.default_input_size)
        if threads is not None:
            torch.set_num_threads(int(threads))
        if anchor_temperature is not None and anchor_temperature < 0:
            raise ValueError(f"anchor_temperature must be positive (or 0: off), got {anchor_temperature}")
        self.anchor_temperature = anchor_temperature or None
        self.vocabulary = list(vocabulary or [])
        self._known = set(self.vocabulary)
        self._anchors: torch.Tensor | None = None

    @staticmethod
    def _default_crops() -> "CropClassifier | None":
        """The second look's crop classifier when none is named: the shipped one (crops.py)."""
        from perception.relevancy.crops import default_classifier

        return default_classifier()

    @torch.inference_mode()
    def text_embeddings(self, phrases: Sequence[str]) -> torch.Tensor:
        """(Q, embed) the model's embeddings of `phrases`: trained ones projected, others anchored."""
        phrases = list(phrases)
        t = torch.from_numpy(self.text.encode(phrases))
        out = self.model.text_embeddings(t)
        unseen = [i for i, p in enumerate(phrases) if p not in self._known]
        if unseen and self.anchor_temperature and self.vocabulary:
            if self._anchors is None:
                self._anchors = torch.from_numpy(self.text.encode(self.vocabulary))
            out[unseen] = self.model.anchored_text_embeddings(t[unseen], self._anchors, self.anchor_temperature)
        return out

    @torch.inference_mode()
    def relevancy(self, rgb: np.ndarray, phrases: Sequence[str], view: "View | None" = None) -> np.ndarray:
        rgb = np.asarray(rgb)
        if rgb.ndim != 3 or rgb.shape[2] != 3:
            raise ValueError(f"rgb must be HxWx3, got {rgb.shape}")
        H, W = rgb.shape[:2]
        if not phrases:
            return check_output(np.zeros((0, H, W), np.float32), rgb, phrases)
        logits = self.image_logits(self.network_input(rgb), phrases)
        rel = torch.sigmoid(F.interpolate(logits, size=(H, W), mode="bilinear", align_corners=False))[0]
        return check_output(rel.numpy(), rgb, phrases)

    def network_input(self, rgb: np.ndarray) -> torch.Tensor:
        """(1, 3, h, w) the view (H, W, 3) uint8 normalised and resized to `input_size`."""
        H, W = rgb.shape[:2]
        x = normalise_images(torch.from_numpy(np.ascontiguousarray(rgb, dtype=np.uint8))[None])
        w, h = self.input_size
        if (H, W) != (h, w):  # antialiasing matters only when shrinking
            x = F.interpolate(x, size=(h, w), mode="bilinear", align_corners=False, antialias=h < H or w < W)
        return x.contiguous(memory_format=torch.channels_last)

    def image_logits(self, x: torch.Tensor, phrases: Sequence[str]) -> torch.Tensor:
        """(1, Q, h, w) logits of each phrase on a normalised, resized image (1, 3, H, W)."""
        return self.model.logits_of(self._pixels(x), self.text_embeddings(phrases))


__all__ = ["RelevancyNet", "LearnedRelevancy", "average_weights", "calibrate_weights", "load_soup", "load_weights",
           "network_sha256", "save_weights", "weights_network_sha256", "weights_path", "WEIGHTS_PATH"]
