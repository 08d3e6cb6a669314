"""Interaction views from closed-loop sweeps, written to HDF5, plus ManiSkill's own trajectory file.

Each episode resets the kitchen with a placement drawn from the habit and the robot sweeps (every
receptacle, or the given ones) with its skills: views of each receptacle closed and then opened by
the gripper. ManiSkill's `RecordEpisode` wrapper records the actions and env states of the same
steps (`trajectory.h5` + `trajectory.json`, replayable with `mani_skill.trajectory.replay_trajectory`).

HDF5 schema (`views.h5`, N views, H x W; attribute `schema` = SCHEMA):
    rgb               (N, H, W, 3) uint8
    depth             (N, H, W) float32   metres, 0 = invalid
    segmentation      (N, H, W) int32     per-pixel segmentation id; names in attrs["segmentation_labels"]
    K                 (N, 3, 3) float32   OpenCV intrinsics
    world_from_camera (N, 4, 4) float32   OpenCV camera to world (extrinsics inverted)
    episode           (N,) int32          episode index (ManiSkill trajectory traj_<episode>)
    seed              (N,) int32          the episode's reset seed
    receptacle        (N,) string         the receptacle the view looks into
    opened            (N,) bool           whether it was open (by the gripper) when seen
    sim_time          (N,) float32        seconds since the episode's reset
    joint_position    (N,) float32        the viewed receptacle's joint at the view (NaN: a surface)
    ground_truth      (N,) JSON string    every object's position, quaternion (wxyz) and receptacle
attrs: schema, layout_seed, width, height, object_names, segmentation_labels (JSON id -> name),
       habit (JSON).
"""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

SCHEMA = "hideseek-episode-views-v1"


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


def _gt_json(u) -> str:
    return json.dumps({k: {"position": [float(x) for x in v["position"]], "quaternion": [float(x) for x in v["quaternion"]],
                           "receptacle": v["receptacle"]} for k, v in u.ground_truth().items()})


def generate(out: str | Path, episodes: int, layout_seed: int, habit, *, first_seed: int = 0,
             receptacles: Sequence[str] | None = None, width: int = 320, height: int = 240,
             trajectory: bool = True, log: Callable[[str], None] | None = None) -> dict:
    import h5py

    from policies.evaluation.closed_loop import make_kitchen
    from policies.robot.skills.robot import Robot
    from policies.robot.sweep import sweep

    log = log or (lambda s: None)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    base = make_kitchen(layout_seed, width, height)
    env = base
    if trajectory:
        from mani_skill.utils.wrappers.record import RecordEpisode

        env = RecordEpisode(_qpos_obs_env(base), str(out), save_trajectory=True, trajectory_name="trajectory", save_video=False,
                            record_reward=False, record_env_state=True, source_type="hideseek",
                            source_desc="sweeps with the robot's skills (hideseek dataset episodes)")
    u = base.unwrapped
    t0 = time.perf_counter()
    n = 0
    with h5py.File(out / "views.h5", "w") as f:
        f.attrs.update({"schema": SCHEMA, "layout_seed": layout_seed, "width": width, "height": height,
                        "object_names": json.dumps(list(u.object_names)), "habit": json.dumps(habit.to_dict())})
        str_t = h5py.string_dtype()
        ds = {}

        def put(name, arr, dtype=None):
            arr = np.asarray(arr) if dtype is None else np.asarray(arr, dtype=dtype)
            if name not in ds:
                ds[name] = f.create_dataset(name, shape=(0, *arr.shape), maxshape=(None, *arr.shape),
                                            dtype=arr.dtype if dtype is None or dtype is not str_t else str_t,
                                            chunks=(1, *arr.shape), compression="gzip" if arr.ndim >= 2 else None)
            d = ds[name]
            d.resize(d.shape[0] + 1, axis=0)
            d[-1] = arr

        for e in range(episodes):
            seed = first_seed + e
            env.reset(seed=seed, options={"layout_seed": layout_seed, "habit": habit.to_dict()})
            habit.check({r.id for r in u.receptacles})
            robot = Robot(env)
            gt = _gt_json(u)
            res = sweep(robot, receptacle_ids=receptacles, closed_views=True)
            for v in res.views:
                view = v.view
                put("rgb", view.rgb.astype(np.uint8))
                put("depth", view.depth.astype(np.float32))
                seg = view.segmentation if view.segmentation is not None else np.zeros(view.depth.shape, np.int32)
                put("segmentation", np.asarray(seg, np.int32))
                put("K", np.asarray(view.K, np.float32))
                put("world_from_camera", np.asarray(view.world_from_camera, np.float32))
                put("episode", np.int32(e))
                put("seed", np.int32(seed))
                put("receptacle", v.receptacle, str_t)
                put("opened", np.bool_(v.opened))
                put("sim_time", np.float32(v.sim_time))
                put("joint_position", np.float32(np.nan if v.joint_position is None else v.joint_position))
                put("ground_truth", gt, str_t)
                n += 1
            log(f"episode {e + 1}/{episodes} (seed {seed}): {len(res.views)} views, "
                f"{sum(not s.success for s in res.skills)} skill failures, {res.wall_seconds:.0f} s")
        f.attrs["segmentation_labels"] = json.dumps({str(k): v for k, v in u.segmentation_labels().items()})
    env.close()
    return {"out": str(out), "views": n, "episodes": episodes, "views_file": str(out / "views.h5"),
            "trajectory": str(out / "trajectory.h5") if trajectory else None, "schema": SCHEMA,
            "wall_s": round(time.perf_counter() - t0, 1)}
