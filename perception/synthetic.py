"""Synthetic RGB-D views of box scenes, by ray casting: test and benchmark data without a simulator.

`render_boxes` returns a `View` (rgb, depth in metres, K, pose, segmentation, labels) of a set of
coloured oriented boxes, exact to the pixel, so that lifting, fusion and localisation can be
checked against a known truth.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from perception.camera import View


@dataclass(frozen=True)
class SceneBox:
    """A solid coloured box with a segmentation id and a label."""

    seg_id: int
    label: str
    center: tuple[float, float, float]
    half_extents: tuple[float, float, float]
    color: tuple[int, int, int] = (128, 128, 128)
    rotation: tuple = field(default=((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)))


def render_boxes(
    boxes: list[SceneBox], K: np.ndarray, world_from_camera: np.ndarray, width: int, height: int,
    max_depth: float = 10.0,
) -> View:
    """Ray-cast `boxes` from a pinhole camera; background pixels get depth 0 (invalid), id 0."""
    K = np.asarray(K, dtype=np.float64)
    T = np.asarray(world_from_camera, dtype=np.float64)
    v, u = np.mgrid[0:height, 0:width]
    d_cam = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u, float)], -1)
    d_cam = d_cam.reshape(-1, 3)
    dirs = d_cam @ T[:3, :3].T  # world ray directions, scaled so that camera z = 1 per unit t
    origin = T[:3, 3]
    best_t = np.full(dirs.shape[0], np.inf)
    seg = np.zeros(dirs.shape[0], dtype=np.int32)
    rgb = np.zeros((dirs.shape[0], 3), dtype=np.uint8)
    for b in boxes:
        R = np.asarray(b.rotation, dtype=np.float64)
        o = (origin - np.asarray(b.center)) @ R  # into the box frame
        d = dirs @ R
        h = np.asarray(b.half_extents, dtype=np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / d
            t1 = (-h - o) * inv
            t2 = (h - o) * inv
        tmin = np.nanmax(np.minimum(t1, t2), axis=1)
        tmax = np.nanmin(np.maximum(t1, t2), axis=1)
        hit = (tmax >= np.maximum(tmin, 1e-6)) & (tmin > 1e-6) & (tmin < best_t)
        best_t[hit] = tmin[hit]
        seg[hit] = b.seg_id
        rgb[hit] = b.color
    depth = np.where(np.isfinite(best_t) & (best_t < max_depth), best_t, 0.0)  # t == camera z
    seg[depth == 0] = 0
    labels = {b.seg_id: b.label for b in boxes}
    return View(
        rgb=rgb.reshape(height, width, 3),
        depth=depth.reshape(height, width).astype(np.float32),
        K=K,
        world_from_camera=T,
        segmentation=seg.reshape(height, width),
        labels=labels,
    )


def cabinet_scene(
    apple_center: tuple[float, float, float] = (1.5, 0.0, 0.45),
    door_open: bool = True,
    decoy_color: tuple[int, int, int] | None = None,
    decoy_center: tuple[float, float, float] = (1.0, 0.3, 0.05),
) -> tuple[list[SceneBox], dict[str, tuple]]:
    """A floor, an open-fronted cabinet (facing -x) holding an 8 cm 'apple', optionally a door
    closing it and a look-alike 'ball' on the floor. Returns the boxes and the receptacle
    interiors as (center, half_extents) by id."""
    red = (200, 30, 30)
    wood = (150, 110, 70)
    boxes = [
        SceneBox(1, "floor", (1.0, 0.0, -0.01), (3.0, 3.0, 0.01), (90, 90, 90)),
        # cabinet 0.5 m deep (x 1.25..1.75), 0.8 m wide, shelves at z 0.4 and 0.8
        SceneBox(2, "cabinet", (1.75, 0.0, 0.45), (0.01, 0.4, 0.45), wood),   # back
        SceneBox(2, "cabinet", (1.5, -0.41, 0.45), (0.25, 0.01, 0.45), wood),  # left side
        SceneBox(2, "cabinet", (1.5, 0.41, 0.45), (0.25, 0.01, 0.45), wood),   # right side
        SceneBox(2, "cabinet", (1.5, 0.0, 0.39), (0.25, 0.4, 0.01), wood),     # lower shelf
        SceneBox(2, "cabinet", (1.5, 0.0, 0.91), (0.25, 0.4, 0.01), wood),     # top
        SceneBox(3, "apple", apple_center, (0.04, 0.04, 0.04), red),
    ]
    if not door_open:
        boxes.append(SceneBox(4, "door", (1.24, 0.0, 0.45), (0.01, 0.42, 0.46), wood))
    if decoy_color is not None:
        boxes.append(SceneBox(5, "ball", decoy_center, (0.05, 0.05, 0.05), decoy_color))
    receptacles = {
        "cabinet_0_upper": ((1.5, 0.0, 0.65), (0.24, 0.4, 0.25)),
        "cabinet_0_lower": ((1.5, 0.0, 0.19), (0.24, 0.4, 0.19)),
    }
    return boxes, receptacles
