"""Privileged staging of the kitchen for benches, datasets and tests: teleport the robot and aim
its head, set joints with the contents of drawers carried along, and take views of a receptacle.

This is the second way views are taken. The robot's skills (`policies.robot`) move everything
through the controllers, as a real robot would; staging sets the simulator's state directly, which
is what a localisation benchmark or a dataset of many kitchens needs (seconds instead of minutes
per view) and what the agent must never do.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from mani_skill.utils.structs.pose import Pose

from perception.camera import View
from tasks.camera import HEAD_CAMERA, HEAD_JOINTS, capture_view, head_errors, joint_limits

HIGH_INTERIOR_Z = 1.2  # interiors centred above this are looked at with the torso raised


def aim_head(env, x: float, y: float, yaw: float, target, torso: float = 0.0,
             iterations: int = 4) -> tuple[float, float]:
    """Teleport the base to (x, y, yaw) with the torso at `torso` and turn the head until its camera
    is centred on `target` (a few corrections: the camera sits off the head's joint axes).
    Returns the (pan, tilt) set."""
    u = env.unwrapped
    limits = joint_limits(env)
    pan, tilt = 0.0, 0.0
    for _ in range(iterations):
        u.set_robot_pose(x, y, yaw, head=(pan, tilt), torso=torso)
        d_pan, d_tilt = head_errors(env, target)
        pan = float(np.clip(pan + d_pan, *limits[HEAD_JOINTS[0]]))
        tilt = float(np.clip(tilt + d_tilt, *limits[HEAD_JOINTS[1]]))
        if abs(d_pan) + abs(d_tilt) < 1e-3:
            break
    u.set_robot_pose(x, y, yaw, head=(pan, tilt), torso=torso)
    return pan, tilt


def contents(env, rid: str) -> list[str]:
    """Objects whose ground-truth receptacle is `rid` right now."""
    return [n for n, g in env.unwrapped.ground_truth().items() if g["receptacle"] == rid]


def set_joints(env, joints: dict[str, float]) -> None:
    """Teleport receptacle joints (by joint name, clipped to their limits), carrying each drawer's
    contents with it (a teleported drawer would otherwise slide out from under them)."""
    u = env.unwrapped
    before = u.joint_positions()
    moving = [r for r in u.receptacles if r.joint_type == "prismatic" and r.joint in joints]
    inside = {r.id: contents(env, r.id) for r in moving}
    u.set_joint_positions(joints)
    after = u.joint_positions()
    for r in moving:
        shift = r.box_at(after[r.joint]).center - r.box_at(before[r.joint]).center
        for name in inside[r.id]:
            pose = u.objects[name].pose
            set_object_pose(env, name, pose.p.reshape(-1).cpu().numpy() + shift, pose.q.reshape(-1).cpu().numpy())


def set_object_pose(env, name: str, position, quaternion=(1.0, 0.0, 0.0, 0.0)) -> None:
    """Teleport object `name` to a world position and orientation (wxyz), at rest."""
    obj = env.unwrapped.objects[name]
    obj.set_pose(Pose.create_from_pq(np.asarray(position, np.float32), np.asarray(quaternion, np.float32)))
    obj.set_linear_velocity(torch.zeros(3))
    obj.set_angular_velocity(torch.zeros(3))


def set_open(env, rid: str, fraction: float) -> float:
    """Teleport a receptacle's joint to `fraction` of its range (0 closed, 1 fully open), contents
    carried; returns the joint position set (a surface has no joint: 0)."""
    rec = env.unwrapped.receptacle(rid)
    if rec.joint is None:
        return 0.0
    lo, hi = rec.joint_range
    q = float(lo + np.clip(fraction, 0.0, 1.0) * (hi - lo))
    set_joints(env, {rec.joint: q})
    return q


def standoff_distance(kind: str) -> float:
    """How far from a receptacle's front the robot stands to look into one of this kind."""
    return {"drawer": 1.0, "surface": 1.1}.get(kind, 1.3)


def viewpoints(env, rid: str, distance: float | None = None,
               q: float = 0.0) -> list[tuple[tuple[float, float, float], np.ndarray, float]]:
    """(base pose, look-at point, torso) for each view of a receptacle: one for a narrow one, several
    spread along the front of a long counter so that the views together cover its width. The torso
    rises for drawers (to look down into them past their front) and for interiors above the head
    (a wall shelf is seen from above its board, not below it)."""
    u = env.unwrapped
    rec = u.receptacle(rid)
    distance = standoff_distance(rec.kind) if distance is None else distance
    cam = u.scene.sensors[HEAD_CAMERA].config
    hfov = 2.0 * np.arctan(np.tan(cam.fov / 2.0) * cam.width / cam.height)
    box = rec.box_at(q)
    width = 2.0 * float(rec.local_half[1])
    cover = 0.8 * 2.0 * distance * np.tan(hfov / 2.0)
    n = max(1, int(np.ceil(width / cover)))
    offsets = (np.arange(n) - (n - 1) / 2.0) * (width / n) if n > 1 else np.zeros(1)
    torso_max = joint_limits(env, ("torso_lift_joint",))["torso_lift_joint"][1]
    torso = torso_max if (rec.kind == "drawer" or box.center[2] > HIGH_INTERIOR_Z) else 0.0
    out = []
    for lat in offsets:
        target = box.center + box.rotation @ np.array([0.0, lat, 0.0])
        # Receptacle.standoff anchors a drawer at its handle and a door at its opening's middle
        anchor_y = rec.handle_local[1] if rec.joint_type == "prismatic" else rec.local_center[1]
        out.append((rec.standoff(distance, lateral=float(rec.local_center[1] - anchor_y + lat)), target, torso))
    return out


def open_only(env, rid: str, q: float | None = None) -> dict[str, float]:
    """Every joint closed but `rid`'s, set to `q` (default: fully open); contents carried. Returns
    the joint positions set."""
    u = env.unwrapped
    rec = u.receptacle(rid)
    joints = {j: 0.0 for j in u.joints}
    if rec.joint:
        joints[rec.joint] = float(rec.joint_range[1] if q is None else q)
    set_joints(env, joints)
    return joints


def views_towards(env, rid: str, target, laterals=(-0.3, 0.0, 0.3), distance: float = 0.95,
                  torso: float = 0.3) -> list[View]:
    """Views aimed at `target` from free base poses in front of receptacle `rid`, `distance` from its
    front and shifted by `laterals` along it (the nearest free poses further out or closer where
    none of those is free)."""
    u = env.unwrapped
    rec = u.receptacle(rid)
    poses = [p for p in (rec.standoff(distance, lateral=lat) for lat in laterals) if u.floorplan.is_free(p[:2])]
    for d in (distance + 0.2, distance - 0.15, distance + 0.4, distance + 0.6):
        if poses:
            break
        poses = [p for p in (rec.standoff(d, lateral=lat) for lat in (0.0, 0.25, -0.25, 0.5, -0.5))
                 if u.floorplan.is_free(p[:2])][:max(1, len(laterals))]
    out = []
    for x, y, yaw in poses:
        pan, tilt = aim_head(env, x, y, yaw, target, torso=torso)
        out.append(capture_view(env, {"receptacle": rid, "base": [x, y, yaw], "head": [pan, tilt], "torso": torso}))
    return out


@dataclass
class ReceptacleViews:
    """Views of one receptacle: `open[i]` and `closed[i]` share a viewpoint (closed may be empty)."""

    receptacle: str
    open: list[View] = field(default_factory=list)
    closed: list[View] = field(default_factory=list)
    joint_open: float = 0.0
    ground_truth: dict = field(default_factory=dict)  # the env's ground truth while it was open


def observe_receptacle(env, rid: str, opened: bool = True, with_closed: bool = False,
                       distance: float | None = None, leave_open: bool = False) -> ReceptacleViews:
    """Staged views of `rid` (opened fully unless opened=False) from its standoff viewpoints, aimed
    into its interior; with_closed adds the same viewpoints closed (for open-minus-closed; not for a
    surface, which has nothing to close). Closes it again unless leave_open."""
    u = env.unwrapped
    opened = opened and u.receptacle(rid).joint is not None
    out = ReceptacleViews(receptacle=rid)
    out.joint_open = set_open(env, rid, 1.0) if opened else 0.0
    out.ground_truth = u.ground_truth()
    state = "open" if opened else "as found"
    poses = []
    for (x, y, yaw), target, torso in viewpoints(env, rid, distance, out.joint_open):
        pan, tilt = aim_head(env, x, y, yaw, target, torso=torso)
        poses.append((x, y, yaw, pan, tilt, torso))
        out.open.append(capture_view(env, {"receptacle": rid, "state": state, "base": [x, y, yaw],
                                           "head": [pan, tilt], "torso": torso, "joint": out.joint_open}))
    if with_closed and opened:
        set_open(env, rid, 0.0)
        for x, y, yaw, pan, tilt, torso in poses:
            u.set_robot_pose(x, y, yaw, head=(pan, tilt), torso=torso)
            out.closed.append(capture_view(env, {"receptacle": rid, "state": "closed", "base": [x, y, yaw],
                                                 "head": [pan, tilt], "torso": torso, "joint": 0.0}))
        if leave_open:
            set_open(env, rid, 1.0)
    elif opened and not leave_open:
        set_open(env, rid, 0.0)
    return out
