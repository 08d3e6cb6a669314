"""Pointing the head camera: pan and tilt until a world point sits at the image centre.

The corrections come from the head camera link's pose (`tasks.camera.head_errors`, forward
kinematics, no render), so looking costs no frames; the head is driven there by its controller.
"""
from __future__ import annotations

import numpy as np

from policies.robot.skills.robot import Robot, SkillResult
from tasks.camera import HEAD_JOINTS, head_errors, joint_limits


def look_at(robot: Robot, point, target: str = "", tol: float = 0.01, budget: int = 100) -> SkillResult:
    """Pan and tilt the head so `point` is centred in the head camera."""
    limits = joint_limits(robot.env)

    def body():
        for _ in range(6):
            d_pan, d_tilt = head_errors(robot.env, point)
            if abs(d_pan) < tol and abs(d_tilt) < tol:
                return True, "", {}
            robot.head_target = tuple(float(np.clip(robot.joint(j) + d, *limits[j]))
                                      for j, d in zip(HEAD_JOINTS, (d_pan, d_tilt)))
            robot.settle(tol=0.01, max_steps=12)
        d_pan, d_tilt = head_errors(robot.env, point)
        ok = abs(d_pan) < 3 * tol and abs(d_tilt) < 3 * tol
        return ok, "" if ok else f"cannot centre the point (off by {d_pan:.2f}, {d_tilt:.2f} rad)", {}

    return robot.run("look_at", target, body, budget)
