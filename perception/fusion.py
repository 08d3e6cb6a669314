"""Lifting relevancy maps to world points and fusing views in a sparse world voxel grid.

`lift` turns one view and its (Q, H, W) relevancy into a relevancy-labelled point cloud;
`VoxelGrid` accumulates such clouds from many views into per-voxel mean relevancy (default 2 cm
voxels, optionally bounded to the kitchen). The grid is sparse: it holds only voxels that some
view has seen, keyed by an int64 voxel index, merged with `np.unique`/`np.searchsorted`.
`open_minus_closed` is the seed paper's trick against look-alikes: the absolute difference of the
relevancy of one viewpoint with a receptacle open and closed keeps what opening revealed.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from perception.camera import View, backproject

# Voxel indices are offset by this much per axis so that packed keys stay non-negative
# (21 bits per axis: about +-20 km at 2 cm).
_OFFSET = 1 << 20
_BITS = 21


@dataclass
class PointCloud:
    """World points (N, 3), their relevancy (N, Q) to `labels`, and colour (N, 3) uint8."""

    xyz: np.ndarray
    relevancy: np.ndarray
    rgb: np.ndarray
    labels: tuple[str, ...]

    def __len__(self) -> int:
        return int(self.xyz.shape[0])


def _as_maps(relevancy: np.ndarray, view: View) -> np.ndarray:
    maps = np.asarray(relevancy, dtype=np.float32)
    if maps.ndim == 2:
        maps = maps[None]
    if maps.ndim != 3 or maps.shape[1:] != (view.height, view.width):
        raise ValueError(f"relevancy shape {maps.shape} does not match view {view.height}x{view.width}")
    return maps


def lift(
    view: View,
    relevancy: np.ndarray,
    labels: Sequence[str] | None = None,
    stride: int = 1,
    mask: np.ndarray | None = None,
    with_rgb: bool = True,
) -> PointCloud:
    """Back-project the valid pixels of `view` with their relevancy ((Q,H,W) or (H,W)).

    with_rgb=False leaves `rgb` empty (fusion does not need colour)."""
    maps = _as_maps(relevancy, view)
    labels = tuple(labels) if labels is not None else tuple(f"q{i}" for i in range(maps.shape[0]))
    if len(labels) != maps.shape[0]:
        raise ValueError(f"{len(labels)} labels for {maps.shape[0]} relevancy maps")
    xyz, idx = backproject(view.depth, view.K, view.world_from_camera, mask=mask, stride=stride)
    rel = np.take(maps.reshape(maps.shape[0], -1), idx, axis=1).T
    rgb = np.take(view.rgb.reshape(-1, 3), idx, axis=0) if with_rgb else np.zeros((0, 3), np.uint8)
    return PointCloud(xyz=xyz, relevancy=np.ascontiguousarray(rel), rgb=rgb, labels=labels)


def open_minus_closed(rel_open: np.ndarray, rel_closed: np.ndarray) -> np.ndarray:
    """|open - closed| of the same viewpoint's relevancy: what opening the receptacle changed."""
    a = np.asarray(rel_open, dtype=np.float32)
    b = np.asarray(rel_closed, dtype=np.float32)
    if a.shape != b.shape:
        raise ValueError(f"open and closed relevancy differ in shape: {a.shape} vs {b.shape}")
    return np.abs(a - b)


class VoxelGrid:
    """Sparse world voxel grid of mean relevancy per label.

    labels: the phrases whose relevancy the grid holds, in the order of the maps fed to it.
    voxel_size: metres (default 0.02). bounds: optional (2, 3) [[xmin, ymin, zmin], [xmax, ...]];
    points outside are dropped. Learned state (after `integrate`): keys_ (M,) sorted int64,
    count_ (M,) points per voxel, rel_sum_ (M, Q), xyz_sum_ (M, 3), views_ (number integrated).
    """

    def __init__(
        self,
        labels: Sequence[str],
        voxel_size: float = 0.02,
        bounds: np.ndarray | Sequence[Sequence[float]] | None = None,
    ):
        if voxel_size <= 0:
            raise ValueError("voxel_size must be positive")
        self.labels = tuple(labels)
        if not self.labels:
            raise ValueError("a VoxelGrid needs at least one label")
        self.voxel_size = float(voxel_size)
        self.bounds = None if bounds is None else np.asarray(bounds, dtype=np.float64).reshape(2, 3)
        if self.bounds is not None:
            if np.any(self.bounds[1] <= self.bounds[0]):
                raise ValueError(f"bounds must have max > min per axis, got {self.bounds.tolist()}")
        Q = len(self.labels)
        self.keys_ = np.zeros(0, dtype=np.int64)
        self.count_ = np.zeros(0, dtype=np.int64)
        self.rel_sum_ = np.zeros((0, Q), dtype=np.float64)
        self.xyz_sum_ = np.zeros((0, 3), dtype=np.float64)
        self.views_ = 0

    def __len__(self) -> int:
        return int(self.keys_.size)

    # --- keys -------------------------------------------------------------------------------
    # Voxel (i, j, k) = floor(p / voxel_size), aligned to the world origin whether or not the
    # grid is bounded; bounds only drop points. Its key packs i, j, k into one int64.
    @staticmethod
    def _pack(ijk: np.ndarray) -> np.ndarray:
        g = ijk.astype(np.int64) + _OFFSET
        return (g[:, 0] << (2 * _BITS)) | (g[:, 1] << _BITS) | g[:, 2]

    @staticmethod
    def _unpack(keys: np.ndarray) -> np.ndarray:
        m = (1 << _BITS) - 1
        return np.stack([keys >> (2 * _BITS), (keys >> _BITS) & m, keys & m], axis=1) - _OFFSET

    def voxel_centers(self) -> np.ndarray:
        """(M, 3) centres of the occupied voxels."""
        return (self._unpack(self.keys_) + 0.5) * self.voxel_size

    def _group(self, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Voxel keys of the kept points: (unique keys, sort order of kept points, run starts).

        Sorting is the hot spot: keys relative to this batch's bounding box are small, so each
        is packed with its point index into one int64 and a plain value sort (much faster than
        argsort) yields both the grouping and the permutation.
        """
        inv = 1.0 / self.voxel_size
        cols = []
        keep = None
        for c in range(3):
            col = xyz[:, c]
            if self.bounds is not None:
                ok = (col >= float(self.bounds[0, c])) & (col < float(self.bounds[1, c]))
                keep = ok if keep is None else keep & ok
            cols.append(np.floor(col * inv).astype(np.int64))
        idx = np.arange(xyz.shape[0], dtype=np.int64)
        if keep is not None and not keep.all():
            idx = np.flatnonzero(keep)
            cols = [c.take(idx) for c in cols]
        n = idx.size
        if n == 0:
            return None
        lo = [int(c.min()) for c in cols]
        dims = [int(c.max()) - m + 1 for c, m in zip(cols, lo)]
        span = dims[0] * dims[1] * dims[2]
        nbits = max(int(n - 1).bit_length(), 1)
        if span.bit_length() + nbits <= 62:
            local = cols[0] - lo[0]
            local *= dims[1]
            local += cols[1]
            local -= lo[1]
            local *= dims[2]
            local += cols[2]
            local -= lo[2]
            local <<= nbits
            local |= np.arange(n, dtype=np.int64)
            local.sort()
            sk = local >> nbits
            order = idx.take(local & ((1 << nbits) - 1))
        else:  # a batch spanning kilometres: fall back to a general argsort
            packed = self._pack(np.stack(cols, axis=1))
            o = np.argsort(packed, kind="stable")
            sk, order = packed.take(o), idx.take(o)
        starts = np.flatnonzero(np.concatenate([[True], sk[1:] != sk[:-1]]))
        first = order.take(starts)
        ijk = np.stack([np.floor(xyz[:, c].take(first) * inv) for c in range(3)], axis=1)
        return self._pack(ijk), order, starts

    # --- accumulation -----------------------------------------------------------------------
    def integrate(self, xyz: np.ndarray, relevancy: np.ndarray) -> "VoxelGrid":
        """Add points (N, 3) with relevancy (N, Q) (or (N,) for one label)."""
        xyz = np.asarray(xyz).reshape(-1, 3)
        if xyz.dtype not in (np.float32, np.float64):
            xyz = xyz.astype(np.float64)
        rel = np.asarray(relevancy)
        if rel.ndim == 1:
            rel = rel[:, None]
        if rel.shape != (xyz.shape[0], len(self.labels)):
            raise ValueError(f"relevancy shape {rel.shape}, expected {(xyz.shape[0], len(self.labels))}")
        self.views_ += 1
        grouped = self._group(xyz)
        if grouped is None:
            return self
        uk, order, starts = grouped
        cnt = np.diff(np.append(starts, order.size))
        # np.take, not fancy indexing: several times faster on (N, k) rows
        if rel.shape[1] == 1:
            rsum = np.add.reduceat(rel[:, 0].take(order).astype(np.float64), starts)[:, None]
        else:
            rsum = np.add.reduceat(np.take(rel, order, axis=0).astype(np.float64), starts, axis=0)
        xsum = np.stack(
            [np.add.reduceat(xyz[:, c].take(order).astype(np.float64), starts) for c in range(3)], axis=1
        )
        self._merge(uk, cnt, rsum, xsum)
        return self

    def _merge(self, uk: np.ndarray, cnt: np.ndarray, rsum: np.ndarray, xsum: np.ndarray) -> None:
        M = self.keys_.size
        pos = np.searchsorted(self.keys_, uk)
        hit = pos < M
        hit[hit] = self.keys_[pos[hit]] == uk[hit]
        if hit.any():
            p = pos[hit]
            self.count_[p] += cnt[hit]
            self.rel_sum_[p] += rsum[hit]
            self.xyz_sum_[p] += xsum[hit]
        new = ~hit
        if new.any():
            # uk is sorted, so inserting at the searchsorted positions keeps keys_ sorted (one
            # linear pass per array, unlike a re-sort whose cost grows with the grid).
            p = pos[new]
            self.keys_ = np.insert(self.keys_, p, uk[new])
            self.count_ = np.insert(self.count_, p, cnt[new])
            self.rel_sum_ = np.insert(self.rel_sum_, p, rsum[new], axis=0)
            self.xyz_sum_ = np.insert(self.xyz_sum_, p, xsum[new], axis=0)

    def integrate_cloud(self, cloud: PointCloud) -> "VoxelGrid":
        if tuple(cloud.labels) != self.labels:
            raise ValueError(f"cloud labels {cloud.labels} differ from grid labels {self.labels}")
        return self.integrate(cloud.xyz, cloud.relevancy)

    def integrate_view(
        self,
        view: View,
        relevancy: np.ndarray,
        closed_relevancy: np.ndarray | None = None,
        stride: int = 1,
    ) -> "VoxelGrid":
        """Lift and add one view. With `closed_relevancy` (same viewpoint, receptacle closed),
        the open-minus-closed difference is fused instead of the open view's relevancy."""
        if closed_relevancy is not None:
            relevancy = open_minus_closed(relevancy, closed_relevancy)
        return self.integrate_cloud(lift(view, relevancy, self.labels, stride=stride, with_rgb=False))

    # --- read-out ---------------------------------------------------------------------------
    def relevancy(self, label: str | int | None = None) -> np.ndarray:
        """Mean relevancy per voxel: (M, Q), or (M,) for one label (name or index)."""
        mean = self.rel_sum_ / np.maximum(self.count_, 1)[:, None]
        if label is None:
            return mean
        return mean[:, self._label_index(label)]

    def positions(self) -> np.ndarray:
        """(M, 3) mean position of the points in each voxel (finer than the voxel centre)."""
        return self.xyz_sum_ / np.maximum(self.count_, 1)[:, None]

    def _label_index(self, label: str | int) -> int:
        if isinstance(label, (int, np.integer)):
            return int(label)
        try:
            return self.labels.index(label)
        except ValueError:
            raise KeyError(f"label {label!r} not in grid labels {self.labels}") from None


def fuse_views(
    views: Sequence[View],
    relevancies: Sequence[np.ndarray],
    labels: Sequence[str],
    closed_relevancies: Sequence[np.ndarray | None] | None = None,
    voxel_size: float = 0.02,
    bounds: np.ndarray | None = None,
    stride: int = 1,
) -> VoxelGrid:
    """One grid from several views and their (Q, H, W) relevancy maps."""
    if len(views) != len(relevancies):
        raise ValueError(f"{len(views)} views but {len(relevancies)} relevancy maps")
    closed = list(closed_relevancies) if closed_relevancies is not None else [None] * len(views)
    grid = VoxelGrid(labels, voxel_size=voxel_size, bounds=bounds)
    for view, rel, rc in zip(views, relevancies, closed):
        grid.integrate_view(view, rel, closed_relevancy=rc, stride=stride)
    return grid
