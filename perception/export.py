"""Writing what perception saw: heatmap overlays, the fused cloud as PLY, a top-down relevancy plot.

Pure numpy/OpenCV (matplotlib only inside `topdown_plot`); the inputs are perception's own records,
so the `perceive` command and notebooks draw the same pictures.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import cv2
import numpy as np

from memory.boxes import Box
from perception.fusion import VoxelGrid
from perception.localize import Detection


def heat_colors(values: np.ndarray, vmax: float | None = None) -> np.ndarray:
    """(N,) relevancy to (N, 3) uint8 RGB with OpenCV's JET map, 0 -> blue, vmax -> red."""
    v = np.asarray(values, dtype=np.float32).reshape(-1)
    top = float(vmax) if vmax is not None else (float(v.max()) if v.size else 1.0)
    u8 = np.clip(255.0 * v / max(top, 1e-9), 0, 255).astype(np.uint8)
    bgr = cv2.applyColorMap(u8.reshape(-1, 1), cv2.COLORMAP_JET).reshape(-1, 3)
    return bgr[:, ::-1].copy()


def overlay_heatmap(rgb: np.ndarray, relevancy: np.ndarray, alpha: float = 0.7,
                    vmax: float | None = 1.0) -> np.ndarray:
    """The image in dimmed grey with a (H, W) relevancy map blended on in colour, more opaque
    where relevancy is higher (an object's own colour cannot hide its heat)."""
    rgb = np.asarray(rgb, dtype=np.uint8)
    rel = np.asarray(relevancy, dtype=np.float32)
    if rel.shape != rgb.shape[:2]:
        raise ValueError(f"relevancy {rel.shape} does not match image {rgb.shape[:2]}")
    top = float(vmax) if vmax is not None else max(float(rel.max()), 1e-9)
    grey = 0.75 * cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(np.float32)[..., None]
    w = (alpha * np.sqrt(np.clip(rel / top, 0.0, 1.0)))[..., None]
    heat = heat_colors(rel, vmax=top).reshape(rgb.shape).astype(np.float32)
    return np.clip((1.0 - w) * grey + w * heat, 0, 255).astype(np.uint8)


def write_ply(path: str | Path, xyz: np.ndarray, rgb: np.ndarray, relevancy: np.ndarray | None = None) -> None:
    """Binary little-endian PLY of points (N, 3) with colours (N, 3) uint8 and optional relevancy (N,)."""
    xyz = np.asarray(xyz, dtype=np.float32).reshape(-1, 3)
    rgb = np.asarray(rgb, dtype=np.uint8).reshape(-1, 3)
    if len(rgb) != len(xyz):
        raise ValueError(f"{len(xyz)} points but {len(rgb)} colours")
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("red", "u1"), ("green", "u1"), ("blue", "u1")]
    if relevancy is not None:
        fields.append(("relevancy", "<f4"))
    rec = np.empty(len(xyz), dtype=fields)
    rec["x"], rec["y"], rec["z"] = xyz.T
    rec["red"], rec["green"], rec["blue"] = rgb.T
    if relevancy is not None:
        rec["relevancy"] = np.asarray(relevancy, dtype=np.float32).reshape(-1)
    types = {"<f4": "float", "u1": "uchar"}
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {len(xyz)}"]
    header += [f"property {types[t]} {n}" for n, t in fields] + ["end_header"]
    with open(path, "wb") as f:
        f.write(("\n".join(header) + "\n").encode("ascii"))
        f.write(rec.tobytes())


def write_grid_ply(path: str | Path, grid: VoxelGrid, label: str | int = 0) -> int:
    """The fused grid as a PLY: one point per voxel at its mean position, coloured by relevancy."""
    rel = grid.relevancy(label)
    write_ply(path, grid.positions(), heat_colors(rel, vmax=max(float(rel.max(initial=0.0)), 1e-9)), rel)
    return len(grid)


def _box_outline(box: Box) -> np.ndarray:
    """(5, 2) x-y outline of a box's footprint, closed."""
    h = np.asarray(box.half_extents, dtype=np.float64)
    R = np.asarray(box.rotation, dtype=np.float64).reshape(3, 3)
    c = np.asarray(box.center, dtype=np.float64)
    sq = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]], dtype=np.float64) * h[:2]
    local = np.column_stack([sq, np.zeros(len(sq))])
    return (local @ R.T + c)[:, :2]


def topdown_plot(path: str | Path, grid: VoxelGrid, label: str | int = 0,
                 detection: Detection | None = None, truth: Sequence[float] | None = None,
                 boxes: Sequence[Box] = (), bounds: np.ndarray | None = None, title: str = "") -> None:
    """PNG of the grid seen from above: seen voxels in grey, relevant ones coloured by relevancy
    (the brightest on top), receptacle outlines, the ground truth (x) and the detection (circle)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rel = grid.relevancy(label)
    xyz = grid.positions()
    fig, ax = plt.subplots(figsize=(7, 6), dpi=110)
    if len(grid):
        top = max(float(rel.max()), 1e-9)
        bg = rel < 0.05 * top  # what was seen but is not relevant: grey, small
        ax.scatter(xyz[bg, 0], xyz[bg, 1], c="0.85", s=1, linewidths=0)
        fg = np.flatnonzero(~bg)
        fg = fg[np.argsort(rel[fg])]  # brightest drawn last, on top
        sc = ax.scatter(xyz[fg, 0], xyz[fg, 1], c=rel[fg], s=3 + 25 * rel[fg] / top, cmap="jet",
                        vmin=0.0, vmax=top, linewidths=0)
        fig.colorbar(sc, ax=ax, label="relevancy (max over height)")
    for b in boxes:
        o = _box_outline(b)
        ax.plot(o[:, 0], o[:, 1], color="0.4", lw=0.8)
        ax.text(float(b.center[0]), float(b.center[1]), str(b.id), fontsize=6, color="0.3",
                ha="center", va="center")
    if truth is not None:
        ax.scatter([truth[0]], [truth[1]], marker="x", s=90, c="white", linewidths=2.5, zorder=5)
        ax.scatter([truth[0]], [truth[1]], marker="x", s=70, c="black", linewidths=1.2, zorder=6, label="ground truth")
    if detection is not None and detection.found:
        p = detection.position
        ax.scatter([p[0]], [p[1]], marker="o", s=260, facecolors="none", edgecolors="magenta",
                   linewidths=1.8, zorder=7, label=f"detection ({detection.receptacle})")
    if bounds is not None:
        b = np.asarray(bounds)
        ax.set_xlim(b[0, 0], b[1, 0])
        ax.set_ylim(b[0, 1], b[1, 1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"relevancy of {grid.labels[grid._label_index(label)]!r}, top view")
    if truth is not None or (detection is not None and detection.found):
        ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
