"""Matching a household's enrolled objects in a backbone's feature space.

An exemplar (perception/exemplars.py) becomes two prototypes: the mean of the backbone's
L2-normalised features over its mask (the mask area-pooled to the feature grid, so that cells the
object only touches count less) and the mean over the rest of the photograph, its background. A
view's pixel then scores its largest cosine similarity to any of the object's prototypes (one per
exemplar, so each side shown stays its own) less its largest similarity to their backgrounds
(`contrast`). The backbone's cells see far beyond a small object, so an object's prototype is
partly its photograph's plain surface: alone, the similarity ranks a kitchen's plain surfaces above
the object (pixel AP 0.0004 on 60 training views, chance 0.0004); less the background's, 0.068.
The backbone's features were trained to tell COCO's categories apart, not one mug from another; the
very instance is told best by its colours. So an exemplar set also gives a colour model: the
hue-saturation histogram of its masked pixels, back-projected onto a view as the ratio of the
object's histogram to the view's own (Swain and Ballard's histogram backprojection, OpenCV's
calcHist/calcBackProject): a pixel scores high when its colour is common on the object and rare in
the view (`colour_evidence`). On three training kitchens' candidate views, fitted on two and
scored on the third, the category logit with the colour scores pixel AP 0.75 where the category
with the similarity scores 0.21. The category score knows the category, the similarity and the
colour the very instance; `Fusion` combines them per pixel as a logistic regression on (category
logit, similarity, colour), fitted on training kitchens (`fit_fusion`), so that none has to be
trusted alone. Pure torch/numpy/OpenCV.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Sequence

import cv2
import numpy as np
import torch
import torch.nn.functional as F

MIN_COVER = 0.25  # a feature cell counts towards a prototype when the mask covers this share of it
# The colour model's histogram: hue (OpenCV's 0-180) and saturation bins. Value (brightness) is left
# out: it is what the kitchen's lighting changes most between the photographs and a search view.
HUE_BINS, SAT_BINS = 30, 32
MAX_RATIO = 50.0  # a colour 50x more common on the object than in the view is as sure as it gets
COLOUR_BLUR_PX = 1.5  # back-projection is per pixel: smoothed over a few so that texture noise averages out


def prototypes(feats: torch.Tensor, masks: torch.Tensor) -> torch.Tensor:
    """(N, C) unit prototypes from features (N, h, w, C) and masks (N, H, W) bool, one per exemplar:
    the mask-weighted mean of the cells it covers by at least MIN_COVER (the best-covered cell when
    none does)."""
    n, h, w, _ = feats.shape
    cover = F.adaptive_avg_pool2d(masks[:, None].float(), (h, w))[:, 0]  # (N, h, w): share of each cell
    weight = torch.where(cover >= MIN_COVER, cover, torch.zeros_like(cover))
    for i in range(n):
        if weight[i].sum() <= 0:
            weight[i].view(-1)[cover[i].argmax()] = 1.0
    proto = torch.einsum("nhw,nhwc->nc", weight, F.normalize(feats, dim=-1))
    return F.normalize(proto, dim=-1)


def similarity(feats: torch.Tensor, protos: torch.Tensor) -> torch.Tensor:
    """(B, h, w) the largest cosine similarity of each cell's features (B, h, w, C) to the unit
    prototypes (P, C)."""
    return torch.einsum("bhwc,pc->bhwp", F.normalize(feats, dim=-1), protos).amax(-1)


def contrast(feats: torch.Tensor, protos: torch.Tensor, background: torch.Tensor) -> torch.Tensor:
    """(B, h, w) `similarity` to the object's prototypes less that to their photographs' backgrounds."""
    return similarity(feats, protos) - similarity(feats, background)


def _hs_histogram(rgb: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
    hsv = cv2.cvtColor(np.ascontiguousarray(rgb, np.uint8), cv2.COLOR_RGB2HSV)
    m = None if mask is None else np.asarray(mask, bool).astype(np.uint8)
    return cv2.calcHist([hsv], [0, 1], m, [HUE_BINS, SAT_BINS], [0, 180, 0, 256])


def colour_model(images: Sequence[np.ndarray], masks: Sequence[np.ndarray]) -> np.ndarray:
    """(HUE_BINS, SAT_BINS) float32, summing to 1: the hue-saturation histogram of the masked pixels
    of an object's exemplar photographs (RGB uint8, masks bool), all sides together."""
    h = sum(_hs_histogram(rgb, m) for rgb, m in zip(images, masks))
    total = float(np.sum(h))
    if total <= 0:
        raise ValueError("a colour model needs masked pixels")
    return (h / total).astype(np.float32)


def colour_evidence(rgb: np.ndarray, model: np.ndarray) -> np.ndarray:
    """(H, W) float32 >= 0: log(1 + r) of each pixel's histogram ratio r = min(object's share of its
    colour / the view's share, MAX_RATIO), smoothed over COLOUR_BLUR_PX (histogram backprojection)."""
    view = _hs_histogram(rgb, None)
    view /= max(float(view.sum()), 1.0)
    ratio = np.minimum(model / np.maximum(view, 1e-9), MAX_RATIO).astype(np.float32)
    hsv = cv2.cvtColor(np.ascontiguousarray(rgb, np.uint8), cv2.COLOR_RGB2HSV)
    bp = cv2.calcBackProject([hsv], [0, 1], ratio, [0, 180, 0, 256], 1)
    return np.log1p(cv2.GaussianBlur(bp.astype(np.float32), (0, 0), COLOUR_BLUR_PX))


@dataclass(frozen=True)
class Fusion:
    """p(object) = sigmoid(a * category logit + b * similarity + d * colour + c): how an enrolled
    object's pixels are scored (`a`, `b`, `c`, `d` from `fit_fusion`; the defaults trust the
    category alone; a fusion fitted before the colour term has d = 0)."""

    a: float = 1.0
    b: float = 0.0
    c: float = 0.0
    d: float = 0.0

    def logits(self, category_logit: torch.Tensor, sim: torch.Tensor, colour: torch.Tensor | None = None) -> torch.Tensor:
        out = self.a * category_logit + self.b * sim + self.c
        return out if colour is None or self.d == 0 else out + self.d * colour

    def to_json(self) -> dict:
        return {k: round(float(v), 6) for k, v in asdict(self).items()}


def fit_fusion(category_logit: np.ndarray, sim: np.ndarray, colour: np.ndarray, positive: np.ndarray,
               max_pixels: int = 400_000, seed: int = 0) -> tuple[Fusion, dict]:
    """The Fusion that best predicts `positive` (bool) from per-pixel category logits,
    similarities and colour evidence (flat arrays of one length), by logistic regression
    (scikit-learn), positives and negatives weighted equally; returns it and the fit's summary
    (pixels used, AP of each input alone and fused, on the pixels given)."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.metrics import average_precision_score

    x = np.stack([np.asarray(v, np.float64).ravel() for v in (category_logit, sim, colour)], 1)
    y = np.asarray(positive, bool).ravel()
    if len(x) != len(y) or y.sum() == 0 or (~y).sum() == 0:
        raise ValueError("fitting the fusion needs pixels of both kinds, one label per pixel")
    rng = np.random.default_rng(seed)
    pos, neg = np.flatnonzero(y), np.flatnonzero(~y)
    neg = rng.choice(neg, size=min(len(neg), max_pixels), replace=False)
    pos = rng.choice(pos, size=min(len(pos), max_pixels), replace=False)
    idx = np.concatenate([pos, neg])
    lr = LogisticRegression(class_weight="balanced", C=1.0).fit(x[idx], y[idx])
    fusion = Fusion(float(lr.coef_[0, 0]), float(lr.coef_[0, 1]), float(lr.intercept_[0]), float(lr.coef_[0, 2]))
    fused = x @ lr.coef_[0] + lr.intercept_[0]
    summary = {"pixels": int(len(y)), "positives": int(y.sum()),
               "ap_category": float(average_precision_score(y, x[:, 0])),
               "ap_similarity": float(average_precision_score(y, x[:, 1])),
               "ap_colour": float(average_precision_score(y, x[:, 2])),
               "ap_fused": float(average_precision_score(y, fused))}
    return fusion, summary


def phrase_labels(phrases: Sequence[str], enrolled: Sequence[str], aliases: dict[str, Sequence[str]]) -> list[str | None]:
    """The enrolled label each phrase names (None: no enrolled object): the label itself, or one of
    its category's phrasings (`aliases`: label -> phrasings), case and surrounding space ignored."""
    table = {}
    for lab in enrolled:
        for p in [lab, *aliases.get(lab, ())]:
            table.setdefault(p.strip().lower(), lab)
    return [table.get(p.strip().lower()) for p in phrases]


__all__ = ["prototypes", "similarity", "contrast", "colour_model", "colour_evidence", "Fusion", "fit_fusion",
           "phrase_labels", "MIN_COVER"]
