"""Can the robot's head camera see an object where a habit puts it? Geometry only, no simulator.

The question is asked before any episode (`hideseek habit check`): a habit that puts the keys flat
on a wall shelf above the robot's eyes produces placements no perception can find, and the fault
is the habit's. The model is a side view through the receptacle's front: the object is a box
(its height, its footprint's diameter deep) resting on the receptacle's floor at the cluster's
depth, the camera stands in front at a distance and an eye height the robot can reach, and what
the front's edges hide is cut away: an open surface above the eye hides what is below the ray
over its front edge; a shelf behind a door (fridge, cabinet) is seen through its opening, between
its floor and the board above; an open drawer is seen from above, past the top of its front wall,
which hides the floor just behind it. The answer is the most pixel rows of the object any such
vantage shows, at the head camera's native density (the second look's), against MIN_ROWS.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tasks.camera import HEAD_FOVY, HEAD_NATIVE_SIZE

# m: the head camera's lowest and highest point over the torso's range (0-0.386 m) and the head's tilt
# (up to 0.76 rad up), from the camera link's pose on ManiSkill's Fetch (tests/test_visibility.py's sim
# test reads it again): 1.032 m (torso down, tilted down) to 1.479 m (torso up, tilted fully up)
EYE_HEIGHTS = (1.032, 1.479)
# m, horizontal, from a receptacle's front (an open drawer's front wall) to the camera: the base centre
# stands at least 0.46 m off a moving front (the skills' BASE_CLEARANCE) and the camera sits 0.16 m
# ahead of it; 3 m is about the depth of the kitchens' free floor
DISTANCES = (0.3, 3.0)
PX_PER_RAD = HEAD_NATIVE_SIZE[1] / 2 / np.tan(HEAD_FOVY / 2)  # 579 rows per radian near the image centre
MIN_ROWS = 4.0  # rows of the object the second look needs: fewer is a sliver no detector tells from noise


@dataclass(frozen=True)
class Sightline:
    """The best vantage on an object in a receptacle: how many rows of it show, from where."""

    rows: float
    distance: float  # m, front to camera
    eye: float  # m, camera height
    reason: str = ""  # why it cannot be seen ("" when it can)

    @property
    def seeable(self) -> bool:
        return not self.reason

    def to_json(self) -> dict:
        return {"rows": round(self.rows, 1), "distance": round(self.distance, 2), "eye": round(self.eye, 3),
                "seeable": self.seeable, "reason": self.reason}


def visible_rows(depth: float, height: float, size: float, floor: float, opening: float | None,
                 distance: float, eye: float, wall: float | None = None) -> float:
    """Pixel rows of an object (`size` deep, `height` tall, its near face `depth` behind the front
    edge, resting at `floor`) seen from `distance` in front of the edge at height `eye`; `opening`:
    the height of the board above (None: open above); `wall`: the height of the front's top edge
    (None: the floor's own edge). Rows are the span of elevation angles of the object's side-view
    corners left between the edges' sightlines, at PX_PER_RAD."""
    xs = distance + np.array([depth, depth, depth + size, depth + size])
    zs = np.array([floor, floor + height, floor, floor + height]) - eye
    a = np.arctan2(zs, xs)
    lo, hi = float(a.min()), float(a.max())
    # the front's lower edge hides what lies below the ray over it (a shelf's board above the eye,
    # a drawer's front wall seen from above; a surface below the eye shows everything behind its edge)
    lo = max(lo, float(np.arctan2((floor if wall is None else wall) - eye, distance)))
    if opening is not None and opening < eye:  # the board above the opening hides what lies above its ray
        hi = min(hi, float(np.arctan2(opening - eye, distance)))
    return max(0.0, hi - lo) * PX_PER_RAD


def best_sightline(rec, height: float, radius: float, local_xy=(0.0, 0.0), steps: int = 25) -> Sightline:
    """The vantage (distance in DISTANCES, eye in EYE_HEIGHTS) that shows most rows of an object of
    `height` and footprint `radius` resting in receptacle `rec` at `local_xy` (interior frame,
    relative to its centre: x towards the front)."""
    box = rec.box
    floor, top = float(box.center[2] - box.half_extents[2]), float(box.center[2] + box.half_extents[2])
    drawer = rec.kind == "drawer"  # pulled out, open above, its front wall as high as its interior
    # the front edge, from the interior's centre: a drawer's inner front wall, another front's face
    edge = float(box.half_extents[0]) if drawer else float(rec.front_x - rec.local_center[0])
    depth = max(0.0, edge - (float(local_xy[0]) + radius))
    opening = None if rec.kind == "surface" or drawer else top
    wall = top if drawer else None
    best = Sightline(-1.0, 0.0, 0.0)
    for eye in np.linspace(*EYE_HEIGHTS, 5):
        for d in np.linspace(*DISTANCES, steps):
            rows = visible_rows(depth, height, 2 * radius, floor, opening, float(d), float(eye), wall)
            if rows > best.rows:
                best = Sightline(rows, float(d), float(eye))
    if best.rows < MIN_ROWS:
        where = (f"its floor is {floor:.2f} m high, {floor - EYE_HEIGHTS[1]:+.2f} m from the robot's highest eye"
                 if floor > EYE_HEIGHTS[1] - 0.1 else f"{depth:.2f} m behind the front")
        return Sightline(best.rows, best.distance, best.eye,
                         f"at most {best.rows:.1f} pixel rows of it show from anywhere in front (need {MIN_ROWS:g}): "
                         f"{height * 100:.1f} cm tall, {where}")
    return best


__all__ = ["EYE_HEIGHTS", "DISTANCES", "MIN_ROWS", "PX_PER_RAD", "Sightline", "visible_rows", "best_sightline"]
