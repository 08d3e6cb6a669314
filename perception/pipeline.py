"""The perception pipeline in one call: relevancy of every label in every view, lifted and fused
into one voxel grid (the open-minus-closed difference where closed views of the same viewpoints
are given), then localised against the receptacles' boxes.

The agent, the `perceive` command and the benchmarks all answer "where is X in these views"
through `locate`, so they cannot drift apart.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from perception.camera import View
from perception.fusion import VoxelGrid, open_minus_closed
from perception.localize import Detection, clusters


@dataclass
class Located:
    """What came of fusing views for some labels."""

    labels: list[str]
    detections: dict[str, Detection]
    grid: VoxelGrid
    views: list[View] = field(default_factory=list)  # the (open) views fused
    boxes: list = field(default_factory=list)  # the receptacle boxes they were localised against
    relevancy: list[np.ndarray] = field(default_factory=list)  # (Q, H, W) per view: what was fused
    relevancy_ms: list[float] = field(default_factory=list)  # backend time per view (closed view included)
    fusion_ms: list[float] = field(default_factory=list)  # wall time of lifting + fusion per view
    fusion_cpu_ms: list[float] = field(default_factory=list)  # the same in this process's CPU time
    # per label its clusters, heaviest first, at most `top` (detections[label] is the first)
    candidates: dict[str, list[Detection]] = field(default_factory=dict)


def locate(views: Sequence[View], labels: Sequence[str], backend, boxes: Sequence = (),
           bounds: np.ndarray | None = None, closed_views: Sequence[View | None] | None = None,
           threshold: float | Mapping[str, float] = 0.5, voxel_size: float = 0.02,
           within: Mapping[str, Sequence] | None = None, top: int = 1) -> Located:
    """Relevancy of `labels` in `views` (open-minus-closed where `closed_views[i]` is given), fused
    into one grid within `bounds` and localised against `boxes` (the receptacles' interiors as they
    were in the views); a label of `within` is looked for only inside its boxes there. Up to `top`
    clusters of each label are kept in `candidates`, heaviest first. `threshold`: the fused relevancy
    a detection must reach, one for all labels or one per label. Times the backend and the fusion
    per view."""
    labels = list(labels)
    if isinstance(threshold, Mapping) and (missing := [lab for lab in labels if lab not in threshold]):
        raise ValueError(f"no detection threshold for {', '.join(missing)}")
    per_label = {lab: float(threshold[lab] if isinstance(threshold, Mapping) else threshold) for lab in labels}
    closed = list(closed_views) if closed_views is not None else [None] * len(views)
    if len(closed) != len(views):
        raise ValueError(f"{len(views)} views but {len(closed)} closed views")
    grid = VoxelGrid(labels, voxel_size=voxel_size, bounds=bounds)
    out = Located(labels, {}, grid, list(views), list(boxes))
    for view, cview in zip(views, closed):
        t = time.perf_counter()
        rel = backend.relevancy(view.rgb, labels, view=view)
        rel_closed = None if cview is None else backend.relevancy(cview.rgb, labels, view=cview)
        out.relevancy_ms.append(1000 * (time.perf_counter() - t))
        t, c = time.perf_counter(), time.process_time()
        grid.integrate_view(view, rel, closed_relevancy=rel_closed)
        out.fusion_ms.append(1000 * (time.perf_counter() - t))
        out.fusion_cpu_ms.append(1000 * (time.process_time() - c))
        out.relevancy.append(rel if rel_closed is None else open_minus_closed(rel, rel_closed))
    within = within or {}
    out.candidates = {lab: clusters(grid, lab, receptacles=boxes, threshold=per_label[lab], within=within.get(lab, ()),
                                    top=top) for lab in labels}
    out.detections = {lab: found[0] for lab, found in out.candidates.items()}
    return out
