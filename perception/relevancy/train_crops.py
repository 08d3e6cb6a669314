"""Training the crop classifier (`perception.relevancy.crops`) on views datasets.

Windows are cut from the views' RGB-D with their labels (the schema: policies/datasets/schema.py):
for every object with at least `min_pixels` pixels in a view, `per_object` windows centred on a
random pixel of it, the centre moved by N(0, `jitter_m`) (a fused detection is a few cm off the
object) and the window's size by +-15%; and `negatives` windows labelled NONE centred on pixels at
least `clear_m` from every object (half of them within 15 cm of one: the near misses). With
`recolour`, each object of a view is first shown in another hue and saturation with that chance
(`train.recolour_objects`), so that a colour alone does not name it. A share of
the kitchens (`val_every`-th layout) is held out to report per-class accuracy. Deterministic for a
seed on one thread count.

`arch` "pretrained" trains a `BackboneCropNet`: the windows are cut at its input size, the frozen
backbone's features of each (and of its mirror image: the one augmentation that survives
precomputing them) are computed once, and only the head is trained on them. `every` keeps every
N-th view of the files (the backbone's features cost about 20 ms a window on one core).
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Sequence

import cv2
import numpy as np
import torch
import torch.nn.functional as F

from perception.relevancy.crops import (BACKBONE_INPUT_PX, INPUT_PX, NONE, BackboneCropNet, CropNet, half_window_px,
                                        save_weights, window_at)
from perception.views_file import open_views


@dataclass
class CropTrainConfig:
    epochs: int = 8
    batch: int = 128
    lr: float = 2e-3
    weight_decay: float = 1e-4
    label_smoothing: float = 0.05
    per_object: int = 2
    negatives: int = 2
    min_pixels: int = 4
    jitter_m: float = 0.02
    clear_m: float = 0.06
    recolour: float = 0.0  # chance that an object of a view is cut in another hue and saturation (train.recolour_objects)
    val_every: int = 10  # layouts whose seed % val_every == 0 are held out for validation (0: none)
    seed: int = 0
    threads: int | None = None
    arch: str = "scratch"  # or "pretrained": a head on the frozen NanoDet backbone (BackboneCropNet)
    every: int = 1  # every N-th view of the files

    @property
    def input_px(self) -> int:
        return BACKBONE_INPUT_PX if self.arch == "pretrained" else INPUT_PX

    def __post_init__(self) -> None:
        if self.arch not in ("scratch", "pretrained"):
            raise ValueError(f"arch is scratch or pretrained, got {self.arch!r}")
        for k in ("epochs", "batch", "per_object", "min_pixels", "every"):
            if getattr(self, k) < 1:
                raise ValueError(f"{k} must be at least 1, got {getattr(self, k)}")
        if self.lr <= 0 or self.negatives < 0 or self.jitter_m < 0 or self.clear_m <= 0:
            raise ValueError("lr and clear_m must be positive; negatives and jitter_m not negative")
        if not 0 <= self.recolour <= 1:
            raise ValueError(f"recolour is a chance in [0, 1], got {self.recolour}")


def sample_windows(rgb: np.ndarray, depth: np.ndarray, label: np.ndarray, K: np.ndarray, objects: dict[int, int],
                   cfg: CropTrainConfig, rng: np.random.Generator) -> tuple[list[np.ndarray], list[int]]:
    """Windows of one view (`cfg.input_px` a side) and their class indices: `objects` maps a view
    label to a class index; NONE is the last class (len(objects))."""
    none = len(objects)
    valid = depth > 0
    obj = np.isin(label, list(objects))
    out, ys = [], []
    fx = float(K[0, 0])

    def add(v: int, u: int, z: float, cls: int, jitter: bool) -> None:
        du, dv = (rng.normal(0.0, cfg.jitter_m * fx / z, 2) if jitter else (0.0, 0.0))
        half = half_window_px(K, z) * rng.uniform(0.87, 1.15)
        out.append(window_at(rgb, depth, (u + du, v + dv), half, z, cfg.input_px).astype(np.float16))
        ys.append(cls)

    for lab, cls in objects.items():
        vs, us = np.nonzero((label == lab) & valid)
        if vs.size < cfg.min_pixels:
            continue
        for i in rng.choice(vs.size, cfg.per_object):
            add(int(vs[i]), int(us[i]), float(depth[vs[i], us[i]]), cls, True)
    if cfg.negatives:
        dist_px = np.minimum(cv2.distanceTransform((~obj).astype(np.uint8), cv2.DIST_L2, 3), 1e4)  # no object: far
        dist_m = dist_px * np.where(valid, depth, 0.0) / fx
        clear = valid & (dist_m >= cfg.clear_m)
        for pool in (clear & (dist_m < 0.15), clear):  # near misses, then anywhere
            vs, us = np.nonzero(pool)
            k = cfg.negatives // 2 if pool is not clear else cfg.negatives - cfg.negatives // 2
            for i in (rng.choice(vs.size, k) if vs.size else []):
                add(int(vs[i]), int(us[i]), float(depth[vs[i], us[i]]), none, False)
    return out, ys


def extract(paths: Sequence[str | Path], cfg: CropTrainConfig, progress=None) -> dict:
    """Windows of every view of the views files: x (N, S, S, 4) float16, y (N,), layout (N,), classes."""
    rng = np.random.default_rng(cfg.seed)
    colours = np.random.default_rng([cfg.seed, 1])  # its own stream: the windows are cut where they would be without it
    xs, ys, lay, classes = [], [], [], None
    for path in paths:
        path = Path(path)
        with open_views(path) as f:
            names = json.loads(f.attrs["class_names"])
            objs = json.loads(f.attrs["object_names"])
            if classes is None:
                classes = [*objs, NONE]
            elif classes[:-1] != objs:
                raise ValueError(f"{path}: object names {objs} differ from {classes[:-1]}")
            objects = {names.index(o): i for i, o in enumerate(objs)}
            n = f["rgb"].shape[0]
            step = 200 * cfg.every
            chunks = range(0, n, step)
            for s in (progress(chunks, desc=path.name) if progress else chunks):
                pick = slice(s, s + step, cfg.every)
                rgb, depth, label = f["rgb"][pick], f["depth"][pick], f["label"][pick]
                K, seeds = f["K"][pick], f["layout_seed"][pick]
                train = (seeds % cfg.val_every != 0) if cfg.val_every else np.ones(len(seeds), bool)
                if cfg.recolour > 0 and train.any():  # the same shapes in other colours (not the validation views)
                    from perception.relevancy.train import recolour_objects

                    rgb = rgb.copy()
                    rgb[train] = recolour_objects(rgb[train], label[train], list(objects), cfg.recolour, colours)
                for i in range(len(rgb)):
                    w, y = sample_windows(rgb[i], depth[i], label[i], K[i], objects, cfg, rng)
                    xs += w
                    ys += y
                    lay += [int(seeds[i])] * len(y)
    if not xs:
        raise ValueError("the views files hold no windows (no objects with valid depth)")
    return {"x": np.stack(xs), "y": np.asarray(ys, np.int64), "layout": np.asarray(lay), "classes": classes}


def _augment(x: torch.Tensor, g: torch.Generator) -> torch.Tensor:
    """Horizontal flips and brightness/contrast jitter of the RGB channels (depth untouched)."""
    flip = torch.rand(x.shape[0], generator=g) < 0.5
    x = torch.where(flip[:, None, None, None], x.flip(3), x)
    gain = 1.0 + 0.3 * (torch.rand(x.shape[0], 1, 1, 1, generator=g) - 0.5)
    bias = 0.3 * (torch.rand(x.shape[0], 1, 1, 1, generator=g) - 0.5)
    rgb = x[:, :3] * gain + bias
    return torch.cat([rgb, x[:, 3:]], dim=1)


@torch.inference_mode()
def predict(model: CropNet, x: np.ndarray, batch: int = 512) -> np.ndarray:
    """(N, S, S, 4) windows -> (N, C) probabilities."""
    model.eval()
    out = [torch.softmax(model(torch.from_numpy(x[i:i + batch].astype(np.float32)).permute(0, 3, 1, 2)), 1).numpy()
           for i in range(0, len(x), batch)]
    return np.concatenate(out) if out else np.zeros((0, len(model.classes)))


def per_class_accuracy(p: np.ndarray, y: np.ndarray, classes: Sequence[str]) -> dict:
    """Accuracy per true class, with the class it is most often mistaken for."""
    pred = p.argmax(1)
    out = {}
    for c, name in enumerate(classes):
        m = y == c
        if not m.any():
            continue
        wrong = pred[m][pred[m] != c]
        out[name] = {"n": int(m.sum()), "accuracy": round(float((pred[m] == c).mean()), 4),
                     "confused_with": classes[int(np.bincount(wrong).argmax())] if wrong.size else None}
    return out


def confusion(p: np.ndarray, y: np.ndarray, classes: Sequence[str]) -> dict[str, dict[str, int]]:
    """{true class: {predicted class: windows}} (scikit-learn's confusion matrix, zeros left out)."""
    from sklearn.metrics import confusion_matrix

    m = confusion_matrix(y, p.argmax(1), labels=range(len(classes)))
    return {classes[i]: {classes[j]: int(m[i, j]) for j in np.flatnonzero(m[i])} for i in range(len(classes)) if m[i].any()}


def evaluate(model: "CropNet | BackboneCropNet", data: Sequence[str | Path], cfg: CropTrainConfig | None = None,
             progress=None) -> dict:
    """The classifier on every window of views files it did not train on (cut as for training, at
    its input size, seed `cfg.seed`): accuracy, per-class accuracy and the confusion table."""
    cfg = replace(cfg or CropTrainConfig(), arch=model.config.get("arch", "scratch"))
    d = extract(list(data), cfg, progress)
    if list(d["classes"]) != list(model.classes):
        raise ValueError(f"the views' classes {d['classes']} differ from the classifier's {list(model.classes)}")
    p = predict(model, d["x"])
    return {"windows": int(len(d["y"])), "layouts": sorted({int(v) for v in d["layout"]}),
            "accuracy": round(float((p.argmax(1) == d["y"]).mean()), 4),
            "per_class": per_class_accuracy(p, d["y"], d["classes"]), "confusion": confusion(p, d["y"], d["classes"])}


def train(data: str | Path | Sequence[str | Path], out: str | Path, cfg: CropTrainConfig | None = None,
          plot: str | Path | None = None, progress=None) -> dict:
    """Extract windows from `data`, train a CropNet, write it to `out`; returns a summary."""
    cfg = cfg or CropTrainConfig()
    t0 = time.perf_counter()
    if cfg.threads is not None:
        torch.set_num_threads(int(cfg.threads))
    paths = [data] if isinstance(data, (str, Path)) else list(data)
    d = extract(paths, cfg, progress)
    val = (d["layout"] % cfg.val_every == 0) if cfg.val_every else np.zeros(len(d["y"]), bool)
    xtr, ytr = torch.from_numpy(d["x"][~val]), torch.from_numpy(d["y"][~val])
    t_extract = time.perf_counter() - t0
    torch.manual_seed(cfg.seed)
    g = torch.Generator().manual_seed(cfg.seed)
    if cfg.arch == "pretrained":  # the frozen backbone's features once (and the mirror images'); the head learns
        model = BackboneCropNet(d["classes"])
        net, trainable = model.head, model.head.parameters()
        ftr = torch.cat([_features(model, xtr, flip, progress) for flip in (False, True)])
        ytr = torch.cat([ytr, ytr])
        batch_of = lambda idx: ftr[idx]  # noqa: E731
    else:
        model = CropNet(d["classes"])
        net, trainable = model, model.parameters()
        batch_of = lambda idx: _augment(xtr[idx].float().permute(0, 3, 1, 2), g)  # noqa: E731
    t_features = time.perf_counter() - t0 - t_extract
    opt = torch.optim.AdamW(trainable, lr=cfg.lr, weight_decay=cfg.weight_decay)
    steps = cfg.epochs * math.ceil(len(ytr) / cfg.batch)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=cfg.lr, total_steps=steps, pct_start=0.1)
    losses = []
    epochs = range(cfg.epochs)
    for _ in (progress(epochs, desc="epochs") if progress else epochs):
        model.train()
        order = torch.randperm(len(ytr), generator=g)
        for i in range(0, len(order), cfg.batch):
            idx = order[i:i + cfg.batch]
            loss = F.cross_entropy(net(batch_of(idx)), ytr[idx], label_smoothing=cfg.label_smoothing)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            losses.append(loss.item())
    summary = {"windows": int(len(d["y"])), "train_windows": int(len(ytr)), "val_windows": int(val.sum()),
               "classes": d["classes"], "steps": steps, "final_loss": float(np.mean(losses[-50:])),
               "extract_minutes": round(t_extract / 60, 2), "features_minutes": round(t_features / 60, 2),
               "minutes": round((time.perf_counter() - t0) / 60, 2),
               "config": asdict(cfg), "data": [str(p) for p in paths]}
    if val.any():
        p = predict(model, d["x"][val])
        summary["val_accuracy"] = round(float((p.argmax(1) == d["y"][val]).mean()), 4)
        summary["val_per_class"] = per_class_accuracy(p, d["y"][val], d["classes"])
    save_weights(out, model, {k: summary[k] for k in ("windows", "steps", "config", "data")}
                 | {"val_accuracy": summary.get("val_accuracy")})
    if plot:
        from perception.relevancy.train import plot_losses

        plot_losses(losses, plot, ylabel="loss (cross entropy)")
    summary["out"] = str(out)
    return summary


@torch.inference_mode()
def _features(model: BackboneCropNet, x: torch.Tensor, flip: bool, progress=None, batch: int = 256) -> torch.Tensor:
    """The head's input for (N, S, S, 4) float16 windows (mirrored left-right with `flip`)."""
    chunks = range(0, len(x), batch)
    out = []
    for i in (progress(chunks, desc="backbone features" + (" (mirrored)" if flip else "")) if progress else chunks):
        w = x[i:i + batch].float().permute(0, 3, 1, 2)
        out.append(model.features(w.flip(3) if flip else w))
    return torch.cat(out)


def add_arguments(p) -> None:
    """The options of `hideseek train crops`, from CropTrainConfig's defaults."""
    d = CropTrainConfig()
    p.add_argument("--data", nargs="+", required=True, help="views HDF5 file(s) of `hideseek dataset views`")
    p.add_argument("--out", required=True, help="weights file to write")
    p.add_argument("--plot", default=None, help="loss plot (default: next to --out, .loss.png)")
    p.add_argument("--epochs", type=int, default=d.epochs, help=f"passes over the windows (default {d.epochs})")
    p.add_argument("--batch", type=int, default=d.batch, help=f"windows per step (default {d.batch})")
    p.add_argument("--lr", type=float, default=d.lr, help=f"peak learning rate, one-cycle schedule (default {d.lr:g})")
    p.add_argument("--per-object", type=int, default=d.per_object, help=f"windows per object per view (default {d.per_object})")
    p.add_argument("--negatives", type=int, default=d.negatives, help=f"NONE windows per view (default {d.negatives})")
    p.add_argument("--jitter", type=float, default=d.jitter_m, help=f"centre jitter, metres (default {d.jitter_m})")
    p.add_argument("--recolour", type=float, default=d.recolour,
                   help=f"chance that an object of a view is cut in another hue and saturation (default {d.recolour:g})")
    p.add_argument("--val-every", type=int, default=d.val_every,
                   help=f"hold out layouts with seed %% N == 0 for validation (default {d.val_every}; 0: none)")
    p.add_argument("--seed", type=int, default=d.seed)
    p.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's)")
    p.add_argument("--arch", choices=("scratch", "pretrained"), default=d.arch,
                   help="scratch (the default: a small network of its own) or pretrained (a head on the pretrained "
                        "backend's frozen NanoDet backbone, windows read at 96 px)")
    p.add_argument("--every", type=int, default=d.every, help=f"every N-th view of the files (default {d.every})")


def config_from_args(a) -> CropTrainConfig:
    return CropTrainConfig(epochs=a.epochs, batch=a.batch, lr=a.lr, per_object=a.per_object, negatives=a.negatives,
                           jitter_m=a.jitter, recolour=a.recolour, val_every=a.val_every, seed=a.seed, threads=a.threads,
                           arch=a.arch, every=a.every)


__all__ = ["CropTrainConfig", "confusion", "evaluate", "extract", "sample_windows", "train", "predict",
           "per_class_accuracy"]
