"""`hideseek bench relevancy`: how good a relevancy backend is on kitchens it never saw.

Joins the simulator (tasks) and perception, so it lives here. Four parts:
- pixel metrics: views of held-out layouts (the training generator's sampler, seeds < 1000), per
  object class pixel average precision over all views pooled (a view without the object adds
  negatives only) and IoU at a threshold; the same for held-out phrasings, and for the validation
  phrasings that choose how the learned model embeds phrasings it never trained on;
- localisation: the perception pipeline (lift, fuse, localise) on views of an opened receptacle,
  with the backend under test and with `groundtruth` on the very same views;
- speed: milliseconds for 4 phrases on a 640x480 image;
- the seed paper's robustness probes as named cases with a pass/fail outcome and an image.
"""
from __future__ import annotations

import time
import warnings
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from perception.camera import View, intrinsics_from_fov
from perception.pipeline import locate
from perception.relevancy import phrases as P
from policies.evaluation.localize_bench import bench_localize
from policies.evaluation.stats import N_BOOT
from tasks.receptacles import boxes_at
from tasks.staging import open_only, set_object_pose, views_towards

N_BINS = 1000


class PixelAP:
    """Average precision and IoU of one score map family, accumulated over views by histogram
    (scores in [0, 1] binned to 1/N_BINS: exact up to ties within a bin)."""

    def __init__(self, threshold: float = 0.5):
        self.pos = np.zeros(N_BINS, np.int64)
        self.neg = np.zeros(N_BINS, np.int64)
        self.inter = 0
        self.union = 0
        self.threshold = threshold

    def add(self, scores: np.ndarray, mask: np.ndarray) -> None:
        b = np.clip((np.asarray(scores, np.float64) * N_BINS).astype(np.int64), 0, N_BINS - 1).ravel()
        m = np.asarray(mask, bool).ravel()
        self.pos += np.bincount(b[m], minlength=N_BINS)
        self.neg += np.bincount(b[~m], minlength=N_BINS)
        hit = np.asarray(scores).ravel() >= self.threshold
        self.inter += int((hit & m).sum())
        self.union += int((hit | m).sum())

    @property
    def positives(self) -> int:
        return int(self.pos.sum())

    def ap(self) -> float | None:
        if self.positives == 0:
            return None
        tp = np.cumsum(self.pos[::-1])
        fp = np.cumsum(self.neg[::-1])
        precision = tp / np.maximum(tp + fp, 1)
        recall_step = self.pos[::-1] / self.positives
        return float((precision * recall_step).sum())

    def iou(self) -> float | None:
        return None if self.union == 0 or self.positives == 0 else self.inter / self.union


def _mean(xs) -> float | None:
    xs = [x for x in xs if x is not None]
    return float(np.mean(xs)) if xs else None


def _ap_rows(pos: np.ndarray, neg: np.ndarray) -> np.ndarray:
    """PixelAP.ap of each row of histograms (n x N_BINS); NaN where a row has no positives."""
    tp = np.cumsum(pos[:, ::-1], axis=1)
    fp = np.cumsum(neg[:, ::-1], axis=1)
    total = pos.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        ap = (tp / np.maximum(tp + fp, 1) * pos[:, ::-1]).sum(axis=1) / total
    return np.where(total > 0, ap, np.nan)


def bootstrap_mean_ap(per_layout: Sequence[dict], n_boot: int = N_BOOT, seed: int = 0) -> np.ndarray:
    """The mean over keys of the pooled pixel AP, for `n_boot` resamples of the layouts with replacement
    (`per_layout`: one {key: PixelAP} per layout). Pooled AP is not a mean of per-layout APs, so this
    resamples the layouts' histograms (stats.bootstrap_mean resamples values); one seed gives the same
    resamples for any statistic of the same layouts, so two can be differenced pairwise."""
    n = len(per_layout)
    rng = np.random.default_rng(seed)
    weights = np.stack([np.bincount(row, minlength=n) for row in rng.integers(0, n, size=(n_boot, n))]).astype(float)
    keys = sorted({k for acc in per_layout for k in acc}, key=str)
    aps = []
    for k in keys:
        pos = np.stack([acc[k].pos if k in acc else np.zeros(N_BINS) for acc in per_layout]).astype(float)
        neg = np.stack([acc[k].neg if k in acc else np.zeros(N_BINS) for acc in per_layout]).astype(float)
        aps.append(_ap_rows(weights @ pos, weights @ neg))
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a resample without any positive of a key
        return np.nanmean(np.stack(aps), axis=0)


def interval(boots: np.ndarray) -> list[float]:
    """The 95% percentile interval of bootstrap values."""
    lo, hi = np.nanpercentile(boots, [2.5, 97.5])
    return [float(lo), float(hi)]


def _pooled(per_layout: Sequence[dict], key) -> PixelAP:
    out = PixelAP()
    for acc in per_layout:
        if key in acc:
            out.pos += acc[key].pos
            out.neg += acc[key].neg
            out.inter += acc[key].inter
            out.union += acc[key].union
    return out


# ----------------------------------------------------------------------------------- pixels
def query_phrase(category: str) -> str:
    """The phrase a category is asked for by: its name in words ("cutting board"), one of its trained
    phrasings (a test checks) and what the groundtruth backend matches a label by."""
    return category.replace("_", " ")


def pixel_metrics(backend, env, seeds: Sequence[int], views: int, threshold: float = 0.5,
                  recolour: bool = False) -> dict:
    """Pixel AP and IoU per category (pooled over the views of `seeds`) with 95% intervals over layouts,
    for the categories' names and their other phrasings: the 13 objects, and in the new world the
    catalogue's other categories too (its distractors). The means are over every category with pixels;
    `objects` gives the 13 objects' alone. `recolour`: every view is rendered again with each object
    repainted in another plausible colour (tasks.recolour), scored the same way."""
    from tasks.camera import capture_view
    from tasks.objects import OBJECT_NAMES
    from tasks.recolour import recoloured
    from policies.datasets.views import class_names, clutter_classes, sample_of, scene_lut, scene_views

    names = class_names()
    objs = list(OBJECT_NAMES) + ([] if env.unwrapped.world.classic else clutter_classes())
    ask = {o: query_phrase(o) for o in objs}
    recol_objs = list(OBJECT_NAMES)  # the recolour probe repaints the query objects' actors
    # other phrasings of the categories: held out (a test) and validation (for choosing)
    other = [(o, p) for o in objs for phr in (P.HELDOUT, P.VALIDATION) for p in phr.get(o, ())]
    train_acc: list[dict[str, PixelAP]] = []
    other_acc: list[dict[tuple[str, str], PixelAP]] = []
    recol_acc: list[dict[str, PixelAP]] = []
    colours: dict[str, dict[str, int]] = {o: {} for o in recol_objs}
    absent_max: list[float] = []
    near: dict[str, list[float]] = {p: [] for p in P.NEAR_MISS}
    n = 0
    for s in seeds:
        rng = np.random.default_rng(50_000 + s)
        train_acc.append({o: PixelAP(threshold) for o in objs})
        other_acc.append({(o, p): PixelAP(threshold) for o, p in other})
        recol_acc.append({o: PixelAP(threshold) for o in recol_objs})
        lut = None
        for v in scene_views(env, s, views, rng, names):
            maps = backend.relevancy(v.rgb, [ask[o] for o in objs] + [p for _, p in other] + list(P.ABSENT)
                                     + list(P.NEAR_MISS), view=v)
            for i, o in enumerate(objs):
                train_acc[-1][o].add(maps[i], v.label == names.index(o))
            for j, (o, p) in enumerate(other):
                other_acc[-1][(o, p)].add(maps[len(objs) + j], v.label == names.index(o))
            k0 = len(objs) + len(other)
            absent_max.extend(float(m.max()) for m in maps[k0:k0 + len(P.ABSENT)])
            for p, m in zip(P.NEAR_MISS, maps[k0 + len(P.ABSENT):]):
                near[p].append(float(m.max()))
            if recolour:  # the same pose, the objects repainted
                lut = scene_lut(env, names) if lut is None else lut
                with recoloured(env, recol_objs) as given:
                    w = sample_of(capture_view(env), lut, env, layout_seed=s)
                for i, m in enumerate(backend.relevancy(w.rgb, recol_objs, view=w)):
                    recol_acc[-1][recol_objs[i]].add(m, w.label == names.index(recol_objs[i]))
                for o, c in given.items():
                    key = ",".join(f"{x:.2f}" for x in c)
                    colours[o][key] = colours[o].get(key, 0) + 1
            n += 1
    boots = bootstrap_mean_ap(train_acc)
    obj_boots = bootstrap_mean_ap([{o: acc[o] for o in OBJECT_NAMES} for acc in train_acc])
    held = [{k: a for k, a in acc.items() if k[1] in P.HELDOUT.get(k[0], ())} for acc in other_acc]
    held_boots = bootstrap_mean_ap(held)
    per_class = {}
    for o in objs:
        pooled = _pooled(train_acc, o)
        per_class[o] = {"ap": pooled.ap(), "iou": pooled.iou(), "positive_pixels": pooled.positives}
        for key, phr in (("heldout", P.HELDOUT), ("validation", P.VALIDATION)):
            aps = {p: _pooled(other_acc, (o, p)).ap() for p in phr.get(o, ())}
            per_class[o].update({f"ap_{key}_phrases": _mean(aps.values()), key: aps})
    scored = [o for o, c in per_class.items() if c["ap"] is not None]
    out = {"views": n, "layouts": len(train_acc), "per_class": per_class,
           "categories": len(scored), "query_phrases": {o: ask[o] for o in scored if ask[o] != o},
           "objects": {"mean_ap": _mean(per_class[o]["ap"] for o in OBJECT_NAMES), "mean_ap_ci95": interval(obj_boots),
                       "mean_ap_heldout_phrases": _mean(per_class[o]["ap_heldout_phrases"] for o in OBJECT_NAMES)},
           "mean_ap": _mean(c["ap"] for c in per_class.values()), "mean_ap_ci95": interval(boots),
           "min_class_ap": min((c["ap"], o) for o, c in per_class.items() if c["ap"] is not None)[0],
           "mean_iou": _mean(c["iou"] for c in per_class.values()),
           "mean_ap_heldout_phrases": _mean(c["ap_heldout_phrases"] for c in per_class.values()),
           "mean_ap_heldout_phrases_ci95": interval(held_boots),
           "mean_ap_validation_phrases": _mean(c["ap_validation_phrases"] for c in per_class.values()),
           "absent_phrases": list(P.ABSENT),
           "absent_max_relevancy": {"median": float(np.median(absent_max)), "p95": float(np.percentile(absent_max, 95)),
                                    "max": float(np.max(absent_max))},
           "near_miss_max_relevancy": {p: float(np.median(v)) for p, v in near.items()}}
    if recolour:
        rb = bootstrap_mean_ap(recol_acc)
        rc = {o: _pooled(recol_acc, o).ap() for o in recol_objs}
        usual = out["objects"]["mean_ap"]
        out["recolour"] = {
            "mean_ap_usual": usual, "mean_ap_recoloured": _mean(rc.values()), "mean_ap_recoloured_ci95": interval(rb),
            "difference": (None if _mean(rc.values()) is None or usual is None else _mean(rc.values()) - usual),
            "difference_ci95": interval(rb - obj_boots),
            "per_class": {o: {"ap_usual": per_class[o]["ap"], "ap_recoloured": rc[o], "colours": colours[o]}
                          for o in recol_objs},
            "note": "the same views rendered twice: as the kitchen is, and with every object repainted in the plausible "
                    "colour farthest from its own (tasks.recolour.PLAUSIBLE); difference = recoloured - usual"}
    return out


# Generalisation axes of the new world (bench relevancy --axes): what is held out besides the layouts.
AXES: dict[str, tuple[str, str]] = {"layouts": ("train", "train"), "instances": ("heldout", "train"),
                                    "styles": ("train", "heldout"), "all": ("heldout", "heldout")}


def axes_metrics(backend, seeds: Sequence[int], views: int, clutter: int, threshold: float = 0.5,
                 width: int = 320, height: int = 240, wrap: Callable = lambda s, what: s,
                 scene: str = "kitchen") -> dict:
    """`pixel_metrics` on held-out layouts `seeds` in each of the new world's AXES (instance split,
    style split; the same clutter), with the recolour probe on the `layouts` axis (train instances and
    styles: colour is then the only thing changed)."""
    from tasks.make import make_env
    from tasks.world import World

    out = {}
    for axis, (instances, styles) in AXES.items():
        world = World("new", instances, styles, clutter)
        env = make_env(seeds[0], scene, camera_width=width, camera_height=height,
                       obs_mode="rgb+depth+segmentation", world=world)
        try:
            res = pixel_metrics(backend, env, wrap(seeds, f"axis {axis}"), views, threshold, recolour=axis == "layouts")
        finally:
            env.close()
        out[axis] = {"world": world.to_dict(), **res}
    return out


# ----------------------------------------------------------------------------------- localisation
def _locate(backend, views, phrase: str, boxes, threshold: float = 0.5):
    """(detection, relevancy maps) of `phrase` in staged views, through the one pipeline."""
    loc = locate(views, [phrase], backend, boxes, threshold=threshold)
    return loc.detections[phrase], loc.relevancy


def localization(backend, env, seeds: Sequence[int], objects: int, threshold: float = 0.5) -> dict:
    """The localisation benchmark (`bench localize`) with `groundtruth` scored on the same views."""
    from perception.relevancy import get_backend

    return bench_localize(env, seeds, lambda s: backend, objects_per_seed=objects, threshold=threshold,
                          reference=get_backend("groundtruth"))


# ----------------------------------------------------------------------------------- speed
def speed(backend, repeats: int = 15) -> dict:
    import cv2
    import torch

    rng = np.random.default_rng(0)
    small = rng.integers(0, 255, (240, 320, 3), dtype=np.uint8)
    rgb = cv2.resize(small, (640, 480))
    from tasks.objects import OBJECT_NAMES

    def seconds(image, words) -> list[float]:
        h, w = image.shape[:2]  # a wall 1.5 m ahead: for a backend that takes the depth too
        view = View(image, np.full((h, w), 1.5, np.float32), intrinsics_from_fov(w, h, 0.8), np.eye(4))
        backend.relevancy(image, words, view=view)  # warm-up
        out = []
        for _ in range(repeats):
            t = time.perf_counter()
            backend.relevancy(image, words, view=view)
            out.append(time.perf_counter() - t)
        return out

    from policies.datasets.views import clutter_classes

    phrases = ["apple", "mug", "fork", "bread"]
    ts = seconds(rgb, phrases)
    ts13 = seconds(small, list(OBJECT_NAMES))  # the loop's case: every object's name on a 320x240 view
    every = [query_phrase(c) for c in [*OBJECT_NAMES, *clutter_classes()]]  # every category of the catalogue
    ts_all = seconds(small, every)
    return {"ms_per_view": 1000 * float(np.median(ts)), "ms_min": 1000 * float(np.min(ts)),
            "image": [480, 640], "phrases": len(phrases), "torch_threads": torch.get_num_threads(),
            "ms_per_view_13_phrases_320x240": 1000 * float(np.median(ts13)),
            "ms_min_13_phrases_320x240": 1000 * float(np.min(ts13)),
            "every_category_phrases": len(every),
            "ms_per_view_every_category_320x240": 1000 * float(np.median(ts_all))}


# ----------------------------------------------------------------------------------- probes
def _overlay(rgb: np.ndarray, rel: np.ndarray) -> np.ndarray:
    import cv2

    heat = cv2.applyColorMap(np.clip(rel * 255, 0, 255).astype(np.uint8), cv2.COLORMAP_JET)[..., ::-1]
    return (0.45 * rgb + 0.55 * heat).astype(np.uint8)


def _save_probe(path: Path | None, view, maps: Sequence[np.ndarray], titles: Sequence[str]) -> str | None:
    if path is None:
        return None
    import cv2

    tiles = [view.rgb.copy()] + [_overlay(view.rgb, m) for m in maps]
    for tile, text in zip(tiles, ["rgb", *titles]):
        cv2.putText(tile, text, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 3, cv2.LINE_AA)
        cv2.putText(tile, text, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    img = np.concatenate(tiles, axis=1)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), img[..., ::-1], [cv2.IMWRITE_PNG_COMPRESSION, 9])
    return str(path)


def _mask(view, name: str) -> np.ndarray:
    ids = [i for i, lab in view.labels.items() if lab == name]
    return np.isin(view.segmentation, ids)


def _mean_on(rel: np.ndarray, mask: np.ndarray) -> float:
    return float(rel[mask].mean()) if mask.any() else float("nan")


def _local_xy(u, rid: str, world_xy) -> list[float]:
    b = u.receptacle(rid).box
    d = np.array([world_xy[0], world_xy[1], b.center[2]]) - b.center
    return [float(v) for v in (b.rotation.T @ d)[:2]]


def _pair_probe(name: str, view, a: str, b: str, backend, threshold: float, png, note: str) -> dict:
    """Two objects in one view: each phrase must clear the threshold on its own object (mean over
    its pixels) and be higher there than on the other object."""
    m = backend.relevancy(view.rgb, [a, b], view=view)
    ma, mb = _mask(view, a), _mask(view, b)
    r = {"name": name, "query": f"{a} / {b}", f"{a}_on_{a}": _mean_on(m[0], ma), f"{a}_on_{b}": _mean_on(m[0], mb),
         f"{b}_on_{b}": _mean_on(m[1], mb), f"{b}_on_{a}": _mean_on(m[1], ma)}
    r["passed"] = bool(r[f"{a}_on_{a}"] > max(threshold, r[f"{a}_on_{b}"])
                       and r[f"{b}_on_{b}"] > max(threshold, r[f"{b}_on_{a}"]))
    r["note"] = note
    r["image"] = _save_probe(png(name), view, m, [a, b])
    return r


def probes(backend, env, seed: int, out_dir: str | Path | None, threshold: float = 0.5) -> list[dict]:
    """The seed paper's robustness probes on held-out kitchen `seed` (in a home, its kitchen); each a
    dict with `passed`."""
    from tasks.habits import shape_of
    from tasks.scenes import kitchen_receptacle

    u = env.unwrapped
    fridge, table = kitchen_receptacle(u.SCENE, "fridge_shelf_0"), kitchen_receptacle(u.SCENE, "table_0")
    in_kitchen = lambda r: r.room in ("", "kitchen")  # noqa: E731  (a home's TV cabinet is no kitchen's)
    out_dir = Path(out_dir) if out_dir else None
    res: list[dict] = []

    def png(name):
        return None if out_dir is None else out_dir / f"{name}.png"

    def reset(placement):
        env.reset(seed=seed, options={"layout_seed": seed, "placement": placement})

    cabs = [r.id for r in u.receptacles if r.kind == "cabinet" and in_kitchen(r)] if u.layout_seed == seed else None
    if cabs is None:
        env.reset(seed=seed, options={"layout_seed": seed})
        cabs = [r.id for r in u.receptacles if r.kind == "cabinet" and in_kitchen(r)]
    cab_a, cab_b = cabs[0], cabs[-1]

    # 1. potato in a bowl in a cabinet: does "bowl" light the bowl or the potato?
    reset({"bowl": {"receptacle": cab_a, "local": [0.0, 0.0]}, "potato": {"receptacle": cab_a, "local": [0.0, 0.15]}})
    bowl = u.ground_truth()["bowl"]["position"]
    lowest = shape_of("potato", u.shapes)[2]  # the potato's lowest point below its centre (its instance's)
    set_object_pose(env, "potato", bowl + np.array([0, 0, -0.03 + 0.006 - lowest + 0.003]))
    open_only(env, cab_a)
    v = views_towards(env, cab_a, bowl[:3], laterals=(0.0,))[0]
    res.append(_pair_probe("potato_in_bowl_in_cabinet", v, "bowl", "potato", backend, threshold, png,
                           '"bowl" clears the threshold on the bowl (mean over its pixels) and is higher there '
                           'than on the potato in it; "potato" the other way round'))

    # 2. lettuce against tomato in the fridge
    reset({"lettuce": {"receptacle": fridge, "local": [0.0, -0.13]}, "tomato": {"receptacle": fridge, "local": [0.0, 0.13]}})
    open_only(env, fridge)
    tgt = u.receptacle(fridge).box.center
    v = views_towards(env, fridge, tgt, laterals=(0.0,), distance=1.1)[0]
    res.append(_pair_probe("lettuce_vs_tomato_in_fridge", v, "lettuce", "tomato", backend, threshold, png,
                           "each phrase clears the threshold on its own object and is higher there than on the other"))

    # 3. "bread above cabinet": bread on the countertop over a cabinet
    from perception.query import parse_query

    q = parse_query("bread above cabinet")
    top = next(r.id for r in u.receptacles if r.id.startswith(kitchen_receptacle(u.SCENE, "countertop")))
    cab_box = u.receptacle(cab_a).box
    reset({"bread": {"receptacle": top, "local": _local_xy(u, top, cab_box.center[:2])}})
    joints = open_only(env, top)
    t = u.ground_truth()["bread"]["position"]
    views = views_towards(env, cab_a, t, distance=1.1, torso=0.35)
    det, rels = _locate(backend, views, q.target, boxes_at(u.receptacles, joints), threshold)
    above = False
    if det.position is not None:
        loc = cab_box.rotation.T @ (det.position - cab_box.center)
        above = bool(loc[2] > cab_box.half_extents[2] and np.all(np.abs(loc[:2]) <= cab_box.half_extents[:2] + 0.1))
    err = None if det.position is None else float(np.linalg.norm(det.position - t))
    r = {"name": "bread_above_cabinet", "query": "bread above cabinet", "parsed": str(q), "found": det.found,
         "error_m": err, "above_cabinet": above, "passed": bool(det.found and above and err is not None and err < 0.1),
         "note": f"localised bread within 10 cm and above {cab_a}'s box"}
    r["image"] = _save_probe(png(r["name"]), views[len(views) // 2], [rels[len(views) // 2][0]], ["bread"])
    res.append(r)

    # 4. a transparent bottle on the countertop
    reset({"bottle": {"receptacle": top, "local": _local_xy(u, top, u.receptacle(cab_b).box.center[:2])}})
    joints = open_only(env, top)
    t = u.ground_truth()["bottle"]["position"]
    views = views_towards(env, cab_b, t, distance=1.1, torso=0.35)
    det, rels = _locate(backend, views, "bottle", boxes_at(u.receptacles, joints), threshold)
    acc = PixelAP(threshold)
    for vv, rr in zip(views, rels):
        acc.add(rr[0], _mask(vv, "bottle"))
    err = None if det.position is None else float(np.linalg.norm(det.position - t))
    r = {"name": "transparent_bottle_on_countertop", "query": "bottle", "pixel_ap": acc.ap(), "found": det.found,
         "error_m": err, "passed": bool(err is not None and err < 0.1 and (acc.ap() or 0) >= 0.5),
         "note": "pixel AP >= 0.5 on the bottle and localised within 10 cm"}
    r["image"] = _save_probe(png(r["name"]), views[len(views) // 2], [rels[len(views) // 2][0]], ["bottle"])
    res.append(r)

    # 5. "tomato in cabinet" when the tomato is on the table
    reset({"tomato": table})
    joints = open_only(env, cab_a)
    views = views_towards(env, cab_a, u.receptacle(cab_a).box.center)
    det, rels = _locate(backend, views, "tomato", boxes_at(u.receptacles, joints), threshold)
    in_cab = bool(det.found and det.receptacle == cab_a)
    peak = max(float(rr.max()) for rr in rels)
    r = {"name": "tomato_in_cabinet_absent", "query": f"tomato in cabinet (tomato on {table}, {cab_a} open)",
         "found": det.found, "receptacle": det.receptacle, "peak_relevancy": peak, "passed": not in_cab,
         "note": f"no confident tomato detection inside {cab_a}"}
    r["image"] = _save_probe(png(r["name"]), views[len(views) // 2], [rels[len(views) // 2][0]], ["tomato"])
    res.append(r)

    # 6. fork in the open cabinet against fork in the closed cabinet (same viewpoints)
    reset({"fork": {"receptacle": cab_b, "local": [0.0, 0.0]}})
    t = u.ground_truth()["fork"]["position"]
    joints = open_only(env, cab_b)
    v_open = views_towards(env, cab_b, t)
    det_o, rel_o = _locate(backend, v_open, "fork", boxes_at(u.receptacles, joints), threshold)
    closed = open_only(env, cab_b, 0.0)
    v_closed = views_towards(env, cab_b, t)
    det_c, rel_c = _locate(backend, v_closed, "fork", boxes_at(u.receptacles, closed), threshold)
    err = None if det_o.position is None else float(np.linalg.norm(det_o.position - t))
    r = {"name": "fork_open_vs_closed_cabinet", "query": f"fork in open / closed {cab_b}",
         "open": {"found": det_o.found, "receptacle": det_o.receptacle, "error_m": err},
         "closed": {"found": det_c.found, "receptacle": det_c.receptacle,
                    "peak_relevancy": max(float(rr.max()) for rr in rel_c)},
         "passed": bool(det_o.receptacle == cab_b and not (det_c.found and det_c.receptacle == cab_b)),
         "note": f"open: found in {cab_b}; closed: no detection in {cab_b}"}
    k = len(v_open) // 2
    r["image"] = _save_probe(png(r["name"]), v_open[k], [rel_o[k][0], rel_c[min(k, len(rel_c) - 1)][0]],
                             ["fork (open)", "fork (closed)"])
    if r["image"] and v_closed:
        import cv2

        img = cv2.imread(r["image"])
        img[:, -v_closed[0].width:] = _overlay(v_closed[min(k, len(v_closed) - 1)].rgb, rel_c[min(k, len(rel_c) - 1)][0])[..., ::-1]
        cv2.putText(img, "fork (closed)", (img.shape[1] - v_closed[0].width + 6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                    (255, 255, 255), 1, cv2.LINE_AA)
        cv2.imwrite(r["image"], img, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    res.append(r)
    return res


# ----------------------------------------------------------------------------------- all
def bench_relevancy(scenes: int = 10, first_seed: int = 0, views: int = 12, objects: int = 4,
                    backend: str = "learned", weights: str | None = None, threshold: float = 0.5,
                    probe_dir: str | None = None, width: int = 320, height: int = 240, threads: int = 1,
                    anchor_temperature: float | None = None, input_size: tuple[int, int] | None = None,
                    world=None, axes: bool = False, speed_only: bool = False,
                    progress: Callable[[Sequence[int], str], Sequence[int]] | None = None,
                    scene: str = "kitchen") -> dict:
    """The whole bench on layouts first_seed..first_seed+scenes-1 of `world` (a tasks.world.World; None:
    classic), kitchens or homes (`scene`); `axes`: the pixel metrics once per generalisation axis of the new world (AXES, with the
    world's clutter) instead of once in `world`. `progress(seeds, what)` may wrap the seeds of each pass
    (the command line draws a bar with it). `speed_only`: the time per view alone, without the world
    (for a quiet machine; `threads` torch threads)."""
    from perception.relevancy import WEIGHTED_BACKENDS, get_backend, weights_used
    from tasks.make import make_env
    from tasks.world import World

    kw: dict[str, Any] = {}
    if backend in WEIGHTED_BACKENDS:
        # crops=False: the pixel metrics and localisation never take the second look, so a calibrated
        # file needs no HIDESEEK_CROP_WEIGHTS here
        kw = {"weights": weights, "threads": threads, "crops": False}
        if anchor_temperature is not None:
            kw["anchor_temperature"] = anchor_temperature
        if input_size is not None:
            kw["input_size"] = tuple(input_size)
    b = get_backend(backend, **kw)
    if speed_only:
        return {"backend": backend, "weights": weights, "weights_used": weights_used(b), "speed_only": True,
                "input_size": list(getattr(b, "input_size", ())) or None, **speed(b)}
    seeds = list(range(first_seed, first_seed + scenes))
    t0 = time.time()
    world = World.of(world)
    if axes and world.classic:
        raise ValueError("the generalisation axes are the new world's: pass a new world")
    env = make_env(seeds[0], scene, camera_width=width, camera_height=height, obs_mode="rgb+depth+segmentation",
                   world=world)
    env.reset(seed=seeds[0])
    out: dict[str, Any] = {"backend": backend, "weights": weights, "weights_used": weights_used(b),
                           "layout_seeds": [seeds[0], seeds[-1]],
                           "world": world.to_dict(), **({"scene": scene} if scene != "kitchen" else {}),
                           "train_layout_seeds": getattr(b, "meta", {}).get("train_layout_seeds"),
                           "image": [height, width], "threshold": threshold,
                           "anchor_temperature": getattr(b, "anchor_temperature", None),
                           "input_size": list(getattr(b, "input_size", ())) or None}
    wrap = progress or (lambda s, what: s)
    if axes:
        out["axes"] = axes_metrics(b, seeds, views, world.clutter, threshold, width, height, wrap, scene)
    else:
        out.update(pixel_metrics(b, env, wrap(seeds, "pixel metrics"), views, threshold))
    out["localization"] = localization(b, env, wrap(seeds, "localisation"), objects, threshold)
    out.update(speed(b))
    try:
        pr = probes(b, env, seeds[0], probe_dir, threshold)
    except Exception as e:  # a probe that cannot be staged in this kitchen is reported, not fatal
        pr = [{"name": "probes", "passed": False, "error": f"{type(e).__name__}: {e}"}]
    out["probes"] = {p["name"]: p for p in pr}
    out["probes_passed"] = f"{sum(p['passed'] for p in pr)}/{len(pr)}"
    out["wall_s"] = time.time() - t0
    env.close()
    return out
