"""Matching a household's enrolled objects in a backbone's feature space.

An exemplar (perception/exemplars.py) becomes two prototypes: the mean of the backbone's
L2-normalised features over its mask (the mask area-pooled to the feature grid, so that cells the
object only touches count less) and the mean over the rest of the photograph, its background. A
view's pixel then scores its largest cosine similarity to any of the object's prototypes (one per
exemplar, so each side shown stays its own) less its largest similarity to their backgrounds
(`contrast`). The backbone's cells see far beyond a small object, so an object's prototype is
partly its photograph's plain surface: alone, the similarity ranks a kitchen's plain surfaces above
the object (pixel AP 0.0004 on 60 training views, chance 0.0004); less the background's, 0.068.
The category score knows the category, the similarity the very instance; `Fusion` combines them per pixel as a logistic
regression on (category logit, similarity), fitted on training kitchens (`fit_fusion`), so that
neither has to be trusted alone. Pure torch/numpy.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Sequence

import numpy as np
import torch
import torch.nn.functional as F

MIN_COVER = 0.25  # a feature cell counts towards a prototype when the mask covers this share of it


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


@dataclass(frozen=True)
class Fusion:
    """p(object) = sigmoid(a * category logit + b * similarity + c): how an enrolled object's pixels
    are scored (`a`, `b`, `c` from `fit_fusion`; the defaults trust the category alone)."""

    a: float = 1.0
    b: float = 0.0
    c: float = 0.0

    def logits(self, category_logit: torch.Tensor, sim: torch.Tensor) -> torch.Tensor:
        return self.a * category_logit + self.b * sim + self.c

    def to_json(self) -> dict:
        return {k: round(float(v), 6) for k, v in asdict(self).items()}


def fit_fusion(category_logit: np.ndarray, sim: np.ndarray, positive: np.ndarray,
               max_pixels: int = 400_000, seed: int = 0) -> tuple[Fusion, dict]:
    """The Fusion that best predicts `positive` (bool) from per-pixel category logits and
    similarities (flat arrays of one length), by logistic regression (scikit-learn), positives and
    negatives weighted equally; returns it and the fit's summary (pixels used, AP of each input alone
    and fused, on the pixels given)."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.metrics import average_precision_score

    x = np.stack([np.asarray(category_logit, np.float64).ravel(), np.asarray(sim, np.float64).ravel()], 1)
    y = np.asarray(positive, bool).ravel()
    if len(x) != len(y) or y.sum() == 0 or (~y).sum() == 0:
        raise ValueError("fitting the fusion needs pixels of both kinds, one label per pixel")
    rng = np.random.default_rng(seed)
    pos, neg = np.flatnonzero(y), np.flatnonzero(~y)
    neg = rng.choice(neg, size=min(len(neg), max_pixels), replace=False)
    pos = rng.choice(pos, size=min(len(pos), max_pixels), replace=False)
    idx = np.concatenate([pos, neg])
    lr = LogisticRegression(class_weight="balanced", C=1.0).fit(x[idx], y[idx])
    fusion = Fusion(float(lr.coef_[0, 0]), float(lr.coef_[0, 1]), float(lr.intercept_[0]))
    fused = fusion.a * x[:, 0] + fusion.b * x[:, 1] + fusion.c
    summary = {"pixels": int(len(y)), "positives": int(y.sum()),
               "ap_category": float(average_precision_score(y, x[:, 0])),
               "ap_similarity": float(average_precision_score(y, x[:, 1])),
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


__all__ = ["prototypes", "similarity", "contrast", "Fusion", "fit_fusion", "phrase_labels", "MIN_COVER"]
