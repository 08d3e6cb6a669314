"""ManiSkill's own trajectory recording of the kitchen (`RecordEpisode`, `merge_trajectories`).

The recorded env sees the robot's qpos as its observation, as ManiSkill lays it out (`obs/agent/qpos`,
which readers such as ManiSkill's LeRobot converter take as the robot state): the skills step
without rendering (the camera images are blank between captures), and a trajectory needs no images
at every step; replaying it with `replay_trajectory -o rgb --save-traj --use-env-states` renders
them (docs/datasets.md). The
kitchen it wraps stays open when a recording closes, so one kitchen serves many episodes; the
files are replayable with `mani_skill.trajectory.replay_trajectory`.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import gymnasium as gym

from tasks.robot_model import sapien_articulation


class _QposObservation(gym.Wrapper):
    def _obs(self):
        return {"agent": {"qpos": sapien_articulation(self.env).get_qpos()[None]}}  # (1, n): one env

    def reset(self, **kw):
        _, info = self.env.reset(**kw)
        return self._obs(), info

    def step(self, action):
        _, r, term, trunc, info = self.env.step(action)
        return self._obs(), r, term, trunc, info


class _KeepOpen(gym.Wrapper):
    def close(self):
        pass


def recording(env, folder: str | Path, source_desc: str, name: str = "trajectory"):
    """`env` (a kitchen) wrapped to record actions and env states into folder/<name>.h5 and .json,
    written when the wrapper is closed; closing it leaves the kitchen open."""
    from mani_skill.utils.wrappers.record import RecordEpisode

    return RecordEpisode(_QposObservation(_KeepOpen(env)), str(folder), save_trajectory=True,
                         trajectory_name=name, save_video=False, record_reward=False, record_env_state=True,
                         source_type="hideseek", source_desc=source_desc)


def merge_trajectory_files(out: str | Path, parts: Sequence[str | Path]) -> None:
    """The recorded trajectories of `parts`, in order, as one file (traj_0, traj_1, ...)."""
    from mani_skill.trajectory.merge_trajectory import merge_trajectories

    merge_trajectories(str(out), [str(p) for p in parts])
