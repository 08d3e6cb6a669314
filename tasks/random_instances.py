"""More training instances: procedural variants of the train instances, in new proportions and colours.

A model trained on three or four instances a category learns those instances, not the category
(docs/perception.md). `random_manifest` draws, for each procedural category, new instances near its
train instances: a train instance's record (its generator and its discrete choices: bread shape,
wallet strap, stripes, tines) with its proportions stretched (a factor per axis) and its colours
redrawn, half of the time anywhere in the colour space and otherwise near the instance's own.
Nothing is drawn from a held-out instance, so what a held-out instance adds (a baguette's shape, a
mug's stripes) stays unseen; its colour may be met, as the recolour augmentation meets it.

Every record is split "train" and the manifest says `train_only`: built into a folder of one's own
(`hideseek assets random`) and named in HIDESEEK_ASSETS while rendering training views
(`dataset views --instances train`), the world draws each layout's objects from the shipped train
instances and these, and the held-out split stays the shipped one.
"""
from __future__ import annotations

import colorsys
import copy
from typing import Sequence

import numpy as np

# the generators' colour parameters (tasks/object_variants.py); "color" is the body's in every one but keys
COLOUR_KEYS = ("color", "speckle", "vein", "eyes", "cap", "metal", "fob_color", "strap_color", "screen", "scrub_color")
STRETCH = (0.8, 1.25)  # range of each axis's factor
_BODY = {"keys": "fob_color"}


def random_colour(rng: np.random.Generator, near: Sequence[float] | None = None) -> list[float]:
    """An RGB colour in 0..1: anywhere (hue uniform, saturation 0-0.9, value 0.08-0.95) or, given
    `near`, that colour's hue turned by up to 0.08 and its saturation and value scaled by 0.75-1.3."""
    if near is None:
        h, s, v = rng.uniform(0, 1), rng.uniform(0, 0.9), rng.uniform(0.08, 0.95)
    else:
        h, s, v = colorsys.rgb_to_hsv(*np.clip(near[:3], 0, 1))
        h = (h + rng.uniform(-0.08, 0.08)) % 1.0
        s, v = float(np.clip(s * rng.uniform(0.75, 1.3), 0, 1)), float(np.clip(v * rng.uniform(0.75, 1.3), 0.03, 1))
    return [round(float(x), 3) for x in colorsys.hsv_to_rgb(h, s, v)]


def variant_of(rec: dict, new_id: str, rng: np.random.Generator, seed: int) -> dict:
    """A new train record from procedural record `rec`: stretched, recoloured, its own texture seed."""
    out = copy.deepcopy(rec)
    params = out.setdefault("params", {})
    body = _BODY.get(rec["model"], "color")
    for key in dict.fromkeys([body, *(k for k in COLOUR_KEYS if k in params)]):  # ordered: the same draws every run
        params[key] = random_colour(rng, None if rng.random() < 0.5 else params.get(key))
    stretch = np.asarray(rec.get("stretch", [1, 1, 1]), float) * rng.uniform(*STRETCH, 3)
    out.update(id=new_id, split="train", seed=int(seed), stretch=[round(float(x), 3) for x in stretch],
               mass=round(float(rec["mass"]) * float(np.prod(stretch) / np.prod(rec.get("stretch", [1, 1, 1]))), 4))
    out.pop("color", None)  # a record-level colour would paint over the generated texture
    return out


def random_manifest(selection: dict, per_category: int, seed: int = 0,
                    categories: Sequence[str] | None = None) -> dict:
    """A `train_only` manifest of `per_category` new instances of each procedural category of the
    selection manifest (or of `categories`), each a `variant_of` one of its train instances, drawn in
    turn. Deterministic for a seed."""
    if per_category < 1:
        raise ValueError(f"per_category must be at least 1, got {per_category}")
    rng = np.random.default_rng(seed)
    by_cat: dict[str, list[dict]] = {}
    for rec in selection["instances"]:
        if rec["source"] == "procedural" and rec["split"] == "train":
            by_cat.setdefault(rec["category"], []).append(rec)
    wanted = list(categories) if categories is not None else sorted(by_cat)
    missing = [c for c in wanted if c not in by_cat]
    if missing:
        raise ValueError(f"no procedural train instance to vary in {', '.join(missing)} "
                         f"(procedural categories: {', '.join(sorted(by_cat))})")
    records = []
    for cat in wanted:
        bases = by_cat[cat]
        for k in range(per_category):
            base = bases[k % len(bases)]
            records.append(variant_of(base, f"{cat}_random_{seed}_{k:03d}", rng, 100_000 + 1000 * seed + k))
    return {"format": selection.get("format", "hideseek object manifest 1"),
            "about": f"{per_category} random train variants a category of {', '.join(wanted)} (seed {seed}): "
                     "tasks/random_instances.py; for training views only",
            "train_only": True,
            "categories": {c: selection["categories"][c] for c in wanted}, "instances": records}
