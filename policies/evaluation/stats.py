"""Statistics of closed-loop episodes: means with 95% bootstrap intervals over episodes clustered by
layout, and paired differences between policies.

Episodes of one kitchen are not independent (the same furniture, the same trained memory), so the
bootstrap resamples whole layouts with replacement and pools their episodes; with one layout it
falls back to resampling episodes. A paired difference compares two policies on the very same
episodes (layout, object, seed), which removes the variance the placements share.

An episode record (a dict) has at least: layout, object, seed, policy, found, correct, opened,
searched, sim_s, wall_s, skill_failures, truth_kind. `success` is found in the receptacle that
holds the target (`correct`); a find anywhere else is `wrong_found`.
"""
from __future__ import annotations

from typing import Callable, Iterable, Sequence

import numpy as np

N_BOOT = 2000
METRICS: dict[str, Callable[[dict], float]] = {
    "success_rate": lambda r: float(bool(r["found"]) and bool(r["correct"])),
    "wrong_found_rate": lambda r: float(bool(r["found"]) and not r["correct"]),
    "mean_opened": lambda r: float(r["opened"]),
    "mean_searched": lambda r: float(r["searched"]),
    "mean_sim_s": lambda r: float(r["sim_s"]),
    "mean_wall_s": lambda r: float(r["wall_s"]),
    "mean_skill_failures": lambda r: float(r["skill_failures"]),
}


def bootstrap_mean(values: Sequence[float], clusters: Sequence, n_boot: int = N_BOOT, seed: int = 0) -> dict:
    """{mean, ci95: [lo, hi], n} of `values`, the interval from resampling clusters (whole layouts)
    with replacement; one cluster: resampling values. Empty: mean None."""
    v = np.asarray(values, float)
    if v.size == 0:
        return {"mean": None, "ci95": [None, None], "n": 0}
    keys, idx = np.unique(np.asarray([str(c) for c in clusters]), return_inverse=True)
    rng = np.random.default_rng(seed)
    if len(keys) > 1:
        sums = np.bincount(idx, weights=v, minlength=len(keys))
        counts = np.bincount(idx, minlength=len(keys)).astype(float)
        pick = rng.integers(0, len(keys), size=(n_boot, len(keys)))
        boots = sums[pick].sum(axis=1) / counts[pick].sum(axis=1)
    else:
        boots = v[rng.integers(0, v.size, size=(n_boot, v.size))].mean(axis=1)
    lo, hi = np.percentile(boots, [2.5, 97.5])
    return {"mean": float(v.mean()), "ci95": [float(lo), float(hi)], "n": int(v.size)}


def summarise(rows: Sequence[dict], seed: int = 0) -> dict:
    """Every metric of METRICS over `rows` (one policy's episodes), each {mean, ci95, n}."""
    clusters = [r["layout"] for r in rows]
    out = {name: bootstrap_mean([f(r) for r in rows], clusters, seed=seed) for name, f in METRICS.items()}
    out["episodes"] = len(rows)
    out["skill_failures"] = int(sum(r["skill_failures"] for r in rows))
    return out


def episode_key(r: dict) -> tuple:
    """(layout, object, seed), and the day after training where a dynamic scenario gives one."""
    return (r["layout"], r["object"], r["seed"]) + ((r["day"],) if r.get("day") is not None else ())


def bootstrap_ratio(num: Sequence[float], den: Sequence[float], clusters: Sequence, n_boot: int = N_BOOT,
                    seed: int = 0) -> dict:
    """{mean, ci95, n} of sum(num) / sum(den) over paired values (a policy's simulated seconds over
    another's on the same episodes), the interval from resampling whole clusters (layouts) with
    replacement, as `bootstrap_mean`. Empty, or a zero denominator: mean None."""
    a, b = np.asarray(num, float), np.asarray(den, float)
    if a.size == 0 or b.sum() <= 0:
        return {"mean": None, "ci95": [None, None], "n": int(a.size)}
    keys, idx = np.unique(np.asarray([str(c) for c in clusters]), return_inverse=True)
    rng = np.random.default_rng(seed)
    if len(keys) > 1:
        sa, sb = np.bincount(idx, weights=a, minlength=len(keys)), np.bincount(idx, weights=b, minlength=len(keys))
        pick = rng.integers(0, len(keys), size=(n_boot, len(keys)))
        num_b, den_b = sa[pick].sum(axis=1), sb[pick].sum(axis=1)
    else:
        pick = rng.integers(0, a.size, size=(n_boot, a.size))
        num_b, den_b = a[pick].sum(axis=1), b[pick].sum(axis=1)
    ok = den_b > 0
    lo, hi = np.percentile(num_b[ok] / den_b[ok], [2.5, 97.5])
    return {"mean": float(a.sum() / b.sum()), "ci95": [float(lo), float(hi)], "n": int(a.size)}


def paired(rows: Sequence[dict], a: str, b: str,
           metrics: Iterable[str] = ("mean_opened", "success_rate", "mean_sim_s"), seed: int = 0) -> dict:
    """a − b on the episodes both policies ran (matched by layout, object, seed, day), per metric
    {mean, ci95, n} with the layout-clustered bootstrap; and `sim_s_ratio`, a's simulated seconds over
    b's on those episodes (sum over sum, the same bootstrap)."""
    by = {p: {episode_key(r): r for r in rows if r["policy"] == p} for p in (a, b)}
    common = sorted(set(by[a]) & set(by[b]), key=str)
    out = {}
    for m in metrics:
        f = METRICS[m]
        out[m] = bootstrap_mean([f(by[a][k]) - f(by[b][k]) for k in common], [k[0] for k in common], seed=seed)
    out["sim_s_ratio"] = bootstrap_ratio([float(by[a][k]["sim_s"]) for k in common],
                                         [float(by[b][k]["sim_s"]) for k in common], [k[0] for k in common], seed=seed)
    out["episodes"] = len(common)
    return out


def grouped(rows: Sequence[dict], key: str, policies: Sequence[str],
            metrics: Iterable[str] = ("success_rate", "mean_opened"), seed: int = 0) -> dict:
    """Per value of `key` (e.g. object, truth_kind), per policy: the metrics with intervals."""
    metrics = list(metrics)
    out: dict = {}
    for value in sorted({str(r[key]) for r in rows}):
        out[value] = {}
        for p in policies:
            sel = [r for r in rows if str(r[key]) == value and r["policy"] == p]
            if sel:
                out[value][p] = {m: bootstrap_mean([METRICS[m](r) for r in sel], [r["layout"] for r in sel], seed=seed)
                                 for m in metrics} | {"episodes": len(sel)}
    return out


def efficiency(rows: Sequence[dict], policies: Sequence[str], budgets: int = 21, seed: int = 0) -> dict:
    """Success as a function of the time spent: per policy, the share of episodes found in the right
    receptacle within each budget of simulated seconds (`budgets` of them, evenly from 0 to the
    longest search of any policy, the horizon H, so policies share one axis), and the area under that
    curve over H, in [0, 1]. The area of a step curve is the mean over episodes of success x (1 - t/H),
    so its interval is the layout bootstrap of those values (MoMa-LLM reports such curves)."""
    done = [r for r in rows if not r.get("skipped") and r["policy"] in policies]
    if not done:
        return {}
    horizon = max(float(r["sim_s"]) for r in done)
    grid = np.linspace(0.0, horizon, budgets)
    out: dict = {"horizon_s": horizon, "budgets_s": [float(b) for b in grid], "policies": {}}
    for p in policies:
        sel = [r for r in done if r["policy"] == p]
        if not sel:
            continue
        t = np.array([float(r["sim_s"]) for r in sel])
        ok = np.array([METRICS["success_rate"](r) for r in sel]) > 0
        area = ok * np.clip(1.0 - t / horizon, 0.0, 1.0) if horizon > 0 else ok.astype(float)
        out["policies"][p] = {"success_within": [float(np.mean(ok & (t <= b))) for b in grid],
                              "auc": bootstrap_mean(area, [r["layout"] for r in sel], seed=seed)}
    return out


def report(rows: Sequence[dict], policies: Sequence[str], pairs: Sequence[tuple[str, str]] = (),
           seed: int = 0) -> dict:
    """The whole statistics block of a suite's summary: policies, paired, by_object, by_kind."""
    done = [r for r in rows if not r.get("skipped")]
    skipped = {p: sum(1 for r in rows if r.get("skipped") and r["policy"] == p) for p in policies}
    return {
        "policies": {p: summarise([r for r in done if r["policy"] == p], seed) | {"skipped": skipped[p]}
                     for p in policies},
        "paired": {f"{a}-{b}": paired(done, a, b, seed=seed) for a, b in pairs if a in policies and b in policies},
        "by_object": grouped(done, "object", policies, seed=seed),
        "by_kind": grouped(done, "truth_kind", policies, seed=seed),
        "efficiency": efficiency(done, policies, seed=seed),
        "skipped": sum(1 for r in rows if r.get("skipped")),
    }
