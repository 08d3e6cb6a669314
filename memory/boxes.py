"""The one oriented box of the project: receptacle interiors for tasks, perception and memory.

It lives here because memory is the lowest package: memory imports none of the others, while
perception (never tasks) and tasks may both import memory, so a box defined here reaches every
package without crossing a border. tasks builds receptacle interiors as `Box`es, perception
localises into them and memory fits and weighs its belief over them; nothing converts between kinds.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np


@dataclass(frozen=True)
class Box:
    """An oriented box in world coordinates: `rotation` maps box coordinates to world (world-from-box,
    3x3, orthonormal); `kind` is the receptacle kind ("drawer", "fridge", ...) or "" when none."""

    id: str
    center: np.ndarray
    half_extents: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    kind: str = ""

    def __post_init__(self) -> None:
        c = np.asarray(self.center, dtype=float).reshape(-1)
        h = np.asarray(self.half_extents, dtype=float).reshape(-1)
        r = np.asarray(self.rotation, dtype=float)
        if c.shape != (3,) or h.shape != (3,) or r.shape != (3, 3):
            raise ValueError(f"box {self.id!r}: center and half_extents need 3 values, rotation 3x3")
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(h)) and np.all(np.isfinite(r))):
            raise ValueError(f"box {self.id!r}: non-finite geometry")
        if np.any(h < 0):
            raise ValueError(f"box {self.id!r}: negative half extents {h.tolist()}")
        if not np.allclose(r.T @ r, np.eye(3), atol=1e-6):
            raise ValueError(f"box {self.id!r}: rotation is not orthonormal")
        object.__setattr__(self, "id", str(self.id))
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "half_extents", h)
        object.__setattr__(self, "rotation", r)
        object.__setattr__(self, "kind", str(self.kind or ""))

    @property
    def volume(self) -> float:
        """Volume in cubic metres (the smallest of several containing boxes is the most specific)."""
        return float(np.prod(2.0 * self.half_extents))

    def contains(self, points: Any, margin: float = 0.0) -> np.ndarray:
        """(n,) bool: which of the (n, 3) world points lie inside the box grown by `margin` metres
        on every side (boundary included)."""
        local = (np.asarray(points, dtype=float).reshape(-1, 3) - self.center) @ self.rotation
        return np.all(np.abs(local) <= self.half_extents + margin, axis=1)

    def corners(self) -> np.ndarray:
        """(8, 3) world corners; corner 4*i + 2*j + k has signs (-1, +1)[i, j, k] along the box axes."""
        signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1], indexing="ij")).reshape(3, -1).T
        return self.center + (signs * self.half_extents) @ self.rotation.T

    def to_json(self) -> dict:
        """Plain lists and strings keyed like the fields, so `Box(**box.to_json())` rebuilds it."""
        return {"id": self.id, "kind": self.kind, "center": self.center.tolist(),
                "half_extents": self.half_extents.tolist(), "rotation": self.rotation.tolist()}


def containing(boxes: Sequence[Box], points: Any) -> np.ndarray:
    """(n, m) bool matrix: point i inside box j."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(boxes) == 0:
        return np.zeros((len(p), 0), dtype=bool)
    return np.stack([b.contains(p) for b in boxes], axis=1)
