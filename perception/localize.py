"""From fused relevancy to a detection: where the object is, how sure, and which receptacle holds it.

The position is robust: the relevancy-weighted centre of the strongest cluster (DBSCAN) among the
top-relevancy voxels, so a few stray bright voxels elsewhere neither move it nor win. Receptacles
arrive as `memory.boxes.Box`es, the one box type tasks, perception and memory share.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Iterable, Sequence

import numpy as np

from memory.boxes import Box
from perception.fusion import VoxelGrid


def containing_receptacle(
    position: np.ndarray, receptacles: Iterable[Box], margin: float = 0.02,
    support: np.ndarray | None = None,
) -> str | None:
    """Id of the smallest box containing `position` (within `margin`); if none does, the box
    holding most of the `support` points (e.g. the winning cluster); None if still nothing."""
    boxes = list(receptacles)
    if not boxes:
        return None
    inside = [b for b in boxes if b.contains(position, margin)[0]]
    if inside:
        return min(inside, key=lambda b: b.volume).id
    if support is not None and len(support):
        counts = [int(b.contains(support, margin).sum()) for b in boxes]
        best = int(np.argmax(counts))
        if counts[best] > 0:
            return boxes[best].id
    return None


@dataclass
class Detection:
    """Where `label` was found. found=False (and position None) when relevancy stayed below
    the threshold everywhere. score: mean relevancy of the winning cluster; peak: its maximum."""

    label: str
    found: bool
    position: np.ndarray | None = None
    score: float = 0.0
    peak: float = 0.0
    receptacle: str | None = None
    n_voxels: int = 0
    extent_m: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["position"] = None if self.position is None else [float(x) for x in self.position]
        return d


def _clusters(xyz: np.ndarray, eps: float, min_samples: int) -> np.ndarray:
    """DBSCAN labels (-1 = noise); a single cluster when there are too few points to bother."""
    if len(xyz) < max(min_samples, 2):
        return np.zeros(len(xyz), dtype=np.int64)
    from sklearn.cluster import DBSCAN

    return DBSCAN(eps=eps, min_samples=min_samples).fit(xyz).labels_


def localize(grid: VoxelGrid, label: str | int = 0, **options) -> Detection:
    """Detect `label` in a fused grid: the heaviest of `clusters` (`options` are its keywords:
    receptacles, threshold, within, ...), or not found."""
    return clusters(grid, label, top=1, **options)[0]


def clusters(
    grid: VoxelGrid,
    label: str | int = 0,
    receptacles: Sequence[Box] = (),
    threshold: float = 0.5,
    relative: float = 0.75,
    max_voxels: int = 20000,
    eps_voxels: float = 1.8,
    min_samples: int = 3,
    min_points: int = 1,
    margin: float = 0.02,
    within: Sequence[Box] = (),
    top: int = 3,
) -> list[Detection]:
    """Detections of `label` in a fused grid, heaviest first, at most `top` (only in the voxels
    inside one of the boxes `within`, when given: "is it in the receptacle just opened", which a
    brighter look-alike elsewhere in the view must not answer). Not found: one Detection with
    found=False and the peak.

    Candidates are voxels whose mean relevancy is at least max(threshold, relative * peak)
    (at most `max_voxels` of the highest) and that were hit by at least `min_points` points.
    They are clustered with DBSCAN (eps = eps_voxels voxel sizes, so 26-neighbours join); clusters
    are ranked by relevancy mass and each one's relevancy-weighted mean position is its answer.
    The threshold is in the backend's units: 0.5 suits `groundtruth` (0..1). A second cluster is
    what a look-alike beside the object leaves: when the heaviest is the look-alike, the object
    may be the next.
    """
    name = grid.labels[grid._label_index(label)]
    if len(grid) == 0:
        return [Detection(label=name, found=False)]
    values = grid.relevancy(label)
    ok = grid.count_ >= min_points
    if within:
        xyz_all = grid.positions()
        ok &= np.any([b.contains(xyz_all, margin) for b in within], axis=0)
    peak = float(values[ok].max()) if ok.any() else 0.0
    if peak < threshold:
        return [Detection(label=name, found=False, peak=peak)]
    positions = grid.positions()

    def ranked(cut: float) -> list[np.ndarray]:
        """Voxel indices of each cluster of the voxels at or above `cut`, heaviest first."""
        cand = np.flatnonzero(ok & (values >= cut))
        if cand.size > max_voxels:
            cand = cand[np.argsort(values[cand])[-max_voxels:]]
        labels = _clusters(positions[cand], eps_voxels * grid.voxel_size, min_samples)
        if np.all(labels < 0):  # all "noise": every candidate its own cluster
            labels = np.arange(len(cand))
        ids = np.unique(labels[labels >= 0])
        mass = np.array([values[cand[labels == i]].sum() for i in ids])
        return [cand[labels == i] for i in ids[np.argsort(-mass, kind="stable")]]

    def detection(idx: np.ndarray) -> Detection:
        xyz, w = positions[idx], values[idx]
        pos = (xyz * w[:, None]).sum(axis=0) / w.sum()
        extent = float(np.linalg.norm(xyz.max(axis=0) - xyz.min(axis=0))) if len(idx) > 1 else 0.0
        return Detection(label=name, found=True, position=pos, score=float(w.mean()), peak=float(w.max()),
                         receptacle=containing_receptacle(pos, receptacles, margin=margin, support=xyz),
                         n_voxels=int(len(idx)), extent_m=extent)

    first = ranked(max(threshold, relative * peak))[0]
    out = [detection(first)]
    if top > 1:  # the others down to the threshold itself: the object beside a brighter look-alike
        out += [detection(idx) for idx in ranked(threshold) if not np.isin(first, idx).any()][:top - 1]
    return out
