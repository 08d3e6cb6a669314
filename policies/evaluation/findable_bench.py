"""The findability benchmark (`hideseek bench findable`): can every place a habit uses be found?

For each layout and each (object, receptacle) pair its habit can produce (the clusters of
`tasks.habits.effective_law`: what placements follow there), the object is placed by that cluster
alone (its spot drawn from the cluster's mean and spread, every other object by the habit) and
`oracle` searches for it: told the true receptacle, it opens that one first, so the first stop
decides (`stops`, default 1). A pair is *found* when the search stops on a detection that survived
its second look, *right* when that detection is in the receptacle the object is in; otherwise the
record says why (rejected by the second look: point out of view, occluded, low score; not seen;
could not open). Each backend runs the same placements.

Kitchens by default; homes with `scene` "home" (tasks/scenes.py), in the classic world or the new
one (`world`: catalogue instances, styles, clutter; each pair's object of its instance's shape).

Work goes through `policies.evaluation.runner.make_executor` (in process, or Ray workers that keep
their kitchen); every finished pair is appended to a JSONL file, so a run resumes where it stopped.
"""
from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from policies.evaluation.stats import bootstrap_mean
from tasks.habits import Cluster, Habit, effective_law, shape_of
from tasks.visibility import best_sightline

PAIR_SEED = 7_000_000  # pair k of layout L, sample s: 7e6 + 10000 L + 10 k + s


@dataclass(frozen=True)
class Pair:
    """One place a habit can put an object in one layout: the cluster that puts it there."""

    layout_seed: int
    object: str
    receptacle: str
    kind: str
    weight: float  # the cluster's probability under the layout's law
    mean: tuple[float, float, float]
    std: float
    index: int  # the pair's place in the layout's list (its seed)
    rows: float = 0.0  # pixel rows of it the best vantage shows (tasks.visibility); below MIN_ROWS: unseeable
    seeable: bool = True

    def habit(self, habit: Habit) -> Habit:
        """`habit` with this object placed by this cluster alone."""
        return Habit({**habit.clusters, self.object: [Cluster(self.receptacle, 1.0, self.mean, self.std)]})

    def seed(self, sample: int) -> int:
        return PAIR_SEED + 10000 * self.layout_seed + 10 * self.index + sample


def habit_pairs(habit: Habit, receptacles: Sequence, layout_seed: int, names: Sequence[str],
                shapes=None) -> list[Pair]:
    """Every cluster of the layout's law (one pair per cluster; a receptacle named by two clusters of
    one object is two pairs), objects in `names` order; `shapes`: the world's instances' (tasks.world:
    what fits where and what shows), default the classic objects'."""
    law = effective_law(habit, receptacles, names, shapes)
    by_id = {r.id: r for r in receptacles}
    out: list[Pair] = []
    for name in names:
        cl = law.clusters[name]
        tot = sum(c.weight for c in cl)
        height, radius, _ = shape_of(name, shapes)
        for c in cl:
            if c.weight > 0 and np.isfinite(c.std):
                s = best_sightline(by_id[c.receptacle], height, radius, c.mean[:2])
                out.append(Pair(layout_seed, name, c.receptacle, by_id[c.receptacle].kind, c.weight / tot,
                                tuple(c.mean), c.std, len(out), float(s.rows), s.seeable))
    return out


def _why(result: dict) -> str:
    """Why a search did not stop right ("" when it did)."""
    if result["found"] and result["correct"]:
        return ""
    if result["found"]:
        return f"wrong receptacle: found in {result['receptacle']}"
    first = result["steps"][0] if result["steps"] else None
    if first is None:
        return result["reason"]
    if first["opened"] is False:
        return "could not open: " + next((s["reason"] for s in first["skills"] if not s["success"]), "")
    if first["rejected"]:
        return "second look: " + first["reject_reason"]
    if first["detection"] is None:
        return "not seen"
    return f"seen in {first['detection']['receptacle']}, not in {first['chosen']}"


class FindableWorker:
    """Keeps one built kitchen and the backends; runs one pair's searches under each backend."""

    def __init__(self, habit: dict | None, backends: Sequence[str], stops: int = 1, world: dict | None = None,
                 scene: str = "kitchen") -> None:
        from perception.relevancy import backend_from_options

        self.habit = Habit.from_dict(habit) if habit else None
        self.backends = {name: backend_from_options(name) for name in backends}
        self.stops = stops
        self.world, self.scene = world, scene
        self.env, self.layout = None, None

    def pid(self) -> int:
        import os

        return os.getpid()

    def close(self) -> None:
        if self.env is not None:
            self.env.close()

    def pair(self, pair: dict, sample: int) -> list[dict]:
        from policies.evaluation.closed_loop import load_habit, make_kitchen, run_episode
        from policies.robot.agent import AgentConfig

        p = Pair(**{**pair, "mean": tuple(pair["mean"])})
        if self.layout != p.layout_seed:
            if self.env is not None:
                self.env.close()
                self.env = None  # not alive while make_kitchen collects and freezes
            self.env = make_kitchen(p.layout_seed, world=self.world, scene=self.scene)
            self.layout = p.layout_seed
        habit = p.habit(self.habit or load_habit(None, self.scene))
        out = []
        for name, backend in self.backends.items():
            t0 = time.perf_counter()
            r = run_episode(self.env, None, "oracle", p.object, p.seed(sample), p.layout_seed, habit, backend,
                            config=AgentConfig(max_searches=self.stops))
            truth = (r.get("truth") or {}).get("receptacle")
            first = r["steps"][0] if r["steps"] else {}
            opens = [k for k in first.get("skills", []) if k["skill"] == "open"]
            out.append({**asdict(p), "sample": sample, "seed": p.seed(sample), "backend": name,
                        "found": bool(r["found"]), "right": bool(r["found"] and r["correct"]),
                        "placed_in": truth, "found_in": r["receptacle"], "reason": _why(r),
                        "detection": first.get("detection"), "opened": r["opened"],
                        # the open skill's own verdict and where the joint ended (a door stuck ajar past
                        # half its range is looked into, articulate.can_look_in)
                        "open_success": opens[0]["success"] if opens else None,
                        "open_joint": opens[0]["info"].get("joint") if opens else None,
                        "sim_seconds": r["sim_seconds"], "wall_seconds": round(time.perf_counter() - t0, 2),
                        **self._where()})
        return out

    def _where(self) -> dict:
        """What a row records of its world and scene: nothing for the classic kitchen (as before)."""
        out = {} if self.world is None else {"world": self.world}
        return {**out, "scene": self.scene} if self.scene != "kitchen" else out


def bench_findable(pairs: Sequence[Pair], backends: Sequence[str], jsonl: Path | None, *, samples: int = 1,
                   habit: dict | None = None, stops: int = 1, workers: int | None = 1, address: str | None = None,
                   progress: Callable[[dict], None] | None = None, world: dict | None = None,
                   scene: str = "kitchen") -> dict:
    """Run every pair's `samples` placements under each backend (resuming from `jsonl`, when its rows
    were made in the same world and scene); the summary. `world`: a tasks.world.World's dict (None:
    classic); `scene`: kitchen or home."""
    from memory.jsonfiles import read_jsonl
    from policies.evaluation.runner import make_executor

    done = read_jsonl(jsonl) if jsonl is not None and jsonl.exists() else []
    check_rows(done, jsonl, world, scene)
    have = {(r["layout_seed"], r["index"], r["sample"]) for r in done}
    todo = [(p, s) for p in pairs for s in range(samples) if (p.layout_seed, p.index, s) not in have]
    t0 = time.perf_counter()
    if todo:
        ex = make_executor(FindableWorker, (habit, list(backends), stops, world, scene), workers, address)
        try:
            for _, rows in ex.run([("pair", (asdict(p), s)) for p, s in todo]):
                done.extend(rows)
                if jsonl is not None:
                    with jsonl.open("a") as f:
                        f.write("".join(json.dumps(r) + "\n" for r in rows))
                if progress:
                    for r in rows:
                        progress(r)
        finally:
            ex.close()
    res = summarise(done, backends, wall_s=time.perf_counter() - t0)
    if world is not None:
        res["world"] = world
    if scene != "kitchen":
        res["scene"] = scene
    return res


def check_rows(rows: Sequence[dict], jsonl, world: dict | None, scene: str) -> None:
    """A ValueError when rows to resume from were made in another world or scene than asked."""
    for r in rows:
        if r.get("world") != world or r.get("scene", "kitchen") != scene:
            made = f"{r.get('scene', 'kitchen')}, world {r.get('world') or 'classic'}"
            raise ValueError(f"{jsonl} holds pairs made in another scene or world ({made}): give another --json, "
                             "or the same --scene and world flags")


def _rates(rows: Sequence[dict]) -> dict:
    """Found and right rates with bootstrap intervals over layouts (pairs of one layout share it)."""
    layouts = [r["layout_seed"] for r in rows]
    return {"pairs": len(rows), "found": bootstrap_mean([float(r["found"]) for r in rows], layouts),
            "right": bootstrap_mean([float(r["right"]) for r in rows], layouts)}


def summarise(rows: Sequence[dict], backends: Sequence[str], wall_s: float | None = None) -> dict:
    """Per backend: the rates, per receptacle kind and per object, and every pair not found right."""
    out: dict = {"layouts": sorted({r["layout_seed"] for r in rows}), "backends": {}}
    for b in backends:
        rs = [r for r in rows if r["backend"] == b]
        if not rs:
            continue
        kinds = sorted({r["kind"] for r in rs})
        objects = sorted({r["object"] for r in rs})
        out["backends"][b] = {
            **_rates(rs),
            "by_kind": {k: _rates([r for r in rs if r["kind"] == k]) for k in kinds},
            "by_object": {o: _rates([r for r in rs if r["object"] == o]) for o in objects},
            "failures": [{k: r.get(k) for k in ("layout_seed", "object", "receptacle", "sample", "seed", "found_in",
                                                "reason", "rows", "seeable")} for r in sorted(rs, key=lambda r: (r["layout_seed"], r["index"]))
                         if not r["right"]],
            "mean_sim_seconds": round(float(np.mean([r["sim_seconds"] for r in rs])), 2),
            "mean_wall_seconds": round(float(np.mean([r["wall_seconds"] for r in rs])), 2),
        }
    if wall_s is not None:
        out["wall_s"] = round(wall_s, 1)
    return out


def _cell(r: dict) -> str:
    lo, hi = r["ci95"]
    return "-" if r["mean"] is None else f"{r['mean']:.3f} [{lo:.2f}, {hi:.2f}]"


def markdown(summary: dict) -> str:
    """The summary as markdown: per backend and receptacle kind the right rate with its interval,
    then every pair not found right with the rows of it the best vantage shows (`tasks.visibility`)
    and its reason (what docs/findable.md shows)."""
    backends = list(summary["backends"])
    kinds = sorted({k for b in backends for k in summary["backends"][b]["by_kind"]})
    lines = [f"Layouts {', '.join(map(str, summary['layouts']))}: found in the right receptacle, mean and 95% "
             "bootstrap interval over layouts.", "",
             "| backend | pairs | all | " + " | ".join(kinds) + " |", "|---|---|---|" + "---|" * len(kinds)]
    for b in backends:
        s = summary["backends"][b]
        lines.append(f"| {b} | {s['pairs']} | {_cell(s['right'])} | "
                     + " | ".join(_cell(s["by_kind"][k]["right"]) if k in s["by_kind"] else "-" for k in kinds) + " |")
    fails = [(b, f) for b in backends for f in summary["backends"][b]["failures"]]
    lines += ["", "| backend | layout | object | receptacle | rows (seeable) | why |", "|---|---|---|---|---|---|"]
    lines += [f"| {b} | {f['layout_seed']} | {f['object']} | {f['receptacle']} | "
              f"{f.get('rows', 0):.1f} ({'yes' if f.get('seeable', True) else 'no'}) | {f['reason']} |" for b, f in fails]
    if not fails:
        lines.append("| - | - | - | - | - | every pair found in the right receptacle |")
    return "\n".join(lines) + "\n"


def pair_line(r: dict) -> str:
    """One progress line for a finished pair."""
    mark = "right" if r["right"] else "FOUND WRONG" if r["found"] else "NOT FOUND"
    return (f"layout {r['layout_seed']} {r['object']:>8} in {r['receptacle']:<15} {r['backend']:<11} {mark}"
            + (f": {r['reason']}" if r["reason"] else "") + f" ({r['sim_seconds']:.0f} sim s, {r['wall_seconds']:.0f} s)")


__all__ = ["Pair", "habit_pairs", "FindableWorker", "bench_findable", "check_rows", "summarise", "markdown", "pair_line"]
