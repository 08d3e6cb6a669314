"""The robot as the skills see it: one place that turns joint targets and base velocities into
ManiSkill actions, counts simulation steps, and enforces a skill's step budget.

Control mode `pd_joint_pos`: arm targets are absolute joint positions, the gripper command is
normalised (-1 closed, +1 open), head pan/tilt and torso are reached through Fetch's delta body
controller (at most 0.1 a step), and the base takes (forward velocity, yaw rate).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from perception.camera import View
from tasks.camera import capture_view
from tasks.kinematics import ArmIK
from tasks.kitchen_env import steps_pass_through
from tasks.robot_model import robot_contacts

CONTROL_MODE = "pd_joint_pos"
HOLD_GAIN = 4.0  # 1/s: how fast a standing base is brought back to where it stopped (Robot._hold)
ARM = ("shoulder_pan_joint", "shoulder_lift_joint", "upperarm_roll_joint", "elbow_flex_joint",
       "forearm_roll_joint", "wrist_flex_joint", "wrist_roll_joint")


class BudgetExceeded(RuntimeError):
    """A skill ran out of simulation steps."""


@dataclass
class SkillResult:
    """What a skill did: success, how long it took (steps, sim and wall seconds), and why it failed."""

    skill: str
    target: str
    success: bool
    sim_steps: int = 0
    sim_seconds: float = 0.0
    wall_seconds: float = 0.0
    reason: str = ""
    attempts: int = 1
    info: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {"skill": self.skill, "target": self.target, "success": self.success, "sim_steps": self.sim_steps,
                "sim_seconds": round(self.sim_seconds, 3), "wall_seconds": round(self.wall_seconds, 3),
                "reason": self.reason, "attempts": self.attempts, "info": self.info}


class Robot:
    """Drives a KitchenSearch-v1 robot through its controllers only."""

    def __init__(self, env, on_step: Callable[[], None] | None = None) -> None:
        self.env = env
        self.u = env.unwrapped
        if self.u.control_mode != CONTROL_MODE:
            raise ValueError(f"the skills need control_mode={CONTROL_MODE!r}, the env has {self.u.control_mode!r}")
        self.ik = ArmIK(env)
        self.dt = 1.0 / self.u.control_freq
        self.on_step = on_step
        self.steps = 0
        self.u.sensors_enabled = False  # steps skip the cameras; `capture()` renders them
        self._quiet = steps_pass_through(env)  # step through `advance`, not the wrappers
        self._budget_end: int | None = None
        self._anchor: np.ndarray | None = None  # base joints (x, y, yaw) held while no velocity is given
        q = self.qpos()
        self.arm_target = np.array([q[self.ik.index[n]] for n in ARM])
        self.gripper_cmd = 1.0
        self.head_target = (self.joint("head_pan_joint"), self.joint("head_tilt_joint"))
        self.torso_target = self.joint("torso_lift_joint")
        self.trace_every = 0  # control steps between the base positions kept in `trace` (0: none kept)
        self.trace: list[tuple[float, float]] = []

    # ---------------------------------------------------------------- state
    def qpos(self) -> np.ndarray:
        return self.ik.qpos()

    def joint(self, name: str) -> float:
        return float(self.qpos()[self.ik.index[name]])

    def base_pose(self) -> tuple[float, float, float]:
        return self.u.robot_pose()

    def contacts(self, min_impulse: float = 1e-3) -> set[tuple[str, str]]:
        """(robot link, other body) pairs touching now: what blocked a motion."""
        return robot_contacts(self.env, min_impulse)

    def gripper_gap(self) -> float:
        return self.joint("l_gripper_finger_joint") + self.joint("r_gripper_finger_joint")

    # ---------------------------------------------------------------- acting
    def set_arm(self, qpos_full: np.ndarray) -> None:
        """Take the arm and torso targets from a full qpos (an IK solution)."""
        self.arm_target = np.array([qpos_full[self.ik.index[n]] for n in ARM])
        self.torso_target = float(qpos_full[self.ik.index["torso_lift_joint"]])

    def capture(self, metadata: dict | None = None) -> View:
        """The head camera's view, rendered now."""
        return capture_view(self.env, metadata)

    def step(self, base: tuple[float, float] = (0.0, 0.0), n: int = 1) -> None:
        """Step `n` control steps towards the current targets with base velocity `base`. With no base
        velocity the base holds where it stopped (`_hold`)."""
        for _ in range(n):
            if self._budget_end is not None and self.steps >= self._budget_end:
                raise BudgetExceeded(f"step budget of the skill exhausted after {self.steps} steps")
            q = self.qpos()
            drive = base
            if any(base):
                self._anchor = None
            else:
                if self._anchor is None:
                    self._anchor = q[:3].copy()
                drive = self._hold(q[:3])
            body = np.array([self.head_target[0] - q[self.ik.index["head_pan_joint"]],
                             self.head_target[1] - q[self.ik.index["head_tilt_joint"]],
                             self.torso_target - q[self.ik.index["torso_lift_joint"]]])
            # the body controller's action is normalised: +-1 is a +-0.1 rad (m) step
            action = np.concatenate([self.arm_target, [self.gripper_cmd], np.clip(body / 0.1, -1, 1), drive]).astype(np.float32)
            if self._quiet:
                self.u.advance(action)
            else:
                self.env.step(action)
            self.steps += 1
            if self.trace_every and self.steps % self.trace_every == 0:
                self.trace.append(self.base_pose()[:2])
            if self.on_step is not None:
                self.on_step()

    def settle(self, tol: float = 0.02, max_steps: int = 40) -> bool:
        """Step until arm, torso and head are at their targets (within `tol` rad or m)."""
        for _ in range(max_steps):
            q = self.qpos()
            err = max(np.abs([q[self.ik.index[n]] for n in ARM] - self.arm_target).max(),
                      abs(q[self.ik.index["torso_lift_joint"]] - self.torso_target),
                      abs(q[self.ik.index["head_pan_joint"]] - self.head_target[0]),
                      abs(q[self.ik.index["head_tilt_joint"]] - self.head_target[1]))
            if err < tol:
                return True
            self.step()
        return False

    def _hold(self, joints: np.ndarray) -> tuple[float, float]:
        """(forward velocity, yaw rate) back to the anchor. Fetch's base joints are driven by a velocity
        (ManiSkill's PDBaseForwardVelController, damping only): given none, a swinging arm pushes
        the base 10-20 cm and 0.15 rad over a move, and a hand sent to a pose solved for the base
        where it was misses by as much. A drift across the base's heading cannot be undone by a
        forward-only base; along it and in yaw it is, proportionally."""
        d = self._anchor - joints
        yaw = joints[2]
        along = d[0] * np.cos(yaw) + d[1] * np.sin(yaw)
        turn = (d[2] + np.pi) % (2 * np.pi) - np.pi
        return (float(np.clip(HOLD_GAIN * along, -0.2, 0.2)), float(np.clip(HOLD_GAIN * turn, -0.5, 0.5)))

    # ---------------------------------------------------------------- bookkeeping
    def run(self, skill: str, target: str, body: Callable[[], tuple[bool, str, dict]], budget: int) -> SkillResult:
        """Run a skill body under a step budget and time it; `body` returns (success, reason, info)."""
        start_steps, start_wall = self.steps, time.perf_counter()
        outer = self._budget_end
        self._budget_end = self.steps + budget if outer is None else min(outer, self.steps + budget)
        try:
            ok, reason, info = body()
        except BudgetExceeded as e:
            ok, reason, info = False, str(e), {}
        finally:
            self._budget_end = outer
        steps = self.steps - start_steps
        return SkillResult(skill, target, bool(ok), steps, steps * self.dt, time.perf_counter() - start_wall, reason,
                           info.pop("attempts", 1) if isinstance(info, dict) else 1, info)
