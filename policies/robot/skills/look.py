"""Pointing the head camera: pan and tilt until a world point sits at the image centre.

Computed from the head camera link's pose (forward kinematics through the simulator, no render),
so it costs no frames: SAPIEN's camera looks along its link's +x with +z up.
"""
from __future__ import annotations

import numpy as np

from policies.robot.skills.robot import Robot, SkillResult

PAN_LIMITS = (-1.57, 1.57)
TILT_LIMITS = (-0.76, 1.45)


def head_errors(robot: Robot, point) -> tuple[float, float]:
    """Pan and tilt corrections (rad) that would centre `point`."""
    link = robot.u.agent.head_camera_link.pose.sp
    local = link.inv().to_transformation_matrix() @ np.append(np.asarray(point, float), 1.0)
    x, y, z = local[:3]
    return float(np.arctan2(y, x)), float(np.arctan2(-z, np.hypot(x, y)))


def look_at(robot: Robot, point, target: str = "", tol: float = 0.01, budget: int = 100) -> SkillResult:
    """Pan and tilt the head so `point` is centred in the head camera."""

    def body():
        for _ in range(6):
            d_pan, d_tilt = head_errors(robot, point)
            if abs(d_pan) < tol and abs(d_tilt) < tol:
                return True, "", {}
            pan = float(np.clip(robot.joint("head_pan_joint") + d_pan, *PAN_LIMITS))
            tilt = float(np.clip(robot.joint("head_tilt_joint") + d_tilt, *TILT_LIMITS))
            robot.head_target = (pan, tilt)
            robot.settle(tol=0.01, max_steps=12)
        d_pan, d_tilt = head_errors(robot, point)
        ok = abs(d_pan) < 3 * tol and abs(d_tilt) < 3 * tol
        return ok, "" if ok else f"cannot centre the point (off by {d_pan:.2f}, {d_tilt:.2f} rad)", {}

    return robot.run("look_at", target, body, budget)
