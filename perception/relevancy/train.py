"""Training the `learned` relevancy model on views datasets (the schema: policies/datasets/schema.py).

Each step takes a batch of views with random scale (0.8-1.25), crop, flip and brightness jitter
(and, with `recolour`, objects in other colours: `recolour_objects`);
for every labelled class one of its training phrasings (perception.relevancy.phrases.TRAIN) is
drawn, plus a few distractor phrases naming nothing present. The loss is per-pixel binary cross
entropy against the class masks (area-averaged to the model's stride-2 output) plus a soft Dice
term on the classes present. Deterministic for a seed and a step count on one thread count.
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Sequence

import numpy as np
import torch
import torch.nn.functional as F

from perception.relevancy import phrases as P
from perception.relevancy.learned import build_network, normalise_images, save_weights, trained_vocabulary
from perception.relevancy.train_config import TrainConfig
from perception.text import TextEncoder
from perception.views_file import open_views



def load_views(paths: str | Path | Sequence[str | Path]) -> tuple[np.ndarray, np.ndarray, list[str], np.ndarray]:
    """rgb (N,H,W,3) uint8, label (N,H,W) uint8, class names, layout seeds from views HDF5 file(s)
    (training needs no depth). Several files are concatenated; they must share the class names and
    the image size."""
    parts = []
    for path in [paths] if isinstance(paths, (str, Path)) else list(paths):
        with open_views(path) as f:
            parts.append((f["rgb"][:], f["label"][:], json.loads(f.attrs["class_names"]), f["layout_seed"][:], path))
    if not parts:
        raise ValueError("no views dataset given")
    names = parts[0][2]
    for rgb, _, n, _, path in parts[1:]:
        if n != names or rgb.shape[1:] != parts[0][0].shape[1:]:
            raise ValueError(f"{path}: class names or image size differ from {parts[0][4]}")
    if len(parts) == 1:
        return parts[0][0], parts[0][1], names, parts[0][3]
    return (np.concatenate([q[0] for q in parts]), np.concatenate([q[1] for q in parts]), names,
            np.concatenate([q[3] for q in parts]))


# RGB -> YIQ: Y is the luma, I and Q the chroma plane a hue turns in
_YIQ = np.array([[0.299, 0.587, 0.114], [0.596, -0.274, -0.322], [0.211, -0.523, 0.312]])


def recolour_objects(rgb: np.ndarray, label: np.ndarray, object_ids: Sequence[int], chance: float,
                     rng: np.random.Generator) -> np.ndarray:
    """Each object of each view (label in `object_ids`), with probability `chance`, in another colour:
    its pixels' hue turned by a random angle and their saturation scaled by 0.4-1.6, the luma kept (a
    rotation about the grey axis in YIQ). The shape stays, the colour changes: a model trained so
    must know an apple by more than its red. rgb (B, H, W, 3) uint8, label (B, H, W); a new array."""
    if chance <= 0:
        return rgb
    out = rgb.copy()
    inv = np.linalg.inv(_YIQ)
    for b in range(len(rgb)):
        for c in np.intersect1d(np.unique(label[b]), object_ids):
            if rng.random() >= chance:
                continue
            a, sat = rng.uniform(-np.pi, np.pi), rng.uniform(0.4, 1.6)
            turn = np.array([[1, 0, 0], [0, sat * np.cos(a), -sat * np.sin(a)], [0, sat * np.sin(a), sat * np.cos(a)]])
            m = label[b] == c
            out[b][m] = np.clip(rgb[b][m].astype(np.float64) @ (inv @ turn @ _YIQ).T, 0, 255).astype(np.uint8)
    return out


def _augment(rgb: torch.Tensor, onehot: torch.Tensor, crop: tuple[int, int], g: torch.Generator,
             scale: tuple[float, float] = (0.8, 1.25), objects: torch.Tensor | None = None,
             object_crop: float = 0.0):
    """Random scale, crop, flip and brightness on a batch: rgb (B,3,H,W) float, onehot (B,C,H,W).

    objects: (C,) bool, the channels that are objects; with probability `object_crop` a view's crop
    is centred (with jitter) on a random pixel of one of them, so small objects are seen often.
    """
    B, _, H, W = rgb.shape
    s = float(torch.empty(1).uniform_(scale[0], scale[1], generator=g))
    # the window of the view that becomes the crop (cut first, then resize: cheaper than resizing the view)
    wh, ww = min(H, round(crop[0] / s)), min(W, round(crop[1] / s))
    ys = torch.randint(0, H - wh + 1, (B,), generator=g)
    xs = torch.randint(0, W - ww + 1, (B,), generator=g)
    centre = torch.rand(B, generator=g) < object_crop
    if objects is not None and objects.any() and centre.any():
        obj = onehot[:, objects].amax(1) > 0.5  # (B, H, W)
        for b in torch.nonzero(centre).flatten().tolist():
            pts = torch.nonzero(obj[b])
            if len(pts) == 0:
                continue
            cy, cx = pts[int(torch.randint(0, len(pts), (1,), generator=g))].tolist()
            jy, jx = (torch.rand(2, generator=g) - 0.5).tolist()
            ys[b] = int(min(max(cy - wh // 2 + jy * wh * 0.6, 0), H - wh))
            xs[b] = int(min(max(cx - ww // 2 + jx * ww * 0.6, 0), W - ww))
    win = list(zip(ys.tolist(), xs.tolist()))
    rgb = torch.stack([rgb[b, :, y:y + wh, x:x + ww] for b, (y, x) in enumerate(win)])
    onehot = torch.stack([onehot[b, :, y:y + wh, x:x + ww] for b, (y, x) in enumerate(win)])
    if (wh, ww) != tuple(crop):
        rgb = F.interpolate(rgb, size=crop, mode="bilinear", align_corners=False)
        onehot = F.interpolate(onehot, size=crop, mode="bilinear", align_corners=False)
    flip = torch.rand(B, generator=g) < 0.5
    rgb = torch.where(flip.view(B, 1, 1, 1), rgb.flip(-1), rgb)
    onehot = torch.where(flip.view(B, 1, 1, 1), onehot.flip(-1), onehot)
    gain = torch.empty(B, 1, 1, 1).uniform_(0.75, 1.25, generator=g) * torch.empty(B, 3, 1, 1).uniform_(0.95, 1.05, generator=g)
    rgb = rgb * gain + torch.empty(B, 1, 1, 1).uniform_(-0.15, 0.15, generator=g)
    return rgb, onehot


def train(data: str | Path, out: str | Path, cfg: TrainConfig | None = None, plot: str | Path | None = None,
          progress: bool = True) -> dict:
    """Train on the views at `data`, write weights to `out` (and a loss plot); returns a summary."""
    from tqdm import tqdm

    cfg = cfg or TrainConfig()
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    g = torch.Generator().manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    rgb_all, lab_all, names, seeds = load_views(data)
    classes = [n for n in names[1:] if n in P.TRAIN]
    class_idx = torch.tensor([names.index(c) for c in classes])
    N = len(rgb_all)
    if N < cfg.batch:
        raise ValueError(f"a batch of {cfg.batch} views needs at least that many; the dataset has {N} (lower --batch)")
    text = TextEncoder()
    vocab = trained_vocabulary(classes)
    text.encode(vocab)
    table = {p: torch.from_numpy(text.cache[p]) for p in vocab}
    init_meta = None
    if cfg.init:
        from perception.relevancy.learned import load_weights

        model, _, init_meta = load_weights(cfg.init)
    else:
        model = build_network(cfg.network())
    model.train()
    freq = torch.from_numpy(np.bincount(lab_all.ravel(), minlength=len(names)).astype(np.float64))
    freq = (freq / freq.sum())[class_idx].float().clamp_min(1e-7)
    pos_w = cfg.pos_weight * ((cfg.balance_ref / freq) ** cfg.class_balance).clamp(1.0, cfg.balance_max)
    pos_w = torch.cat([pos_w, torch.full((cfg.distractors,), cfg.pos_weight)]).view(1, -1, 1, 1)
    # object crops and recolouring are for the 13 objects: the clutter's larger categories (a laptop,
    # a cutting board) would otherwise take most crop centres from the keys and the fork
    objects = torch.tensor([c in P.OBJECTS for c in classes])
    object_ids = [names.index(c) for c in classes if c in P.OBJECTS]
    # a pretrained backbone learns at backbone_lr times the rate of the rest (PretrainedRelevancyNet)
    groups = model.trainable_groups(cfg.backbone_lr) if hasattr(model, "trainable_groups") else \
        [{"params": list(model.parameters()), "lr_scale": 1.0}]
    opt = torch.optim.AdamW(groups, lr=cfg.lr, weight_decay=cfg.weight_decay)

    def lr_at(step: int) -> float:
        if step < cfg.warmup:
            return cfg.lr * (step + 1) / cfg.warmup
        return cfg.lr * 0.5 * (1 + math.cos(math.pi * (step - cfg.warmup) / max(1, cfg.steps - cfg.warmup)))

    losses: list[float] = []
    stopped = None
    t0 = time.time()
    bar = tqdm(range(cfg.steps), desc="train relevancy", unit="step", disable=not progress)
    for step in bar:
        idx = rng.choice(N, size=cfg.batch, replace=False)
        x = normalise_images(torch.from_numpy(recolour_objects(rgb_all[idx], lab_all[idx], object_ids, cfg.recolour, rng)))
        lab = torch.from_numpy(lab_all[idx]).long()
        onehot = (lab[:, None] == class_idx.view(1, -1, 1, 1)).float()
        x, onehot = _augment(x, onehot, cfg.crop, g, cfg.scale, objects, cfg.object_crop)
        target = F.avg_pool2d(onehot, model.stride)  # soft targets at the model's output stride
        phr = [P.TRAIN[c][int(rng.integers(len(P.TRAIN[c])))] for c in classes]
        phr += list(rng.choice(P.DISTRACTORS, size=cfg.distractors, replace=False))
        t = torch.stack([table[p] for p in phr])
        if cfg.text_noise > 0:
            t = F.normalize(t + cfg.text_noise * torch.randn(t.shape, generator=g), dim=-1)
        target = torch.cat([target, target.new_zeros(target.shape[0], cfg.distractors, *target.shape[2:])], 1)
        for grp in opt.param_groups:
            grp["lr"] = lr_at(step) * grp["lr_scale"]
        logits = model.logits(x, t)
        bce = F.binary_cross_entropy_with_logits(logits, target, pos_weight=pos_w)
        prob = torch.sigmoid(logits)
        inter = (prob * target).sum((2, 3))
        denom = prob.sum((2, 3)) + target.sum((2, 3))
        present = target.sum((2, 3)) > 1.0
        dice = (1 - (2 * inter + 1) / (denom + 1))[present].mean() if present.any() else logits.new_zeros(())
        loss = bce + cfg.dice_weight * dice
        if cfg.ce_weight > 0:
            labelled = target.sum(1) > 0.5  # pixels of some class (not "other", not a crop's border blur)
            if labelled.any():
                logp = F.log_softmax(logits, dim=1)
                ce = -(target * logp).sum(1)[labelled].mean()
                loss = loss + cfg.ce_weight * ce
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        losses.append(loss.item())
        if cfg.checkpoint_every and step and step % cfg.checkpoint_every == 0:
            save_weights(Path(out).with_suffix(".ckpt.pt"), model, {}, {"step": step})
        if (cfg.max_minutes and (time.time() - t0) / 60 > cfg.max_minutes) or (cfg.stop_at and step + 1 >= cfg.stop_at):
            stopped = step + 1
            break
        if step % 10 == 0:
            bar.set_postfix(loss=f"{np.mean(losses[-50:]):.4f}", lr=f"{lr_at(step):.1e}")
    minutes = (time.time() - t0) / 60
    model.eval()
    text.encode(P.all_phrases())
    meta = {"train_layout_seeds": [int(seeds.min()), int(seeds.max())], "views": int(N), "classes": classes,
            "config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in cfg.__dict__.items()},
            "minutes": minutes, "final_loss": float(np.mean(losses[-100:])),
            "input_size": [int(rgb_all.shape[2]), int(rgb_all.shape[1])],  # the views' (w, h), not the inference size
            "steps_done": len(losses), "stopped_early_at": stopped, "vocabulary": vocab,
            "pos_weight_per_class": {c: round(float(w), 2) for c, w in zip(classes, pos_w.flatten())},
            "init_meta": init_meta}
    save_weights(out, model, text.cache, meta)
    if plot:
        plot_losses(losses, plot)
    return {"weights": str(out), "plot": str(plot) if plot else None, "steps": cfg.steps, "steps_done": len(losses),
            "stopped_early_at": stopped, "minutes": minutes,
            "final_loss": meta["final_loss"], "views": int(N)}


def plot_losses(losses: list[float], path: str | Path, ylabel: str = "loss (BCE + 0.5 Dice)") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    y = np.asarray(losses)
    k = max(1, len(y) // 100)
    smooth = np.convolve(y, np.ones(k) / k, mode="valid")
    fig, ax = plt.subplots(figsize=(5, 3), dpi=100)
    ax.plot(y, alpha=0.25, lw=0.6, label="step")
    ax.plot(np.arange(len(smooth)) + k // 2, smooth, lw=1.5, label=f"mean of {k}")
    ax.set_xlabel("step")
    ax.set_ylabel(ylabel)
    ax.set_yscale("log")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """`python -m perception.relevancy.train`: the same as `hideseek train relevancy`."""
    import argparse

    from perception.relevancy.train_config import add_arguments, config_from_args

    p = argparse.ArgumentParser(description=main.__doc__)
    add_arguments(p)
    a = p.parse_args(argv)
    print(json.dumps(train(a.data, a.out, config_from_args(a), plot=a.plot or str(Path(a.out).with_suffix(".loss.png"))), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
