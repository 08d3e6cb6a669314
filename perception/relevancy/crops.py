"""The crop classifier: which of the kitchen's objects is at a 3D point, from a metric window of a view.

The relevancy model answers "where is X" for every pixel at once, at 320x240; its weakest answers are
between look-alikes (the keys against the wallet beside them, the potato against the bread), which is
what the loop's second look must settle before it stops. This model answers only that question, for
one point: a window `WINDOW_M` metres wide at the point's depth is cut from the view, resized to
`INPUT_PX` pixels (so an object has the same size in it whatever the distance or the zoom), and
classified among the objects and `NONE` (nothing of them at the centre). Its input is the window's
RGB and its depth relative to the point's, so flat things and round things differ.

Two networks read the window: `CropNet`, a small classifier trained from scratch, and
`BackboneCropNet`, a head on the frozen features of the pretrained backend's NanoDet backbone
(`perception.relevancy.backbone`), which reads the window at `BACKBONE_INPUT_PX` (its features need
more pixels than 48). Shipped weights: `perception/relevancy/weights/crops.pt` (a CropNet, `hideseek
train crops`, the recipe's `crops` stage); `HIDESEEK_CROP_WEIGHTS=PATH` uses others. Pure
numpy/OpenCV/torch: no simulator.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Sequence

import cv2
import numpy as np
import torch
import torch.nn as nn

from perception.camera import View, project

WEIGHTS_PATH = Path(__file__).resolve().parent / "weights" / "crops.pt"
BACKBONE_WEIGHTS_PATH = WEIGHTS_PATH.with_name("crops_pretrained.pt")  # the pretrained backend's (BackboneCropNet)
WEIGHTS_ENV = "HIDESEEK_CROP_WEIGHTS"
FORMAT = "hideseek-crop-classifier-v1"
WINDOW_M = 0.24  # the window's side at the point's depth: the largest object's width, a few keys long
INPUT_PX = 48  # the window's side in the network's input: 0.5 cm per pixel
BACKBONE_INPUT_PX = 96  # BackboneCropNet's (a multiple of NanoDet's stride 32): 0.25 cm per pixel
BACKBONE_TAPS = (8, 16, 32)  # the backbone's stages it pools (strides): 12, 6 and 3 cells a side at 96 px
DEPTH_GRID = 4  # BackboneCropNet: the relative depth pooled to 4x4 cells beside the image features
DEPTH_RANGE_M = 0.1  # relative depth is clipped to +-this and scaled to +-1 (invalid: +1, far)
NONE = "none"
_MEAN = np.array([0.485, 0.456, 0.406], np.float32)
_STD = np.array([0.229, 0.224, 0.225], np.float32)


def window_at(rgb: np.ndarray, depth: np.ndarray, uv: Sequence[float], half_px: float, z: float,
              out: int = INPUT_PX) -> np.ndarray:
    """(out, out, 4) float32: the square window of half-size `half_px` pixels centred at pixel uv,
    resized to `out` (area averaging when shrinking), as ImageNet-normalised RGB and depth relative
    to `z`. Parts outside the image repeat its border (RGB) and read as invalid depth."""
    H, W = depth.shape
    half = max(2, int(round(half_px)))
    u, v = int(round(uv[0])), int(round(uv[1]))
    x0, y0, x1, y1 = u - half, v - half, u + half, v + half
    pads = (max(0, -y0), max(0, y1 - H), max(0, -x0), max(0, x1 - W))
    cx0, cy0, cx1, cy1 = max(0, x0), max(0, y0), min(W, x1), min(H, y1)
    if cx1 <= cx0 or cy1 <= cy0:
        raise ValueError(f"window at {uv} (half {half} px) lies outside the {W}x{H} image")
    c = np.ascontiguousarray(rgb[cy0:cy1, cx0:cx1])
    d = np.ascontiguousarray(depth[cy0:cy1, cx0:cx1], dtype=np.float32)
    if any(pads):
        c = cv2.copyMakeBorder(c, *pads, cv2.BORDER_REPLICATE)
        d = cv2.copyMakeBorder(d, *pads, cv2.BORDER_CONSTANT, value=0.0)
    interp = cv2.INTER_AREA if 2 * half > out else cv2.INTER_LINEAR
    c = cv2.resize(c, (out, out), interpolation=interp).astype(np.float32) / 255.0
    d = cv2.resize(d, (out, out), interpolation=cv2.INTER_NEAREST)
    rel = np.where(d > 0, np.clip((d - z) / DEPTH_RANGE_M, -1.0, 1.0), 1.0).astype(np.float32)
    return np.concatenate([(c - _MEAN) / _STD, rel[..., None]], axis=2)


def half_window_px(K: np.ndarray, z: float, window_m: float = WINDOW_M) -> float:
    """Half the window's side in pixels for a point at camera depth z."""
    return float(K[0, 0]) * window_m / 2.0 / max(float(z), 1e-3)


def window_of(view: View, point: Sequence[float], window_m: float = WINDOW_M, out: int = INPUT_PX) -> np.ndarray | None:
    """The classifier's input (`out` pixels a side) for world `point` in `view` (None: behind the
    camera or off the image)."""
    (uv,), (z,) = project(np.asarray(point, float)[None], view.K, view.world_from_camera)
    if not (z > 0 and 0 <= uv[0] < view.width and 0 <= uv[1] < view.height):
        return None
    return window_at(view.rgb, view.depth, uv, half_window_px(view.K, z, window_m), float(z), out)


def _cbr(cin: int, cout: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class CropNet(nn.Module):
    """A small VGG-like classifier: three stride-2 stages of two 3x3 convolutions, global average
    pooling, a linear layer over `classes` (the objects, then NONE)."""

    input_px = INPUT_PX

    def __init__(self, classes: Sequence[str], widths: Sequence[int] = (32, 64, 128), in_channels: int = 4):
        super().__init__()
        self.classes = list(classes)
        layers, c = [], in_channels
        for w in widths:
            layers += [_cbr(c, w, 2), _cbr(w, w)]
            c = w
        self.features = nn.Sequential(*layers)
        self.head = nn.Sequential(nn.Dropout(0.2), nn.Linear(c, len(self.classes)))
        self.config = {"classes": self.classes, "widths": list(widths), "in_channels": in_channels}

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 4, S, S) windows -> (B, C) logits."""
        return self.head(self.features(x).mean((2, 3)))

    def trained_state(self) -> dict[str, torch.Tensor]:
        return self.state_dict()


class BackboneCropNet(nn.Module):
    """The crop classifier on the pretrained backbone: NanoDet's stage outputs at BACKBONE_TAPS for
    the window's RGB, each averaged over the window, beside its relative depth pooled to a
    DEPTH_GRID x DEPTH_GRID grid, into a two-layer head over `classes`. The backbone is frozen and
    not stored with the head (it is the shipped conversion, checked by its SHA-256)."""

    input_px = BACKBONE_INPUT_PX

    def __init__(self, classes: Sequence[str], hidden: int = 256, backbone_sha256: str | None = None,
                 backbone_path: str | Path | None = None, arch: str = "pretrained"):
        from perception.relevancy import backbone as B
        from perception.relevancy.pretrained import load_backbone

        super().__init__()
        self.classes = list(classes)
        self.backbone, sha = load_backbone([B.FEATURES[s] for s in BACKBONE_TAPS], backbone_path or B.WEIGHTS_PATH)
        if backbone_sha256 and backbone_sha256 != sha:
            raise ValueError(f"this crop classifier was trained on the backbone file with SHA-256 {backbone_sha256[:12]}, "
                             f"not {sha[:12]}: rebuild it with `hideseek assets backbone`")
        self.backbone.requires_grad_(False).eval()
        self.width = sum(B.FEATURE_CHANNELS[s] for s in BACKBONE_TAPS) + DEPTH_GRID * DEPTH_GRID
        self.head = nn.Sequential(nn.LayerNorm(self.width), nn.Linear(self.width, hidden), nn.ReLU(inplace=True),
                                  nn.Dropout(0.2), nn.Linear(hidden, len(self.classes)))
        self.config = {"arch": arch, "classes": self.classes, "hidden": hidden, "backbone_sha256": sha}
        self.register_buffer("_mean", torch.tensor(_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("_std", torch.tensor(_STD).view(1, 3, 1, 1), persistent=False)

    def train(self, mode: bool = True) -> "BackboneCropNet":
        super().train(mode)
        self.backbone.eval()  # frozen: its batch norms are folded constants either way
        return self

    @torch.no_grad()
    def features(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 4, S, S) windows (S = BACKBONE_INPUT_PX) -> (B, width): what the head reads."""
        rgb = x[:, :3] * self._std + self._mean  # back to NanoDet's input, RGB in [0, 1]
        maps = self.backbone(rgb)
        pooled = [m.mean((2, 3)) for m in maps.values()]
        depth = nn.functional.adaptive_avg_pool2d(x[:, 3:], DEPTH_GRID).flatten(1)
        return torch.cat(pooled + [depth], dim=1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 4, S, S) windows -> (B, C) logits."""
        return self.head(self.features(x))

    def trained_state(self) -> dict[str, torch.Tensor]:
        return {f"head.{k}": v for k, v in self.head.state_dict().items()}


def save_weights(path: str | Path, model: "CropNet | BackboneCropNet", meta: dict[str, Any] | None = None) -> Path:
    """Write the model's trained parameters (fp16; a BackboneCropNet's head alone) and its config."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: (v.half() if v.is_floating_point() else v) for k, v in model.trained_state().items()}
    torch.save({"format": FORMAT, "config": model.config, "state_dict": state,
                "window_m": WINDOW_M, "input_px": model.input_px, "meta": dict(meta or {})}, path)
    return path


def weights_path(path: str | Path | None = None) -> Path:
    """The weights file `path` names, else $HIDESEEK_CROP_WEIGHTS, else the shipped one."""
    return Path(path or os.environ.get(WEIGHTS_ENV) or WEIGHTS_PATH)


def load_weights(path: str | Path | None = None) -> tuple[CropNet, dict]:
    """Model (eval mode, float32) and metadata from a weights file (default: the shipped one)."""
    path = weights_path(path)
    if not path.exists():
        raise FileNotFoundError(f"crop classifier weights not found at {path}; train them with "
                                f"`hideseek train crops --data VIEWS.h5 --out WEIGHTS` or set {WEIGHTS_ENV}=PATH")
    blob = torch.load(path, map_location="cpu", weights_only=False)
    if blob.get("format") != FORMAT:
        raise ValueError(f"{path}: not a crop classifier weights file (format {blob.get('format')!r})")
    cfg = dict(blob["config"])
    state = {k: v.float() if v.is_floating_point() else v for k, v in blob["state_dict"].items()}
    if cfg.get("arch") == "pretrained":
        model = BackboneCropNet(**cfg)
        model.head.load_state_dict({k[len("head."):]: v for k, v in state.items()})
    else:
        model = CropNet(**cfg)
        model.load_state_dict(state)
    return model.eval(), dict(blob.get("meta", {}))


class CropClassifier:
    """P(object at a point) from a view: the classifier over a metric window (module docstring)."""

    def __init__(self, weights: str | Path | None = None, model: CropNet | None = None):
        self.weights = None if model is not None else weights_path(weights)
        self.model, self.meta = (model.eval(), {}) if model is not None else load_weights(self.weights)
        self.classes = list(self.model.classes)

    @torch.inference_mode()
    def probabilities(self, windows: np.ndarray) -> np.ndarray:
        """(N, S, S, 4) windows -> (N, C) class probabilities, in `classes` order."""
        x = torch.from_numpy(np.ascontiguousarray(windows, dtype=np.float32)).permute(0, 3, 1, 2)
        return torch.softmax(self.model(x), dim=1).numpy()

    def probability(self, view: View, point: Sequence[float], label: str) -> float | None:
        """P(`label` is what `view` shows at world `point`); None when the label is not one of the
        classes or the point is not in the view."""
        if label not in self.classes or label == NONE:
            return None
        w = window_of(view, point, out=self.model.input_px)
        if w is None:
            return None
        return float(self.probabilities(w[None])[0, self.classes.index(label)])


def default_classifier(shipped: Path = WEIGHTS_PATH) -> CropClassifier | None:
    """The shipped (or $HIDESEEK_CROP_WEIGHTS) classifier; None when the shipped weights are absent.
    A $HIDESEEK_CROP_WEIGHTS that names no file is an error, not a silent second look without one.
    `shipped`: which shipped file (the learned backend's CropNet, or BACKBONE_WEIGHTS_PATH)."""
    path = Path(os.environ.get(WEIGHTS_ENV) or shipped)
    if os.environ.get(WEIGHTS_ENV) and not path.exists():
        raise FileNotFoundError(f"${WEIGHTS_ENV} names no file: {path}")
    return CropClassifier(path) if path.exists() else None


__all__ = ["CropClassifier", "CropNet", "BackboneCropNet", "NONE", "WINDOW_M", "INPUT_PX", "BACKBONE_INPUT_PX",
           "window_at", "window_of", "half_window_px", "load_weights", "save_weights", "default_classifier",
           "weights_path"]
