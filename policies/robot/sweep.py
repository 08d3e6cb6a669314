"""Visiting a stop, and the sweep: visit every receptacle, look at it closed, open it with the
gripper, look inside, close it.

`visit` is the one way the robot visits a stop, for the search, the sweep and a day's revisit: view
it closed if asked, open it (a surface: nothing to open), view it open, let the caller inspect the
open views while it is still open, close it unless the caller keeps it open (a find).

Receptacles that share a door (the fridge's shelves) are one stop. Stops are visited in greedy
nearest-neighbour order from where the robot stands (the kitchen has a dozen stops, for which a
greedy tour is within a few percent of the best one). Every view is a `ViewRecord` that perception
consumes as it is: a `perception.View` (rgb, depth in metres, intrinsics, world-from-camera,
segmentation and its labels) plus the receptacle, whether it was open, the joint position and the
simulation time.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from perception import View
from policies.robot.skills.articulate import TUCK_TORSO, can_look_in, close_receptacle, open_receptacle
from policies.robot.skills.look import look_at
from policies.robot.skills.navigate import navigate_to
from policies.robot.skills.robot import Robot, SkillResult
from policies.robot.travel import home_travel

VIEW_DISTANCE = 1.0  # m from the front, to see an open interior whole
HIGH = 1.2  # interiors centred above this are seen with the torso raised
LOW_TORSO = TUCK_TORSO  # m: the torso lift for views of low interiors, where the tucked arm keeps it
# m: raised for interiors above HIGH, and for open drawers: from higher up the camera looks down past
# a drawer's front wall at the floor just behind it (docs/findable.md; the views dataset samples up to it too)
HIGH_TORSO = 0.38


@dataclass
class ViewRecord:
    view: View
    receptacle: str
    opened: bool
    joint_position: float | None
    sim_time: float


@dataclass
class SweepResult:
    views: list[ViewRecord] = field(default_factory=list)
    skills: list[SkillResult] = field(default_factory=list)
    order: list[str] = field(default_factory=list)
    wall_seconds: float = 0.0
    sim_seconds: float = 0.0


def stops(receptacles: Sequence) -> list[list]:
    """Receptacles grouped by what must be opened to see them: one group per joint, surfaces alone."""
    groups: dict[str, list] = {}
    for r in receptacles:
        groups.setdefault(r.joint or r.id, []).append(r)
    return list(groups.values())


def greedy_order(groups: list[list], start_xy, travel=None) -> list[list]:
    """Nearest-neighbour tour over the groups' standoff points: in a straight line, or with `travel`
    (a home's policies.robot.travel.FloorTravel) by the path over the floor, so that a room is done
    before the next (a wall between two fronts makes them far)."""
    left = list(groups)
    here = np.asarray(start_xy, float)
    out = []
    while left:
        if travel is None:
            d = [np.hypot(*(np.array(g[0].standoff()[:2]) - here)) for g in left]
        else:
            d = list(travel.metres(here, [g[0].id for g in left]))
        g = left.pop(int(np.argmin(d)))
        out.append(g)
        here = np.array(g[0].standoff()[:2])
    return out


def look_points(rec, q: float = 0.0) -> list[np.ndarray]:
    """Points to centre the head on so that the interior is seen whole: its centre, and for wide
    interiors also its left and right thirds."""
    box = rec.box_at(q)
    pts = [box.center]
    width = 2 * box.half_extents[1]
    if width > 0.9:
        lateral = box.rotation[:, 1]
        pts += [box.center + lateral * width / 3, box.center - lateral * width / 3]
    return pts


def view_pose(robot: Robot, rec) -> tuple[float, float, float]:
    """A free base pose facing the receptacle from VIEW_DISTANCE, nearest first among a few."""
    plan = robot.u.current_floorplan()
    for dist in (VIEW_DISTANCE, 1.2, 0.85, 1.4):
        for lat in (0.0, 0.2, -0.2, 0.4, -0.4):
            pose = rec.standoff(dist, lat)
            if plan.is_free(pose[:2]):
                return pose
    return rec.standoff(VIEW_DISTANCE)


def capture_views(robot: Robot, recs: list, opened: bool, log: Callable[[str], None] | None = None,
                  on_view: Callable[[ViewRecord], None] | None = None) -> list[ViewRecord]:
    """Navigate to a viewing pose, then look at each receptacle's points and capture a view of each."""
    out = []
    q = robot.u.joint_positions()
    first = recs[0]
    high = any(r.box.center[2] > HIGH or (opened and r.kind == "drawer") for r in recs)
    robot.torso_target = HIGH_TORSO if high else LOW_TORSO
    res = navigate_to(robot, view_pose(robot, first), first.id)
    if not res.success and log:
        log(f"  view pose for {first.id}: {res.reason}")
    for r in recs:
        qr = r.joint_in(q)
        for p in look_points(r, qr):
            look_at(robot, p, r.id)
            view = robot.capture({"receptacle": r.id, "opened": opened})
            out.append(ViewRecord(view, r.id, opened, qr if r.joint else None, robot.steps * robot.dt))
            if on_view:
                on_view(out[-1])
    return out


@dataclass
class Visit:
    """One stop visited: its views (closed ones first, if taken), and what opening and closing did."""

    group: list
    views: list[ViewRecord] = field(default_factory=list)
    opened: SkillResult | None = None  # None: a surface, nothing to open
    closed: SkillResult | None = None  # None: a surface, or kept open
    looked: bool = True  # open enough to look in (articulate.can_look_in); a surface always
    trip: SkillResult | None = None  # in a home, the walk from another room first (`trip_to`)

    @property
    def skills(self) -> list[SkillResult]:
        return [s for s in (self.trip, self.opened, self.closed) if s is not None]


TRIP_SPEED = 0.25  # m/s: a trip's step budget allows this slow an average (the base drives at up to 0.6)


def trip_to(robot: Robot, group: list, log: Callable[[str], None] | None = None) -> SkillResult | None:
    """In a home, when the stop is in another room than the robot: walk there first, to the pose it is
    looked at from, with a step budget for the path's length (a kitchen, or the same room: None, the
    opening's own approach does). Its result carries the path's length and the planning time (the
    navigate skill's `path_m`, `plan_s`)."""
    u = robot.u
    rooms = getattr(u.layout, "rooms", None)
    rec = group[0]
    if not rooms:
        return None
    x, y, _ = robot.base_pose()
    here = u.layout.room_at((x, y))
    if here is not None and here.name == rec.room:
        return None
    goal = view_pose(robot, rec)
    metres = float(home_travel(robot.env).metres((x, y), [rec.id])[0])
    budget = max(1200, int(np.ceil(metres / TRIP_SPEED / robot.dt)) if np.isfinite(metres) else 1200)
    res = navigate_to(robot, goal, f"{rec.room} ({rec.id})", budget=budget)
    res.skill = "trip"
    if log and not res.success:
        log(f"    trip to {rec.room} for {rec.id}: {res.reason}")
    return res


def visit(robot: Robot, group: list, inspect: Callable[[list[ViewRecord]], Any] | None = None, *,
          closed_views: bool = False, keep_open: Callable[[Any], bool] | None = None,
          log: Callable[[str], None] | None = None,
          on_view: Callable[[ViewRecord], None] | None = None) -> tuple[Visit, Any]:
    """Visit one stop (`group`: the receptacles one joint opens): view it closed (`closed_views`),
    open it with the gripper, view it open if it is open enough to look in, `inspect` those views
    while it is open, then close it unless `keep_open(inspect's result)`. Returns the visit and what
    `inspect` returned (None when nothing was looked at)."""
    rec = group[0]
    v, result = Visit(list(group)), None
    v.trip = trip_to(robot, group, log)
    if rec.articulated:
        if closed_views:
            v.views += capture_views(robot, group, opened=False, log=log, on_view=on_view)
        v.opened = open_receptacle(robot, rec)
        v.looked = can_look_in(rec, v.opened)
        if log and not v.opened.success:
            log(f"    could not open {rec.joint} fully: {v.opened.reason}" + ("; looking in anyway" if v.looked else ""))
    if v.looked:
        inside = capture_views(robot, group, opened=True, log=log, on_view=on_view)
        v.views += inside
        if inspect is not None:
            result = inspect(inside)
    if rec.articulated and not (keep_open is not None and v.looked and keep_open(result)):
        v.closed = close_receptacle(robot, rec)
        if log and not v.closed.success:
            log(f"    could not close {rec.joint}: {v.closed.reason}")
    return v, result


def sweep(robot: Robot, receptacle_ids: Sequence[str] | None = None, closed_views: bool = True,
          on_stop: Callable[[str, int, int], None] | None = None, log: Callable[[str], None] | None = None,
          on_view: Callable[[ViewRecord], None] | None = None) -> SweepResult:
    """One sweep of the kitchen (or of the given receptacles) with the robot's own skills."""
    t0, s0 = time.perf_counter(), robot.steps
    u = robot.u
    recs = [u.receptacle(i) for i in receptacle_ids] if receptacle_ids is not None else list(u.receptacles)
    result = SweepResult()
    tour = greedy_order(stops(recs), robot.base_pose()[:2], home_travel(robot.env))
    for k, group in enumerate(tour):
        rec = group[0]
        name = rec.joint or rec.id
        result.order.append(name)
        if on_stop:
            on_stop(name, k, len(tour))
        v, _ = visit(robot, group, closed_views=closed_views, log=log, on_view=on_view)
        result.views += v.views
        result.skills += v.skills
    robot.torso_target = LOW_TORSO
    result.wall_seconds = time.perf_counter() - t0
    result.sim_seconds = (robot.steps - s0) * robot.dt
    return result
