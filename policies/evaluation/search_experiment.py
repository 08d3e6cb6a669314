"""The seed paper's abstract search experiment, no physics, and what beats it.

An object is placed by habit: one of a few cluster centres, chosen by the habit's weights, plus
Gaussian noise. A location model is fitted to `n` training placements; each policy then searches
the known places (boxes at the cluster centres, like receptacles in a map) for each of 100,000
test placements. A check at a place succeeds when the object lies within `radius` of the place's
point. Reported per (distribution, policy, training size), over seeded repeats: first-try
success, the expected number of places checked until found, and the expected travel distance.

All placements are handled at once: a policy's check order only depends on the belief and the
random draws (every check before the last one misses), so `SearchPolicy.plan` gives one order
per placement and the rest is array indexing.
"""
from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from memory.belief import Belief
from memory.boxes import Box
from memory.gmm import LocationGMM
from policies.robot.search import POLICY_NAMES, CostModel, make_policy

# The seed code's cluster centres (AI2-THOR coordinates, y up) and its two distributions.
DEFAULT_CENTERS = ((1.2, 1.87, -1.4), (0.8, 1.87, -1.4), (0.3, 1.67, -1.7))
DISTRIBUTIONS = {"one": (0.7, 0.2, 0.1), "two": (1 / 3, 1 / 3, 1 / 3)}
DEFAULT_SIZES = (1, 2, 5, 10, 20, 50, 100, 200, 500)


@dataclass(frozen=True)
class Cluster:
    center: tuple[float, float, float]
    weight: float
    std: float | tuple[float, float, float]


@dataclass(frozen=True)
class Habit:
    """Where an object tends to be put: weighted clusters with Gaussian placement noise."""

    name: str
    clusters: tuple[Cluster, ...]

    def __post_init__(self) -> None:
        if not self.clusters:
            raise ValueError(f"habit {self.name!r} has no clusters")
        w = self.weights_raw
        if np.any(w < 0) or w.sum() <= 0:
            raise ValueError(f"habit {self.name!r}: cluster weights must be >= 0 and not all zero")
        c = self.centers
        if len(c) > 1:
            d = np.linalg.norm(c[:, None] - c[None], axis=-1)[np.triu_indices(len(c), 1)]
            if d.min() <= 0:
                raise ValueError(f"habit {self.name!r}: cluster centres must be distinct")

    @property
    def centers(self) -> np.ndarray:
        return np.array([c.center for c in self.clusters], dtype=float)

    @property
    def weights_raw(self) -> np.ndarray:
        return np.array([c.weight for c in self.clusters], dtype=float)

    @property
    def weights(self) -> np.ndarray:
        return self.weights_raw / self.weights_raw.sum()

    @property
    def stds(self) -> np.ndarray:
        return np.array([np.broadcast_to(np.asarray(c.std, float), (3,)) for c in self.clusters])

    def sample(self, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """n placements (n, 3) and the cluster each came from (n,)."""
        lab = rng.choice(len(self.clusters), size=n, p=self.weights)
        return self.centers[lab] + rng.standard_normal((n, 3)) * self.stds[lab], lab

    def places(self, half_extent: float | None = None, radius: float = 0.3) -> list[Box]:
        """The known places: a cube at each centre, half extent min(radius, half the distance to
        the nearest other centre) unless given, so that neighbouring places do not overlap."""
        c = self.centers
        if half_extent is None:
            if len(c) > 1:
                d = np.linalg.norm(c[:, None] - c[None], axis=-1)
                np.fill_diagonal(d, np.inf)
                half_extent = min(radius, 0.5 * float(d.min()))
            else:
                half_extent = radius
        return [Box(f"place_{i}", c[i], np.full(3, half_extent), kind="cluster") for i in range(len(c))]


def default_habits(centers: Sequence[Sequence[float]] = DEFAULT_CENTERS, std: float = 0.05
                   ) -> list[Habit]:
    if len(centers) != 3:
        raise ValueError(f"distributions one and two are over three centres, got {len(centers)}")
    return [Habit(name, tuple(Cluster(tuple(map(float, c)), w, std) for c, w in zip(centers, ws)))
            for name, ws in DISTRIBUTIONS.items()]


def load_habit(path: str | Path, default_std: float = 0.05) -> Habit:
    """A habit from JSON: {"clusters": [{"center": [x, y, z], "weight": w, "std": s}, ...]}."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"habit file not found: {p}")
    try:
        data = json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"habit file {p} is not valid JSON: {exc}") from None
    clusters = data.get("clusters") if isinstance(data, dict) else None
    if not isinstance(clusters, list) or not clusters:
        raise ValueError(f"habit file {p}: needs a non-empty list under \"clusters\"")
    out = []
    for i, c in enumerate(clusters):
        if not isinstance(c, dict) or "center" not in c:
            raise ValueError(f"habit file {p}: cluster {i} needs a \"center\": [x, y, z]")
        center = np.asarray(c["center"], dtype=float).reshape(-1)
        if center.shape != (3,) or not np.all(np.isfinite(center)):
            raise ValueError(f"habit file {p}: cluster {i} centre must be 3 finite numbers")
        std = np.asarray(c.get("std", default_std), dtype=float).reshape(-1)
        if std.size not in (1, 3) or np.any(std < 0) or not np.all(np.isfinite(std)):
            raise ValueError(f"habit file {p}: cluster {i} std must be one or three numbers >= 0")
        weight = float(c.get("weight", 1.0))
        out.append(Cluster(tuple(center), weight, float(std[0]) if std.size == 1 else tuple(std)))
    return Habit(str(data.get("name", p.stem)), tuple(out))


@dataclass
class SearchConfig:
    sizes: tuple[int, ...] = DEFAULT_SIZES
    policies: tuple[str, ...] = POLICY_NAMES
    test_size: int = 100_000
    repeats: int = 10
    radius: float = 0.3
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    speed: float = 0.5
    open_time: float = 2.0
    model: str = "bic"  # "bic" (the paper's), "receptacles" (BIC plus receptacle start), "dirichlet"
    max_components: int = 6
    n_init: int = 2
    prior_weight: float = 0.05
    belief_samples: int = 20_000
    place_half_extent: float | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        bad = [p for p in self.policies if p not in POLICY_NAMES]
        if bad:
            raise ValueError(f"unknown policies {bad}; choose from {', '.join(POLICY_NAMES)}")
        if not self.policies:
            raise ValueError("no policies to evaluate")
        if any(int(s) < 0 for s in self.sizes) or not self.sizes:
            raise ValueError("training sizes must be non-negative integers")
        if self.test_size < 1 or self.repeats < 1:
            raise ValueError("test size and repeats must be at least 1")
        if self.radius <= 0:
            raise ValueError("radius must be positive")
        if self.model not in ("bic", "receptacles", "dirichlet"):
            raise ValueError(f"unknown model {self.model!r}; use bic, receptacles or dirichlet")


def score_orders(order: np.ndarray, hit: np.ndarray, points: np.ndarray, start: np.ndarray
                 ) -> dict[str, np.ndarray]:
    """Per-placement outcomes of searching places in `order` (T or 1, m) when `hit` (T, m) says
    which places would find each placement: first-try success, checks made, metres travelled
    (start -> first place -> ... -> the place where it was found, or all of them)."""
    T, m = hit.shape
    shared = order.shape[0] == 1  # one order for every placement: path lengths computed once
    h = np.take_along_axis(hit, np.broadcast_to(order, (T, order.shape[1])), axis=1)
    found = h.any(axis=1)
    k = np.where(found, np.argmax(h, axis=1), order.shape[1] - 1)
    pts = points[order]  # (T or 1, m, 3)
    prev = np.concatenate([np.broadcast_to(start, (pts.shape[0], 1, 3)), pts[:, :-1]], axis=1)
    cum = np.cumsum(np.linalg.norm(pts - prev, axis=-1), axis=1)
    dist = cum[0, k] if shared else cum[np.arange(T), k]
    return {"first": h[:, 0], "checks": k + 1, "distance": dist, "found": found}


def expected_outcomes(orders: np.ndarray, probs: np.ndarray, hit: np.ndarray, points: np.ndarray,
                      start: np.ndarray) -> dict[str, float]:
    """Means over placements and over the policy's own randomness, computed exactly from the
    law of its check orders (K, m) with probabilities (K,): placements only matter through which
    places would find them (their hit pattern), so they are counted per distinct pattern.
    Equals the mean of `score_orders` over placements with orders drawn from that law."""
    T, m = hit.shape
    if m > 62:
        raise ValueError("more than 62 places: use score_orders on sampled plans")
    packed = hit.astype(np.int64) @ (np.int64(1) << np.arange(m, dtype=np.int64))
    patterns, counts = np.unique(packed, return_counts=True)
    bits = (patterns[:, None] >> np.arange(m)) & 1  # (U, m)
    freq = counts / T
    h = bits[:, orders].astype(bool)  # (U, K, m)
    found = h.any(axis=2)
    k = np.where(found, np.argmax(h, axis=2), orders.shape[1] - 1)  # (U, K)
    pts = points[orders]  # (K, m, 3)
    prev = np.concatenate([np.broadcast_to(start, (len(orders), 1, 3)), pts[:, :-1]], axis=1)
    cum = np.cumsum(np.linalg.norm(pts - prev, axis=-1), axis=1)  # (K, m)
    dist = np.take_along_axis(cum[None].repeat(len(bits), 0), k[..., None], axis=2)[..., 0]
    w = freq[:, None] * np.asarray(probs)[None, :]  # (U, K) joint weight
    return {"first": float(np.sum(w * h[:, :, 0])), "checks": float(np.sum(w * (k + 1))),
            "distance": float(np.sum(w * dist)), "found": float(np.sum(w * found))}


def _fit_model(cfg: SearchConfig, X: np.ndarray, places: list[Box], seed: int) -> LocationGMM:
    gmm = LocationGMM(cfg.max_components, method="dirichlet" if cfg.model == "dirichlet" else "bic",
                      n_init=cfg.n_init, random_state=seed)
    return gmm.fit(X, receptacles=places if cfg.model == "receptacles" else None)


def run_trial(habit: Habit, n_train: int, cfg: SearchConfig, rng: np.random.Generator,
              places: list[Box] | None = None) -> tuple[dict[str, dict[str, float]], dict[str, Any]]:
    """One repeat at one training size: fit, build the belief, score every policy on the same
    test placements. Returns per-policy means and what the plots need (train set, model)."""
    places = places if places is not None else habit.places(cfg.place_half_extent, cfg.radius)
    ids = [p.id for p in places]
    X, _ = habit.sample(n_train, rng)
    t0 = time.perf_counter()
    gmm = _fit_model(cfg, X, places, int(rng.integers(2**31)))
    fit_s = time.perf_counter() - t0
    belief = Belief.from_gmm(gmm, places, prior_weight=cfg.prior_weight,
                             n_samples=cfg.belief_samples, rng=rng)
    truth = Belief(ids, habit.weights)
    Y, _ = habit.sample(cfg.test_size, rng)
    pts = np.array([p.center for p in places])
    hit = np.linalg.norm(Y[:, None, :] - pts[None], axis=-1) <= cfg.radius
    start = np.asarray(cfg.start, float)
    cost = CostModel(cfg.speed, cfg.open_time)
    out: dict[str, dict[str, float]] = {}
    for name in cfg.policies:
        pol = make_policy(name, places, cost=cost, truth=truth)
        orders, probs = pol.order_distribution(belief, start, rng=rng)
        r = expected_outcomes(orders, probs, hit, pts, start)
        if name == "gmm-sample" and not gmm.is_empty:
            # The paper's literal protocol: the guess is the drawn point itself, not a place.
            guess = gmm.sample(cfg.test_size, rng)
            r["first_point"] = float(np.mean(np.linalg.norm(guess - Y, axis=1) <= cfg.radius))
        out[name] = r
    extra = {"X": X, "gmm": gmm, "fit_s": fit_s, "belief": belief.as_dict()}
    return out, extra


def _ci95(v: np.ndarray) -> list[float]:
    if len(v) < 2:
        return [float(v.mean())] * 2
    from scipy.stats import t

    half = float(t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / np.sqrt(len(v)))
    return [float(v.mean() - half), float(v.mean() + half)]


def run_sweep(habits: Sequence[Habit], cfg: SearchConfig, *, keep_size: int | None = 100,
              progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Every habit x training size x repeat; summary in the JSON layout of issue 5. Each trial
    has its own seed (cfg.seed, habit, size, repeat), so results do not depend on what else ran."""
    t_start = time.perf_counter()
    results, kept, fit_times = [], {}, {}
    for hi, habit in enumerate(habits):
        places = habit.places(cfg.place_half_extent, cfg.radius)
        for size in cfg.sizes:
            per: dict[str, list[dict[str, float]]] = {p: [] for p in cfg.policies}
            ncomp = []
            for rep in range(cfg.repeats):
                rng = np.random.default_rng([cfg.seed, hi, int(size), rep])
                trial, extra = run_trial(habit, int(size), cfg, rng, places)
                for p, r in trial.items():
                    per[p].append(r)
                ncomp.append(extra["gmm"].n_components_)
                fit_times.setdefault(int(size), []).append(extra["fit_s"])
                if rep == 0 and keep_size is not None and int(size) == keep_size:
                    kept[habit.name] = extra
            for p in cfg.policies:
                first = np.array([r["first"] for r in per[p]])
                checks = np.array([r["checks"] for r in per[p]])
                row = {
                    "distribution": habit.name, "policy": p, "train_size": int(size),
                    "first_try_success": {"mean": float(first.mean()), "ci95": _ci95(first)},
                    "expected_checks": float(checks.mean()),
                    "expected_checks_ci95": _ci95(checks),
                    "expected_distance": float(np.mean([r["distance"] for r in per[p]])),
                    "found_rate": float(np.mean([r["found"] for r in per[p]])),
                    "expected_time_s": float(np.mean([r["distance"] / cfg.speed
                                                      + r["checks"] * cfg.open_time for r in per[p]])),
                    "gmm_components_mean": float(np.mean(ncomp)),
                }
                pts = [r["first_point"] for r in per[p] if "first_point" in r]
                if pts:
                    row["first_try_success_point"] = {"mean": float(np.mean(pts)),
                                                      "ci95": _ci95(np.array(pts))}
                results.append(row)
            if progress:
                best = {p: round(float(np.mean([r["first"] for r in per[p]])), 3) for p in cfg.policies}
                progress(f"{habit.name} n={size}: {best}")
    wall = time.perf_counter() - t_start
    config = asdict(cfg)
    config["habits"] = [{"name": h.name, "clusters": [asdict(c) for c in h.clusters]} for h in habits]
    timing = {"gmm_fit_ms_by_size": {s: {"mean": 1000 * float(np.mean(v)), "max": 1000 * float(np.max(v))}
                                     for s, v in fit_times.items()}}
    return {"results": results, "config": config, "wall_s": wall, "timing": timing, "_kept": kept}


# -- plots ----------------------------------------------------------------------------------------
_COLORS = {"random": "tab:gray", "gmm-sample": "tab:orange", "gmm-map": "tab:blue",
           "bayes": "tab:green", "oracle": "black"}


def plot_success(summary: dict[str, Any], path: str | Path, metric: str = "first_try_success") -> Path:
    """Per distribution: the metric against training size per policy (95% band), the oracle
    drawn as a dashed limit line; the paper's literal point-sampling gmm-sample dotted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = summary["results"]
    dists = list(dict.fromkeys(r["distribution"] for r in rows))
    fig, axes = plt.subplots(1, len(dists), figsize=(4.2 * len(dists), 3.4), squeeze=False, sharey=True)
    for ax, dname in zip(axes[0], dists):
        for pol in dict.fromkeys(r["policy"] for r in rows):
            rs = sorted((r for r in rows if r["distribution"] == dname and r["policy"] == pol),
                        key=lambda r: r["train_size"])
            x = np.array([max(r["train_size"], 0.5) for r in rs])
            if metric == "first_try_success":
                y = np.array([r[metric]["mean"] for r in rs])
                lo, hi = np.array([r[metric]["ci95"] for r in rs]).T
            else:
                y = np.array([r[metric] for r in rs])
                lo, hi = np.array([r.get(metric + "_ci95", [v, v]) for r, v in zip(rs, y)]).T
            style = dict(color=_COLORS.get(pol), lw=1.6)
            if pol == "oracle":
                ax.plot(x, y, "--", label="oracle (limit)", **style)
                continue
            ax.plot(x, y, marker="o", ms=3, label=pol, **style)
            ax.fill_between(x, lo, hi, color=_COLORS.get(pol), alpha=0.2, lw=0)
            if pol == "gmm-sample" and metric == "first_try_success" and "first_try_success_point" in rs[-1]:
                yp = [r.get("first_try_success_point", {}).get("mean", np.nan) for r in rs]
                ax.plot(x, yp, ":", color=_COLORS[pol], lw=1.2, label="gmm-sample, paper's point draw")
        ax.set_xscale("log")
        if metric == "first_try_success":
            ax.set_ylim(0, 1)
        ax.set_xlabel("training placements")
        ax.set_title(f"distribution {dname}")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel({"first_try_success": "first-try success",
                           "expected_checks": "expected places checked"}.get(metric, metric))
    axes[0][-1].legend(fontsize=7, loc="best")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def plot_projection(summary: dict[str, Any], path: str | Path, radius: float = 0.3) -> Path:
    """The paper's 2-D view: training placements projected on the two axes along which the
    cluster centres spread most, with the fitted GMM's 2-sigma ellipses."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse

    kept = summary.get("_kept", {})
    if not kept:
        raise ValueError("no kept trial to draw (the projection size is not among the sizes)")
    habits = {h["name"]: h for h in summary["config"]["habits"]}
    fig, axes = plt.subplots(1, len(kept), figsize=(4.2 * len(kept), 3.6), squeeze=False)
    for ax, (dname, extra) in zip(axes[0], kept.items()):
        centers = np.array([c["center"] for c in habits[dname]["clusters"]])
        a, b = np.sort(np.argsort(-centers.var(axis=0))[:2])
        X, gmm = extra["X"], extra["gmm"]
        ax.scatter(X[:, a], X[:, b], s=6, alpha=0.6, label=f"{len(X)} placements")
        ax.scatter(centers[:, a], centers[:, b], marker="x", c="k", label="cluster centres")
        for w, mu, cov in zip(gmm.weights_, gmm.means_, gmm.covariances_):
            c2 = cov[np.ix_([a, b], [a, b])]
            vals, vecs = np.linalg.eigh(c2)
            ang = np.degrees(np.arctan2(vecs[1, 1], vecs[0, 1]))
            ax.add_patch(Ellipse((mu[a], mu[b]), 4 * np.sqrt(vals[1]), 4 * np.sqrt(vals[0]), angle=ang,
                                 fill=False, color="tab:red", lw=1.2))
            ax.annotate(f"{w:.2f}", (mu[a], mu[b]), fontsize=7, color="tab:red",
                        xytext=(4, 4), textcoords="offset points")
        ax.set_aspect("equal", adjustable="datalim")
        names = "xyz"
        ax.set_xlabel(f"{names[a]} (m)")
        ax.set_ylabel(f"{names[b]} (m)")
        ax.set_title(f"distribution {dname}: GMM k={gmm.n_components_} (2-sigma)")
        ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
