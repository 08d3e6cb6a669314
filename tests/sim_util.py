"""Test-only helpers for driving the simulator directly (the robot's own skills live in policies/)."""
from __future__ import annotations

import numpy as np

from tasks.camera import head_errors, view_from_obs


def hold_action(env, head: tuple[float, float] | None = None) -> np.ndarray:
    """A pd_joint_pos action that holds the robot where it is (optionally moving the head towards a
    pan/tilt: Fetch's body controller takes normalised deltas, at most 0.1 rad a step)."""
    robot = env.unwrapped.agent.robot
    names = [j.name for j in robot.active_joints]
    q = robot.get_qpos()[0].cpu().numpy()
    val = dict(zip(names, q))
    arm = [val[n] for n in env.unwrapped.agent.arm_joint_names]
    d_pan, d_tilt = (0.0, 0.0) if head is None else (head[0] - val["head_pan_joint"], head[1] - val["head_tilt_joint"])
    body = np.clip(np.array([d_pan, d_tilt, 0.0]) / 0.1, -1, 1)  # normalised: +-1 is +-0.1 rad
    return np.array(arm + [val["r_gripper_finger_joint"]] + list(body) + [0.0, 0.0], np.float32)


def aim_head(env, point, iterations: int = 4):
    """Point the head camera at a world point by driving the head a few times; returns the last
    observation (rendered)."""
    names = [j.name for j in env.unwrapped.agent.robot.active_joints]
    obs = None
    for _ in range(iterations):
        q = dict(zip(names, env.unwrapped.agent.robot.get_qpos()[0].cpu().numpy()))
        d_pan, d_tilt = head_errors(env, point)
        for _ in range(8):
            obs, *_ = env.step(hold_action(env, (q["head_pan_joint"] + d_pan, q["head_tilt_joint"] + d_tilt)))
    return obs


def drive_joint(env, joint: str, target: float, steps: int = 40) -> float:
    """Open or close a receptacle joint with a temporary position drive (tests only); returns its position."""
    j = env.unwrapped.joints[joint]
    stiffness, damping = float(j.stiffness.reshape(-1)[0]), float(j.damping.reshape(-1)[0])
    j.set_drive_properties(stiffness=400.0, damping=40.0)
    j.set_drive_target(target)
    for _ in range(steps):
        env.step(hold_action(env))
    j.set_drive_properties(stiffness=stiffness, damping=damping)
    return float(j.qpos.reshape(-1)[0])


def pixels_of(obs, env, name: str) -> int:
    seg = view_from_obs(env, obs).segmentation
    return int((seg == env.unwrapped.objects[name].per_scene_id.item()).sum())
