"""A second look at a detection: the relevancy model on a close crop around the detected point,
and the backend's crop classifier on a metric window around it, when it has one.

A fused detection can be a look-alike (a fork for the keys, the potato for the bread) or a blur of
relevancy over a few pixels. Before the loop stops, or before a sighting goes into memory, the
point is looked at again: the view (a new head angle from the agent, or the best of the views
already taken) is cropped around the point's projection and the crop, which the backend resizes
to its input size, shows the object `zoom` times larger. The *margin* is scored on the crop's
pixels whose back-projected 3D points lie within `radius` of the detection: the target's
relevancy times the chance that the target, not the most relevant other label asked, is what the
pixel shows, sigmoid(logit of the target's relevancy minus the best other label's logit). Relevancy
near 1 for several labels is common (a tomato lights "apple" at 0.98 and "tomato" at 0.999), so the
comparison is made in logits, where those differ, not in relevancy, where they do not. The score is
the mean margin of the `top` best pixels (a small object covers a few dozen of them; one pixel is
noise). A backend with a crop classifier (`backend.crops`, perception/relevancy/crops.py) also
gives the probability that the point shows the target, which is the evidence under the shipped
EVIDENCE_RULE. A point hidden from the view or out of it has no evidence (0).

Pure numpy on `View`s and a relevancy backend: no simulator.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.special import expit, logit

from perception.camera import View, project
from perception.relevancy import calibration

# The evidence a find (and a sighting in memory) must reach, per backend: one number, or one per
# object, chosen on training kitchens by `hideseek bench verify` (docs/perception.md: per object, with
# its detection threshold, the smallest threshold, at least MIN_VERIFY_THRESHOLD, with at most 0.5%
# false accepts per opened receptacle without that object; `--loop` raises them until closed-loop
# runs on training kitchens would stop at no wrong place). Look-alikes are not evenly spread over the objects, so the choice is
# made per object. Other backends use DEFAULT_VERIFY_THRESHOLD.
VERIFY_THRESHOLDS: dict[str, float | dict[str, float]] = {
    # bench verify --layouts 0-39 --threshold 0.1 --max-false 0.005 (the soup weights at 480x360 with
    # the crop classifier c1, evidence rule "classifier", the zoomed look, 3 clusters):
    # runs/perception14/verify_0-39_t0.1.json; the fork, thin and a few pixels wide, is the one object
    # whose look-alikes pass 0.5 (2 wrong accepts of 494 absent pairs at detection 0.3 and 0.86)
    "learned": {"apple": 0.5, "bottle": 0.5, "bowl": 0.5, "bread": 0.5, "fork": 0.86, "keys": 0.5,
                "lettuce": 0.5, "mug": 0.5, "phone": 0.5, "potato": 0.5, "sponge": 0.5, "tomato": 0.5,
                "wallet": 0.5},
    "groundtruth": 0.5,
}
DEFAULT_VERIFY_THRESHOLD = 0.5
# The fused relevancy a detection must reach to become a candidate, per backend: one number, or one per
# object, chosen with the verification threshold by the same bench run. With a crop classifier
# deciding, a faint detection inside the opened receptacle is worth a second look: on layouts 0-39
# the learned model's keys were accepted in 36 of their 40 receptacles from 0.1 with no false accept.
# The bowl and the fork take 0.3: there the bowl loses its one false accept (on a shelf) and no right
# one, the fork two of its four (on fridge shelves, at its 0.86) for two right ones (35 of 40 left).
DETECTION_THRESHOLDS: dict[str, float | dict[str, float]] = {
    "learned": {"apple": 0.1, "bottle": 0.1, "bowl": 0.3, "bread": 0.1, "fork": 0.3, "keys": 0.1,
                "lettuce": 0.1, "mug": 0.1, "phone": 0.1, "potato": 0.1, "sponge": 0.1, "tomato": 0.1,
                "wallet": 0.1},
}
DEFAULT_DETECTION_THRESHOLD = 0.5
MIN_VERIFY_THRESHOLD = 0.5  # evidence below this says the pixels are more likely not the object
# How much larger the second look shows the object than a search view: the new look renders as much
# of it as the sensor's density allows (tasks.camera.max_zoom) and crops the rest.
LOOK_MAGNIFICATION = 2.0


# How a candidate's evidence is made of its fused score and its second look (`evidence`): "relevancy",
# the lower of the fused score and the look's margin; "classifier", the crop classifier's P(label)
# on the look; "geometric", the geometric mean of the look's margin and the classifier's P(label).
# Backends without a crop classifier always use "relevancy".
EVIDENCE_RULES = ("relevancy", "classifier", "geometric")
EVIDENCE_RULE = "classifier"  # bench verify on layouts 0-39: recall 0.96 at 0.11% false accepts (relevancy: 0.86 at 0.56%)


@dataclass(frozen=True)
class SecondLook:
    """What the second look saw of `label` near the detected point."""

    label: str
    score: float  # mean of the best `top` margins: relevancy x sigmoid(label's logit - the best other's)
    visible: bool  # the point projects into the view in front of the camera, with pixels near it
    pixels: int  # crop pixels within `radius` of the point
    winner: str | None  # the label most relevant on those pixels (by summed relevancy)
    peak: float = 0.0  # the label's highest relevancy on those pixels, whatever the others
    classifier: float | None = None  # the backend's crop classifier: P(label) at the point (None: it has none)
    in_view: bool = True  # the point projects into the image in front of the camera (False: out of view)
    source: str = ""  # which view was looked at: "zoomed" (a new head angle), "first view" (a crop of it)
    rule: str = EVIDENCE_RULE  # how `evidence` combines it with the fused score: the backend's for the label

    def to_json(self) -> dict:
        return {"label": self.label, "score": round(self.score, 4), "visible": self.visible,
                "pixels": self.pixels, "winner": self.winner, "peak": round(self.peak, 4),
                "classifier": None if self.classifier is None else round(self.classifier, 4),
                "in_view": self.in_view, "source": self.source, "rule": self.rule}


def rejection(look: SecondLook | dict | None, value: float, threshold: float) -> str:
    """Why a candidate whose second look (`look`, a SecondLook or its JSON) gave evidence `value`
    was not accepted at `threshold` ("" when it was): no look, point out of view, occluded, or
    low score (the look saw the point and scored it below the threshold)."""
    if value >= threshold:
        return ""
    if look is None:
        return "no view sees the point"
    visible, in_view = (look["visible"], look.get("in_view", True)) if isinstance(look, dict) else (look.visible,
                                                                                                  look.in_view)
    if not visible:
        return "point out of view" if not in_view else "occluded"
    return f"low score ({value:.2f} < {threshold:.2f})"


def crop_view(view: View, center_uv: Sequence[float], zoom: float) -> View:
    """The window of `view` 1/zoom of its size centred (clipped to the image) at pixel (u, v), with
    its intrinsics shifted so that back-projection of the crop still lands in the world frame."""
    if zoom < 1:
        raise ValueError(f"zoom must be at least 1, got {zoom}")
    H, W = view.height, view.width
    h, w = max(8, int(round(H / zoom))), max(8, int(round(W / zoom)))
    x0 = int(np.clip(round(center_uv[0] - w / 2), 0, W - w))
    y0 = int(np.clip(round(center_uv[1] - h / 2), 0, H - h))
    K = view.K.copy()
    K[0, 2] -= x0
    K[1, 2] -= y0
    seg = None if view.segmentation is None else view.segmentation[y0:y0 + h, x0:x0 + w]
    return View(view.rgb[y0:y0 + h, x0:x0 + w].copy(), view.depth[y0:y0 + h, x0:x0 + w].copy(), K,
                view.world_from_camera, seg, view.labels, {**view.metadata, "crop": [x0, y0, w, h]})


def projects_into(view: View, point: Sequence[float], margin: float = 0.05) -> float | None:
    """How far from the image centre `point` projects, as a fraction of the half-diagonal; None when
    it is behind the camera or outside the image (with a `margin` fraction of border)."""
    uv, z = project(np.asarray(point, float)[None], view.K, view.world_from_camera)
    (u, v), z = uv[0], float(z[0])
    if not z > 0:
        return None
    mx, my = margin * view.width, margin * view.height
    if not (mx <= u < view.width - mx and my <= v < view.height - my):
        return None
    c = np.array([view.width / 2, view.height / 2])
    return float(np.hypot(*(np.array([u, v]) - c)) / np.hypot(*c))


def second_look(view: View, point: Sequence[float], label: str, labels: Sequence[str], backend,
                zoom: float = 2.0, radius: float = 0.06, top: int = 20) -> SecondLook:
    """Look again at `point` (world, metres) for `label` in a `zoom`x crop of `view` around it;
    `labels` are the competitors (the label itself is added when missing)."""
    point = np.asarray(point, float)
    labels = list(dict.fromkeys([label, *labels]))
    (uv,), (z,) = project(point[None], view.K, view.world_from_camera)
    if not (z > 0 and 0 <= uv[0] < view.width and 0 <= uv[1] < view.height):
        return SecondLook(label, 0.0, False, 0, None, in_view=False, rule=evidence_rule(backend, label))
    crop = crop_view(view, uv, zoom)
    pts, idx = crop.points_world()
    near = idx[np.linalg.norm(pts - point, axis=1) <= radius]
    if near.size == 0:  # occluded from here, or the point floats in front of what the view sees
        return SecondLook(label, 0.0, False, 0, None, rule=evidence_rule(backend, label))
    rel = backend.relevancy(crop.rgb, labels, view=crop).reshape(len(labels), -1)[:, near]
    r = np.clip(rel.astype(np.float64), 1e-6, 1.0 - 1e-6)
    lg = logit(r)
    beats = expit(lg[0] - lg[1:].max(0)) if len(labels) > 1 else 1.0
    margin = r[0] * beats  # relevant, and more so than any other label (background: neither)
    best = np.sort(margin)[-min(top, margin.size):]
    crops = getattr(backend, "crops", None)  # the window is metric: the view itself, not the crop
    return SecondLook(label, float(best.mean()), True, int(near.size), labels[int(rel.sum(1).argmax())],
                      float(rel[0].max()), None if crops is None else crops.probability(view, point, label),
                      rule=evidence_rule(backend, label))


def evidence(score: float, look: SecondLook | dict | None, rule: str | None = None) -> float:
    """What a candidate is worth: its fused `score` and second `look` (a SecondLook or its JSON)
    combined by `rule` (EVIDENCE_RULES; None: the look's own, which its backend chose for the label,
    else EVIDENCE_RULE); without a look, the fused score."""
    if rule is None:
        rule = (look.get("rule") if isinstance(look, dict) else getattr(look, "rule", None)) or EVIDENCE_RULE
    if rule not in EVIDENCE_RULES:
        raise ValueError(f"unknown evidence rule {rule!r}; use one of {', '.join(EVIDENCE_RULES)}")
    if look is None:
        return float(score)
    margin, p = (look["score"], look.get("classifier")) if isinstance(look, dict) else (look.score, look.classifier)
    if p is None or rule == "relevancy":
        return float(min(score, margin))
    return float(p if rule == "classifier" else np.sqrt(max(margin, 0.0) * p))


def _per_object(table: dict, default: float, backend, label: str, what: str) -> float:
    """`label`'s threshold under `backend`: a backend object's own `thresholds[what]` when it carries
    them (learned weights calibrated by `bench verify --calibrate`), else `table`'s under its
    calibration (`calibrated_as`, else `name`, perception.relevancy.calibration) or under the name
    itself; a name not in the table: `default`."""
    name = backend if isinstance(backend, str) else calibration(backend)
    own = None if isinstance(backend, str) else (getattr(backend, "thresholds", None) or {}).get(what)
    t = table.get(name, default) if own is None else own
    if isinstance(t, dict):
        if label not in t:
            raise ValueError(f"no {what} threshold for {label!r} under {name!r}; "
                             f"rerun `hideseek bench verify` (have: {', '.join(sorted(t))})")
        return float(t[label])
    return float(t)


def evidence_rule(backend, label: str) -> str:
    """The evidence rule `label`'s thresholds under this backend were chosen for: the backend's own
    thresholds may name one per object (`evidence_rule`, written by `bench verify --calibrate`: the
    pretrained backend's enrolled objects), else EVIDENCE_RULE."""
    own = None if isinstance(backend, str) else (getattr(backend, "thresholds", None) or {}).get("evidence_rule")
    rule = (own or {}).get(label, EVIDENCE_RULE)
    if rule not in EVIDENCE_RULES:
        raise ValueError(f"unknown evidence rule {rule!r} for {label!r}; use one of {', '.join(EVIDENCE_RULES)}")
    return rule


def verify_threshold(backend, label: str) -> float:
    """The second-look threshold chosen for `label` under this backend (or the backend of this name)."""
    return _per_object(VERIFY_THRESHOLDS, DEFAULT_VERIFY_THRESHOLD, backend, label, "verification")


def detection_threshold(backend, label: str) -> float:
    """The fused relevancy a detection of `label` must reach under this backend (or the backend of this name)."""
    return _per_object(DETECTION_THRESHOLDS, DEFAULT_DETECTION_THRESHOLD, backend, label, "detection")


def detection_thresholds(backend, labels: Sequence[str]) -> dict[str, float]:
    """`detection_threshold` of each of `labels`: what `perception.pipeline.locate` takes."""
    return {lab: detection_threshold(backend, lab) for lab in labels}


def best_view(views: Sequence[View], point: Sequence[float]) -> View | None:
    """The view in which `point` projects nearest the image centre (None: in none of them)."""
    scored = [(d, i) for i, v in enumerate(views) if (d := projects_into(v, point)) is not None]
    return views[min(scored)[1]] if scored else None


__all__ = ["LOOK_MAGNIFICATION", "SecondLook", "rejection", "evidence", "EVIDENCE_RULES", "EVIDENCE_RULE", "crop_view", "projects_into",
           "second_look", "best_view", "evidence_rule", "verify_threshold", "VERIFY_THRESHOLDS", "MIN_VERIFY_THRESHOLD",
           "DETECTION_THRESHOLDS", "detection_threshold", "detection_thresholds"]
