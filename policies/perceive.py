"""Perception in the kitchen: look into receptacles, fuse relevancy, locate an object, score it.

`perceive` answers one query in one kitchen (the `hideseek perceive` command); `bench_localize`
measures localisation over many layouts (`hideseek bench localize`). Views come from
`policies.observe`, which still uses direct setters rather than the robot's skills.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from perception import Detection, Query, View, VoxelGrid, localize, parse_query
from perception.relevancy import RelevancyBackend, available, get_backend
from policies.observe import DIRECT_SETTERS, ReceptacleViews, observe_receptacle, receptacle_boxes, room_bounds
from tasks.habits import PlacementError
from tasks.layout import generate_layout
from tasks.objects import OBJECT_NAMES, get_spec
from tasks.receptacles import layout_receptacles

# Words people use for a receptacle kind -> the receptacle id prefix.
REFERENCE_ALIASES = {
    "refrigerator": "fridge", "fridge": "fridge", "fridge shelf": "fridge_shelf",
    "drawer": "drawer", "cabinet": "cabinet", "cupboard": "cabinet", "countertop": "countertop",
    "counter": "countertop", "shelf": "shelf", "table": "table",
}


def make_backend(name: str, **kwargs: Any) -> RelevancyBackend:
    """A relevancy backend by name; an unknown name is a ValueError listing the known ones."""
    if name not in available():
        raise ValueError(f"unknown relevancy backend {name!r}; available: {', '.join(available())}")
    return get_backend(name, **kwargs)


def backend_from_options(name: str, noise: str | None = None, seed: int = 0,
                         options: dict[str, Any] | None = None) -> RelevancyBackend:
    """The backend the command line asks for: `noise` (a NoiseModel preset) and `seed` go to
    `groundtruth` only; `options` go to any backend's constructor."""
    kwargs = dict(options or {})
    if name == "groundtruth":
        kwargs.setdefault("noise", noise or "none")
        kwargs.setdefault("seed", seed)
    elif noise is not None:
        raise ValueError(f"--noise applies to the groundtruth backend only, not {name!r}")
    return make_backend(name, **kwargs)


def check_target(query: Query) -> None:
    """The query's target must be one of the kitchen's objects."""
    if query.target not in OBJECT_NAMES:
        raise ValueError(f"unknown object {query.target!r} in query {query.text!r}; "
                         f"known objects: {', '.join(OBJECT_NAMES)}")


def receptacles_for(reference: str | None, receptacle_ids: Sequence[str]) -> list[str]:
    """Receptacle ids a query's reference names: an exact id ("drawer_1"), or a kind ("fridge":
    every fridge shelf); no reference means every receptacle."""
    ids = list(receptacle_ids)
    if reference is None:
        return ids
    key = reference.strip().lower()
    if key.replace(" ", "_") in ids:
        return [key.replace(" ", "_")]
    prefix = REFERENCE_ALIASES.get(key, key.replace(" ", "_"))
    found = [i for i in ids if i.startswith(prefix + "_")]
    if not found:
        raise ValueError(f"the query's reference {reference!r} names no receptacle in this kitchen; "
                         f"have: {', '.join(ids)}")
    return found


@dataclass
class Located:
    """Views fused for one target and what came of it."""

    target: str
    views: list[View]
    relevancy: list[np.ndarray]  # (H, W) per view: what was fused (open-minus-closed if used)
    grid: VoxelGrid
    detection: Detection
    boxes: list = field(default_factory=list)  # the receptacle boxes it was localised against
    fusion_ms: list[float] = field(default_factory=list)  # wall time of lifting + fusion per view
    fusion_cpu_ms: list[float] = field(default_factory=list)  # the same in this process's CPU time
    relevancy_ms: list[float] = field(default_factory=list)


def locate_in_views(observed: Sequence[ReceptacleViews], target: str, backend: RelevancyBackend,
                    boxes: Sequence, bounds: np.ndarray | None, threshold: float = 0.5,
                    voxel_size: float = 0.02) -> Located:
    """Relevancy of `target` in every view, fused into one grid (open-minus-closed where closed
    views exist), localised against the receptacle boxes; times relevancy and lifting + fusion."""
    grid = VoxelGrid([target], voxel_size=voxel_size, bounds=bounds)
    views, rels, fms, fcpu, rms = [], [], [], [], []
    for rv in observed:
        closed = rv.closed if rv.closed else [None] * len(rv.open)
        for view, cview in zip(rv.open, closed):
            t = time.perf_counter()
            rel = backend.relevancy(view.rgb, [target], view=view)
            rel_closed = None if cview is None else backend.relevancy(cview.rgb, [target], view=cview)
            rms.append(1000 * (time.perf_counter() - t))
            t, c = time.perf_counter(), time.process_time()
            grid.integrate_view(view, rel, closed_relevancy=rel_closed)
            fms.append(1000 * (time.perf_counter() - t))
            fcpu.append(1000 * (time.process_time() - c))
            views.append(view)
            rels.append(rel[0] if rel_closed is None else np.abs(rel[0] - rel_closed[0]))
    det = localize(grid, target, receptacles=boxes, threshold=threshold)
    return Located(target, views, rels, grid, det, list(boxes), fms, fcpu, rms)


def boxes_as_observed(env, observed: Sequence[ReceptacleViews]) -> list:
    """Receptacle boxes with each observed receptacle's joint where it was when its views were taken."""
    q = {j: 0.0 for j in env.unwrapped.joint_positions()}
    for rv in observed:
        joint = env.unwrapped.receptacle(rv.receptacle).joint
        if joint:
            q[joint] = rv.joint_open
    return receptacle_boxes(env, q)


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
    """Answer one query in the env's current kitchen: view the receptacles its reference names
    (opened, unless the query says closed or the relation is not "in"), fuse and localise.
    Returns the query, the observations, the result and a JSON-ready record."""
    query = parse_query(text)
    check_target(query)
    u = env.unwrapped
    rids = receptacles_for(query.reference, [r.id for r in u.receptacles])
    open_it = query.reference_state != "closed" and query.relation in (None, "in")
    observed = [observe_receptacle(env, rid, opened=open_it, with_closed=open_minus_closed and open_it)
                for rid in rids]
    loc = locate_in_views(observed, query.target, backend, boxes_as_observed(env, observed),
                          room_bounds(env), threshold=threshold)
    truth = _truth(env, observed, query.target)
    record = {
        "query": {"text": query.text, "target": query.target, "relation": query.relation,
                  "reference": query.reference, "reference_state": query.reference_state},
        "layout_seed": u.layout_seed,
        "relevancy": backend.name,
        "open_minus_closed": open_minus_closed,
        "receptacles_viewed": rids,
        "opened": open_it,
        "views": len(loc.views),
        "detection": loc.detection.to_dict(),
        "ground_truth": {"position": [float(x) for x in truth["position"]], "receptacle": truth["receptacle"]},
        **score(loc.detection, truth),
        "fusion_ms_per_view": float(np.median(loc.fusion_ms)) if loc.fusion_ms else None,
        "note": DIRECT_SETTERS,
    }
    return query, observed, loc, record


def fits(name: str, rec) -> bool:
    """Whether object `name` fits in a receptacle's interior (the same rule placement uses)."""
    spec = get_spec(name)
    return (spec.extents()[2] + 0.01 <= 2 * rec.local_half[2]
            and spec.footprint_radius() <= min(rec.local_half[:2]))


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
    """Reset the env to layout `seed` with n objects in random receptacles (resampled when the
    habit's other objects then find no room); returns object -> receptacle id."""
    rng = np.random.default_rng(seed)
    recs = layout_receptacles(generate_layout(seed))
    for _ in range(tries):
        placement = sample_cases(recs, rng, n)
        try:
            env.reset(seed=seed, options={"layout_seed": seed, "placement": placement})
            return placement
        except PlacementError:
            continue
    raise RuntimeError(f"layout {seed}: no placement of {n} objects in random receptacles in {tries} tries")


def bench_localize(env, seeds: Sequence[int], backend_factory, objects_per_seed: int = 3,
                   open_minus_closed: bool = False, threshold: float = 0.5, log=None) -> dict:
    """Localisation over layouts: per seed, `objects_per_seed` objects in random receptacles, each
    located from views of its receptacle opened. backend_factory(seed) builds the backend."""
    cases, fusion_ms, fusion_cpu_ms, relevancy_ms, capture_s = [], [], [], [], []
    n_views = 0
    t_all = time.perf_counter()
    for seed in seeds:
        placement = place_cases(env, seed, objects_per_seed)
        backend = backend_factory(seed)
        for obj, rid in placement.items():
            t = time.perf_counter()
            rv = observe_receptacle(env, rid, opened=True, with_closed=open_minus_closed)
            capture_s.append(time.perf_counter() - t)
            loc = locate_in_views([rv], obj, backend, boxes_as_observed(env, [rv]), room_bounds(env),
                                  threshold=threshold)
            truth = _truth(env, [rv], obj)
            n_views += len(loc.views)
            fusion_ms += loc.fusion_ms
            fusion_cpu_ms += loc.fusion_cpu_ms
            relevancy_ms += loc.relevancy_ms
            case = {"seed": int(seed), "object": obj, "receptacle": rid, "truth_receptacle": truth["receptacle"],
                    "found": loc.detection.found, "detected_receptacle": loc.detection.receptacle,
                    "views": len(loc.views), **score(loc.detection, truth)}
            cases.append(case)
            if log:
                log(case)
    errors = [c["error_m"] for c in cases if c["error_m"] is not None]
    return {
        "median_error_m": float(np.median(errors)) if errors else None,
        "receptacle_accuracy": float(np.mean([c["receptacle_correct"] for c in cases])) if cases else None,
        "not_found_rate": float(np.mean([not c["found"] for c in cases])) if cases else None,
        "views": n_views,
        "fusion_ms_per_view": float(np.median(fusion_ms)) if fusion_ms else None,
        "fusion_ms_p90": float(np.percentile(fusion_ms, 90)) if fusion_ms else None,
        # CPU time of lifting + fusion: the wall time on an otherwise idle core
        "fusion_cpu_ms_per_view": float(np.median(fusion_cpu_ms)) if fusion_cpu_ms else None,
        "relevancy_ms_per_view": float(np.median(relevancy_ms)) if relevancy_ms else None,
        "capture_s_per_receptacle": float(np.median(capture_s)) if capture_s else None,
        "error_m_p90": float(np.percentile(errors, 90)) if errors else None,
        "cases": len(cases),
        "seeds": [int(s) for s in seeds],
        "objects_per_seed": objects_per_seed,
        "open_minus_closed": open_minus_closed,
        "wall_s": time.perf_counter() - t_all,
        "note": DIRECT_SETTERS,
        "per_case": cases,
    }
