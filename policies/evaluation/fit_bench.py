"""`hideseek bench fit`: a relevancy backend's pixel AP per class on the views of views files (the
command scores the learned model).

On the model's own training views it says how well the model fits them (a model that cannot fit
its training views will not generalise from them; docs/perception.md measures the new world's
candidates so); on any other views file, how it does there. No simulator: the views are read from
the file, a random sample of `views` of them (seeded), each scored with the phrase
(`relevancy_bench.query_phrase`) of every category that has pixels somewhere in the sample (so a
view without it counts as its negatives), pooled over the views; and per class the share of the views
showing it whose map peaks on it (`peak_on_class`: each view alone, as a search's look at it is),
and that share for the 13 objects by their size in the view (`objects_peak_by_size`).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from policies.datasets.views import FURNITURE
from policies.evaluation.relevancy_bench import PixelAP, query_phrase
from tasks.catalogue import QUERY_CATEGORIES


# lower ends of the apparent sizes (an object's pixels in a view) `objects_peak_by_size` groups by
SIZE_BINS = (1, 64, 256, 1024)


def views_fit(backend, paths: Sequence[str | Path], views: int = 200, seed: int = 0,
              progress: Callable = lambda it, desc: it) -> dict:
    """Pooled pixel AP per class of `backend` on `views` views drawn from the files at `paths`."""
    from perception.camera import View
    from perception.views_file import open_views

    rng = np.random.default_rng(seed)
    counts, names = [], None
    for path in paths:
        with open_views(path) as f:
            counts.append(len(f["rgb"]))
            n = json.loads(f.attrs["class_names"])
        if names is not None and n != names:
            raise ValueError(f"{path}: its class names differ from {paths[0]}'s")
        names = n
    total = sum(counts)
    if total == 0:
        raise ValueError("the views files hold no views")
    picked = np.sort(rng.choice(total, size=min(views, total), replace=False))
    starts = np.cumsum([0] + counts)
    rows = [picked[(picked >= starts[k]) & (picked < starts[k + 1])] - starts[k] for k in range(len(paths))]
    labels = []
    for path, r in zip(paths, rows):  # the classes first: each is scored on every view, its absences too
        with open_views(path) as f:
            labels.append(f["label"][r] if len(r) else None)
    ids = np.unique(np.concatenate([np.unique(lab) for lab in labels if lab is not None]))
    index = {c: names.index(c) for c in names[1:] if names.index(c) in ids}  # the classes the sample shows
    present = list(index)
    acc = {c: PixelAP() for c in present}
    peaks = {c: [0, 0] for c in present}  # views that show the class, and of them those whose map peaks on it
    by_size = np.zeros((len(SIZE_BINS), 2), np.int64)  # the same for the 13 objects, by their pixels in the view
    for path, r, lab in zip(paths, rows, labels):
        if lab is None:
            continue
        with open_views(path) as f:
            cams = [View(rgb, depth, K, T) for rgb, depth, K, T in
                    zip(f["rgb"][r], f["depth"][r], f["K"][r], f["world_from_camera"][r])]
        for view, lb in progress(list(zip(cams, lab)), f"views of {Path(path).name}"):
            maps = backend.relevancy(view.rgb, [query_phrase(c) for c in present], view=view)
            for c, m in zip(present, maps):
                mask = lb == index[c]
                acc[c].add(m, mask)
                if mask.any():
                    on = bool(mask.flat[int(np.argmax(m))])
                    peaks[c][0] += 1
                    peaks[c][1] += on
                    if c in QUERY_CATEGORIES:
                        by_size[np.searchsorted(SIZE_BINS, int(mask.sum()), side="right") - 1] += (1, on)
    per = {c: a.ap() for c, a in acc.items() if a.positives}
    things = {c: v for c, v in per.items() if c not in FURNITURE}
    objects = {c: v for c, v in things.items() if c in QUERY_CATEGORIES}
    mean = lambda d: float(np.mean(list(d.values()))) if d else None  # noqa: E731
    return {"data": [str(p) for p in paths], "views": int(len(picked)), "seed": seed,
            "mean_ap": mean(things), "categories": len(things), "objects_mean_ap": mean(objects),
            "furniture_mean_ap": mean({c: v for c, v in per.items() if c in FURNITURE}),
            "per_class": {c: round(v, 4) for c, v in per.items()},
            "positive_pixels": {c: acc[c].positives for c in per},
            # the share of the views showing a class whose map peaks on it: each view on its own, the
            # maps' levels across views (which the pooled AP ranks together) aside
            "peak_on_class": {c: round(peaks[c][1] / peaks[c][0], 4) for c in per},
            "objects_peak_on_class": mean({c: peaks[c][1] / peaks[c][0] for c in objects}),
            "views_showing": {c: peaks[c][0] for c in per},
            "objects_peak_by_size": [{"pixels_from": int(lo), "views": int(n), "peak_on_object": round(k / n, 4) if n else None}
                                     for lo, (n, k) in zip(SIZE_BINS, by_size)]}
