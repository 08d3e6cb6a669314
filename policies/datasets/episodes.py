"""Interaction views from closed-loop sweeps, written to HDF5, plus ManiSkill's own trajectory file.

Each episode resets the kitchen with a placement drawn from the habit and the robot sweeps (every
receptacle, or the given ones) with its skills: views of each receptacle closed and then opened by
the gripper. ManiSkill's `RecordEpisode` wrapper records the actions and env states of the same
steps (`trajectory.h5` + `trajectory.json`, replayable with `mani_skill.trajectory.replay_trajectory`).

`views.h5` is of the one views schema (policies/datasets/schema.py, docs/datasets.md): every view
names its episode (traj_<episode> in trajectory.h5) and its trajectory_step, the env steps since
that episode's reset (the Robot's step counter, which counts RecordEpisode's steps: the env state
at the view is env_states[trajectory_step]); its metadata holds the reset seed, the receptacle
looked into, whether it was opened, the receptacle's joint position (None: a surface) and sim_time.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, Sequence

from policies.datasets.schema import SCHEMA, ViewsWriter


def _qpos_obs_env(env):
    """The env with the robot's qpos as its observation: the skills step without rendering (the
    camera observation is empty between captures), and RecordEpisode needs one layout every step."""
    import gymnasium as gym

    class QposObservation(gym.Wrapper):
        def _obs(self):
            return self.env.unwrapped.agent.robot.get_qpos()

        def reset(self, **kw):
            _, info = self.env.reset(**kw)
            return self._obs(), info

        def step(self, action):
            _, r, term, trunc, info = self.env.step(action)
            return self._obs(), r, term, trunc, info

    return QposObservation(env)


def generate(out: str | Path, episodes: int, layout_seed: int, habit, *, first_seed: int = 0,
             receptacles: Sequence[str] | None = None, width: int = 320, height: int = 240,
             trajectory: bool = True, log: Callable[[str], None] | None = None) -> dict:
    """Sweep `episodes` episodes (reset seeds first_seed..) and write out/views.h5 (+ trajectory)."""
    from policies.datasets.views import class_names, sample_of, scene_lut
    from policies.evaluation.closed_loop import make_kitchen
    from policies.robot.skills.robot import Robot
    from policies.robot.sweep import ViewRecord, sweep

    log = log or (lambda s: None)
    out = Path(out)
    base = make_kitchen(layout_seed, width, height)
    env = base
    if trajectory:
        from mani_skill.utils.wrappers.record import RecordEpisode

        env = RecordEpisode(_qpos_obs_env(base), str(out), save_trajectory=True, trajectory_name="trajectory", save_video=False,
                            record_reward=False, record_env_state=True, source_type="hideseek",
                            source_desc="sweeps with the robot's skills (hideseek dataset episodes)")
    u = base.unwrapped
    names = class_names()
    t0 = time.perf_counter()
    with ViewsWriter(out / "views.h5", width, height, names, u.object_names, source="hideseek dataset episodes") as w:
        for e in range(episodes):
            seed = first_seed + e
            env.reset(seed=seed, options={"layout_seed": layout_seed, "habit": habit.to_dict()})
            habit.check({r.id for r in u.receptacles})
            robot = Robot(env)  # its step counter starts at this reset, as the trajectory's steps do
            lut = scene_lut(env, names)
            n0 = len(w)

            def write(v: ViewRecord) -> None:
                w.append(sample_of(v.view, lut, env, layout_seed=layout_seed, episode=e, trajectory_step=robot.steps,
                                   metadata={"seed": seed, "receptacle": v.receptacle, "opened": v.opened,
                                             "joint_position": v.joint_position, "sim_time": v.sim_time}))

            res = sweep(robot, receptacle_ids=receptacles, closed_views=True, on_view=write)
            log(f"episode {e + 1}/{episodes} (seed {seed}): {len(w) - n0} views, {robot.steps} steps, "
                f"{sum(not s.success for s in res.skills)} skill failures, {res.wall_seconds:.0f} s")
        n = len(w)
        w.close(layout_seed=layout_seed, habit=habit.to_dict(), episodes=episodes,
                trajectory="trajectory.h5" if trajectory else "")
    env.close()
    return {"out": str(out), "views": n, "episodes": episodes, "views_file": str(out / "views.h5"),
            "trajectory": str(out / "trajectory.h5") if trajectory else None, "schema": SCHEMA,
            "wall_s": round(time.perf_counter() - t0, 1)}
