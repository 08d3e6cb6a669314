"""Driving the base: a shortest path over the floor plan's free cells, then a pure-pursuit
follower that turns in place when the heading is far off, and a final turn to the goal heading."""
from __future__ import annotations

import time

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from policies.robot.skills.robot import Robot, SkillResult

MAX_SPEED = 0.6  # m/s
MAX_TURN = 1.5  # rad/s
POS_TOL = 0.03
YAW_TOL = 0.03


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


def _neighbour_pairs(free: np.ndarray, idx: np.ndarray, dy: int, dx: int):
    """Index pairs of free cells (y, x) and (y + dy, x + dx), dy >= 0."""
    h, w = free.shape
    ys, ys2 = slice(0, h - dy), slice(dy, h)
    xs, xs2 = (slice(0, w - dx), slice(dx, w)) if dx >= 0 else (slice(-dx, w), slice(0, w + dx))
    ok = free[ys, xs] & free[ys2, xs2]
    return idx[ys, xs][ok], idx[ys2, xs2][ok]


def grid_path(free: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> list[tuple[int, int]] | None:
    """Shortest 8-connected path of cells over `free` (scipy's Dijkstra on the grid graph)."""
    h, w = free.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, cost = [], [], []
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a, b = _neighbour_pairs(free, idx, dy, dx)
        rows += [a, b]
        cols += [b, a]
        cost += [np.full(2 * len(a), np.hypot(dy, dx))]
    graph = coo_matrix((np.concatenate(cost), (np.concatenate(rows), np.concatenate(cols))), shape=(h * w, h * w)).tocsr()
    s, g = idx[start], idx[goal]
    dist, pred = dijkstra(graph, indices=s, return_predecessors=True)
    if not np.isfinite(dist[g]):
        return None
    path = [g]
    while path[-1] != s:
        path.append(pred[path[-1]])
    return [divmod(int(p), w) for p in path[::-1]]


def _line_free(free: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> bool:
    n = int(max(abs(b[0] - a[0]), abs(b[1] - a[1]))) + 1
    ys = np.round(np.linspace(a[0], b[0], n)).astype(int)
    xs = np.round(np.linspace(a[1], b[1], n)).astype(int)
    return bool(free[ys, xs].all())


def shortcut(free: np.ndarray, cells: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """Drop waypoints that a straight free line can skip."""
    out = [cells[0]]
    i = 0
    while i < len(cells) - 1:
        j = len(cells) - 1
        while j > i + 1 and not _line_free(free, cells[i], cells[j]):
            j -= 1
        out.append(cells[j])
        i = j
    return out


def plan_path(plan, start_xy, goal_xy) -> list[np.ndarray] | None:
    """World waypoints from start to goal over the free floor (start and goal snapped to free cells)."""
    free = plan.free
    s = plan.to_cell(start_xy if plan.is_free(start_xy) else plan.nearest_free(start_xy))
    g = plan.to_cell(goal_xy if plan.is_free(goal_xy) else plan.nearest_free(goal_xy))
    cells = grid_path(free, s, g)
    if cells is None:
        return None
    pts = [plan.to_world(c) for c in shortcut(free, cells)]
    pts[-1] = np.asarray(goal_xy, float)[:2]
    return pts


def _turn_to(robot: Robot, yaw: float) -> None:
    while True:
        err = _wrap(yaw - robot.base_pose()[2])
        if abs(err) < YAW_TOL:
            robot.step()  # let the base stop
            return
        robot.step(base=(0.0, float(np.clip(3.0 * err, -MAX_TURN, MAX_TURN))))


STALL_STEPS = 40  # control steps without 1 cm of progress: the base is blocked


def _drive_to(robot: Robot, xy: np.ndarray, final: bool) -> bool:
    """Drive towards `xy`; False when the base makes no progress (blocked by something)."""
    best, since = np.inf, 0
    while True:
        x, y, yaw = robot.base_pose()
        d = np.asarray(xy) - (x, y)
        dist = float(np.hypot(*d))
        if dist < (POS_TOL if final else 0.12):
            return True
        err = _wrap(np.arctan2(d[1], d[0]) - yaw)
        if abs(err) > 0.5:  # turning on the spot (no progress expected)
            robot.step(base=(0.0, float(np.clip(3.0 * err, -MAX_TURN, MAX_TURN))))
            continue
        if dist < best - 0.01:
            best, since = dist, 0
        else:
            since += 1
            if since > STALL_STEPS:
                return False
        v = float(min(MAX_SPEED, 1.5 * dist + 0.05) * np.cos(err))
        robot.step(base=(v, float(np.clip(3.0 * err, -MAX_TURN, MAX_TURN))))


def back_off(robot: Robot, distance: float = 0.25, speed: float = 0.2) -> bool:
    """Reverse the base straight back, if the floor behind is free; whether it did."""
    x, y, yaw = robot.base_pose()
    heading = np.array([np.cos(yaw), np.sin(yaw)])
    plan = robot.u.current_floorplan()
    if not all(plan.is_free(np.array([x, y]) - d * heading) for d in np.linspace(0.05, distance, 4)):
        return False
    for _ in range(int(round(distance / (speed * robot.dt)))):
        robot.step(base=(-speed, 0.0))
    robot.step()
    return True


def navigate_to(robot: Robot, goal: tuple[float, float, float], target: str = "", budget: int = 1200) -> SkillResult:
    """Drive the base to (x, y, yaw) around the furniture, then face yaw."""

    planning = [0.0, 0.0]  # wall seconds spent planning, metres of the first pass's path

    def body():
        for attempt in range(2):  # a second pass from where the first stopped (the base was pushed off)
            t0 = time.perf_counter()
            plan = robot.u.current_floorplan()
            x, y, _ = robot.base_pose()
            if not plan.is_free(goal[:2]):
                return False, f"goal ({goal[0]:.2f}, {goal[1]:.2f}) is not on free floor", {}
            path = plan_path(plan, (x, y), goal[:2])
            planning[0] += time.perf_counter() - t0
            if path is None:
                return False, "no path over the free floor", {}
            if attempt == 0:
                planning[1] = float(sum(np.hypot(*(b - a)) for a, b in zip(path[:-1], path[1:])))
            if not all(_drive_to(robot, p, final=i == len(path) - 1) for i, p in enumerate(path[1:], 1)):
                x, y, _ = robot.base_pose()
                touching = sorted(robot.contacts())
                if attempt == 0 and back_off(robot):  # caught on something (a door): reverse, plan again
                    continue
                return False, (f"blocked at ({x:.2f}, {y:.2f})" + (f", touching {touching}" if touching else "")), {}
            _turn_to(robot, goal[2])
            x, y, yaw = robot.base_pose()
            err = float(np.hypot(x - goal[0], y - goal[1]))
            ok = err < 2 * POS_TOL and abs(_wrap(yaw - goal[2])) < 2 * YAW_TOL
            if ok:
                break
        return ok, "" if ok else f"stopped {err:.3f} m from the goal", {"position_error_m": round(err, 4),
                                                                          "waypoints": len(path), "passes": attempt + 1}

    res = robot.run("navigate", target, body, budget)
    res.info.update({"path_m": round(planning[1], 3), "plan_s": round(planning[0], 4)})  # the trip: planned length, time
    return res
