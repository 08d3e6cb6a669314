"""`hideseek bench verify`: how well the second look separates right detections from wrong ones,
and the threshold the loop uses (`perception.verify.VERIFY_THRESHOLDS`), chosen on training kitchens.

Per kitchen (objects placed by the habit), every receptacle is opened by staging and viewed as in
`bench localize`; every one of the 13 objects is looked for in those views through the one
pipeline. Each detection inside the opened receptacle is a *candidate*, the moment the loop would
stop: it is right when the object really is there. Each candidate gets the agent's second look
(a new view aimed at the point from the same base, a close crop of it, `perception.verify`).
A threshold is judged by the candidates it accepts: recall (accepted among right) and the false
accepts per *absent pair* (an opened receptacle and an object that is not in it: what the loop
meets each time it opens a receptacle that does not hold its target), with precision beside them.
The one chosen is the smallest whose false accepts per absent pair are at most `max_false` (1%:
a search opens about two wrong receptacles before the right one, so about 2% of searches would
stop at a wrong one).
"""
from __future__ import annotations

import time
from typing import Callable, Sequence

import numpy as np

from perception.pipeline import locate
from perception.verify import best_view, second_look
from policies.evaluation.localize_bench import boxes_as_observed
from tasks.camera import capture_view
from tasks.staging import aim_head, observe_receptacle, set_open


def candidates(env, backend, seed: int, threshold: float = 0.5) -> tuple[list[dict], int]:
    """The candidate detections of one kitchen (reset to layout `seed`), with their second looks,
    and the number of absent pairs (receptacle opened, object not in it)."""
    env.reset(seed=seed, options={"layout_seed": seed})
    u = env.unwrapped
    labels = list(u.object_names)
    out, absent = [], 0
    for rec in u.receptacles:
        rv = observe_receptacle(env, rec.id, opened=True, leave_open=True)
        absent += sum(rv.ground_truth.get(lab, {}).get("receptacle") != rec.id for lab in labels)
        loc = locate(rv.open, labels, backend, boxes_as_observed(env, [rv]), u.layout.bounds(), threshold=threshold)
        for lab, det in loc.detections.items():
            if not det.found or det.receptacle != rec.id:
                continue
            pos = np.asarray(det.position, float)
            truth = rv.ground_truth.get(lab, {})
            v = best_view(rv.open, pos)
            crop = second_look(v, pos, lab, labels, backend) if v is not None else None
            look = None
            if v is not None:
                x, y, yaw = v.metadata["base"]
                aim_head(env, x, y, yaw, pos, torso=v.metadata["torso"])
                look = second_look(capture_view(env, {"receptacle": rec.id}), pos, lab, labels, backend)
            out.append({"seed": int(seed), "receptacle": rec.id, "label": lab, "score": float(det.score),
                        "right": truth.get("receptacle") == rec.id,
                        "truth_receptacle": truth.get("receptacle"),
                        "crop": None if crop is None else crop.to_json(),
                        "look": None if look is None else look.to_json()})
        if rec.joint:
            set_open(env, rec.id, 0.0)
    return out, absent


def operating_points(scores: np.ndarray, right: np.ndarray, grid: Sequence[float], absent: int) -> list[dict]:
    """Precision, recall and false accepts per absent pair of accepting candidates whose score is
    at least t, for t in grid."""
    rows = []
    for t in grid:
        acc = scores >= t
        wrong = int((acc & ~right).sum())
        rows.append({"threshold": round(float(t), 3), "accepted": int(acc.sum()),
                     "precision": float(right[acc].mean()) if acc.any() else None,
                     "recall": float(acc[right].mean()) if right.any() else None,
                     "wrong_accepted": wrong, "false_per_absent_pair": wrong / absent if absent else None})
    return rows


def choose(rows: list[dict], max_false: float) -> dict | None:
    """The smallest threshold with at most `max_false` false accepts per absent pair (None: none)."""
    ok = [r for r in rows if r["false_per_absent_pair"] is not None and r["false_per_absent_pair"] <= max_false]
    return min(ok, key=lambda r: r["threshold"]) if ok else None


def bench_verify(env, seeds: Sequence[int], backend, max_false: float = 0.01, threshold: float = 0.5,
                 progress: Callable | None = None) -> dict:
    """Candidates over `seeds`, and the operating points of the fused score alone, the crop and
    the new look; the chosen threshold is the new look's (the one the agent applies to a find)."""
    t0 = time.perf_counter()
    cases: list[dict] = []
    absent = 0
    for seed in (progress(seeds) if progress else seeds):
        c, a = candidates(env, backend, seed, threshold)
        cases, absent = cases + c, absent + a
    right = np.array([c["right"] for c in cases], bool)
    grid = np.round(np.arange(0.0, 1.0001, 0.02), 3)

    def scores(key):
        if key == "score":
            return np.array([c["score"] for c in cases])
        return np.array([min(c["score"], c[key]["score"]) if c[key] else 0.0 for c in cases])

    points = {k: operating_points(scores(k), right, grid, absent) for k in ("score", "crop", "look")}
    chosen = {k: choose(v, max_false) for k, v in points.items()}
    return {"relevancy": backend.name, "seeds": [int(s) for s in seeds], "candidates": len(cases),
            "right": int(right.sum()), "wrong": int((~right).sum()), "absent_pairs": absent,
            "max_false_per_absent_pair": max_false,
            "detection_threshold": threshold,
            "without_second_look": {"precision": float(right.mean()) if len(right) else None},
            "chosen": chosen, "chosen_threshold": None if chosen["look"] is None else chosen["look"]["threshold"],
            "operating_points": points, "wall_s": round(time.perf_counter() - t0, 1),
            "views_taken_by": "staging (tasks.staging: teleported robot and joints)", "per_case": cases}
