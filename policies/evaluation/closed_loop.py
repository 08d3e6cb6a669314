"""What the closed-loop commands share: the memory file and its kitchen, days of habits (explore),
one search episode (find), videos and plots.

A memory file is the SQLite `ObservationStore`; beside it, `<file>.kitchen.json` says which kitchen
layout it was built in, so a memory from another kitchen is refused with a message instead of
silently steering the search wrong. A corrupt or foreign file is refused and never overwritten.
"""
from __future__ import annotations

import gc
import json
import shutil
import sqlite3
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

from memory.store import ObservationStore
from tasks.habits import DEFAULT_HABIT, Habit, PlacementError, effective_law

Log = Callable[[str], None]


# ------------------------------------------------------------------------------------ memory files
def meta_path(path: str | Path) -> Path:
    return Path(str(path) + ".kitchen.json")


def open_memory(path: str | Path, layout_seed: int, *, create: bool = True, scene: str = "kitchen") -> ObservationStore:
    """Open (or create) a memory file for kitchen (or home: `scene`) `layout_seed`; a file that is not a
    hideseek memory, or one built in another layout or scene, is a ValueError with a message (the
    file is left untouched). The note beside it records the layout, and the scene when it is a home."""
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"memory path {p} is a directory; give a file such as {p / 'memory.sqlite'}")
    existed = p.exists() and p.stat().st_size > 0
    if not existed and not create:
        raise FileNotFoundError(f"no memory file at {p} (run `hideseek explore --memory {p}` first, "
                                "or omit --memory to search by the prior)")
    meta = meta_path(p)
    if existed and meta.exists():
        try:
            note = json.loads(meta.read_text())
            built, built_scene = note.get("layout_seed"), note.get("scene", "kitchen")
        except (json.JSONDecodeError, AttributeError):
            built, built_scene = None, scene
        if built is not None and built_scene != scene:
            raise ValueError(f"memory {p} was built in a {built_scene} (layout {built}), not a {scene}: "
                             f"pass --scene {built_scene}, or start a new memory file")
        if built is not None and int(built) != int(layout_seed):
            raise ValueError(f"memory {p} was built in {scene} layout {built}, not layout {layout_seed}: "
                             f"pass --layout-seed {built}, or start a new memory file")
    try:
        store = ObservationStore(p, create=create)
        store.count()  # reads a table: a damaged file fails here, not mid-episode
    except sqlite3.DatabaseError as exc:
        raise ValueError(f"memory {p} is not a readable hideseek memory ({exc}); it was left as it is") from None
    if not meta.exists():
        note = {"layout_seed": int(layout_seed)} if scene == "kitchen" else {"layout_seed": int(layout_seed), "scene": scene}
        meta.write_text(json.dumps(note) + "\n")
    return store


def check_memory_kitchen(store: ObservationStore, receptacle_ids: Sequence[str]) -> list[str]:
    """Receptacle ids in the memory that this kitchen does not have (a sign of another kitchen)."""
    known = set(receptacle_ids)
    seen = {o.receptacle_id for o in store.observations() if o.receptacle_id}
    return sorted(seen - known)


def copy_memory(src: str | Path, dst: str | Path) -> Path:
    """A private copy of a memory (and its kitchen note), so one episode's sightings do not leak
    into the next one's belief. The source must be closed (its WAL checkpointed)."""
    dst = Path(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(src, dst)
    if meta_path(src).exists():
        shutil.copyfile(meta_path(src), meta_path(dst))
    return dst


def load_habit(path: str | Path | None, scene: str = "kitchen") -> Habit:
    """A habit file, or the scene's default habit (a home's: tasks.habits.DEFAULT_HOME_HABIT)."""
    if path is not None:
        return Habit.load(path)
    from tasks.habits import DEFAULT_HOME_HABIT

    return DEFAULT_HOME_HABIT if scene == "home" else DEFAULT_HABIT


# A habit over four drawers, asymmetric: what the demo and the measurement use by default.
DRAWER_HABIT = {"objects": {"keys": [
    {"receptacle": "drawer_1", "weight": 0.6, "mean": [0.0, 0.05, 0.0], "std": 0.04},
    {"receptacle": "drawer_0", "weight": 0.25, "mean": [0.0, -0.05, 0.0], "std": 0.04},
    {"receptacle": "drawer_2", "weight": 0.1, "mean": [0.0, 0.0, 0.0], "std": 0.04},
    {"receptacle": "drawer_3", "weight": 0.05, "mean": [0.0, 0.0, 0.0], "std": 0.04}]}}


def default_find_habit(scene: str = "kitchen"):
    """The habit `find`, `explore`, `demo` and `dataset episodes` run with when none is given: the
    default habit with the keys in the four drawers (DRAWER_HABIT); in a home, the home's habit."""
    if scene == "home":
        return load_habit(None, scene)
    h = Habit(dict(DEFAULT_HABIT.clusters))
    h.clusters.update(Habit.from_dict(DRAWER_HABIT).clusters)
    return h


def make_kitchen(layout_seed: int, width: int = 320, height: int = 240, world=None, sim_config: dict | None = None,
                 scene: str = "kitchen"):
    """KitchenSearch-v1 (`scene` "home": HomeSearch-v1) for the skills (pd_joint_pos) with the head
    camera at width x height, in `world` (a tasks.world.World or its dict; default classic),
    truncated at the sweep's horizon (tasks.kitchen_env.SWEEP_EPISODE_STEPS, a home's
    tasks.home_env.HOME_SWEEP_EPISODE_STEPS) rather than a search's. `sim_config`: ManiSkill's
    overrides of the task's simulation settings (`bench loop --solver-iterations`)."""
    from tasks.kitchen_env import SWEEP_EPISODE_STEPS
    from tasks.make import make_env

    steps = SWEEP_EPISODE_STEPS
    if scene == "home":
        from tasks.home_env import HOME_SWEEP_EPISODE_STEPS as steps

    # Every seeded reset builds a fresh scene, and ManiSkill's `_clear` runs a full garbage
    # collection for it (the old scene's SAPIEN objects hold cycles). With the process's long-lived
    # objects (about 300,000: torch, SAPIEN, the modules) frozen first, that collection walks only
    # the kitchen's: 0.14 s → 0.01 s a reset. What an earlier call froze is thawed and collected
    # first (a kitchen closed since), so no garbage stays frozen; the kitchen, built after, is
    # collected as usual.
    gc.unfreeze()
    gc.collect()
    gc.freeze()
    return make_env(layout_seed, scene, control_mode="pd_joint_pos", camera_width=width, camera_height=height,
                    render_mode="rgb_array", world=world, max_episode_steps=steps, sim_config=dict(sim_config or {}))


def reset_kitchen(env, seed: int, layout_seed: int, habit: Habit, placement: dict | None = None,
                  target: str | None = None) -> None:
    """Reset to episode `seed` of `layout_seed` (a seeded reset is a fresh scene: the record is the
    same whichever worker ran what before it); `target`: the object the env's evaluate() scores."""
    opts = {"layout_seed": layout_seed, "habit": habit}
    if placement:
        opts["placement"] = placement
    if target:
        opts["target"] = target
    env.reset(seed=seed, options=opts)


# ------------------------------------------------------------------------------------ explore
@dataclass
class DayResult:
    day: int
    seed: int
    visited: list[str]
    views: int
    sightings: dict[str, str | None]  # label -> receptacle it was seen in
    truth: dict[str, str | None]
    skill_failures: int
    sim_seconds: float
    wall_seconds: float
    note: str = ""  # a skipped day: why
    skipped: bool = False  # its placement could not be made: no sweep, nothing recorded
    evidence: dict[str, float] = field(default_factory=dict)  # label -> the sighting's evidence (its score in memory)
    revisited: list[str] = field(default_factory=list)  # stops reopened for a doubtful sighting's zoomed look
    rooms: list[str] = field(default_factory=list)  # a home: the rooms the sweep went through, in order

    def to_json(self) -> dict:
        d = dict(self.__dict__)
        d["sim_seconds"], d["wall_seconds"] = round(self.sim_seconds, 2), round(self.wall_seconds, 2)
        if not self.rooms:  # a kitchen's day, as before
            d.pop("rooms")
        return d


def sighting_errors(days: Sequence[dict], min_score: Callable[[str], float] | float | None = None) -> dict:
    """False sightings of training days (DayResult JSON): a sighting whose receptacle is not where
    the object was that day. Counted over every sighting, and over those the memory uses (evidence
    at least `min_score`, a number or a function of the label; a day recorded without evidence
    counts its sightings as used)."""
    floor = min_score if callable(min_score) or min_score is None else (lambda label: min_score)
    total = false = used = used_false = 0
    for d in days:
        truth, ev = d.get("truth", {}), d.get("evidence", {})
        for label, rid in d.get("sightings", {}).items():
            wrong = rid != truth.get(label)
            total, false = total + 1, false + wrong
            if floor is None or ev.get(label, 1.0) >= floor(label):
                used, used_false = used + 1, used_false + wrong
    return {"sightings": total, "false": false, "false_rate": false / total if total else None,
            "used": used, "used_false": used_false, "used_false_rate": used_false / used if used else None,
            "min_score": None if floor is None else {k: floor(k) for k in sorted({lab for d in days for lab in d.get("sightings", {})})}}


# A training day's clusters of each object given a second look, heaviest first: the heaviest can be
# a look-alike (the apple for "tomato"), and the object the next.
DAY_CLUSTERS = 5


def explore(env, store: ObservationStore | None, habit: Habit, days: int, layout_seed: int, backend, *,
            first_seed: int = 1000, receptacles: Sequence[str] | None = None, threshold: float | None = None,
            log: Log | None = None, on_day: Callable[[DayResult], None] | None = None,
            first_day: float | None = None) -> list[DayResult]:
    """D days of habits: each day the kitchen is reset with the objects placed by the habit, the robot
    sweeps (every receptacle, or the given ones) with its skills, perceives every object in the opened
    views and appends what it saw to the memory (episode "day-<seed>", time: the day on the memory's
    clock, which continues after what the memory holds: a fresh memory gets days 0 .. D-1; `first_day`
    sets the first day's time instead, such as an evening after that day's search). A day
    whose placement cannot be made is skipped (a DayResult with `skipped` and the reason in `note`),
    its day passes, and the days go on. `threshold`: the detections' fused relevancy (None: the
    backend's per object, `perception.verify.detection_threshold`)."""
    from perception.verify import detection_thresholds
    from policies.robot.sightings import detect, record_sightings, revisit_doubtful
    from policies.robot.skills.robot import Robot
    from policies.robot.sweep import sweep

    log = log or (lambda s: None)
    out = []
    if first_day is None:  # no store: the days are only perceived
        first_day = store.next_day() if store is not None else 0.0
    for d in range(days):
        seed = first_seed + d
        t0 = time.perf_counter()
        try:
            reset_kitchen(env, seed, layout_seed, habit)
        except PlacementError as e:
            log(f"day {d + 1}/{days} (seed {seed}): skipped, its placement cannot be made: {e}")
            out.append(DayResult(d, seed, [], 0, {}, {}, 0, 0.0, time.perf_counter() - t0, note=str(e), skipped=True))
            if on_day:
                on_day(out[-1])
            continue
        u = env.unwrapped
        truth = {k: v["receptacle"] for k, v in u.ground_truth().items()}
        robot = Robot(env)
        log(f"day {d + 1}/{days} (seed {seed}): sweeping {len(receptacles) if receptacles else 'all'} receptacles")
        res = sweep(robot, receptacle_ids=receptacles, closed_views=False,
                    on_stop=lambda name, k, n: log(f"  stop {k + 1}/{n}: {name}"), log=log)
        labels = list(u.object_names)
        t = detection_thresholds(backend, labels) if threshold is None else threshold
        found = detect(env, res.views, labels, backend, t, top=DAY_CLUSTERS)
        revisited, again = revisit_doubtful(robot, found, labels, backend, receptacles=receptacles, log=log)
        record_sightings(store, found, f"day-{seed}", first_day + d, view_id=f"day-{seed}")
        day = DayResult(d, seed, res.order, len(res.views), {k: (s.receptacle if s else None) for k, s in found.items()
                                                             if s is not None}, truth,
                        sum(not s.success for s in res.skills + again), robot.steps * robot.dt, time.perf_counter() - t0,
                        evidence={k: round(s.evidence, 4) for k, s in found.items() if s is not None},
                        revisited=revisited, rooms=rooms_in_order(u.receptacles, res.order))
        log(f"  saw {len(day.sightings)} objects: " + ", ".join(f"{k} in {v}" for k, v in day.sightings.items())
            + f" ({day.wall_seconds:.0f} s wall, {day.skill_failures} skill failures"
            + (f", {len(revisited)} stops revisited" if revisited else "") + ")")
        out.append(day)
        if on_day:
            on_day(day)
    return out


def rooms_in_order(receptacles: Sequence, order: Sequence[str]) -> list[str]:
    """The rooms a sweep's stops (`order`: joints or receptacle ids) went through, each run once
    (a home's; a kitchen's receptacles name no room: [])."""
    room = {r.id: r.room for r in receptacles} | {r.joint: r.room for r in receptacles if r.joint}
    out: list[str] = []
    for stop in order:
        k = room.get(stop)
        if k and (not out or out[-1] != k):
            out.append(k)
    return out


# ------------------------------------------------------------------------------------ one episode
def habit_truth(habit: Habit, receptacles: Sequence, names: Sequence[str],
                shapes: dict | None = None) -> dict[str, dict[str, float]]:
    """Per object, the true probability of each receptacle (the oracle's knowledge): the law the
    placements follow in this layout (`effective_law`, with the kitchen's object `shapes` in the new
    world), not the habit's raw weights."""
    law = effective_law(habit, receptacles, names, shapes)
    return {n: {r.id: law.distribution(n).get(r.id, 0.0) for r in receptacles} for n in names}


def run_episode(env, memory: str | Path | None, policy: str, query: str, seed: int, layout_seed: int,
                habit: Habit, backend, *, video: str | Path | None = None, video_every: int = 4,
                placement: dict | None = None, log: Log | None = None, config=None,
                on_search=None, day: float | None = None) -> dict:
    """One search episode on a fresh placement drawn from the habit (the same seed gives the same
    placement for every policy); writes the video if asked; returns the result as JSON. `day`: the
    memory day it runs on (None: the day after everything the memory holds). A placement that cannot
    be made raises tasks.habits.PlacementError (a caller running many skips the episode)."""
    from policies.robot.agent import Agent
    from policies.robot.skills.robot import Robot

    from perception import parse_query

    reset_kitchen(env, seed, layout_seed, habit, placement, target=parse_query(query).target)
    u = env.unwrapped
    store = open_memory(memory, layout_seed, scene=u.SCENE) if memory else None
    from policies.evaluation.video import Recorder  # imports the simulator: only when a video is made

    rec = Recorder(env, every=video_every, title=f"{query} ({policy})") if video else None
    try:
        robot = Robot(env, on_step=rec.on_step if rec else None)
        ids = [r.id for r in u.receptacles]
        agent = Agent(robot, store, policy, backend, episode=f"find-{policy}-{seed}", config=config,
                      truth=habit_truth(habit, u.receptacles, u.object_names, u.shapes), log=log, on_search=on_search,
                      on_view=(lambda v: setattr(rec, "inset", v.view.rgb)) if rec else None, day=day)
        if rec is not None:
            rec.attach(agent)
        if store is not None:
            foreign = check_memory_kitchen(store, ids)
            if foreign and log:
                log(f"warning: memory names receptacles this kitchen lacks ({', '.join(foreign)}); ignoring those")
        result = agent.find(query, seed=seed).to_json()
    except KeyboardInterrupt:
        if rec is not None and rec.frames:  # the video so far, then the caller writes what it knows
            rec.write(video)
        raise
    finally:
        if store is not None:
            store.close()
    result.update({"seed": seed, "layout_seed": layout_seed, **({"scene": u.SCENE} if u.SCENE != "kitchen" else {})})
    target = parse_query(query).target
    if target in u.instances:  # the new world: which instance was looked for, in which style
        result.update({"instance": u.instances[target].id, "style": u.style.index if u.style else None})
    if rec is not None:
        p = rec.write(video)
        result["video"] = str(p) if p else None
        result["follow_camera"] = rec.stats()
        result["follow_camera_robot_visible_fraction"] = result["follow_camera"]["follow_camera_robot_visible_fraction"]
    return result


def forget_if_empty(path: str, created: bool) -> None:
    """Remove a memory file this run created and filled with nothing (and its kitchen note)."""
    p = Path(path)
    if not created or not p.exists():
        return
    try:
        with ObservationStore(p, create=False) as s:
            if s.count():
                return
    except Exception:  # noqa: BLE001 - unreadable and ours: gone as well
        pass
    for f in (p, meta_path(p), p.with_name(p.name + "-wal"), p.with_name(p.name + "-shm")):
        f.unlink(missing_ok=True)
