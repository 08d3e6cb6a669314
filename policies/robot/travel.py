"""Travel over a home's floor plan: how far the robot walks from where it stands to a receptacle, and
in how many simulated seconds. In one kitchen a straight line is near enough (every front faces the
same floor), and the kitchen keeps it; in a home a wall stands between most pairs of places, so the
search's cost model (`policies.robot.search.CostModel`) and the sweep's tour read the length of the
shortest path over the free floor instead, through the doorways (`tasks.floorplan.FloorPlan.distances`).

A receptacle is reached at the place the robot searches it from: a door's or drawer's standoff, a
surface's viewing pose. A point inside furniture (a receptacle's centre, where a search policy's
abstract plan stands) is taken to the nearest free floor of its own room, never through a wall.
"""
from __future__ import annotations

from collections import OrderedDict
from typing import Sequence

import numpy as np

# m/s of simulated time over the path's length, turns and starts included (the kitchen's straight-line
# cost model charges 0.5 m/s too)
HOME_SPEED = 0.5
SEARCH_STANDOFF = 1.0  # m: where a surface is looked at from (policies.robot.sweep.VIEW_DISTANCE)


class FloorTravel:
    """Path lengths (m) and travel times (s) over `plan` between the robot and `receptacles`' search
    poses; `rooms`: the home's layout (HomeLayout) whose rooms keep snapped points on their side."""

    def __init__(self, plan, receptacles: Sequence, layout=None, speed: float = HOME_SPEED, cache: int = 64) -> None:
        if speed <= 0:
            raise ValueError(f"speed must be positive, got {speed}")
        self.plan, self.layout, self.speed = plan, layout, float(speed)
        self._cells = {r.id: self._cell(r.standoff(0.75 if r.articulated else SEARCH_STANDOFF)[:2], r.box.center[:2])
                       for r in receptacles}
        self._fields: OrderedDict = OrderedDict()
        self._cache = cache

    def _cell(self, xy, home_xy=None) -> tuple[int, int]:
        """The free cell a point stands for: itself if free, else the nearest free one in its room
        (`home_xy`: the point whose room that is, e.g. the receptacle's centre)."""
        plan = self.plan
        if plan.is_free(xy):
            return plan.to_cell(xy)
        room = self.layout.room_at(home_xy if home_xy is not None else xy) if self.layout is not None else None
        return plan.to_cell(plan.nearest_free(xy, within=None if room is None else room.rect))

    def field(self, xy) -> np.ndarray:
        """Metres from (x, y) to every cell (cached per start cell)."""
        start = self._cell(np.asarray(xy, float)[:2])
        if start not in self._fields:
            self._fields[start] = self.plan.distances(self.plan.to_world(start))
            if len(self._fields) > self._cache:
                self._fields.popitem(last=False)
        self._fields.move_to_end(start)
        return self._fields[start]

    def metres(self, position, ids: Sequence[str]) -> np.ndarray:
        """Path length from `position` ((x, y) or (x, y, z)) to each receptacle's search pose."""
        f = self.field(position)
        return np.array([f[self._cells[i]] for i in ids], float)

    def __call__(self, position, ids: Sequence[str]) -> np.ndarray:
        """Simulated seconds of travel from `position` to each of `ids`: `metres` / speed."""
        return self.metres(position, ids) / self.speed


def home_travel(env, speed: float = HOME_SPEED) -> FloorTravel | None:
    """A FloorTravel over the env's static floor plan in a home (HomeSearch-v1), None in a kitchen
    (whose straight lines the kitchen's results were made with)."""
    u = env.unwrapped
    if getattr(u, "SCENE", "kitchen") != "home":
        return None
    kept = getattr(u, "_floor_travel", None)  # one per scene: its fields are cached
    if kept is None or kept.plan is not u.floorplan or kept.speed != speed:
        kept = u._floor_travel = FloorTravel(u.floorplan, u.receptacles, u.layout, speed)
    return kept


__all__ = ["HOME_SPEED", "FloorTravel", "home_travel"]
