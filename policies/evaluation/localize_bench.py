"""Staged perception in the kitchen: answer one query (`hideseek perceive`) and the one
localisation benchmark (`hideseek bench localize`, also the localisation part of `bench relevancy`).

Views are staged (`tasks.staging`: receptacle teleported open, robot teleported to its standoff
viewpoints), not taken by the robot's skills: this measures perception alone, seconds per case.
Fusion and localisation go through `perception.pipeline.locate`, as in the agent.
"""
from __future__ import annotations

import time
from typing import Callable, Sequence

import numpy as np

from perception import Query, parse_query
from perception.localize import Detection
from perception.pipeline import Located, locate
from perception.relevancy import RelevancyBackend
from policies.robot.agent import check_target, referenced_receptacles
from tasks.habits import PlacementError, fits
from tasks.objects import OBJECT_NAMES
from tasks.receptacles import boxes_at
from tasks.scenes import scene_receptacles
from tasks.staging import ReceptacleViews, observe_receptacle


def boxes_as_observed(env, observed: Sequence[ReceptacleViews]) -> list:
    """Receptacle boxes with each observed receptacle's joint where it was when its views were taken."""
    u = env.unwrapped
    return boxes_at(u.receptacles, {u.receptacle(rv.receptacle).joint: rv.joint_open for rv in observed})


def locate_observed(env, observed: Sequence[ReceptacleViews], target: str, backend: RelevancyBackend,
                    threshold: float = 0.5) -> Located:
    """`perception.pipeline.locate` over the staged views (closed views, where taken, give the
    open-minus-closed difference)."""
    views = [v for rv in observed for v in rv.open]
    closed = [c for rv in observed for c in (rv.closed or [None] * len(rv.open))]
    return locate(views, [target], backend, boxes_as_observed(env, observed), env.unwrapped.layout.bounds(),
                  closed_views=closed, threshold=threshold)


def _truth(env, observed: Sequence[ReceptacleViews], target: str) -> dict:
    """The target's ground truth as the views saw it (inside its receptacle, opened if observed)."""
    for rv in observed:
        g = rv.ground_truth.get(target)
        if g is not None and g["receptacle"] == rv.receptacle:
            return g
    return env.unwrapped.ground_truth()[target]


def score(det: Detection, truth: dict) -> dict:
    """Error in metres and whether the receptacle is right (a miss is wrong)."""
    err = None if det.position is None else float(np.linalg.norm(det.position - np.asarray(truth["position"])))
    return {"error_m": err, "receptacle_correct": bool(det.found and det.receptacle == truth["receptacle"])}


def perceive(env, text: str, backend: RelevancyBackend, open_minus_closed: bool = False,
             threshold: float = 0.5) -> tuple[Query, list[ReceptacleViews], Located, dict]:
    """Answer one query in the env's current kitchen or home: view the receptacles its reference names
    (opened, unless the query says closed or the relation is not "in"), fuse and localise.
    Returns the query, the observations, the result and a JSON-ready record."""
    query = parse_query(text)
    check_target(query)
    u = env.unwrapped
    rids = referenced_receptacles(query.reference, u.receptacles) if query.reference else [r.id for r in u.receptacles]
    open_it = query.reference_state != "closed" and query.relation in (None, "in")
    observed = [observe_receptacle(env, rid, opened=open_it, with_closed=open_minus_closed and open_it)
                for rid in rids]
    loc = locate_observed(env, observed, query.target, backend, threshold)
    det = loc.detections[query.target]
    truth = _truth(env, observed, query.target)
    record = {
        "query": {"text": query.text, "target": query.target, "relation": query.relation,
                  "reference": query.reference, "reference_state": query.reference_state},
        "layout_seed": u.layout_seed,
        "relevancy": backend.name,
        "open_minus_closed": open_minus_closed,
        "receptacles_viewed": rids,
        "opened": open_it,
        "views": len(loc.relevancy),
        "detection": det.to_dict(),
        "ground_truth": {"position": [float(x) for x in truth["position"]], "receptacle": truth["receptacle"]},
        **score(det, truth),
        "fusion_ms_per_view": float(np.median(loc.fusion_ms)) if loc.fusion_ms else None,
        "views_taken_by": "staging (tasks.staging: teleported robot and joints)",
    }
    return query, observed, loc, record


def sample_cases(receptacles: Sequence, rng: np.random.Generator, n: int) -> dict[str, str]:
    """n distinct objects, each in a distinct random receptacle it fits in: object -> receptacle id."""
    out: dict[str, str] = {}
    free = list(receptacles)
    for name in rng.permutation(list(OBJECT_NAMES)):
        if len(out) == n:
            break
        ok = [r for r in free if fits(str(name), r)]
        if ok:
            r = ok[int(rng.integers(len(ok)))]
            out[str(name)] = r.id
            free.remove(r)
    return out


def place_cases(env, seed: int, n: int, tries: int = 20) -> dict[str, str]:
    """Reset the env to layout `seed` (of its scene: a kitchen or a home) with n objects in random
    receptacles (resampled when the habit's other objects then find no room); returns object ->
    receptacle id."""
    rng = np.random.default_rng(seed)
    recs = scene_receptacles(env.unwrapped.SCENE, seed)
    for _ in range(tries):
        placement = sample_cases(recs, rng, n)
        try:
            env.reset(seed=seed, options={"layout_seed": seed, "placement": placement})
            return placement
        except PlacementError:
            continue
    raise RuntimeError(f"layout {seed}: no placement of {n} objects in random receptacles in {tries} tries")


def _summary(cases: Sequence[dict]) -> dict:
    errors = [c["error_m"] for c in cases if c["error_m"] is not None]
    return {"median_error_m": float(np.median(errors)) if errors else None,
            "error_m_p90": float(np.percentile(errors, 90)) if errors else None,
            "receptacle_accuracy": float(np.mean([c["receptacle_correct"] for c in cases])) if cases else None,
            "not_found_rate": float(np.mean([not c["found"] for c in cases])) if cases else None}


def bench_localize(env, seeds: Sequence[int], backend_factory: Callable[[int], RelevancyBackend],
                   objects_per_seed: int = 3, open_minus_closed: bool = False, threshold: float = 0.5,
                   reference: RelevancyBackend | None = None, log: Callable[[dict], None] | None = None) -> dict:
    """Localisation over layouts: per seed, `objects_per_seed` objects in random receptacles, each
    located from staged views of its receptacle opened. backend_factory(seed) builds the backend;
    `reference` (e.g. groundtruth) is scored on the very same views, for a ratio."""
    cases, fusion_ms, fusion_cpu_ms, relevancy_ms, capture_s = [], [], [], [], []
    t_all = time.perf_counter()
    for seed in seeds:
        placement = place_cases(env, seed, objects_per_seed)
        backend = backend_factory(seed)
        for obj, rid in placement.items():
            t = time.perf_counter()
            rv = observe_receptacle(env, rid, opened=True, with_closed=open_minus_closed)
            capture_s.append(time.perf_counter() - t)
            loc = locate_observed(env, [rv], obj, backend, threshold)
            det, truth = loc.detections[obj], _truth(env, [rv], obj)
            fusion_ms += loc.fusion_ms
            fusion_cpu_ms += loc.fusion_cpu_ms
            relevancy_ms += loc.relevancy_ms
            case = {"seed": int(seed), "object": obj, "receptacle": rid, "truth_receptacle": truth["receptacle"],
                    "found": det.found, "detected_receptacle": det.receptacle, "views": len(loc.relevancy),
                    **score(det, truth)}
            if reference is not None:
                ref = locate_observed(env, [rv], obj, reference, threshold).detections[obj]
                case["reference"] = {"found": ref.found, "detected_receptacle": ref.receptacle, **score(ref, truth)}
            cases.append(case)
            if log:
                log(case)
    out = {
        **_summary(cases),
        "views": int(sum(c["views"] for c in cases)),
        "fusion_ms_per_view": float(np.median(fusion_ms)) if fusion_ms else None,
        "fusion_ms_p90": float(np.percentile(fusion_ms, 90)) if fusion_ms else None,
        # CPU time of lifting + fusion: the wall time on an otherwise idle core
        "fusion_cpu_ms_per_view": float(np.median(fusion_cpu_ms)) if fusion_cpu_ms else None,
        "relevancy_ms_per_view": float(np.median(relevancy_ms)) if relevancy_ms else None,
        "capture_s_per_receptacle": float(np.median(capture_s)) if capture_s else None,
        "cases": len(cases),
        "seeds": [int(s) for s in seeds],
        "objects_per_seed": objects_per_seed,
        "open_minus_closed": open_minus_closed,
        "wall_s": time.perf_counter() - t_all,
        "views_taken_by": "staging (tasks.staging: teleported robot and joints)",
        "per_case": cases,
    }
    if reference is not None:
        ref = _summary([c["reference"] for c in cases])
        out["reference"] = {"relevancy": reference.name, **ref}
        ra, la = ref["receptacle_accuracy"], out["receptacle_accuracy"]
        out["receptacle_accuracy_ratio"] = None if not ra else la / ra
    return out
