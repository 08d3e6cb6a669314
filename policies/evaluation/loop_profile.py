"""Where the loop's wall time goes (`hideseek bench loop`): training days and one search episode of
each policy on one kitchen, timed by part, beside the floor the simulator sets.

Each part's time is exclusive: wrappers around the functions of a part charge the time spent in
them to that part, less the time spent in the inner wrapped functions. A render inside a second
look is the render's, and a step inside a skill is the step's, so the parts add up to the wall time.
The parts (`PARTS`):

- physics: PhysX's step, the scene's `step`, five per control step;
- env: the rest of KitchenSearch-v1's control step (`advance`, the skills' step, or gymnasium's
  `step`): writing the drive targets (`tasks.drive.LeanDrive`, or ManiSkill's controllers), and
  with `step` the observation and evaluate;
- render: the head camera's renders (`capture`), with the observation turned into a View;
- relevancy: the backend's maps;
- fusion: lifting, voxel fusion and localisation (`perception.pipeline.locate`, less relevancy);
- second look: the sightings' verification code (`verify_inside`, `check_sightings`, `second_look`),
  less its steps, renders and maps;
- memory: the store, recall and the GMM fit;
- planning: the skills' reach planning (`articulate.plan_reach`) and the arm's IK;
- control: the skills' step loop (`Robot.step`: building actions, the base hold), less the env;
- rest: everything else (the agent's and the sweep's own code, Python).

The floor is the run's control steps times a bare step, plus its views times a bare render, plus
its views times the perception each view cost in this run (relevancy and fusion per view). A bare
step and a bare render are measured on the same kitchen: the robot held still, sensors off, once
the kitchen has settled, and one head render. The ratio wall / floor says how much of the run is
ours or avoidable.

Wrapping is done by hand, not with cProfile. cProfile's cumulative times overlap, because a
render inside a second look counts in both, and its overhead per call inflates the many small
calls of the step loop.
"""
from __future__ import annotations

import shutil
import sys
import tempfile
import time
from collections import Counter, defaultdict
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

import numpy as np

PARTS = ("physics", "env", "render", "relevancy", "fusion", "second look", "memory", "planning", "control", "rest")


class Ledger:
    """Exclusive seconds and calls per part: the part on top of the stack is charged the time."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: Counter = Counter()
        self.stack = ["rest"]
        self.t = time.perf_counter()

    def _charge(self) -> None:
        now = time.perf_counter()
        self.seconds[self.stack[-1]] += now - self.t
        self.t = now

    def enter(self, part: str) -> None:
        self._charge()
        self.stack.append(part)
        self.calls[part] += 1

    def leave(self) -> None:
        self._charge()
        self.stack.pop()

    def snapshot(self) -> tuple[dict[str, float], Counter]:
        self._charge()
        return dict(self.seconds), Counter(self.calls)


def _wrapped(f: Callable, part: str, ledger: Ledger) -> Callable:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        ledger.enter(part)
        try:
            return f(*args, **kwargs)
        finally:
            ledger.leave()

    wrapper.__wrapped__ = f  # type: ignore[attr-defined]
    return wrapper


@contextmanager
def timed(ledger: Ledger, methods: Sequence[tuple[Any, str, str]], functions: Sequence[tuple[Callable, str]]
          ) -> Iterator[Ledger]:
    """Within the block, `methods` (owner: a class or an instance, attribute, part) and `functions`
    (a function, part: patched in every loaded module that holds it by name) charge `ledger`."""
    undo: list[tuple[Any, str, Any, bool]] = []
    try:
        for owner, attr, part in methods:
            had = attr in vars(owner)
            undo.append((owner, attr, vars(owner).get(attr), had))
            setattr(owner, attr, _wrapped(getattr(owner, attr), part, ledger))
        for f, part in functions:
            w = _wrapped(f, part, ledger)
            for module in list(sys.modules.values()):
                d = getattr(module, "__dict__", None)
                for name, value in list(d.items()) if isinstance(d, dict) else ():
                    if value is f:
                        undo.append((module, name, f, True))
                        setattr(module, name, w)
        yield ledger
    finally:
        for owner, attr, value, had in reversed(undo):
            if had:
                setattr(owner, attr, value)
            else:
                delattr(owner, attr)


def _targets(env, backend) -> tuple[list, list]:
    """What each part wraps, in this kitchen with this backend."""
    from memory.belief import Belief
    from memory.gmm import LocationGMM
    from memory.recall import belief_for
    from memory.store import ObservationStore
    from perception.pipeline import locate
    from perception.verify import second_look
    from policies.robot.sightings import check_sightings, verify_inside
    from policies.robot.skills.articulate import plan_reach
    from policies.robot.skills.robot import Robot
    from tasks.kinematics import ArmIK

    u = env.unwrapped
    methods = [(type(u.scene), "step", "physics"), (type(u), "step", "env"), (type(u), "advance", "env"),
               (type(u), "capture", "render"),
               (backend, "relevancy", "relevancy"), (Robot, "step", "control"), (ArmIK, "solve", "planning"),
               (LocationGMM, "fit", "memory"), (Belief, "from_gmm", "memory")]
    methods += [(ObservationStore, m, "memory") for m in ("add_observation", "add_observations", "add_miss",
                                                           "observations", "positions", "misses")]
    functions = [(locate, "fusion"), (second_look, "second look"), (verify_inside, "second look"),
                 (check_sightings, "second look"), (belief_for, "memory"), (plan_reach, "planning")]
    return methods, functions


def settled_median(step: Callable[[], None], block: int = 20, max_blocks: int = 12, tol: float = 0.1,
                   rest: int = 100, clock: Callable[[], float] = time.perf_counter) -> float:
    """The median seconds of `step` once the kitchen rests: `rest` calls untimed, then blocks of
    `block` calls timed until three blocks in a row have medians within `tol` of each other, at most
    `max_blocks` blocks; the last block's median. A kitchen just reset is dearer to step until PhysX
    puts its resting objects to sleep: in the new world's clutter on 777 the first 60 control steps
    (3 s) cost 2.6 ms each, flat, and every later one 0.5 ms (on 101: the first 10); the rest is
    longer than that plateau, which blocks alone could take for the settled cost."""
    for _ in range(rest):
        step()

    def median_of_block() -> float:
        ts = []
        for _ in range(block):
            t = clock()
            step()
            ts.append(clock() - t)
        return float(np.median(ts))

    seen = [median_of_block()]
    while len(seen) < max_blocks:
        seen.append(median_of_block())
        last3 = seen[-3:]
        if len(last3) == 3 and max(last3) - min(last3) <= tol * min(last3):
            break
    return seen[-1]


def bare_costs(env, renders: int = 5) -> dict:
    """Median seconds of a control step with the robot held still and sensors off, once the kitchen
    has settled (`settled_median`), and of one head render, in this kitchen as it stands."""
    from policies.robot.skills.robot import Robot
    from tasks.camera import capture_view

    robot = Robot(env)
    step_s = settled_median(robot.step)
    render_s = []
    for _ in range(renders):
        t = time.perf_counter()
        capture_view(env)
        render_s.append(time.perf_counter() - t)
    return {"step_s": step_s, "render_s": float(np.median(render_s))}


def _row(name: str, before: tuple, after: tuple, steps: int, sim_s: float, bare: dict, extra: dict) -> dict:
    (s0, c0), (s1, c1) = before, after
    parts = {p: s1.get(p, 0.0) - s0.get(p, 0.0) for p in PARTS}
    calls = {p: c1.get(p, 0) - c0.get(p, 0) for p in PARTS if p != "rest"}
    wall = sum(parts.values())
    views = calls["render"]
    per_view = (parts["relevancy"] + parts["fusion"]) / views if views else 0.0
    floor = {"steps_s": steps * bare["step_s"], "renders_s": views * bare["render_s"], "perception_s": views * per_view}
    floor["total_s"] = sum(floor.values())
    return {"run": name, "wall_s": round(wall, 2), "sim_s": round(sim_s, 2), "control_steps": steps, "views": views,
            "parts_s": {p: round(v, 2) for p, v in parts.items()},
            "parts_share": {p: round(v / wall, 4) if wall else 0.0 for p, v in parts.items()},
            "calls": calls, "floor_s": {k: round(v, 2) for k, v in floor.items()},
            "wall_over_floor": round(wall / floor["total_s"], 2) if floor["total_s"] else None,
            "perception_per_view_s": round(per_view, 3), **extra}


def home_over_kitchen(home: dict, kitchen: dict) -> dict:
    """Wall-time ratios of a home's `profile_loop` over its kitchen's (the same layout seed, one
    process): per training day (their means) and per search of each policy; what a day and a search
    cost in a home against the kitchen alone."""
    def by(res, prefix):
        rows = [r for r in res["runs"] if r["run"].startswith(prefix)]
        return rows

    def mean(rows, key):
        return sum(r[key] for r in rows) / len(rows) if rows else None

    hd, kd = by(home, "training day"), by(kitchen, "training day")
    out = {"day_wall": None if not hd or not kd else round(mean(hd, "wall_s") / mean(kd, "wall_s"), 2),
           "day_sim": None if not hd or not kd else round(mean(hd, "sim_s") / mean(kd, "sim_s"), 2),
           "day_receptacles": [mean(hd, "receptacles"), mean(kd, "receptacles")], "search_wall": {}, "search_sim": {}}
    for r in by(home, "search "):
        k = next((x for x in by(kitchen, "search ") if x["run"] == r["run"]), None)
        if k and k["wall_s"] > 0:
            out["search_wall"][r["policy"]] = round(r["wall_s"] / k["wall_s"], 2)
            out["search_sim"][r["policy"]] = round(r["sim_s"] / k["sim_s"], 2) if k["sim_s"] else None
    return out


def profile_loop(layout_seed: int, policies: Sequence[str], query: str, *, days: int = 1, seed: int = 0,
                 habit=None, backend=None, width: int = 320, height: int = 240, world=None,
                 solver_iterations: int | None = None, log: Callable[[str], None] | None = None,
                 scene: str = "kitchen") -> dict:
    """Training days on `layout_seed` (a kitchen, or the home of that seed: `scene`) into a fresh memory, then one search for `query` by each of
    `policies` on a copy of it (the same placement for every policy, from `seed`), every run timed
    by part (`PARTS`) beside its floor. `solver_iterations`: PhysX's position iterations instead of
    the task's (a what-if of the physics' cost; it changes what the skills do). Returns the JSON of
    `hideseek bench loop`."""
    from perception.relevancy import backend_from_options
    from policies.evaluation.closed_loop import explore, load_habit, make_kitchen, meta_path, open_memory, run_episode

    log = log or (lambda s: None)
    habit = habit or load_habit(None, scene)
    backend = backend or backend_from_options("groundtruth")
    tmp = Path(tempfile.mkdtemp(prefix="hideseek-profile-"))
    t0 = time.perf_counter()
    sim = {"scene_config": {"solver_position_iterations": int(solver_iterations)}} if solver_iterations else None
    env = make_kitchen(layout_seed, width, height, world, sim, scene=scene)
    iterations = env.unwrapped.sim_config.scene_config.solver_position_iterations  # what the kitchen ran with
    try:
        env.reset(seed=seed, options={"layout_seed": layout_seed})
        bare = bare_costs(env)
        log(f"bare control step {1000 * bare['step_s']:.1f} ms, head render {1000 * bare['render_s']:.0f} ms")
        ledger = Ledger()
        rows = []
        methods, functions = _targets(env, backend)
        memory = tmp / "memory.sqlite"
        with timed(ledger, methods, functions):
            store = open_memory(memory, layout_seed, scene=scene)
            try:
                for d in range(days):
                    before, steps0 = ledger.snapshot(), ledger.calls["env"]
                    day = explore(env, store, habit, 1, layout_seed, backend, first_seed=1000 + seed + d)[0]
                    steps = ledger.calls["env"] - steps0
                    rows.append(_row(f"training day {d}", before, ledger.snapshot(), steps, day.sim_seconds, bare,
                                     {"receptacles": len(day.visited), "skill_failures": day.skill_failures}))
                    log(f"training day {d}: {rows[-1]['wall_s']:.0f} s wall for {day.sim_seconds:.0f} s simulated")
            finally:
                store.close()
            for policy in policies:
                copy = tmp / f"memory-{len(rows)}.sqlite"
                shutil.copy(memory, copy)
                shutil.copy(meta_path(memory), meta_path(copy))
                before, steps0 = ledger.snapshot(), ledger.calls["env"]
                res = run_episode(env, copy, policy, query, seed, layout_seed, habit, backend)
                steps = ledger.calls["env"] - steps0
                rows.append(_row(f"search {policy}", before, ledger.snapshot(), steps, res["sim_seconds"], bare,
                                 {"policy": policy, "found": res["found"], "opened": res["opened"],
                                  "searched": res["searched"]}))
                log(f"search {policy}: {rows[-1]['wall_s']:.0f} s wall, {res['opened']} opened, found {res['found']}")
    finally:
        env.close()
        shutil.rmtree(tmp, ignore_errors=True)
    return {"layout_seed": layout_seed, **({"scene": scene} if scene != "kitchen" else {}), "query": query, "seed": seed, "days": days, "policies": list(policies),
            "relevancy": getattr(backend, "name", ""), "camera": [width, height],
            "world": (world.to_dict() if hasattr(world, "to_dict") else world) or {"name": "classic"},
            "bare": {"step_ms": round(1000 * bare["step_s"], 2), "render_ms": round(1000 * bare["render_s"], 1)},
            "solver_position_iterations": iterations,
            "runs": rows, "wall_s": round(time.perf_counter() - t0, 1)}
