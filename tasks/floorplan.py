"""The floor as an occupancy grid: where the robot's base may stand, from the layout alone.

Obstacles are the furniture footprints and the walls, inflated by the robot's radius, so a free
cell is a place the base centre can be. Planners (policies/) search this grid; the environment
uses it to start the robot at a free spot.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np

from tasks.layout import KitchenLayout

ROBOT_RADIUS = 0.36  # Fetch's base is about 0.56 m across; a margin for the tucked arm and control error


@dataclass
class FloorPlan:
    origin: np.ndarray  # world xy of cell (0, 0)'s centre
    resolution: float  # metres per cell
    free: np.ndarray  # bool (H, W), indexed [iy, ix]

    @classmethod
    def from_layout(cls, layout: KitchenLayout, resolution: float = 0.05, radius: float = ROBOT_RADIUS) -> "FloorPlan":
        lx, ly = layout.room
        w, h = int(np.ceil(lx / resolution)), int(np.ceil(ly / resolution))
        origin = np.array([-lx / 2 + resolution / 2, -ly / 2 + resolution / 2])
        occ = np.zeros((h, w), np.uint8)
        for corners, _ in layout.footprints():
            pix = np.round((corners - origin) / resolution).astype(np.int32)
            cv2.fillConvexPoly(occ, pix, 1)
        # Inflate by the robot radius (a disc), and keep the same distance from the walls.
        r = int(np.ceil(radius / resolution))
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        occ = cv2.dilate(occ, kernel)
        occ[:r, :] = occ[-r:, :] = 1
        occ[:, :r] = occ[:, -r:] = 1
        return cls(origin, resolution, occ == 0)

    @classmethod
    def from_home(cls, home, resolution: float = 0.05, radius: float = ROBOT_RADIUS) -> "FloorPlan":
        """The floor of a home (tasks.home.HomeLayout): free inside the rooms and through the doorways,
        less the furniture, inflated by the robot's radius as the kitchen's is. The grid's cells line
        up with the kitchen's own plan (the kitchen is centred on the origin), so its floor is cut the
        same way in both."""
        lx, ly = home.kitchen.room
        e = home.extent()
        kx, ky = -lx / 2 + resolution / 2, -ly / 2 + resolution / 2  # the kitchen plan's cell (0, 0)
        origin = np.array([kx - resolution * np.ceil((kx - e.x0) / resolution),
                           ky - resolution * np.ceil((ky - e.y0) / resolution)])
        w = int(np.ceil((e.x1 - origin[0]) / resolution)) + 1
        h = int(np.ceil((e.y1 - origin[1]) / resolution)) + 1
        xs = origin[0] + np.arange(w) * resolution
        ys = origin[1] + np.arange(h) * resolution
        inside = np.zeros((h, w), bool)
        for r in [room.rect for room in home.rooms] + [d.gap() for d in home.doorways]:
            inside |= ((ys[:, None] > r.y0) & (ys[:, None] < r.y1)) & ((xs[None, :] > r.x0) & (xs[None, :] < r.x1))
        occ = (~inside).astype(np.uint8)
        for corners, _ in home.footprints():
            pix = np.round((corners - origin) / resolution).astype(np.int32)
            cv2.fillConvexPoly(occ, pix, 1)
        r = int(np.ceil(radius / resolution))
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        return cls(origin, resolution, cv2.dilate(occ, kernel) == 0)

    def with_obstacles(self, segments: list[tuple[np.ndarray, np.ndarray, float]], radius: float = ROBOT_RADIUS) -> "FloorPlan":
        """A copy with extra obstacles: (start xy, end xy, half thickness) segments, inflated by `radius`."""
        occ = (~self.free).astype(np.uint8)
        extra = np.zeros_like(occ)
        for a, b, half in segments:
            pa = tuple(int(v) for v in np.round((np.asarray(a) - self.origin) / self.resolution))
            pb = tuple(int(v) for v in np.round((np.asarray(b) - self.origin) / self.resolution))
            thick = max(1, int(np.ceil(2 * (half + radius) / self.resolution)))
            cv2.line(extra, pa, pb, 1, thickness=thick)
        return FloorPlan(self.origin, self.resolution, (occ | extra) == 0)

    def to_cell(self, xy) -> tuple[int, int]:
        ix, iy = np.round((np.asarray(xy, float)[:2] - self.origin) / self.resolution).astype(int)
        return int(iy), int(ix)

    def to_world(self, cell) -> np.ndarray:
        iy, ix = cell
        return self.origin + np.array([ix, iy]) * self.resolution

    def is_free(self, xy) -> bool:
        iy, ix = self.to_cell(xy)
        h, w = self.free.shape
        return 0 <= iy < h and 0 <= ix < w and bool(self.free[iy, ix])

    def sample_free(self, rng: np.random.Generator) -> np.ndarray:
        """A uniformly random free position (x, y)."""
        cells = np.argwhere(self.free)
        if len(cells) == 0:
            raise RuntimeError("the floor plan has no free cell")
        return self.to_world(cells[rng.integers(len(cells))])

    def reachable_from(self, xy) -> np.ndarray:
        """Bool grid of the free cells connected (8-neighbours) to `xy` (snapped to the nearest free cell)."""
        from scipy import ndimage

        start = xy if self.is_free(xy) else self.nearest_free(xy)
        labels, _ = ndimage.label(self.free, structure=np.ones((3, 3), int))
        return labels == labels[self.to_cell(start)]

    def nearest_free(self, xy, within=None) -> np.ndarray:
        """The free cell nearest (x, y); `within`: a rectangle (x0, y0, x1, y1 attributes, a home's
        room) to look in first, so that a point in a piece of furniture is not snapped through a wall."""
        cells = np.argwhere(self.free)
        world = self.origin + cells[:, ::-1] * self.resolution
        if within is not None:
            mine = (world[:, 0] >= within.x0) & (world[:, 0] <= within.x1) & (world[:, 1] >= within.y0) & (world[:, 1] <= within.y1)
            if mine.any():
                world = world[mine]
        return world[np.argmin(np.linalg.norm(world - np.asarray(xy)[:2], axis=1))]

    def distances(self, xy) -> np.ndarray:
        """(H, W) metres of the shortest 8-connected path over free cells from (x, y) (snapped to the
        nearest free cell) to each cell; inf where none reaches. scipy's Dijkstra on the grid graph,
        built once per plan."""
        from scipy.sparse.csgraph import dijkstra

        start = xy if self.is_free(xy) else self.nearest_free(xy)
        iy, ix = self.to_cell(start)
        d = dijkstra(self._graph, indices=iy * self.free.shape[1] + ix)
        return d.reshape(self.free.shape) * self.resolution

    @functools.cached_property
    def _graph(self):
        """The free cells' 8-neighbour graph (CSR), edges weighted by their length in cells."""
        from scipy.sparse import coo_matrix

        h, w = self.free.shape
        idx = np.arange(h * w).reshape(h, w)
        rows, cols, cost = [], [], []
        for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
            ys, ys2 = slice(0, h - dy), slice(dy, h)
            xs, xs2 = (slice(0, w - dx), slice(dx, w)) if dx >= 0 else (slice(-dx, w), slice(0, w + dx))
            ok = self.free[ys, xs] & self.free[ys2, xs2]
            a, b = idx[ys, xs][ok], idx[ys2, xs2][ok]
            rows += [a, b]
            cols += [b, a]
            cost += [np.full(2 * len(a), np.hypot(dy, dx))]
        return coo_matrix((np.concatenate(cost), (np.concatenate(rows), np.concatenate(cols))), shape=(h * w, h * w)).tocsr()
