"""`groundtruth` relevancy: an oracle that reads the simulator's segmentation, not a VLM.

Relevancy is 1 on the pixels of the named object and 0 elsewhere, optionally degraded by a noise
model (blur, missed blobs, false positives on similarly coloured segments, a background floor)
so that downstream code can be tested against imperfect maps with a known truth underneath.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Sequence

import cv2
import numpy as np

from perception.relevancy import check_output, register

if TYPE_CHECKING:
    from perception.camera import View


@dataclass(frozen=True)
class NoiseModel:
    """How `groundtruth` maps are degraded. All zero is the exact oracle.

    blur_sigma: Gaussian blur of the object mask, pixels (relevancy bleeds past the silhouette).
    miss_rate: fraction of the object's pixels dropped, in smooth blobs of about miss_blob_px.
    false_positive: relevancy given to other segments whose mean colour is within
        similar_color (RGB Euclidean, 0-255) of the target's mean colour, falling off linearly.
    floor: background relevancy everywhere; pixel_noise: std of added Gaussian pixel noise.
    """

    blur_sigma: float = 0.0
    miss_rate: float = 0.0
    miss_blob_px: float = 6.0
    false_positive: float = 0.0
    similar_color: float = 60.0
    floor: float = 0.0
    pixel_noise: float = 0.0

    @classmethod
    def none(cls) -> "NoiseModel":
        return cls()

    @classmethod
    def default(cls) -> "NoiseModel":
        """The project's default imperfect oracle: blurred, holed, with look-alikes and a floor."""
        return cls(blur_sigma=3.0, miss_rate=0.25, false_positive=0.5, similar_color=60.0,
                   floor=0.05, pixel_noise=0.03)

    @property
    def is_exact(self) -> bool:
        return self == NoiseModel()


_NOISE_PRESETS = {"none": NoiseModel.none, "default": NoiseModel.default}


def normalize_label(text: str) -> str:
    """'Apple_0' -> 'apple', 'the red-mug 2' -> 'red mug', 'clutter_3_cutting_board' -> 'cutting board'
    (a distractor's actor is named clutter_<k>_<category>: it names its category): names compare
    after this."""
    t = re.sub(r"^clutter_\d+_", "", str(text).strip().lower())
    t = re.sub(r"[_\-]+", " ", t)
    toks = [w for w in t.split() if w not in {"a", "an", "the"}]
    while toks and toks[-1].isdigit():
        toks.pop()
    return " ".join(toks)


@register("groundtruth")
class GroundTruthRelevancy:
    """Oracle relevancy from `view.segmentation` and `view.labels` (id -> object name).

    noise: a NoiseModel, or "none" / "default". seed fixes the noise; each call draws fresh noise
    from the backend's generator, so a run is reproducible but two views are not identical.
    """

    name = "groundtruth"

    def __init__(self, noise: NoiseModel | str | None = None, seed: int = 0, **overrides: float):
        if noise is None:
            noise = NoiseModel.none()
        elif isinstance(noise, str):
            if noise not in _NOISE_PRESETS:
                raise ValueError(f"unknown noise preset {noise!r}; use one of {sorted(_NOISE_PRESETS)}")
            noise = _NOISE_PRESETS[noise]()
        if overrides:
            noise = replace(noise, **overrides)
        self.noise = noise
        self.rng = np.random.default_rng(seed)

    def object_mask(self, view: "View", phrase: str) -> np.ndarray:
        """Exact HxW bool mask of the segments whose label names `phrase`."""
        if view is None or view.segmentation is None:
            raise ValueError("the groundtruth relevancy backend needs a View with segmentation and labels")
        want = normalize_label(phrase)
        ids = [i for i, lab in view.labels.items() if normalize_label(lab) == want]
        if not ids:
            return np.zeros(view.segmentation.shape, dtype=bool)
        return np.isin(view.segmentation, ids)

    def relevancy(
        self, rgb: np.ndarray, phrases: Sequence[str], view: "View | None" = None
    ) -> np.ndarray:
        if view is None or view.segmentation is None:
            raise ValueError("the groundtruth relevancy backend needs a View with segmentation and labels")
        rgb = np.asarray(rgb)
        maps = np.zeros((len(phrases),) + rgb.shape[:2], dtype=np.float32)
        for q, phrase in enumerate(phrases):
            mask = self.object_mask(view, phrase)
            maps[q] = mask if self.noise.is_exact else self._degrade(mask, rgb, view.segmentation)
        return check_output(maps, rgb, phrases)

    def _degrade(self, mask: np.ndarray, rgb: np.ndarray, seg: np.ndarray) -> np.ndarray:
        n, rng = self.noise, self.rng
        H, W = mask.shape
        rel = mask.astype(np.float32)
        if n.false_positive > 0 and mask.any():
            rel = np.maximum(rel, self._lookalikes(mask, rgb, seg))
        if n.miss_rate > 0 and mask.any():
            field = rng.standard_normal((H, W)).astype(np.float32)
            field = cv2.GaussianBlur(field, (0, 0), n.miss_blob_px)
            cut = np.quantile(field[mask], n.miss_rate)
            rel[mask & (field < cut)] = 0.0
        if n.blur_sigma > 0:
            rel = cv2.GaussianBlur(rel, (0, 0), n.blur_sigma)
        if n.floor > 0:
            rel = n.floor + (1.0 - n.floor) * rel
        if n.pixel_noise > 0:
            rel = rel + n.pixel_noise * rng.standard_normal((H, W)).astype(np.float32)
        return np.clip(rel, 0.0, 1.0)

    def _lookalikes(self, mask: np.ndarray, rgb: np.ndarray, seg: np.ndarray) -> np.ndarray:
        """Relevancy on other segments in proportion to how close their mean colour is."""
        n = self.noise
        colours = rgb.reshape(-1, 3).astype(np.float64)
        flat = seg.reshape(-1)
        target = colours[mask.reshape(-1)].mean(axis=0)
        ids, inv = np.unique(flat, return_inverse=True)
        counts = np.bincount(inv, minlength=ids.size).astype(np.float64)
        means = np.stack([np.bincount(inv, colours[:, c], ids.size) for c in range(3)], 1) / counts[:, None]
        target_ids = set(np.unique(seg[mask]).tolist())
        dist = np.linalg.norm(means - target, axis=1)
        level = n.false_positive * np.clip(1.0 - dist / max(n.similar_color, 1e-9), 0.0, 1.0)
        level[[i in target_ids for i in ids.tolist()]] = 0.0
        return level[inv].reshape(mask.shape).astype(np.float32)
