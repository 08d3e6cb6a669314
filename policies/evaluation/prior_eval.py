"""`eval prior`: how far the language prior alone takes a search in a kitchen it has no memory of.

Cold start, computed exactly, without the simulator. For each object and layout the searcher goes
through the receptacles in decreasing belief, opening each receptacle's stop once (a door shows
every shelf behind it, `policies.robot.sweep.stops`); what is counted is what the closed loop's
`opened` counts: doors and drawers opened until the object is seen, the one it is in included. A
surface needs no opening: searched, but it adds nothing. Expected opened = sum over receptacles of
P(object there) x the opens until its stop comes up, P the true law of the layout
(`tasks.habits.effective_law`).

Ties in the belief are broken uniformly at random and the expectation over that draw is exact: a
stop comes up with its likeliest receptacle, and of two stops whose likeliest receptacles tie, the
one with c_a such receptacles comes first with probability c_a / (c_a + c_b) (the first of the
tied receptacles in a random order is each of them alike). So `uniform` is the expected opens of
a uniformly random order, and a prior that spreads a kind over four drawers gets no lucky order
among them. Policies: `uniform` (the agent's belief with no memory and no prior), `semantic` (the
agent's belief with no memory and the language prior: exactly `perception.text.language_prior`),
`oracle` (the true law itself). gap_closed = mean over objects of (uniform - semantic) /
(uniform - oracle), objects where uniform equals oracle left out.
"""
from __future__ import annotations

import time
from typing import Sequence

import numpy as np

POLICIES = ("uniform", "semantic", "oracle")
UNSEEN_OBJECTS = ("milk", "spoon", "cereal box")  # objects the kitchen does not have
DEFAULT_LAYOUTS = "100-104"  # held out (docs/ARCHITECTURE.md: 100-199 for reported numbers)


def expected_opened(belief: Sequence[float], truth: Sequence[float], stops: Sequence[Sequence[int]],
                    articulated: Sequence[bool]) -> float:
    """Expected number of stops opened until the object is found: receptacles searched in
    decreasing `belief` (ties in random order, exact expectation), `stops` the receptacle indices
    seen together, `articulated` whether each stop must be opened; `truth` where the object is."""
    b = np.asarray(belief, dtype=float)
    t = np.asarray(truth, dtype=float)
    t = t / t.sum()
    key = np.round(b / b.max(), 12)  # equal beliefs (up to rounding) are ties
    top = np.array([key[list(s)].max() for s in stops])
    ties = np.array([np.sum(key[list(s)] == k) for s, k in zip(stops, top)], dtype=float)
    mass = np.array([t[list(s)].sum() for s in stops])
    a = np.asarray(articulated, dtype=float)
    total = 0.0
    for i in np.flatnonzero(mass > 0):
        first = np.where(top > top[i], 1.0, np.where(top == top[i], ties / (ties + ties[i]), 0.0))
        first[i] = 1.0  # its own stop is opened too
        total += mass[i] * float(a @ first)
    return total


def kitchen(layout_seed: int) -> tuple[list, list[list[int]], list[bool]]:
    """(receptacles, stops as index lists, whether each stop is opened) of layout `layout_seed`."""
    from policies.robot.sweep import stops
    from tasks.layout import generate_layout
    from tasks.receptacles import layout_receptacles

    recs = layout_receptacles(generate_layout(layout_seed))
    index = {r.id: i for i, r in enumerate(recs)}
    groups = stops(recs)
    return recs, [[index[r.id] for r in g] for g in groups], [g[0].articulated for g in groups]


def evaluate_prior(layouts: Sequence[int], habit=None, objects: Sequence[str] | None = None,
                   unseen: Sequence[str] = UNSEEN_OBJECTS) -> dict:
    """The `eval prior` summary: per object the expected opened of each policy (mean over
    `layouts`), gap_closed, and the language prior's ranking for objects the kitchen lacks."""
    from perception.text import RECEPTACLE_DESCRIPTIONS, kind_prior
    from policies.robot.agent import AgentConfig, belief_from_memory
    from tasks.habits import DEFAULT_HABIT, PlacementError, effective_law
    from tasks.objects import OBJECT_NAMES

    t0 = time.perf_counter()
    habit = DEFAULT_HABIT if habit is None else habit
    objects = list(objects or OBJECT_NAMES)
    configs = {"uniform": AgentConfig(), "semantic": AgentConfig(prior="semantic")}
    per: dict[str, dict[str, list[float]]] = {o: {p: [] for p in POLICIES} for o in objects}
    skipped = []
    for lay in layouts:
        recs, groups, opened = kitchen(lay)
        boxes = [r.box for r in recs]
        for name in objects:
            try:
                law = effective_law(habit, recs, [name]).distribution(name)
            except PlacementError as e:
                skipped.append({"layout": lay, "object": name, "reason": str(e)})
                continue
            truth = np.array([law.get(r.id, 0.0) for r in recs])
            beliefs = {p: belief_from_memory(None, name, boxes, cfg)[0].p for p, cfg in configs.items()}
            beliefs["oracle"] = truth
            for p in POLICIES:
                per[name][p].append(expected_opened(beliefs[p], truth, groups, opened))
    rows: dict[str, dict] = {}
    gaps = []
    for name in objects:
        if not per[name]["uniform"]:
            continue
        row = {p: round(float(np.mean(per[name][p])), 4) for p in POLICIES}
        span = row["uniform"] - row["oracle"]
        row["gap_closed"] = round((row["uniform"] - row["semantic"]) / span, 4) if abs(span) > 1e-9 else None
        if row["gap_closed"] is not None:
            gaps.append(row["gap_closed"])
        row["kinds"] = _ranked(kind_prior(name))[:3]
        row["per_layout"] = {p: [round(v, 4) for v in per[name][p]] for p in POLICIES}
        rows[name] = row
    recs, _, _ = kitchen(layouts[0])
    boxes = [r.box for r in recs]
    unseen_out = {}
    for name in unseen:
        p = belief_from_memory(None, name, boxes, configs["semantic"])[0].as_dict()
        unseen_out[name] = {"kinds": _ranked(kind_prior(name)),
                            "ranking": [(r, round(p[r], 4)) for r in sorted(p, key=lambda r: -p[r])]}
    return {
        "layouts": list(layouts), "habit": "default" if habit is DEFAULT_HABIT else "custom",
        "policies": list(POLICIES), "objects": rows,
        "mean": {p: round(float(np.mean([r[p] for r in rows.values()])), 4) for p in POLICIES},
        "gap_closed": round(float(np.mean(gaps)), 4) if gaps else None, "gap_objects": len(gaps),
        "unseen_objects": unseen_out, "skipped": skipped, "descriptions": dict(RECEPTACLE_DESCRIPTIONS),
        "definition": "expected receptacles opened (doors and drawers; a door once for its shelves) until found, "
                      "searching in decreasing belief with ties in random order (exact expectation), cold start",
        "wall_s": round(time.perf_counter() - t0, 2),
    }


def prior_table(summary: dict) -> str:
    """Markdown tables of an `eval prior` summary: expected opened per object, the unseen objects."""
    lay = summary["layouts"]
    out = [f"Expected receptacles opened until found, cold start, layouts {lay[0]}-{lay[-1]} "
           f"({len(lay)} kitchens), the default habit; gap closed = (uniform - semantic) / (uniform - oracle).", "",
           "| object | uniform | semantic | oracle | gap closed | the prior's first kinds |",
           "|---|---:|---:|---:|---:|---|"]
    for name, r in summary["objects"].items():
        gap = "-" if r["gap_closed"] is None else f"{r['gap_closed']:.2f}"
        kinds = ", ".join(f"{k} {p:.2f}" for k, p in r["kinds"])
        out.append(f"| {name} | {r['uniform']:.2f} | {r['semantic']:.2f} | {r['oracle']:.2f} | {gap} | {kinds} |")
    m = summary["mean"]
    gap = "-" if summary["gap_closed"] is None else f"**{summary['gap_closed']:.2f}**"
    out += [f"| **mean** | {m['uniform']:.2f} | {m['semantic']:.2f} | {m['oracle']:.2f} | {gap} | |", "",
            "Objects the kitchen does not have: the language prior's kinds, most likely first.", "",
            "| object | kinds (probability) | receptacles of layout " + str(lay[0]) + ", first five |", "|---|---|---|"]
    for name, u in summary["unseen_objects"].items():
        out.append(f"| {name} | " + ", ".join(f"{k} {p:.2f}" for k, p in u["kinds"]) + " | "
                   + ", ".join(r for r, _ in u["ranking"][:5]) + " |")
    return "\n".join(out) + "\n"


def _ranked(probs: dict[str, float]) -> list[tuple[str, float]]:
    return [(k, round(float(p), 4)) for k, p in sorted(probs.items(), key=lambda kv: -kv[1])]
