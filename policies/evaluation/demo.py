"""The demo pipeline (`hideseek demo`, `make demo`): days of habits build a memory, then one object
is searched for with each policy on a private copy of it; JSON, belief and GMM plots, videos and a
report under one folder."""
from __future__ import annotations

import json
import re
import time
from pathlib import Path
from typing import Callable, Sequence

from memory.jsonfiles import dumps
from perception import parse_query
from policies.evaluation.closed_loop import copy_memory, explore, make_kitchen, open_memory, run_episode
from policies.evaluation.plots import belief_plot, gmm_topdown_plot
from policies.evaluation.report import report_beside
from policies.robot.agent import AgentConfig

EPISODE_FIELDS = ("found", "reason", "receptacle", "truth", "opened", "searched", "skill_failures", "sim_seconds",
                  "wall_seconds", "video", "belief_plot")


def run_demo(out: Path, query: str, policies: Sequence[str], days: int, layout_seed: int, seed: int, habit, backend,
             receptacles: list[str] | None = None, prior: str = "uniform", width: int = 320, height: int = 240,
             world=None, video_every: int | None = 5, log: Callable[[str], None] = print,
             stage: Callable[[str], object] | None = None, days_bar: Callable[[int], object] | None = None,
             scene: str = "kitchen") -> dict:
    """Run the demo into `out` and return its summary (also written as summary.json, with
    explore.json, find_<policy>.json and the plots). `video_every=None` writes no video. On
    Ctrl-C the summary so far is written with "interrupted": true before re-raising. `stage(desc)`
    is a context manager around the kitchen build and `days_bar(total)` one whose `update(1)` ticks
    each day (progress bars); both optional."""
    from contextlib import nullcontext

    t0 = time.perf_counter()
    say = lambda s: log(f"[{time.perf_counter() - t0:6.1f} s] {s}")  # noqa: E731
    target = parse_query(query).target
    out.mkdir(parents=True, exist_ok=True)
    memory = out / "memory.sqlite"
    with (stage or (lambda d: nullcontext()))(f"building {scene} layout {layout_seed}"):
        env = make_kitchen(layout_seed, width, height, world, scene=scene)
    summary: dict = {"out": str(out), "query": query, "seed": seed, "layout_seed": layout_seed,
                     **({"scene": scene} if scene != "kitchen" else {}),
                     "habit": {target: habit.distribution(target)} if target in habit.clusters else None,
                     "relevancy": backend.name, "prior": prior, "world": env.unwrapped.world.to_dict(), "episodes": {}}
    try:
        say(f"{days} days of habits: the robot sweeps {', '.join(receptacles) if receptacles else 'every receptacle'} each day")
        store = open_memory(memory, layout_seed, scene=scene)
        try:
            with (days_bar or (lambda n: nullcontext(None)))(days) as bar:
                done = explore(env, store, habit, days, layout_seed, backend, receptacles=receptacles, log=say,
                               on_day=lambda d: bar.update(1) if bar is not None else None)
            u = env.unwrapped
            gmm_png = gmm_topdown_plot(out / "gmm_topdown.png", store, [target] + [x for x in store.labels() if x != target],
                                       [r.box for r in u.receptacles], floor_extent(u.layout),
                                       title=f"location GMMs from memory after {days} days (top-down)")
            summary["memory"] = {"file": str(memory), "sightings": store.count(),
                                 f"sightings_of_{target}": len(store.positions(target)[0])}
        finally:
            store.close()
        summary["days"] = [d.to_json() for d in done]
        summary["plots"] = {"gmm_topdown": str(gmm_png)}
        (out / "explore.json").write_text(dumps(summary["days"]) + "\n")
        for pol in policies:
            say(f"find {query!r} with {pol} (episode seed {seed}; a private copy of the memory)")
            name = file_name(pol)
            mem = copy_memory(memory, out / f"memory_{name}.sqlite")
            res = run_episode(env, mem, pol, query, seed, layout_seed, habit, backend,
                              video=None if video_every is None else out / f"find_{name}.mp4",
                              video_every=video_every or 1, log=say, config=AgentConfig(prior=prior))
            res["belief_plot"] = str(belief_plot(out / f"belief_{name}.png", res,
                                                 title=f"{pol}: belief before each search for the {target}"))
            (out / f"find_{name}.json").write_text(dumps(res) + "\n")
            summary["episodes"][pol] = {k: res.get(k) for k in EPISODE_FIELDS}
            summary["episodes"][pol]["order"] = [s["chosen"] for s in res["steps"]]
    except KeyboardInterrupt:  # what is done so far: the days, the finished episodes
        summary.update(interrupted=True, wall_s=round(time.perf_counter() - t0, 1))
        (out / "summary.json").write_text(dumps(summary) + "\n")
        say(f"interrupted: what was done is in {out / 'summary.json'}")
        raise
    finally:
        env.close()
    summary["wall_s"] = round(time.perf_counter() - t0, 1)
    (out / "summary.json").write_text(dumps(summary) + "\n")
    report_beside(out / "summary.json", summary,
                  episodes={pol: json.loads((out / f"find_{file_name(pol)}.json").read_text()) for pol in summary["episodes"]})
    return summary


def floor_extent(layout) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) of a kitchen's room (centred on the origin) or a home's rooms."""
    from tasks.home import HomeLayout

    if isinstance(layout, HomeLayout):
        e = layout.extent()
        return e.x0, e.x1, e.y0, e.y1
    lx, ly = layout.room
    return -lx / 2, lx / 2, -ly / 2, ly / 2


def demo_lines(summary: dict, out: Path) -> str:
    """The demo's closing lines: each policy's result and order, then the files written."""
    lines = [""]
    for pol, e in summary["episodes"].items():
        lines.append(f"  {pol:>10}: {'found' if e['found'] else 'NOT found'} after opening {e['opened']} "
                     f"({' -> '.join(e['order'])}); {e['sim_seconds']:.0f} s simulated, {e['wall_seconds']:.0f} s wall")
    lines.append(f"\nwritten to {out}/:")
    lines += [f"  {p}" for p in sorted(out.iterdir()) if p.suffix in (".json", ".png", ".mp4", ".sqlite", ".html")]
    return "\n".join(lines)


def file_name(policy: str) -> str:
    """A policy spec as a file name part: a plug-in's `path/to/file.py:Class` has characters a file
    name cannot hold ("examples/x.py:C" -> "examples_x.py_C"); built-in names are kept."""
    return re.sub(r"[^A-Za-z0-9._@-]+", "_", policy)
