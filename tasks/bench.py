"""Simulator speed: make, reset and step times with and without the head camera (`hideseek bench sim`)."""
from __future__ import annotations

import time

import numpy as np

CONFIGS = [
    ("no_camera", "state", 640, 480),
    ("rgbd_320x240", "rgb+depth", 320, 240),
    ("rgbd_640x480", "rgb+depth", 640, 480),
    ("rgbd_seg_640x480", "rgb+depth+segmentation", 640, 480),
]


def bench_sim(layout_seed: int = 0, steps: int = 30, resets: int = 3) -> dict:
    """Times one process's gym.make, resets after the first, and steps, per camera configuration;
    then what keeping a built kitchen between episodes saves (`bench_reuse`, run first: it needs a
    fresh process)."""
    from tasks.make import make_env

    out: dict = {"layout_seed": layout_seed, "steps": steps, "actor_reuse": bench_reuse(), "configs": {}}
    for name, obs_mode, w, h in CONFIGS:
        t = time.perf_counter()
        env = make_env(layout_seed, obs_mode=obs_mode, camera_width=w, camera_height=h)
        make_s = time.perf_counter() - t
        t = time.perf_counter()
        env.reset(seed=0)
        first_reset_s = time.perf_counter() - t
        a = np.zeros(env.action_space.shape, dtype=np.float32)
        env.step(a)  # the first render of a camera compiles shaders
        reset_times = []
        for k in range(resets):
            t = time.perf_counter()
            env.reset(seed=k + 1)
            reset_times.append(time.perf_counter() - t)
        for _ in range(3):
            env.step(a)
        times = []
        for _ in range(steps):
            t = time.perf_counter()
            env.step(a)
            times.append(time.perf_counter() - t)
        env.close()
        out["configs"][name] = {
            "obs_mode": obs_mode, "width": w, "height": h, "make_s": round(make_s, 3),
            "first_reset_s": round(first_reset_s, 3), "reset_s_median": round(float(np.median(reset_times)), 4),
            "step_ms_median": round(1000 * float(np.median(times)), 2),
            "step_ms_p90": round(1000 * float(np.percentile(times, 90)), 2),
        }
    return out


def bench_reuse(layout_seed: int = 100, repeats: int = 3) -> dict:
    """What a worker that keeps its kitchen saves per episode: a fresh process's first kitchen (make,
    reset, first head-camera render: shader compilation) against the fresh scene every later episode
    resets to (a seeded reset, one render)."""
    from tasks.camera import capture_view
    from tasks.make import make_env

    t = time.perf_counter()
    env = make_env(layout_seed, control_mode="pd_joint_pos", camera_width=320, camera_height=240,
                   render_mode="rgb_array")
    env.reset(seed=0)
    capture_view(env)
    first = time.perf_counter() - t
    again = []
    for k in range(repeats):
        t = time.perf_counter()
        env.reset(seed=k + 1, options={"layout_seed": layout_seed})  # a seeded reset: a fresh scene
        capture_view(env)
        again.append(time.perf_counter() - t)
    env.close()
    reuse = float(np.median(again))
    return {"layout_seed": layout_seed, "first_kitchen_s": round(first, 3), "fresh_scene_s_median": round(reuse, 3),
            "saved_per_episode_s": round(first - reuse, 3)}
