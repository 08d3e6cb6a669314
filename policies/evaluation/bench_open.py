"""The skills benchmark (`hideseek bench open`): open and close every articulated receptacle of
several kitchens (or homes: `scene`) with the robot's skills, from wherever the previous trial left
the robot. In a home a receptacle in another room is walked to first (`policies.robot.sweep.trip_to`,
the trip in the trial's record), as a sweep does; the opening's own approach does the rest.

Each trial is appended to a JSONL file as it finishes, so a long run can be read (or resumed)
while it goes; the summary has the rates per receptacle kind, objects displaced, and times.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from memory.jsonfiles import dumps, read_jsonl
from policies.robot.skills.articulate import close_receptacle, open_receptacle
from policies.robot.sweep import trip_to
from tasks.world import CLASSIC, World


def _trial(robot, rec) -> dict:
    u = robot.u
    before = {n: g["receptacle"] for n, g in u.ground_truth().items()}
    inside = [n for n, r in before.items() if r is not None and u.receptacle(r).joint == rec.joint]
    trip = trip_to(robot, [rec])  # a home: the walk from another room (None in a kitchen, or the same room)
    opened = open_receptacle(robot, rec)
    closed = close_receptacle(robot, rec)
    after = {n: g["receptacle"] for n, g in u.ground_truth().items()}
    moved = [n for n in before if after[n] != before[n]]
    out = {"receptacle": rec.id, "joint": rec.joint, "kind": rec.kind, "open": opened.to_json(),
           "close": closed.to_json(), "objects_inside": inside, "objects_displaced": moved}
    return {**out, "room": rec.room, "trip": trip.to_json() if trip else None} if rec.room else out


def finished_trials(jsonl: Path | None, world: World, scene: str = "kitchen") -> list[dict]:
    """The trials a `jsonl` already holds, to resume; a ValueError if they were made in another world
    or scene."""
    done = read_jsonl(jsonl) if jsonl is not None and jsonl.exists() else []
    other = next((t.get("world") for t in done if t.get("world", CLASSIC.to_dict()) != world.to_dict()), None)
    if other is not None:
        raise ValueError(f"{jsonl} holds trials of another world ({World.of(other).label()}): "
                         "give another --json, or the same world")
    elsewhere = next((t.get("scene", "kitchen") for t in done if t.get("scene", "kitchen") != scene), None)
    if elsewhere is not None:
        raise ValueError(f"{jsonl} holds trials made in a {elsewhere}, not a {scene}: give another --json, "
                         f"or --scene {elsewhere}")
    return done


def bench_open(seeds: Sequence[int], jsonl: Path | None = None, progress: Callable[[str], None] | None = None,
               world: World | None = None, scene: str = "kitchen") -> dict:
    """Run the trials over layout seeds in `world` (default classic) and `scene` (kitchens, or homes)
    and summarise them; a `jsonl` of finished trials is resumed, when they were made in the same
    world and scene."""
    from policies.robot.skills.robot import CONTROL_MODE, Robot
    from tasks.make import make_env

    world = world or CLASSIC
    done = finished_trials(jsonl, world, scene)
    have = {(t["layout_seed"], t["joint"]) for t in done}
    env = make_env(int(seeds[0]), scene, obs_mode="state", control_mode=CONTROL_MODE, world=world)
    t0 = time.perf_counter()
    for seed in seeds:
        env.reset(seed=int(seed), options={"layout_seed": int(seed)})
        robot = Robot(env)
        joints = []
        for r in env.unwrapped.receptacles:
            if r.articulated and r.joint not in [j.joint for j in joints]:
                joints.append(r)
        for rec in joints:
            if (int(seed), rec.joint) in have:
                continue
            t = _trial(robot, rec)
            t["layout_seed"] = int(seed)
            t["world"] = world.to_dict()
            if scene != "kitchen":
                t["scene"] = scene
            done.append(t)
            if jsonl is not None:
                with jsonl.open("a") as f:
                    f.write(dumps(t, indent=None) + "\n")
            if progress:
                progress(f"seed {seed} {rec.joint:15s} open {'ok ' if t['open']['success'] else 'FAIL'} "
                         f"close {'ok ' if t['close']['success'] else 'FAIL'} "
                         f"({t['open']['sim_seconds']:.1f}+{t['close']['sim_seconds']:.1f} sim s)")
    env.close()
    return summarise(done, wall_s=time.perf_counter() - t0)


def _trips(trials: list[dict]) -> dict:
    """A home's walks between rooms before the trials: how many, how many arrived, their planned
    length and planning time (the navigate skill's `path_m`, `plan_s`)."""
    trips = [t["trip"] for t in trials if t.get("trip")]
    path = [k["info"].get("path_m", 0.0) for k in trips]
    plan = [k["info"].get("plan_s", 0.0) for k in trips]
    return {"trips": len(trips), "arrived": sum(bool(k["success"]) for k in trips),
            "path_m_median": float(np.median(path)) if path else None,
            "plan_s_median": float(np.median(plan)) if plan else None, "plan_s_max": float(max(plan)) if plan else None,
            "sim_s_median": float(np.median([k["sim_seconds"] for k in trips])) if trips else None}


def summarise(trials: list[dict], wall_s: float | None = None) -> dict:
    def rates(ts):
        # a close only counts where the open succeeded: closing what never opened proves nothing
        closes = [t["close"]["success"] for t in ts if t["open"]["success"]]
        return {"open_success_rate": float(np.mean([t["open"]["success"] for t in ts])) if ts else None,
                "close_success_rate": float(np.mean(closes)) if closes else None,
                "trials": len(ts), "close_trials": len(closes)}

    kinds = sorted({t["kind"] for t in trials})
    opens = [t for t in trials if t["open"]["success"]]
    sim = [t["open"]["sim_seconds"] for t in opens]
    wall = [t["open"]["wall_seconds"] for t in opens]
    failures: dict[str, int] = {}
    for t in trials:
        for phase in ("open", "close"):
            if not t[phase]["success"]:
                key = f"{phase}: {t[phase]['reason'].split(';')[-1].split('(')[0].strip()}"
                failures[key] = failures.get(key, 0) + 1
    return {
        **rates(trials),
        "by_kind": {k: rates([t for t in trials if t["kind"] == k]) for k in kinds},
        "objects_displaced_rate": float(np.mean([bool(t["objects_displaced"]) for t in trials])) if trials else None,
        "objects_displaced": sum(len(t["objects_displaced"]) for t in trials),
        "open_sim_s_median": float(np.median(sim)) if sim else None,
        "open_sim_s_p90": float(np.percentile(sim, 90)) if sim else None,
        "open_wall_s_median": float(np.median(wall)) if wall else None,
        "open_wall_s_p90": float(np.percentile(wall, 90)) if wall else None,
        "layout_seeds": sorted({t["layout_seed"] for t in trials}),
        "world": trials[0].get("world", CLASSIC.to_dict()) if trials else None,
        **({"scene": trials[0]["scene"], "trips": _trips(trials)} if trials and trials[0].get("scene") else {}),
        "failure_reasons": dict(sorted(failures.items(), key=lambda kv: -kv[1])),
        "wall_s": wall_s,
    }
