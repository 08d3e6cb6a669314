"""Observing receptacles: the simulator glue between KitchenSearch-v1 and `perception`.

`view_from_obs` turns an observation of the head camera into a `perception.View`. `observe_receptacle`
takes views of one receptacle with it open (and optionally closed, from the same viewpoints, for
the open-minus-closed difference). For now it moves the robot and the receptacle's joint with the
environment's direct setters (teleports), not with the robot's skills: the skills replace
`place_robot` and `set_receptacle_open` when they land. `DIRECT_SETTERS` says so to callers.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from mani_skill.utils.structs.pose import Pose

from perception import View, view_from_maniskill
from tasks.make import head_arrays

DIRECT_SETTERS = ("views are taken with direct setters (robot and joints teleported), "
                  "not the robot's skills, until policies/skills provides navigate/open")
HEAD_TILT_RANGE = (-0.76, 1.45)  # Fetch's head_tilt_joint limits, radians (positive looks down)
HEAD_PAN_RANGE = (-1.57, 1.57)
HEAD_HFOV = 1.0  # horizontal field of view of the 4:3 head camera (45 degrees vertical), radians
TORSO_MAX = 0.38  # torso_lift_joint upper limit, metres
HIGH_INTERIOR_Z = 1.2  # interiors centred above this are looked at with the torso raised


def view_from_obs(env, obs: dict, metadata: dict | None = None) -> View:
    """The head camera of `obs` as a View, with the scene's segmentation id -> name labels."""
    h = head_arrays(obs)
    return view_from_maniskill(h["rgb"], h["depth_mm"], h["intrinsic_cv"], h["extrinsic_cv"],
                               segmentation=h.get("segmentation"),
                               labels=env.unwrapped.segmentation_labels(), metadata=metadata)


def _camera_from_world(u) -> np.ndarray:
    """Current head camera extrinsic (3x4, OpenCV, camera-from-world), without rendering an image."""
    u.scene.update_render()
    ext = u.get_sensor_params()["fetch_head"]["extrinsic_cv"]
    ext = ext[0] if ext.ndim == 3 else ext
    return ext.cpu().numpy() if hasattr(ext, "cpu") else np.asarray(ext)


def place_robot(env, x: float, y: float, yaw: float, look_at: np.ndarray, torso: float = 0.0,
                iterations: int = 4) -> tuple[float, float]:
    """Teleport the base to (x, y, yaw) and turn the head until the camera's axis meets `look_at`.

    The pan/tilt are corrected from the camera extrinsic a few times (the camera sits off the
    head's joint axes, so one geometric guess is not exact). Returns the final (pan, tilt).
    """
    u = env.unwrapped
    target = np.asarray(look_at, dtype=np.float64)
    pan, tilt = 0.0, 0.0
    for _ in range(iterations):
        u.set_robot_pose(x, y, yaw, head=(pan, tilt), torso=torso)
        ext = _camera_from_world(u)
        pc = ext[:, :3] @ target + ext[:, 3]
        d_pan, d_tilt = -np.arctan2(pc[0], pc[2]), np.arctan2(pc[1], pc[2])
        pan = float(np.clip(pan + d_pan, *HEAD_PAN_RANGE))
        tilt = float(np.clip(tilt + d_tilt, *HEAD_TILT_RANGE))
        if abs(d_pan) + abs(d_tilt) < 1e-3:
            break
    u.set_robot_pose(x, y, yaw, head=(pan, tilt), torso=torso)
    return pan, tilt


def contents(env, rid: str) -> list[str]:
    """Objects whose ground-truth receptacle is `rid` right now."""
    return [n for n, g in env.unwrapped.ground_truth().items() if g["receptacle"] == rid]


def set_receptacle_open(env, rid: str, fraction: float) -> float:
    """Teleport a receptacle's joint to `fraction` of its range (0 closed, 1 fully open).

    A drawer's contents are carried with it (a teleported drawer would otherwise slide out from
    under them). Returns the joint position set; surfaces (no joint) return 0.
    """
    u = env.unwrapped
    rec = u.receptacle(rid)
    if rec.joint is None:
        return 0.0
    lo, hi = rec.joint_range
    q_new = float(lo + np.clip(fraction, 0.0, 1.0) * (hi - lo))
    q_old = u.joint_positions()[rec.joint]
    inside = contents(env, rid) if rec.joint_type == "prismatic" else []
    u.set_joint_positions({rec.joint: q_new})
    if inside:
        shift = rec.box_at(q_new).center - rec.box_at(q_old).center
        for name in inside:
            obj = u.objects[name]
            p = obj.pose.p.reshape(-1).cpu().numpy() + shift
            obj.set_pose(Pose.create_from_pq(p.astype(np.float32), obj.pose.q.reshape(-1)))
    return q_new


def standoff_distance(env, rid: str) -> float:
    """How far from a receptacle's front the robot stands to look into it."""
    kind = env.unwrapped.receptacle(rid).kind
    return {"drawer": 1.0, "surface": 1.1}.get(kind, 1.3)


def viewpoints(env, rid: str, distance: float | None = None, q: float = 0.0,
               hfov: float = HEAD_HFOV) -> list[tuple[tuple[float, float, float], np.ndarray, float]]:
    """(base pose, look-at point, torso) for each view of a receptacle: one for a narrow one, several
    spread along the front of a long counter so that the views together cover its width. The torso
    rises for drawers (to look down into them past their front) and for interiors above the head
    (a wall shelf is seen from above its board, not below it)."""
    rec = env.unwrapped.receptacle(rid)
    distance = standoff_distance(env, rid) if distance is None else distance
    box = rec.box_at(q)
    width = 2.0 * float(rec.local_half[1])
    cover = 0.8 * 2.0 * distance * np.tan(hfov / 2.0)
    n = max(1, int(np.ceil(width / cover)))
    offsets = (np.arange(n) - (n - 1) / 2.0) * (width / n) if n > 1 else np.zeros(1)
    torso = TORSO_MAX if (rec.kind == "drawer" or box.center[2] > HIGH_INTERIOR_Z) else 0.0
    out = []
    for lat in offsets:
        target = box.center + box.rotation @ np.array([0.0, lat, 0.0])
        anchor_y = rec.handle_local[1] if rec.handle_local is not None else rec.local_center[1]
        out.append((rec.standoff(distance, lateral=float(rec.local_center[1] - anchor_y + lat)), target, torso))
    return out


def capture(env, metadata: dict | None = None) -> View:
    """Render the head camera now (after direct setters) and return its View."""
    u = env.unwrapped
    u.scene.update_render()
    return view_from_obs(env, u.get_obs(), metadata=metadata)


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
    """Views of `rid` (opened fully unless opened=False) from its standoff viewpoints, aimed into its
    interior; with_closed adds the same viewpoints closed (for open-minus-closed; not for a surface,
    which has nothing to close). Uses direct setters (see DIRECT_SETTERS) and closes it again
    unless leave_open."""
    u = env.unwrapped
    opened = opened and u.receptacle(rid).joint is not None
    out = ReceptacleViews(receptacle=rid)
    q_open = set_receptacle_open(env, rid, 1.0) if opened else 0.0
    out.joint_open = q_open
    out.ground_truth = u.ground_truth()
    state = "open" if opened else "as found"
    poses = []
    for (x, y, yaw), target, torso in viewpoints(env, rid, distance, q_open):
        pan, tilt = place_robot(env, x, y, yaw, target, torso=torso)
        poses.append((x, y, yaw, pan, tilt, torso))
        out.open.append(capture(env, {"receptacle": rid, "state": state, "base": [x, y, yaw],
                                      "head": [pan, tilt], "torso": torso, "joint": q_open}))
    if with_closed and opened:
        set_receptacle_open(env, rid, 0.0)
        for x, y, yaw, pan, tilt, torso in poses:
            u.set_robot_pose(x, y, yaw, head=(pan, tilt), torso=torso)
            out.closed.append(capture(env, {"receptacle": rid, "state": "closed", "base": [x, y, yaw],
                                            "head": [pan, tilt], "torso": torso, "joint": 0.0}))
        if leave_open:
            set_receptacle_open(env, rid, 1.0)
    elif opened and not leave_open:
        set_receptacle_open(env, rid, 0.0)
    return out


def receptacle_boxes(env, joints: dict[str, float] | None = None) -> list:
    """Every receptacle's interior box with its joint at `joints` (default: the current positions),
    as BoxLike records for `perception.localize`."""
    u = env.unwrapped
    q = u.joint_positions() if joints is None else joints
    return [r.box_at(q.get(r.joint, 0.0) if r.joint else 0.0) for r in u.receptacles]


def room_bounds(env, height: float = 2.5) -> np.ndarray:
    """(2, 3) world bounds of the kitchen for the voxel grid: the room's floor rectangle up to `height`."""
    lx, ly = env.unwrapped.layout.room
    return np.array([[-lx / 2, -ly / 2, -0.05], [lx / 2, ly / 2, height]])
