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


def bench_sim(layout_seed: int = 0, steps: int = 30, resets: int = 3, scene: str = "kitchen") -> dict:
    """Times one process's gym.make, resets after the first, and steps, per camera configuration;
    then what keeping a built kitchen (`scene` "home": home) between episodes saves (`bench_reuse`,
    run first: it needs a fresh process)."""
    from tasks.make import make_env

    out: dict = {"layout_seed": layout_seed, **({"scene": scene} if scene != "kitchen" else {}), "steps": steps,
                 "actor_reuse": bench_reuse(scene=scene), "configs": {}}
    for name, obs_mode, w, h in CONFIGS:
        t = time.perf_counter()
        env = make_env(layout_seed, scene, obs_mode=obs_mode, camera_width=w, camera_height=h)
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


def bench_reuse(layout_seed: int = 100, repeats: int = 3, scene: str = "kitchen") -> dict:
    """What a worker that keeps its kitchen (or home) saves per episode: a fresh process's first
    scene (make, reset, first head-camera render: shader compilation) against the fresh scene every
    later episode resets to (a seeded reset, one render)."""
    from tasks.camera import capture_view
    from tasks.make import make_env

    t = time.perf_counter()
    env = make_env(layout_seed, scene, control_mode="pd_joint_pos", camera_width=320, camera_height=240,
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


def _world_worker(conn, world: dict, sizes: list[tuple[int, int]], views: int) -> None:
    """One process of `bench_worlds`: kitchens of one world, on request, timed; its peak memory at the end."""
    import resource

    from tasks.camera import capture_view
    from tasks.make import make_env

    envs: dict = {}
    while True:
        lay = conn.recv()
        if lay is None:
            conn.send({"max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024})
            conn.close()
            return
        out: dict = {}
        for w, h in sizes:
            if (w, h) not in envs:
                envs[(w, h)] = make_env(lay, world=world, control_mode="pd_joint_pos", camera_width=w, camera_height=h)
                envs[(w, h)].reset(seed=0)
                capture_view(envs[(w, h)])  # the first render of a process compiles shaders
            env = envs[(w, h)]
            t = time.perf_counter()
            env.reset(seed=1, options={"layout_seed": lay})  # a fresh scene of this kitchen
            build = time.perf_counter() - t
            times = []
            for _ in range(views):
                t = time.perf_counter()
                capture_view(env)
                times.append(time.perf_counter() - t)
            out[f"{w}x{h}"] = {"build_s": build, "view_ms": 1000 * float(np.median(times))}
        conn.send(out)


def bench_worlds(layouts: list[int], worlds: dict[str, dict], sizes=((320, 240), (640, 480)), views: int = 5) -> dict:
    """Kitchen build time (a seeded reset's fresh scene) and head-camera view time (render, read back)
    of each world, one process per world kept for the whole run and asked in turn, layout by layout,
    so both share the machine's load; ratios to the first world per layout, and each process's peak
    memory (both hold one kitchen per camera size)."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    pipes, procs = {}, {}
    for name, world in worlds.items():
        parent, child = ctx.Pipe()
        procs[name] = ctx.Process(target=_world_worker, args=(child, world, list(sizes), views))
        procs[name].start()
        pipes[name] = parent
    rows = []
    try:
        for lay in layouts:
            row = {"layout_seed": lay}
            for name in worlds:
                pipes[name].send(lay)
                row[name] = pipes[name].recv()
            rows.append(row)
        memory = {}
        for name in worlds:
            pipes[name].send(None)
            memory[name] = round(pipes[name].recv()["max_rss_mb"], 1)
    finally:
        for p in procs.values():
            p.join(timeout=30)
            if p.is_alive():
                p.kill()
    base = next(iter(worlds))
    summary: dict = {}
    for name in worlds:
        summary[name] = {"max_rss_mb": memory[name]}
        for w, h in sizes:
            key = f"{w}x{h}"
            for metric in ("build_s", "view_ms"):
                vals = [r[name][key][metric] for r in rows]
                entry = {"median": round(float(np.median(vals)), 4)}
                if name != base:
                    ratios = [r[name][key][metric] / r[base][key][metric] for r in rows]
                    entry.update(ratio_median=round(float(np.median(ratios)), 3),
                                 ratio_min=round(float(np.min(ratios)), 3), ratio_max=round(float(np.max(ratios)), 3))
                summary[name][f"{metric}_{key}"] = entry
    return {"layouts": list(layouts), "worlds": worlds, "views_per_kitchen": views, "summary": summary,
            "per_layout": rows}
