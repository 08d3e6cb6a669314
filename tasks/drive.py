"""The robot's pd_joint_pos controllers as one write of drive targets, for the skills' steps.

ManiSkill's CombinedController turns an action into drive targets through small torch tensors, one
joint at a time: about 0.6 ms a control step on the CPU, as long as PhysX's five substeps of the
robot standing still. `LeanDrive` writes the same float32 targets straight to SAPIEN's joints in
under 0.1 ms. It does ManiSkill's arithmetic in its order (clip to [-1, 1], scale to the range,
add to the joints for a delta, copy to the mimic joints, turn the base's forward speed by its
heading with torch's cosine and sine), so a step through it leaves the scene where one through
the controllers does, bit for bit (tests/test_tasks_sim.py). Written by hand because ManiSkill has
no batched CPU path for one environment; it covers the controllers the kitchen's Fetch has in
pd_joint_pos, and `LeanDrive.of` returns None for any other (the env then steps through
ManiSkill's controllers).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from mani_skill.agents.controllers.base_controller import CombinedController
from mani_skill.agents.controllers.pd_base_vel import PDBaseForwardVelController
from mani_skill.agents.controllers.pd_joint_pos import PDJointPosController, PDJointPosMimicController

_ONE, _HALF, _ZERO = np.float32(1), np.float32(0.5), np.float32(0)


@dataclass
class _Part:
    """One controller: its slice of the action, its SAPIEN joints and how it maps the slice."""

    kind: str  # "position", "delta", "mimic" or "base"
    start: int
    end: int
    joints: list  # SAPIEN PhysxArticulationJoint, in the controller's order
    qpos_index: np.ndarray  # the joints' places in the articulation's qpos
    low: np.ndarray | None  # a normalised action's range (float32), None when not normalised
    high: np.ndarray | None
    control: np.ndarray | None = None  # mimic: joints the action sets, in action order
    mimic: np.ndarray | None = None  # mimic: joints that follow ...
    follows: np.ndarray | None = None  # ... these joints (indices into `joints`)
    multiplier: np.ndarray | None = None
    offset: np.ndarray | None = None

    def scaled(self, a: np.ndarray) -> np.ndarray:
        """ManiSkill's gym_utils.clip_and_scale_action in float32, operation for operation."""
        if self.low is None:
            return a
        a = np.clip(a, -_ONE, _ONE)
        return _HALF * (self.high + self.low) + _HALF * (self.high - self.low) * a


class LeanDrive:
    """Sets the drive targets an action asks for, as the agent's CombinedController would."""

    def __init__(self, parts: list[_Part], articulation, dim: int) -> None:
        self.parts = parts
        self.articulation = articulation  # SAPIEN's PhysxArticulation (its qpos: float32)
        self.dim = dim

    @classmethod
    def of(cls, agent, scene) -> LeanDrive | None:
        """The lean drive of `agent`'s controllers, or None where they are not all ones it covers
        (position and mimic position controllers, absolute or delta, without interpolation or a
        kept target; the forward-velocity base) or the scene is not one CPU environment."""
        controller = agent.controller
        if type(controller) is not CombinedController or scene.gpu_sim_enabled or scene.num_envs != 1:
            return None
        parts = []
        for uid, c in controller.controllers.items():
            part = _part(c, *controller.action_mapping[uid])
            if part is None:
                return None
            parts.append(part)
        return cls(parts, agent.robot._objs[0], int(controller.single_action_space.shape[0]))

    def __call__(self, a: np.ndarray) -> None:
        """Set the targets of a flat float32 action of `dim` values (`KitchenSearchEnv.advance`
        hands over only those)."""
        if np.isnan(a).any():
            raise ValueError(f"Action cannot be NaN: {a}")
        qpos = self.articulation.qpos
        for p in self.parts:
            x = p.scaled(a[p.start:p.end])
            if p.kind == "base":
                # PDBaseForwardVelController: (forward speed, yaw rate) -> world (vx, vy), yaw rate
                # rotation [[cos, -sin], [sin, cos]] times (speed, 0), summed as torch's small
                # matrix product sums it: from +0, so a zero speed gives +0 whatever the heading
                yaw = torch.from_numpy(qpos[p.qpos_index[2:3]])
                c, s = torch.cos(yaw).numpy()[0], torch.sin(yaw).numpy()[0]
                vx, vy = (_ZERO + c * x[0]) + (-s) * _ZERO, (_ZERO + s * x[0]) + c * _ZERO
                for joint, v in zip(p.joints, (vx, vy, x[1])):
                    joint.set_drive_velocity_target(v)
                continue
            if p.kind == "position":
                target = x
            elif p.kind == "delta":
                target = qpos[p.qpos_index] + x
            else:
                target = np.empty(len(p.joints), np.float32)
                target[p.control] = x
                target[p.mimic] = target[p.follows] * p.multiplier + p.offset
            for joint, v in zip(p.joints, target):
                joint.set_drive_target(v)


def _range(c) -> tuple[np.ndarray | None, np.ndarray | None]:
    if not c._normalize_action:
        return None, None
    return c.action_space_low.cpu().numpy().reshape(-1), c.action_space_high.cpu().numpy().reshape(-1)


def _part(c, start: int, end: int) -> _Part | None:
    joints = [j._objs[0] for j in c.joints]
    index = c.active_joint_indices.cpu().numpy().astype(int)
    low, high = _range(c)
    if type(c) is PDBaseForwardVelController:
        return _Part("base", start, end, joints, index, low, high) if len(joints) == 3 else None
    if type(c) not in (PDJointPosController, PDJointPosMimicController):
        return None
    cfg = c.config
    if cfg.interpolate or cfg.use_target:
        return None
    if type(c) is PDJointPosController:
        return _Part("delta" if cfg.use_delta else "position", start, end, joints, index, low, high)
    if not cfg.use_delta:
        control = c.control_joint_indices.cpu().numpy().astype(int)
        mimic = c.mimic_joint_indices.cpu().numpy().astype(int).reshape(-1)
        if set(control) | set(mimic) != set(range(len(joints))):
            return None
        return _Part("mimic", start, end, joints, index, low, high, control=control, mimic=mimic,
                     follows=c.mimic_control_joint_indices.cpu().numpy().astype(int).reshape(-1),
                     multiplier=c._multiplier.cpu().numpy(), offset=c._offset.cpu().numpy())
    return None
