"""Opening and closing drawers and doors with the gripper.

The robot plans the reach before it moves: it searches base poses in front of the receptacle for one
from which inverse kinematics (arm and torso) follows the handle's whole path, from pre-grasp
through the grasp to the goal joint position, without joint jumps, with the base clear of the
door's swing or the drawer's travel. Then it drives there, moves the hand to the pre-grasp pose,
approaches along a straight line, closes the gripper on the bar handle, checks the grasp, and
follows the handle's path in closed loop: each step aims at the handle's pose for the receptacle's
*measured* joint position plus a small increment, so the hand moves with the part rather than
against it. It releases, backs off along the handle's normal and tucks the arm. A slipped grasp
or an unreachable path is retried from another base pose, a bounded number of times; a door can
also be pushed by a point of its face (`Hold`, `push_holds`) where no grasp reaches, and grasped by
its free edge (`edge_hold`) where neither the handle nor a face can be reached.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable

import numpy as np

from tasks.kinematics import grasp_rotation, pose_matrix
from policies.robot.skills.navigate import POS_TOL, YAW_TOL, back_off, navigate_to
from policies.robot.skills.robot import ARM, Robot, SkillResult

PREGRASP = 0.12  # m back from the handle along its normal
BASE_CLEARANCE = 0.46  # m from the base centre to a moving door (with its handle) or drawer front
MAX_JOINT_JUMP = 0.6  # rad between consecutive IK solutions along a path
ARRIVED = (0.1, np.radians(20))  # m, rad: farther than this from the pre-grasp, the arm was stopped
SKILL_OPEN_FRACTION = 0.8  # what the open skill drives to and checks: this fraction of the joint range
# (more than the task's success threshold, tasks.receptacles.SUCCESS_OPEN_FRACTION, so the camera sees in)
# Fetch's tucked arm, with shoulder lift and wrist 0.05 and 0.16 rad short of the keyframe's (1.40,
# 1.66), which has a finger against the torso: a moving arm never gets there. TUCK_VIA is the
# folded arm raised to shoulder height beside the torso: a straight joint-space move between the
# tuck and a reach can drag the hand across the robot's own base and torso (measured in free
# space: 2 of 4 such moves stuck on the robot itself, none of 7 by way of TUCK_VIA), but raising
# the arm beside the torso can hit an open door there, so the via pose is the second try.
TUCK = np.array([1.32, 1.35, -0.2, 1.72, 0.0, 1.50, 0.0])
TUCK_VIA = np.array([1.32, 0.0, -0.2, 1.72, 0.0, 1.50, 0.0])
TUCK_TORSO = 0.3
DOOR_OPEN_MARGIN = 0.15  # rad past "open enough" that a door is swung to, not to its stop: from
# a door wide open against its stop, neither a grasp nor a push of the outer face reaches to close it
PUSH_OPEN_FROM = 0.35  # rad: a door this far ajar can be pushed wider from inside
STALL = 0.05  # rad (m for a drawer): an attempt that moved the part less than this towards the goal did
# not help; a kind of hold that failed or did so twice, or knocked the part back once, is tried after
# the others (on home 104's kitchen_cabinet_1 inner-face pushes twice met the door on their way and
# shut it, from 0.93 and 1.02 rad, and the handle's partial paths reopened it, until the attempts ran out)
PUSH_LEAD = 0.08  # rad: how far ahead of the door's measured angle a push aims, at least ...
PUSH_DEPTH = 0.04  # m: ... this far past the face at the pushed point. 0.08 rad is 2.4-2.6 cm at
# 0.30-0.33 m from the hinge: the closed fingertips then stopped short of the face and the door
# stayed where it was (every push that stalled on training kitchens 10-44 was at 0.30-0.33 m;
# those at 0.37-0.40 m, 3.0-3.2 cm, moved their doors)
# IK steps per solve while a reach is planned (tasks.kinematics: 500 elsewhere). Most of planning's
# solves are of poses the arm cannot reach from a candidate base, and each ran to the limit: 1,472
# failed pre-grasp problems of 13 solves each were 20.7 s of a 68 s training day on layout 777. Run
# beside the 500-step planner on the training days of layouts 777, 3 and 42 (108 plans), 100 gave
# the same plan every time, in 31% less planning time; 40 did not (17 of 39 plans differed on 777).
PLAN_IK_ITERATIONS = 100


@dataclass(frozen=True)
class Hold:
    """Where the hand acts on the moving part: the handle bar, grasped (`grip`), or a point of a door's
    outer (side +1) or inner (side -1) face, pushed with the closed gripper's fingertips.

    `local` is the gripper origin's position in the unit frame with the joint closed (for a push, the
    point `PUSH_STANDOFF` off the face, where a grasped handle's bar would be)."""

    rec: object
    local: np.ndarray
    side: float = 1.0
    grip: bool = True
    name: str = "handle"
    edge: bool = False  # the door's free edge, grasped across the panel (`edge_hold`)

    def point(self, q: float) -> np.ndarray:
        """World position of the gripper origin at joint position `q`."""
        return self.rec.moving_point_world(self.local, q)

    def normal(self, q: float) -> np.ndarray:
        """Outward normal of the face the hand works on (the hand approaches along its negative); for
        the free edge, the door's direction from hinge to edge."""
        if self.edge:
            hinge = np.asarray(self.rec.hinge_local, float)
            d = self.rec.moving_point_world(hinge + [0.0, free_side(self.rec), 0.0], q) - self.rec.moving_point_world(hinge, q)
            return d / np.linalg.norm(d)
        return self.side * self.rec.front_normal(q)

    def pose(self, q: float, back: float = 0.0) -> np.ndarray:
        n = self.normal(q)
        vertical_bar = self.rec.handle_axis != "horizontal"
        closing = np.cross([0.0, 0.0, 1.0], -n) if vertical_bar else np.array([0.0, 0.0, 1.0])
        return pose_matrix(self.point(q) + back * n, grasp_rotation(-n, closing))


PUSH_STANDOFF = 0.06  # m from the face to the gripper origin when the fingertips touch it
PUSH_HEIGHT = 1.0  # m above the floor: where a door is pushed (a fridge's handle is at 1.05)


def free_side(rec) -> float:
    """+1 or -1: the side of a door's hinge, along the unit's y, where its free edge (and handle) lies."""
    return float(np.sign(rec.handle_local[1] - np.asarray(rec.hinge_local, float)[1]))


def handle_hold(rec) -> Hold:
    return Hold(rec, np.array(rec.handle_local, float))


def door_thickness(rec) -> float:
    from tasks.layout import PANEL
    from tasks.receptacles import FRIDGE_DOOR

    return FRIDGE_DOOR if rec.kind == "fridge" else PANEL


def push_holds(rec, side: float) -> list[Hold]:
    """Points of a door's face to push, at several distances from the hinge (clear of the handle):
    the outer face (side +1) to close it, the inner face (side -1) to swing an ajar door wider."""
    hinge = np.asarray(rec.hinge_local, float)
    width = rec.door_width
    free = free_side(rec)
    x = rec.front_x + PUSH_STANDOFF if side > 0 else rec.front_x - door_thickness(rec) - PUSH_STANDOFF
    z = min(PUSH_HEIGHT, float(rec.handle_local[2]))
    out = []
    for r in (width - 0.22, 0.6 * width, width - 0.04):
        if r > 0.12:
            out.append(Hold(rec, np.array([x, hinge[1] + free * r, z]), side, grip=False,
                            name=f"push {'outer' if side > 0 else 'inner'} face at {r:.2f} m"))
    return out


EDGE_INSET = 0.02  # m in from a door's free edge to the gripper origin: the fingertips wrap the
# edge, clear of the handle bar (6 cm in from the edge and HANDLE_OFFSET off the face)
EDGE_RELEASE = 0.5  # rad: an edge grasp closes a door this far, no farther (nearer closed, the
# palm beyond the edge meets the unit beside it); the handle or the outer face does the rest


def edge_hold(rec) -> Hold:
    """The free edge of a door, grasped across its panel at the handle's height. The fallback where
    neither the handle nor a face can be reached: a door swung past 80 degrees beside a wall or a
    tall unit on its hinge side has both its outer face and its handle turned to that side, while
    its edge points into the room."""
    hinge = np.asarray(rec.hinge_local, float)
    free = free_side(rec)
    x = rec.front_x - door_thickness(rec) / 2
    return Hold(rec, np.array([x, hinge[1] + free * (rec.door_width - EDGE_INSET), float(rec.handle_local[2])]),
                name="door edge", edge=True)


@dataclass
class ReachPlan:
    base: tuple[float, float, float]
    pregrasp: np.ndarray  # full qpos
    path_q: np.ndarray  # joint positions along the path
    path_qpos: list[np.ndarray]  # IK solution for each
    hold: Hold


def _door_segment(rec, q: float) -> tuple[np.ndarray, np.ndarray]:
    hinge = rec.hinge_world[:2]
    edge = rec.handle_world(q)[:2]
    d = edge - hinge
    return hinge, hinge + d / np.linalg.norm(d) * (np.linalg.norm(d) + 0.07)


def _seg_dist(p, a, b) -> float:
    ab = b - a
    t = np.clip((p - a) @ ab / (ab @ ab), 0, 1)
    return float(np.linalg.norm(p - (a + t * ab)))


def _base_clear(rec, base_xy: np.ndarray, q: float) -> bool:
    """Whether the base stays clear of the door (or the drawer's front) at joint position `q`."""
    if rec.joint_type == "revolute":
        a, b = _door_segment(rec, q)
        return _seg_dist(base_xy, a, b) >= BASE_CLEARANCE
    front = rec.handle_world(q)[:2]
    n = rec.front_normal()[:2]
    return float((base_xy - front) @ n) > BASE_CLEARANCE - 0.05


def _in_front(hold: Hold, base, q: float, margin: float = 0.25) -> bool:
    """Whether the base stands on the side of the face the hand works on at `q`: from behind a
    door the arm would reach round its edge and push it the wrong way."""
    return float((np.asarray(base[:2]) - hold.point(q)[:2]) @ hold.normal(q)[:2]) >= margin


def candidate_bases(hold: Hold, q0: float, q1: float):
    """Base poses (x, y, yaw) around the hand's path, facing its middle, at a comfortable reach
    for Fetch's arm (about 0.65 m from the base centre) first."""
    n = hold.rec.front_normal()
    lateral = np.cross([0.0, 0.0, 1.0], n)
    front = hold.point(0.0)
    mid = hold.point(q0 + 0.15 * (q1 - q0))  # the part of the path done first matters most
    out = []
    for dist in np.arange(0.45, 1.16, 0.1):
        for lat in np.arange(-1.5, 1.51, 0.15):
            xy = front[:2] + dist * n[:2] + lat * lateral[:2]
            reach = float(np.hypot(*(mid[:2] - xy)))
            if not 0.4 <= reach <= 0.9:
                continue
            face = float(np.arctan2(mid[1] - xy[1], mid[0] - xy[0]))
            for dh in (0.0, 0.3, -0.3):
                out.append((abs(reach - 0.65) + 0.1 * abs(dh), (float(xy[0]), float(xy[1]), face + dh)))
    out.sort(key=lambda t: t[0])
    return [b for _, b in out]


def plan_reach(robot: Robot, rec, q0: float, q1: float, exclude: list | None = None,
               step: float | None = None, max_candidates: int = 150, hold: Hold | None = None) -> ReachPlan | None:
    """A base pose and IK solutions that carry the hand's `hold` (default: the handle) from joint
    position q0 towards q1, including the straight approach from the pre-grasp pose.

    The first base pose that reaches the whole path wins; otherwise the one that reaches the
    longest part of it (at least a quarter), so that the skill can re-grasp from another pose for
    the rest. Base poses whose approach survives the navigation error are searched first; only
    where there is none, those whose grasp alone does (a wide-open door leaves few poses).
    """
    # open parts are obstacles, this one where it is now too (as navigate_to will see it); the
    # rest of its swing is checked by _base_clear
    plan = robot.u.current_floorplan()
    reachable = plan.reachable_from(robot.base_pose()[:2])  # an open door can fence the robot in
    # base -> pre-grasp IK, kept for the loose pass. Exact: the loose pass runs only when the strict
    # one found no full path, so the strict pass went through every candidate up to max_candidates
    # (the same list, filtered the same way whatever `strict` is) and drew their restarts in order.
    pregrasps: dict[tuple, tuple[np.ndarray, bool]] = {}
    hold = hold or handle_hold(rec)
    pose = functools.cache(hold.pose)  # every candidate base aims at the same hand poses along the path
    for strict in (True, False):
        found = _search_bases(robot, rec, q0, q1, exclude or [], step, max_candidates, hold, pose, strict, plan,
                              reachable, pregrasps)
        if found is not None:
            return found
    return None


def _search_bases(robot: Robot, rec, q0: float, q1: float, exclude: list, step: float | None,
                  max_candidates: int, hold: Hold, pose: Callable[..., np.ndarray], strict: bool, plan,
                  reachable: np.ndarray, pregrasps: dict[tuple, tuple[np.ndarray, bool]]) -> ReachPlan | None:
    u = robot.u
    ik = robot.ik
    step = step or (0.03 if rec.joint_type == "prismatic" else 0.08)
    qs = np.linspace(q0, q1, max(2, int(np.ceil(abs(q1 - q0) / step)) + 1))
    here = ik.qpos()
    rng = np.random.default_rng(0)
    root = ik.articulation.get_root_pose()
    best: ReachPlan | None = None
    full: list[ReachPlan] = []
    tried = 0
    for base in candidate_bases(hold, q0, q1):
        if tried >= max_candidates:
            break
        if any(np.hypot(base[0] - e[0], base[1] - e[1]) < 0.05 and abs(base[2] - e[2]) < 0.1 for e in exclude):
            continue
        if not plan.is_free(base[:2]) or not reachable[plan.to_cell(base[:2])] or not _base_clear(rec, np.array(base[:2]), q0):
            continue
        if np.linalg.norm(hold.point(q0)[:2] - base[:2]) > 1.05:
            continue
        tried += 1
        # IK as if the base stood there: the planar base joints are set in the model only
        if base not in pregrasps:  # the same candidates in the same order: the rng draws the same restarts
            pregrasps[base] = ik.solve(pose(q0, PREGRASP), _with_base(here, base, root), restarts=12, rng=rng,
                                       max_iterations=PLAN_IK_ITERATIONS)[:2]
        pre, ok = pregrasps[base]
        if not ok:
            continue
        chain, prev = [], pre
        for q in qs:
            if not _in_front(hold, base, q) or not _base_clear(rec, np.array(base[:2]), q):
                break
            sol, ok, _ = ik.solve(pose(q), prev, max_iterations=PLAN_IK_ITERATIONS)
            if not ok or np.abs((sol - prev) * ik.mask).max() > (1.5 if not chain else MAX_JOINT_JUMP):
                break
            chain.append(sol)
            prev = sol
        if rec.joint_type == "revolute" and len(chain) < len(qs):
            chain = chain[:-1]  # stop a step short of where the door would reach the base
        # the costly checks (robustness: 24 solves; the fence: a floor plan) last, and only where
        # the pose would be kept: a full path, or a partial one longer than the best so far
        if len(chain) < len(qs) and (len(chain) < 2 or (best is not None and len(chain) <= len(best.path_q))):
            continue
        if not _robust(ik, pose, q0, base, root, pre, strict):
            continue
        if _fenced(u, rec, base, float(qs[len(chain) - 1]), int(reachable.sum())):
            continue
        if len(chain) == len(qs):
            full.append(ReachPlan(base, pre, qs, chain, hold))
            if len(full) >= 3:
                break
        else:
            best = ReachPlan(base, pre, qs[: len(chain)], chain, hold)
    if full:
        return max(full, key=lambda p: _limit_margin(ik, p.path_qpos))
    if best is not None and abs(best.path_q[-1] - q0) >= 0.25 * abs(q1 - q0):
        return best
    return None


def _fenced(u, rec, base, q_end: float, area_now: int) -> bool:
    """Whether, with the part at `q_end`, the base would stand in a pocket of the floor (less than
    half the free cells it reaches now): a door swung round the robot shuts it in."""
    return u.current_floorplan({rec.joint: q_end}).reachable_from(base[:2]).sum() < 0.5 * area_now


def _robust(ik, pose: Callable[..., np.ndarray], q0: float, base, root, pre: np.ndarray, strict: bool = True) -> bool:
    """Whether the approach still works if the base stops a little off where it was planned
    (navigate_to stops within POS_TOL, YAW_TOL). strict: the pre-grasp and the whole straight
    approach solve from four such base poses; otherwise the grasp alone from two."""
    c, s = np.cos(base[2]), np.sin(base[2])
    d, a = POS_TOL, YAW_TOL
    if not _approachable(ik, pose, q0, pre):
        return False
    offsets = ((d, d, a), (-d, -d, -a), (d, -d, -a), (-d, d, a))
    for dx, dy, dyaw in offsets if strict else offsets[:2]:
        shifted = (base[0] + c * dx - s * dy, base[1] + s * dx + c * dy, base[2] + dyaw)
        if strict:
            start, ok, _ = ik.solve(pose(q0, PREGRASP), _with_base(pre, shifted, root),
                                    max_iterations=PLAN_IK_ITERATIONS)
            ok = ok and _approachable(ik, pose, q0, start)
        else:
            _, ok, _ = ik.solve(pose(q0), _with_base(pre, shifted, root), max_iterations=PLAN_IK_ITERATIONS)
        if not ok:
            return False
    return True


def _approachable(ik, pose: Callable[..., np.ndarray], q0: float, pre: np.ndarray, waypoints: int = 4) -> bool:
    """Whether the straight approach from the pre-grasp solution `pre` solves waypoint by waypoint,
    as `_cartesian` will drive it, without a joint jump."""
    prev = pre
    for k in range(1, waypoints + 1):
        sol, ok, _ = ik.solve(pose(q0, PREGRASP * (1 - k / waypoints)), prev, max_iterations=PLAN_IK_ITERATIONS)
        if not ok or np.abs((sol - prev) * ik.mask).max() > 0.35:
            return False
        prev = sol
    return True


def _limit_margin(ik, chain: list[np.ndarray]) -> float:
    """Smallest distance (rad or m) of the chain's arm joints to their limits: bigger is safer,
    since the base never stops exactly where it was planned."""
    lo = np.where(np.isfinite(ik.lower), ik.lower, -1e9)
    hi = np.where(np.isfinite(ik.upper), ik.upper, 1e9)
    m = ik.mask.astype(bool)
    return float(min(np.minimum(q - lo, hi - q)[m].min() for q in chain))


def _with_base(qpos: np.ndarray, base, root) -> np.ndarray:
    """qpos with the planar base joints set so that the base stands at world (x, y, yaw)."""
    q = np.array(qpos, float)
    T = root.to_transformation_matrix()
    yaw0 = np.arctan2(T[1, 0], T[0, 0])
    rel = T[:3, :3].T @ (np.array([base[0], base[1], 0.0]) - T[:3, 3])
    q[0], q[1], q[2] = rel[0], rel[1], base[2] - yaw0
    q[2] = (q[2] + np.pi) % (2 * np.pi) - np.pi + 2 * np.pi * np.round((qpos[2] - q[2]) / (2 * np.pi))
    return q


def _move_arm(robot: Robot, goal_qpos: np.ndarray, speed: float = 1.0) -> None:
    """Joint-space move of arm and torso to `goal_qpos` at about `speed` rad/s on the largest joint."""
    ik = robot.ik
    start = np.concatenate([robot.arm_target, [robot.torso_target]])
    goal = np.array([goal_qpos[ik.index[n]] for n in ARM] + [goal_qpos[ik.index["torso_lift_joint"]]])
    n = max(1, int(np.ceil(np.abs(goal - start).max() / (speed * robot.dt))))
    for k in range(1, n + 1):
        v = start + (goal - start) * k / n
        robot.arm_target, robot.torso_target = v[:7], float(v[7])
        robot.step()
    robot.settle(tol=0.02, max_steps=30)


def _ik_step(robot: Robot, target: np.ndarray, prev: np.ndarray, max_jump: float = 0.35):
    """IK for the next waypoint from the previous solution; if that fails, from random restarts,
    accepting only a solution near the previous one (no sudden swing while holding a handle)."""
    sol, ok, _ = robot.ik.solve(target, prev)
    if ok:
        return sol
    sol, ok, _ = robot.ik.solve(target, prev, restarts=6, rng=np.random.default_rng(robot.steps))
    if ok and np.abs((sol - prev) * robot.ik.mask).max() < max_jump:
        return sol
    return None


def _cartesian(robot: Robot, start: np.ndarray, goal: np.ndarray, steps: int) -> bool:
    """Straight-line move of the gripper between two world poses (same orientation), by IK waypoints."""
    prev = robot.qpos()
    for k in range(1, steps + 1):
        T = goal.copy()
        T[:3, 3] = start[:3, 3] + (goal[:3, 3] - start[:3, 3]) * k / steps
        sol = _ik_step(robot, T, prev)
        if sol is None:
            return False
        robot.set_arm(sol)
        robot.step(n=2)
        prev = sol
    robot.settle(tol=0.01, max_steps=15)
    return True


def _arm_pose(robot: Robot, arm: np.ndarray, torso: float) -> np.ndarray:
    q = robot.qpos()
    for name, v in zip(ARM, arm):
        q[robot.ik.index[name]] = v
    q[robot.ik.index["torso_lift_joint"]] = torso
    return q


def tuck(robot: Robot) -> None:
    """Fold the arm beside the torso: straight there, else by way of TUCK_VIA."""
    goal = _arm_pose(robot, TUCK, TUCK_TORSO)
    _move_arm(robot, goal)
    if not _arrived(robot, goal):
        _move_arm(robot, _arm_pose(robot, TUCK_VIA, TUCK_TORSO))
        _move_arm(robot, goal)


def _arrived(robot: Robot, qpos: np.ndarray, tol: float = 0.1) -> bool:
    """Whether every arm joint is within `tol` rad of `qpos` (a stopped arm is far off)."""
    q = robot.qpos()
    return max(abs(q[robot.ik.index[n]] - qpos[robot.ik.index[n]]) for n in ARM) < tol


def _joint_q(robot: Robot, rec) -> float:
    return robot.u.joint_positions()[rec.joint]


def _follow(robot: Robot, hold: Hold, q_goal: float, step: float, tol: float) -> tuple[bool, str]:
    """Carry the grasped handle (or push the door's face) to `q_goal` (within `tol`), re-aiming at
    the measured joint position each step; aims a little past the goal so that a joint limit, not
    the hand, ends the motion. A push aims `step` ahead of the part, so the hand presses on it."""
    rec = hold.rec
    stall = 0
    best = _joint_q(robot, rec)
    direction = np.sign(q_goal - best)
    while True:
        q = _joint_q(robot, rec)
        if direction * (q_goal - q) <= tol:
            return True, ""
        if hold.grip and robot.gripper_gap() < 0.004:
            return False, "grasp slipped (fingers closed on nothing)"
        hand = robot.ik.forward(robot.qpos())[:3, 3]
        if hold.grip and np.linalg.norm(hand - hold.point(q)) > 0.06:
            return False, "grasp slipped (hand left the handle)"
        aim = q + direction * (step if not hold.grip else min(step, abs(q_goal - q) + tol))
        sol = _ik_step(robot, hold.pose(aim), robot.qpos())
        if sol is None:
            return False, f"handle path unreachable at q={aim:.2f}"
        robot.set_arm(sol)
        robot.step(n=2)
        q_new = _joint_q(robot, rec)
        if direction * (q_new - best) > 0.002:
            best, stall = q_new, 0
        else:
            stall += 1
            if stall > 15:
                return False, f"joint stuck at q={q_new:.2f}"


def _push_lead(hold: Hold) -> float:
    """The angle a push aims ahead of the door: PUSH_LEAD, or PUSH_DEPTH at the pushed point's
    distance from the hinge where that is more."""
    radius = abs(float(hold.local[1]) - float(np.asarray(hold.rec.hinge_local, float)[1]))
    return max(PUSH_LEAD, PUSH_DEPTH / max(radius, 0.12))  # push_holds keeps its points > 0.12 m out


def _release_and_tuck(robot: Robot, hold: Hold) -> None:
    if hold.grip:
        robot.gripper_cmd = 1.0
        robot.step(n=8)
    q = _joint_q(robot, hold.rec)
    here = robot.ik.forward(robot.qpos())
    back = here.copy()
    back[:3, 3] = here[:3, 3] + 0.12 * hold.normal(q)
    _cartesian(robot, here, back, 6)
    back_off(robot)  # so that tucking the arm does not sweep it through the part (a door is knocked back)
    tuck(robot)


def _to_pregrasp(robot: Robot, hold: Hold, q0: float, plan: ReachPlan) -> str:
    """Move the arm to the pre-grasp pose, solved again from where the base really stopped and
    where the part really is. The joint-space move is not collision-checked (no planner here that
    works on this robot, see docs/ARCHITECTURE.md): when the arm does not arrive (it hit something, or itself,
    on the way), it tucks and tries again by way of TUCK_VIA, then with the IK branch nearest the
    tucked arm."""
    target = hold.pose(q0, PREGRASP)
    blocked = ""
    # the plan's IK branch straight from the tuck, then by way of TUCK_VIA, then the branch nearest
    # the tucked arm (its move sweeps the least) by way of TUCK_VIA
    for nearest, via in ((False, False), (False, True), (True, True)):
        seed = _rebase(robot, plan.pregrasp) if not nearest else robot.qpos()
        pre, ok, _ = robot.ik.solve(target, seed, restarts=12 if nearest else 0,
                                    rng=np.random.default_rng(robot.steps), nearest=nearest)
        if not ok:
            continue
        if via:
            _move_arm(robot, _arm_pose(robot, TUCK_VIA, TUCK_TORSO))
        _move_arm(robot, pre)
        off = _pose_error(robot.ik.forward(robot.qpos()), target)
        if off[0] < ARRIVED[0] and off[1] < ARRIVED[1]:
            return ""  # a few centimetres of lag are fine: the approach starts from where the hand is
        touching = sorted(robot.contacts())
        blocked = (f"arm did not reach the pre-grasp (off by {off[0]:.3f} m, {np.degrees(off[1]):.0f} deg"
                   + (f"; touching {touching}" if touching else "") + ")")
        tuck(robot)
    return blocked or "pre-grasp unreachable from the reached base pose"


def _pose_error(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Position (m) and rotation (rad) between two 4x4 poses."""
    c = (np.trace(a[:3, :3].T @ b[:3, :3]) - 1) / 2
    return float(np.linalg.norm(a[:3, 3] - b[:3, 3])), float(np.arccos(np.clip(c, -1.0, 1.0)))


def _act(robot: Robot, hold: Hold, plan: ReachPlan, q_goal: float, tol: float) -> str:
    """From the reached base pose: pre-grasp, approach, grasp (or touch), follow the path, let go
    and tuck. Returns "" on success, else why it failed."""
    rec = hold.rec
    q0 = _joint_q(robot, rec)
    robot.gripper_cmd = 1.0 if hold.grip else -1.0
    why = _to_pregrasp(robot, hold, q0, plan)
    if why:
        return why
    reached = True
    for _ in range(3):  # approach; if the part moved meanwhile, aim again at where it is
        q0 = _joint_q(robot, rec)
        reached = _cartesian(robot, robot.ik.forward(robot.qpos()), hold.pose(q0), 8)
        if not reached or abs(_joint_q(robot, rec) - q0) < 0.01 or not hold.grip:
            break
    if not reached:
        _release_and_tuck(robot, hold)
        return "approach unreachable"
    if hold.grip:
        hand = robot.ik.forward(robot.qpos())[:3, 3]
        miss = hand - hold.point(_joint_q(robot, rec))
        if np.linalg.norm(miss) > 0.02:
            touching = sorted(robot.contacts())
            _release_and_tuck(robot, hold)
            return (f"hand did not reach the handle (off by {np.linalg.norm(miss):.3f} m, part moved "
                    f"{_joint_q(robot, rec) - q0:+.3f} during the approach" + (f"; touching {touching}" if touching else "") + ")")
        robot.gripper_cmd = -1.0
        robot.step(n=10)
        if robot.gripper_gap() < 0.004:
            _release_and_tuck(robot, hold)
            return "grasp missed the handle"
    step = 0.03 if rec.joint_type == "prismatic" else (0.05 if hold.grip else _push_lead(hold))
    ok, why = _follow(robot, hold, float(plan.path_q[-1]), step=step, tol=tol / 3)
    _release_and_tuck(robot, hold)
    return "" if ok else why


def actuate(robot: Robot, rec, q_goal: float, skill: str, tol: float, retries: int = 6,
            budget: int = 3600) -> SkillResult:
    """Move receptacle `rec`'s joint towards `q_goal` with the gripper; done once it is within `tol`
    of it, or beyond it (an opening door may swing on a little after it is let go)."""
    lo, _ = rec.joint_range
    opening = q_goal > lo + 1e-6

    def done() -> bool:
        q = _joint_q(robot, rec)
        return q >= q_goal - tol if opening else q <= q_goal + tol

    def plan(q0: float, tried: list, push_first: bool, spent: set[str]) -> ReachPlan | None:
        """The handle first; a revolute door is pushed where no grasp reaches (its outer face to
        close it; its inner face to swing it wider once it is ajar enough for the hand to get
        behind), and grasped by its free edge where neither reaches (closing: only to
        EDGE_RELEASE). `push_first`: try the pushes before the handle (grasps keep failing);
        `spent`: kinds of hold (`_kind`) that failed or stalled twice, tried last."""
        holds = [(handle_hold(rec), q_goal)]
        if rec.joint_type == "revolute":
            closing = q_goal < q0
            if closing or q0 >= PUSH_OPEN_FROM:
                pushes = [(h, q_goal) for h in push_holds(rec, 1.0 if closing else -1.0)]
                holds = pushes + holds if push_first else holds + pushes
                if not closing or q0 > EDGE_RELEASE + 0.1:
                    holds.append((edge_hold(rec), max(q_goal, EDGE_RELEASE) if closing else q_goal))
                holds = [h for h in holds if _kind(h[0]) not in spent] + [h for h in holds if _kind(h[0]) in spent]
        for h, q1 in holds:
            p = plan_reach(robot, rec, q0, q1, exclude=tried, hold=h)
            if p is not None:
                return p
        return None

    def body():
        tried: list = []
        reasons: list[str] = []
        holds: list[str] = []  # what each attempt held: "handle", "push ... face at r m" or "door edge"
        grasp_failures = 0
        missed: dict[str, int] = {}  # by kind of hold: attempts that failed, or moved the part less than STALL
        for attempt in range(1, retries + 1):
            if done():
                return True, "", {"attempts": attempt - 1 or 1, "joint": _joint_q(robot, rec), "failures": reasons,
                                  "holds": holds}
            q0 = _joint_q(robot, rec)
            p = plan(q0, tried, push_first=grasp_failures >= 2, spent={n for n, k in missed.items() if k >= 2})
            if p is None:
                reasons.append("no base pose reaches the handle's path" + (" nor a push's" if rec.joint_type == "revolute" else ""))
                break
            hold = p.hold
            tried.append(p.base)
            holds.append(hold.name)
            nav = navigate_to(robot, p.base, rec.id, budget=900)
            if not nav.success:
                reasons.append(f"navigation: {nav.reason}")
                continue
            why = _act(robot, hold, p, q_goal, tol)
            if why:
                reasons.append(why if hold.name == "handle" else f"{hold.name}: {why}")
                grasp_failures += int(hold.grip)
            moved = (_joint_q(robot, rec) - q0) * (1.0 if opening else -1.0)  # towards the goal
            if why or (not done() and moved < STALL):  # a setback (the arm knocked the part back) counts twice
                missed[_kind(hold)] = missed.get(_kind(hold), 0) + (2 if moved < -STALL else 1)
        ok = done()
        return ok, "" if ok else "; ".join(reasons) or "did not reach the goal", {
            "attempts": len(tried) or 1, "joint": round(_joint_q(robot, rec), 4), "failures": reasons, "holds": holds}

    return robot.run(skill, rec.id, body, budget)


def open_enough(rec, view_distance: float = 1.0) -> float:
    """The joint position from which a receptacle counts as open: 80% of its range, or for a door,
    the angle past which the door no longer hides any of the opening from a camera `view_distance`
    in front of it (the door's free edge clears the line of sight to the far edge of the opening:
    tan(q) >= 2 * view_distance / width), plus 3 degrees."""
    lo, hi = rec.joint_range
    q = lo + SKILL_OPEN_FRACTION * (hi - lo)
    if rec.joint_type == "revolute":
        q = min(q, float(np.arctan(2 * view_distance / rec.door_width)) + np.radians(3))
    return q


def _kind(hold: Hold) -> str:
    """What a hold is, whatever its point: "handle", "push outer face", "push inner face", "door edge"
    (pushes of one face at other points reach in the same way, and meet a door the same way)."""
    return hold.name.split(" at ")[0]


def _rebase(robot: Robot, qpos: np.ndarray) -> np.ndarray:
    """An IK seed: the plan's arm joints with the base joints where the base is now."""
    q = np.array(qpos, float)
    q[:3] = robot.qpos()[:3]
    return q


def open_receptacle(robot: Robot, rec, **kw) -> SkillResult:
    """Open a drawer fully, a door to DOOR_OPEN_MARGIN past `open_enough` (success: `open_enough`)."""
    if not rec.articulated:
        return SkillResult("open", rec.id, True, reason="", info={"note": "open surface, nothing to open"})
    lo, hi = rec.joint_range
    enough = open_enough(rec)
    goal = min(hi, enough + DOOR_OPEN_MARGIN) if rec.joint_type == "revolute" else hi
    return actuate(robot, rec, goal, "open", tol=goal - enough, **kw)


def can_look_in(rec, opened: SkillResult) -> bool:
    """Whether an open attempt left `rec` open enough to look in: the skill reached its goal, or the
    joint ended where the task counts it open (`Receptacle.counts_open`: a door stuck at 60% of its
    range against the furniture still shows most of its interior)."""
    return opened.success or rec.counts_open(opened.info.get("joint"))


def close_receptacle(robot: Robot, rec, **kw) -> SkillResult:
    """Close a drawer or door (success: within 2% of its range from closed)."""
    if not rec.articulated:
        return SkillResult("close", rec.id, True, reason="", info={"note": "open surface, nothing to close"})
    lo, hi = rec.joint_range
    return actuate(robot, rec, lo, "close", tol=0.02 * (hi - lo), **kw)
