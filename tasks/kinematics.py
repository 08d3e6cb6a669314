"""Inverse kinematics of Fetch's arm and torso, on SAPIEN's Pinocchio model of the robot.

Targets are world poses of `gripper_link` (the point midway between the finger pads); the model
works in the articulation's root frame, so world targets are mapped through the root pose. The
base joints stay where they are: reaching is arm and torso only.
"""
from __future__ import annotations

import numpy as np
import sapien

from tasks.robot_model import sapien_articulation

MAX_ITERATIONS = 500  # damped Newton steps per solve (SAPIEN's Pinocchio IK)
REACH_SLACK = 0.008  # m added to the arm's reach bound on top of a solve's accepted position error (`tol`)
ARM_JOINTS = ("torso_lift_joint", "shoulder_pan_joint", "shoulder_lift_joint", "upperarm_roll_joint",
              "elbow_flex_joint", "forearm_roll_joint", "wrist_flex_joint", "wrist_roll_joint")


def grasp_rotation(approach: np.ndarray, closing: np.ndarray) -> np.ndarray:
    """World-from-gripper rotation: gripper x along `approach`, fingers closing along y."""
    x = np.asarray(approach, float) / np.linalg.norm(approach)
    y = np.asarray(closing, float) - x * (x @ closing)
    y /= np.linalg.norm(y)
    return np.stack([x, y, np.cross(x, y)], axis=1)


def pose_matrix(position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = rotation, position
    return T


class ArmIK:
    """IK for the gripper over torso and arm joints of the kitchen's robot."""

    def __init__(self, env) -> None:
        self.articulation = sapien_articulation(env)
        self.model = self.articulation.create_pinocchio_model()
        names = [j.name for j in self.articulation.get_active_joints()]
        self.joint_names = [_strip(n) for n in names]
        self.index = {n: i for i, n in enumerate(self.joint_names)}
        self.mask = np.array([1 if n in ARM_JOINTS else 0 for n in self.joint_names], dtype=np.int32)
        links = [l.name for l in self.articulation.get_links()]
        self.ee_index = next(i for i, n in enumerate(links) if n.endswith("gripper_link"))
        lim = np.array([j.get_limit()[0] for j in self.articulation.get_active_joints()], float)
        self.lower, self.upper = lim[:, 0], lim[:, 1]  # +-inf for a joint without limits
        self._arm = np.flatnonzero(self.mask)
        # the arm's reach, from its links: Fetch's roll joints turn about the line between the joints
        # either side of them, so shoulder lift -> elbow -> wrist flex are two fixed lengths, the
        # wrist centre sits a fixed length behind the gripper origin along the gripper's x, and the
        # shoulder lift a fixed length from the shoulder pan's origin, which the torso lifts straight up
        self.model.compute_forward_kinematics(self.qpos())
        p = {n: np.asarray(self.model.get_link_pose(next(i for i, l in enumerate(links) if l.endswith(n))).p, float)
             for n in ("shoulder_lift_link", "elbow_flex_link", "wrist_flex_link", "gripper_link")}
        self._upper_arm = float(np.linalg.norm(p["shoulder_lift_link"] - p["elbow_flex_link"])
                                + np.linalg.norm(p["elbow_flex_link"] - p["wrist_flex_link"]))
        self._wrist_to_grip = float(np.linalg.norm(p["wrist_flex_link"] - p["gripper_link"]))
        self._pan_index = next(i for i, l in enumerate(links) if l.endswith("shoulder_pan_link"))
        self._pan_to_lift = float(np.linalg.norm(np.asarray(self.model.get_link_pose(self._pan_index).p, float)
                                                 - p["shoulder_lift_link"]))
        self._torso = self.index["torso_lift_joint"]
        # where the restarts are drawn: a joint's range, a turn either way for one without limits
        self._restart_box = (np.where(np.isfinite(self.lower), self.lower, -np.pi)[self._arm],
                             np.where(np.isfinite(self.upper), self.upper, np.pi)[self._arm])

    def within_reach(self, target: np.ndarray, seed: np.ndarray, tol: float = 2e-3) -> bool:
        """Whether some torso height puts the wrist centre that world pose `target` asks for within
        the arm's reach (plus `tol` and REACH_SLACK), with the base where `seed` puts it: at the cost
        of one forward kinematics, a necessary condition for a solution that reaches the pose,
        position and orientation. (`solve` accepts a position within `tol` whatever the
        orientation: a solve at the edge of reach with the hand tilted a few degrees would pass
        there and is refused here. None was among the 1,316 successful pre-grasp solves of
        layout 777's plans, whose wrist reach was at most 0.639 m of the bound's 0.6735.)"""
        local = (self.articulation.get_root_pose().inv() * sapien.Pose(target)).to_transformation_matrix()
        wrist = local[:3, 3] - self._wrist_to_grip * local[:3, 0]
        self.model.compute_forward_kinematics(np.asarray(seed, float))
        pan = np.asarray(self.model.get_link_pose(self._pan_index).p, float)
        t = float(seed[self._torso])
        dz = wrist[2] - pan[2]
        dz -= np.clip(dz, self.lower[self._torso] - t, self.upper[self._torso] - t)  # the best torso height
        reach = float(np.hypot(np.hypot(*(wrist[:2] - pan[:2])), dz)) - self._pan_to_lift
        return reach <= self._upper_arm + tol + REACH_SLACK

    def qpos(self) -> np.ndarray:
        return np.asarray(self.articulation.get_qpos(), dtype=np.float64)

    def forward(self, qpos: np.ndarray) -> np.ndarray:
        """World pose (4x4) of the gripper for a full qpos."""
        self.model.compute_forward_kinematics(qpos)
        local = self.model.get_link_pose(self.ee_index)
        root = self.articulation.get_root_pose()
        return (root * local).to_transformation_matrix()

    def solve(self, target: np.ndarray, seed: np.ndarray, tol: float = 2e-3, restarts: int = 0,
              rng: np.random.Generator | None = None, nearest: bool = False,
              max_iterations: int = MAX_ITERATIONS) -> tuple[np.ndarray, bool, float]:
        """Joint positions (full qpos) putting the gripper at world pose `target` (4x4), starting from `seed`;
        with `restarts`, also from random arm configurations, keeping the solution nearest the seed
        (by the largest joint change). `nearest`: run the restarts even when the seed's own solution
        works, so that a joint-space move from the seed sweeps as little as it can. `max_iterations`
        bounds each solve's damped Newton steps: what an unreachable pose costs. A pose out of the
        arm's reach (`within_reach`) is not solved: it returns the seed, not ok, and draws from `rng`
        what its failed restarts would have, so that later solves draw the same restarts."""
        if not self.within_reach(target, seed, tol):
            if restarts and rng is not None:
                rng.uniform(*self._restart_box, size=(restarts, len(self._arm)))
            return np.array(seed, float), False, float("inf")
        best = self._solve_once(target, seed, tol, max_iterations)
        if (best[1] and not nearest) or restarts == 0:
            return best
        rng = rng or np.random.default_rng(0)
        found = [best[0]] if best[1] else []
        for _ in range(restarts):
            s = np.array(seed, float)
            s[self._arm] = rng.uniform(*self._restart_box)
            q, ok, err = self._solve_once(target, s, tol, max_iterations)
            if ok:
                found.append(q)
                if len(found) >= 3 + int(nearest):
                    break
        if not found:
            return best
        q = min(found, key=lambda q: np.abs((q - seed) * self.mask).max())
        return q, True, float(np.linalg.norm(self.forward(q)[:3, 3] - target[:3, 3]))

    def _solve_once(self, target: np.ndarray, seed: np.ndarray, tol: float,
                    max_iterations: int = MAX_ITERATIONS) -> tuple[np.ndarray, bool, float]:
        root = self.articulation.get_root_pose()
        local = root.inv() * sapien.Pose(target)
        q, ok, err = self.model.compute_inverse_kinematics(
            self.ee_index, local, initial_qpos=np.asarray(seed, float), active_qmask=self.mask, eps=1e-4,
            max_iterations=max_iterations, dt=0.2, damp=1e-4)
        q = np.asarray(q, float)
        inside = bool((q >= self.lower - 1e-6).all() and (q <= self.upper + 1e-6).all())
        q = np.clip(q, self.lower, self.upper)
        perr = float(np.linalg.norm(self.forward(q)[:3, 3] - target[:3, 3]))
        return q, bool(inside and perr < tol), perr


def _strip(name: str) -> str:
    # "scene-0-kitchen_fetch_torso_lift_joint" -> "torso_lift_joint"
    for prefix in ("kitchen_fetch_", "fetch_"):
        if prefix in name:
            return name.split(prefix, 1)[1]
    return name
