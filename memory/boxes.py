"""Receptacles as memory sees them: named, oriented boxes in the world frame.

The simulator's own receptacle records only need the attributes `id`, `center`, `half_extents` and
`rotation` to be used wherever memory takes a box; `as_box` turns any such record into a `Box`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence

import numpy as np


@dataclass(frozen=True)
class Box:
    """An oriented box: `rotation` maps box coordinates to world (world-from-box, 3x3)."""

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
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "half_extents", h)
        object.__setattr__(self, "rotation", r)

    @property
    def volume(self) -> float:
        return float(np.prod(2.0 * self.half_extents))

    def contains(self, points: Any) -> np.ndarray:
        """Which of the (n, 3) world points lie inside the box (boundary included)."""
        return contains(self, points)


def contains(box: Any, points: Any) -> np.ndarray:
    """Vectorised inside test for any box-like record; returns a bool array of shape (n,)."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    local = (p - np.asarray(box.center, dtype=float)) @ np.asarray(box.rotation, dtype=float)
    return np.all(np.abs(local) <= np.asarray(box.half_extents, dtype=float), axis=1)


def as_box(record: Any) -> Box:
    """A `Box` from anything with `.id, .center, .half_extents, .rotation` (and maybe `.kind`)."""
    if isinstance(record, Box):
        return record
    return Box(
        id=str(record.id),
        center=record.center,
        half_extents=record.half_extents,
        rotation=getattr(record, "rotation", np.eye(3)),
        kind=str(getattr(record, "kind", "") or ""),
    )


def as_boxes(records: Iterable[Any]) -> list[Box]:
    boxes = [as_box(r) for r in records]
    ids = [b.id for b in boxes]
    if len(set(ids)) != len(ids):
        raise ValueError(f"receptacle ids must be unique, got {ids}")
    return boxes


def containing(boxes: Sequence[Any], points: Any) -> np.ndarray:
    """(n, m) bool matrix: point i inside box j."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(boxes) == 0:
        return np.zeros((len(p), 0), dtype=bool)
    return np.stack([contains(b, p) for b in boxes], axis=1)
