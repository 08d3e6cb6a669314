"""Interaction views from closed-loop sweeps, written to HDF5, plus ManiSkill's own trajectory file.

Each episode resets the kitchen with a placement drawn from the habit and the robot sweeps (every
receptacle, or the given ones) with its skills: views of each receptacle closed and then opened by
the gripper. ManiSkill's `RecordEpisode` wrapper (`tasks.recording`) records the actions and env states of the same
steps (`trajectory.h5` + `trajectory.json`, replayable with `mani_skill.trajectory.replay_trajectory`).

`views.h5` is of the one views schema (policies/datasets/schema.py, docs/datasets.md): every view
names its episode (traj_<episode> in trajectory.h5) and its trajectory_step, the env steps since
that episode's reset (the Robot's step counter, which counts RecordEpisode's steps: the env state
at the view is env_states[trajectory_step]); its metadata holds the reset seed, the receptacle
looked into, whether it was opened, the receptacle's joint position (None: a surface) and sim_time.
"""
from __future__ import annotations

import json
import shutil
import tempfile
import time
from pathlib import Path
from typing import Callable, Sequence

from policies.datasets.schema import SCHEMA
from tasks.world import CLASSIC, World


class EpisodesWorker:
    """Sweeps one episode a task with the robot's skills, keeping its kitchen between episodes (the
    `hideseek dataset episodes` work, in process or as a Ray actor). Returns the views and the
    episode's own trajectory files, so no file system need be shared with the caller."""

    def __init__(self, layout_seed: int, habit: dict, receptacles: Sequence[str] | None, width: int, height: int,
                 trajectory: bool, world: dict | None = None, scene: str = "kitchen") -> None:
        from tasks.habits import Habit

        self.world, self.scene = world, scene
        self.layout_seed, self.habit, self.receptacles = layout_seed, Habit.from_dict(habit), receptacles
        self.width, self.height, self.trajectory = width, height, trajectory
        self.base = None
        self.tmp = Path(tempfile.mkdtemp(prefix="hideseek-episodes-"))

    def episode(self, e: int, seed: int) -> dict:
        from policies.datasets.views import class_names, sample_of, scene_lut
        from policies.evaluation.closed_loop import make_kitchen
        from policies.robot.skills.robot import Robot
        from policies.robot.sweep import ViewRecord, sweep
        from tasks.habits import PlacementError

        if self.base is None:
            self.base = make_kitchen(self.layout_seed, self.width, self.height, self.world, scene=self.scene)
        env, d = self.base, self.tmp / f"ep_{e}"
        shutil.rmtree(d, ignore_errors=True)
        if self.trajectory:
            from tasks.recording import recording

            env = recording(self.base, d, "sweeps with the robot's skills (hideseek dataset episodes)")
        # a seeded reset is a fresh scene: the same episode whichever worker ran what before it
        try:
            env.reset(seed=seed, options={"layout_seed": self.layout_seed, "habit": self.habit.to_dict()})
        except PlacementError as err:  # this seed's placement cannot be made: skipped, the run goes on
            return {"e": e, "seed": seed, "skipped": str(err)}
        robot = Robot(env)  # its step counter starts at this reset, as the trajectory's steps do
        names = class_names()
        lut = scene_lut(env, names)
        samples = []

        def write(v: ViewRecord) -> None:
            samples.append(sample_of(v.view, lut, env, layout_seed=self.layout_seed, episode=e,
                                     trajectory_step=robot.steps,
                                     metadata={"seed": seed, "receptacle": v.receptacle, "opened": v.opened,
                                               "joint_position": v.joint_position, "sim_time": v.sim_time}))

        res = sweep(robot, receptacle_ids=self.receptacles, closed_views=True, on_view=write)
        out = {"e": e, "seed": seed, "samples": samples, "steps": robot.steps,
               "skill_failures": sum(not s.success for s in res.skills), "wall_s": res.wall_seconds}
        if self.trajectory:
            env.close()  # writes the trajectory; the kitchen stays open
            out["trajectory"] = (d / "trajectory.h5").read_bytes()
            out["trajectory_json"] = (d / "trajectory.json").read_text()
        return out


def run_config(episodes: int, layout_seed: int, habit, first_seed: int, receptacles, width: int, height: int,
               trajectory: bool, world: World = CLASSIC, scene: str = "kitchen") -> dict:
    """The settings a cut-short run in `<out>/parts` must share to be resumed (`schema.check_parts`);
    the classic world's runs have no "world" key and a kitchen's no "scene" key, as before they existed."""
    cfg = {"episodes": episodes, "layout_seed": layout_seed, "habit": habit.to_dict(), "first_seed": first_seed,
           "receptacles": list(receptacles) if receptacles else None, "width": width, "height": height,
           "trajectory": trajectory}
    if not world.classic:
        cfg["world"] = world.to_dict()
    return cfg if scene == "kitchen" else {**cfg, "scene": scene}


def generate(out: str | Path, episodes: int, layout_seed: int, habit, *, first_seed: int = 0,
             receptacles: Sequence[str] | None = None, width: int = 320, height: int = 240,
             trajectory: bool = True, log: Callable[[str], None] | None = None, workers: int = 1,
             address: str | None = None, on_episode: Callable[[int, int], None] | None = None,
             world: World = CLASSIC, scene: str = "kitchen") -> dict:
    """Sweep `episodes` episodes (reset seeds first_seed..) of `world` and write out/views.h5 (+ trajectory);
    `scene` "home": the home of layout_seed, every room swept (tasks.scenes).

    Each episode is one task of the benchmark's executor (`workers`, `address`); finished episodes
    are kept in out/parts/ until all are done (the same command resumes), then merged: views in
    episode order, trajectories with ManiSkill's merge_trajectories (traj_<episode>). `on_episode(done,
    episodes)` is called as episodes finish (a progress bar)."""
    from policies.datasets.schema import merge_views, start_parts, write_views
    from policies.datasets.views import class_names
    from policies.evaluation.runner import make_executor
    from tasks.objects import OBJECT_NAMES
    from tasks.recording import merge_trajectory_files

    log = log or (lambda s: None)
    out, t0 = Path(out), time.perf_counter()
    parts = out / "parts"
    start_parts(parts, run_config(episodes, layout_seed, habit, first_seed, receptacles, width, height, trajectory, world,
                                  scene))
    names = class_names()
    todo = [e for e in range(episodes) if not (parts / f"ep_{e}" / "done.json").exists()]
    log(f"{episodes - len(todo)} episodes already in {parts}; {len(todo)} to run")
    tick = on_episode or (lambda done, total: None)
    finished = episodes - len(todo)
    tick(finished, episodes)
    if todo:
        ex = make_executor(EpisodesWorker, (layout_seed, habit.to_dict(), receptacles, width, height, trajectory,
                                            world.to_dict(), scene), workers, address)
        try:
            for _, r in ex.run(("episode", (e, first_seed + e)) for e in todo):
                d = parts / f"ep_{r['e']}"
                d.mkdir(exist_ok=True)
                if "skipped" in r:
                    (d / "done.json").write_text(json.dumps({"seed": r["seed"], "skipped": r["skipped"]}))
                    log(f"episode {r['e'] + 1}/{episodes} (seed {r['seed']}): skipped: {r['skipped']}")
                    finished += 1
                    tick(finished, episodes)
                    continue
                write_views(d / "views.h5", r["samples"], width, height, names, OBJECT_NAMES, "part")
                if trajectory:
                    (d / "trajectory.h5").write_bytes(r["trajectory"])
                    (d / "trajectory.json").write_text(r["trajectory_json"])
                (d / "done.json").write_text(json.dumps({k: r[k] for k in ("seed", "steps", "skill_failures", "wall_s")}))
                log(f"episode {r['e'] + 1}/{episodes} (seed {r['seed']}): {len(r['samples'])} views, {r['steps']} steps, "
                    f"{r['skill_failures']} skill failures, {r['wall_s']:.0f} s")
                finished += 1
                tick(finished, episodes)
        finally:
            ex.close()
    done = {e: json.loads((parts / f"ep_{e}" / "done.json").read_text()) for e in range(episodes)}
    eps = [parts / f"ep_{e}" for e in range(episodes) if "skipped" not in done[e]]
    skipped = episodes - len(eps)
    # a skipped episode has no trajectory: views are renumbered to the merged trajectory's traj_<k>
    n = merge_views([d / "views.h5" for d in eps], out / "views.h5", width, height, names, OBJECT_NAMES,
                    "hideseek dataset episodes", renumber_episodes=True, layout_seed=layout_seed,
                    habit=habit.to_dict(), episodes=episodes, trajectory="trajectory.h5" if trajectory else "",
                    **({"scene": scene} if scene != "kitchen" else {}))
    if trajectory:
        merge_trajectory_files(out / "trajectory.h5", [d / "trajectory.h5" for d in eps])
    shutil.rmtree(parts)
    return {"out": str(out), **({"scene": scene} if scene != "kitchen" else {}), "views": n, "episodes": episodes,
            "skipped": skipped, "views_file": str(out / "views.h5"),
            "trajectory": str(out / "trajectory.h5") if trajectory else None, "schema": SCHEMA,
            "wall_s": round(time.perf_counter() - t0, 1)}
