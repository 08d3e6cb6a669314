"""The seed paper's abstract search experiment, no physics, and what beats it.

An object is placed by habit: one of a few cluster centres, chosen by the habit's weights, plus
Gaussian noise. A location model is fitted to `n` training placements; each policy then searches
the known places (boxes at the cluster centres, like receptacles in a map) for each of 100,000
test placements. A check at a place succeeds when the object lies within `radius` of the place's
point. Reported per (distribution, policy, training size), over seeded repeats: first-try
success, the expected number of places checked until found, and the expected travel distance.

Beside the oracle (knows the weights) the experiment reports its own bound for learners, the
`ideal` learner: it knows the places and which place each training placement belongs to (the
cluster it was drawn from), estimates the weights by the counts and checks places in the order of
the counts, ties broken uniformly at random. Its first try is the argmax of the counts, the Bayes
decision under a symmetric Dirichlet prior on the weights: the best any learner from n placements
can do on average over distributions, not on every one (a learner whose bias happens to favour
the heavy place beats it there). `gap_to_ideal` (ideal - policy, paired on the same training
and test placements) says how far gmm-map, bayes and the rest are from it. It is a row of this
experiment only, not a search policy of the robot (it needs the labels of the training points).

Repeats adapt to the training size: after `min_repeats`, more are run until every policy's 95%
t interval of first-try success (and of its gap to the ideal learner) is within
`target_half_width`, or `max_repeats` is reached; a fixed `repeats` turns that off. An interval
of width 0 means the repeats did not differ (a rare failure can hide in `min_repeats` of them).

All placements are handled at once: a policy's check order only depends on the belief and the
random draws (every check before the last one misses), so `SearchPolicy.plan` gives one order
per placement and the rest is array indexing.
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from memory.belief import Belief
from memory.boxes import Box
from memory.gmm import LocationGMM
from memory.jsonfiles import load_json
from policies.evaluation.plots import save_figure
from policies.robot.search import CostModel, make_policy

# The seed code's cluster centres (AI2-THOR coordinates, y up) and its two distributions.
DEFAULT_CENTERS = ((1.2, 1.87, -1.4), (0.8, 1.87, -1.4), (0.3, 1.67, -1.7))
DISTRIBUTIONS = {"one": (0.7, 0.2, 0.1), "two": (1 / 3, 1 / 3, 1 / 3)}
DEFAULT_SIZES = (1, 2, 5, 10, 20, 50, 100, 200, 500)
# The experiment's rows: the robot's search policies that need no memory records (the baselines
# last-seen, counts and semantic read the closed loop's store), plus the ideal learner (this
# experiment only: `counts` is its closed-loop counterpart).
EXPERIMENT_POLICIES = ("random", "gmm-sample", "gmm-map", "bayes", "ideal", "oracle")


@dataclass(frozen=True)
class PointCluster:
    """One place of a point habit: a centre in space, its weight and the placement noise."""

    center: tuple[float, float, float]
    weight: float
    std: float | tuple[float, float, float]


@dataclass(frozen=True)
class PointHabit:
    """Where one object tends to be put in the abstract experiment: weighted points in space with
    Gaussian placement noise. Not the kitchen's habit (`tasks.habits.Habit`: per object, clusters
    inside receptacles), hence the name and its own file format."""

    name: str
    clusters: tuple[PointCluster, ...]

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


def default_point_habits(centers: Sequence[Sequence[float]] = DEFAULT_CENTERS, std: float = 0.05
                   ) -> list[PointHabit]:
    if len(centers) != 3:
        raise ValueError(f"distributions one and two are over three centres, got {len(centers)}")
    return [PointHabit(name, tuple(PointCluster(tuple(map(float, c)), w, std) for c, w in zip(centers, ws)))
            for name, ws in DISTRIBUTIONS.items()]


def load_point_habit(path: str | Path, default_std: float = 0.05) -> PointHabit:
    """A habit from JSON: {"clusters": [{"center": [x, y, z], "weight": w, "std": s}, ...]}."""
    p = Path(path)
    data = load_json(p, "habit file")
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
        out.append(PointCluster(tuple(center), weight, float(std[0]) if std.size == 1 else tuple(std)))
    return PointHabit(str(data.get("name", p.stem)), tuple(out))


@dataclass
class SearchConfig:
    sizes: tuple[int, ...] = DEFAULT_SIZES
    policies: tuple[str, ...] = EXPERIMENT_POLICIES
    test_size: int = 100_000
    repeats: int | None = None  # fixed repeats per point; None: adaptive (below)
    target_half_width: float = 0.02  # adaptive: stop when every 95% half width is within this
    min_repeats: int = 20
    max_repeats: int = 1000
    radius: float = 0.3
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    speed: float = 0.5
    open_time: float = 2.0
    # "receptacles": the robot memory's fit (memory.recall gives LocationGMM the receptacles: BIC
    # plus candidates started at them); "bic": the paper's (k full covariances only); "dirichlet"
    model: str = "receptacles"
    max_components: int = 6
    n_init: int = 2
    prior_weight: float = 0.05
    belief_samples: int = 20_000
    place_half_extent: float | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        bad = [p for p in self.policies if p not in EXPERIMENT_POLICIES]
        if bad:
            raise ValueError(f"unknown policies {bad}; choose from {', '.join(EXPERIMENT_POLICIES)}")
        if not self.policies:
            raise ValueError("no policies to evaluate")
        if any(int(s) < 0 for s in self.sizes) or not self.sizes:
            raise ValueError("training sizes must be non-negative integers")
        if self.test_size < 1 or (self.repeats is not None and self.repeats < 1):
            raise ValueError("test size and repeats must be at least 1")
        if self.repeats is None:
            if not 2 <= self.min_repeats <= self.max_repeats:
                raise ValueError("adaptive repeats need 2 <= min_repeats <= max_repeats")
            if self.target_half_width <= 0:
                raise ValueError("target_half_width must be positive")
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


def hit_patterns(hit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which places would find a placement, counted: the distinct rows of `hit` (U, m) as bits
    and their frequencies (U,). Placements only matter to a check order through this."""
    T, m = hit.shape
    if m > 62:
        raise ValueError("more than 62 places: use score_orders on sampled plans")
    packed = hit.astype(np.int64) @ (np.int64(1) << np.arange(m, dtype=np.int64))
    patterns, counts = np.unique(packed, return_counts=True)
    return ((patterns[:, None] >> np.arange(m)) & 1).astype(bool), counts / T


def expected_outcomes(orders: np.ndarray, probs: np.ndarray, hit: np.ndarray | None, points: np.ndarray,
                      start: np.ndarray, patterns: tuple[np.ndarray, np.ndarray] | None = None
                      ) -> dict[str, float]:
    """Means over placements and over the policy's own randomness, computed exactly from the
    law of its check orders (K, m) with probabilities (K,): placements only matter through which
    places would find them (their hit pattern), so they are counted per distinct pattern
    (`patterns`, from `hit_patterns(hit)`, may be passed instead of `hit` to count them once).
    Equals the mean of `score_orders` over placements with orders drawn from that law."""
    bits, freq = patterns if patterns is not None else hit_patterns(hit)
    h = bits[:, orders]  # (U, K, m)
    found = h.any(axis=2)
    k = np.where(found, np.argmax(h, axis=2), orders.shape[1] - 1)  # (U, K)
    pts = points[orders]  # (K, m, 3)
    prev = np.concatenate([np.broadcast_to(start, (len(orders), 1, 3)), pts[:, :-1]], axis=1)
    cum = np.cumsum(np.linalg.norm(pts - prev, axis=-1), axis=1)  # (K, m)
    dist = np.take_along_axis(cum[None].repeat(len(bits), 0), k[..., None], axis=2)[..., 0]
    w = freq[:, None] * np.asarray(probs)[None, :]  # (U, K) joint weight
    return {"first": float(np.sum(w * h[:, :, 0])), "checks": float(np.sum(w * (k + 1))),
            "distance": float(np.sum(w * dist)), "found": float(np.sum(w * found))}


def ideal_order_distribution(counts: Sequence[int], rng: np.random.Generator | int | None = None,
                             max_orders: int = 720, n_sampled: int = 4096
                             ) -> tuple[np.ndarray, np.ndarray]:
    """The ideal learner's law of check orders (K, m), probabilities (K,): places by decreasing
    training count, places with equal counts in uniformly random order. Exact while the orders
    that respect the counts number at most `max_orders`, else an empirical law of `n_sampled`."""
    c = np.asarray(counts).reshape(-1)
    groups = [np.flatnonzero(c == v) for v in np.unique(c)[::-1]]
    if math.prod(math.factorial(len(g)) for g in groups) <= max_orders:
        orders = np.array([np.concatenate(parts) for parts in
                           itertools.product(*(list(itertools.permutations(g)) for g in groups))],
                          dtype=np.int64)
        return orders, np.full(len(orders), 1.0 / len(orders))
    gen = np.random.default_rng(rng)
    drawn = np.lexsort((gen.random((n_sampled, len(c))), np.broadcast_to(-c, (n_sampled, len(c)))), axis=-1)
    orders, n = np.unique(drawn, axis=0, return_counts=True)
    return orders, n / n.sum()


def _fit_model(cfg: SearchConfig, X: np.ndarray, places: list[Box], seed: int) -> LocationGMM:
    gmm = LocationGMM(cfg.max_components, method="dirichlet" if cfg.model == "dirichlet" else "bic",
                      n_init=cfg.n_init, random_state=seed)
    return gmm.fit(X, receptacles=places if cfg.model == "receptacles" else None)


# The rows that need the location model (fitted to the training points, then the belief).
_MODEL_POLICIES = ("gmm-sample", "gmm-map", "bayes")


def run_trial(habit: PointHabit, n_train: int, cfg: SearchConfig, rng: np.random.Generator,
              places: list[Box] | None = None) -> tuple[dict[str, dict[str, float]], dict[str, Any]]:
    """One repeat at one training size: fit, build the belief, score every policy on the same
    test placements. Returns per-policy means and what the plots need (train set, model).
    Place i is cluster i's (as `PointHabit.places` makes them): the ideal learner counts by it.
    One stream, drawn in a fixed order (training set, model, belief, test placements, then the
    policies in turn; the ideal learner draws nothing while its tied orders can be listed), so
    adding the ideal learner changed none of the other rows. With no policy that needs the
    model it is not fitted, and the test placements then differ from a run with one."""
    places = places if places is not None else habit.places(cfg.place_half_extent, cfg.radius)
    ids = [p.id for p in places]
    X, lab = habit.sample(n_train, rng)
    gmm, belief, fit_s = None, None, float("nan")
    if any(p in _MODEL_POLICIES for p in cfg.policies):
        t0 = time.perf_counter()
        gmm = _fit_model(cfg, X, places, int(rng.integers(2**31)))
        fit_s = time.perf_counter() - t0
        belief = Belief.from_gmm(gmm, places, prior_weight=cfg.prior_weight,
                                 n_samples=cfg.belief_samples, rng=rng)
    truth = Belief(ids, habit.weights)
    Y, _ = habit.sample(cfg.test_size, rng)
    pts = np.array([p.center for p in places])
    hit = np.linalg.norm(Y[:, None, :] - pts[None], axis=-1) <= cfg.radius
    patterns = hit_patterns(hit)
    start = np.asarray(cfg.start, float)
    cost = CostModel(cfg.speed, cfg.open_time)
    out: dict[str, dict[str, float]] = {}
    for name in cfg.policies:
        if name == "ideal":
            if len(places) != len(habit.clusters):
                raise ValueError("the ideal learner needs one place per cluster (PointHabit.places)")
            orders, probs = ideal_order_distribution(np.bincount(lab, minlength=len(places)), rng)
        else:
            pol = make_policy(name, places, cost=cost, truth=truth)
            orders, probs = pol.order_distribution(belief if belief is not None else truth, start, rng=rng)
        r = expected_outcomes(orders, probs, None, pts, start, patterns)
        if name == "gmm-sample" and not gmm.is_empty:
            # The paper's literal protocol: the guess is the drawn point itself, not a place.
            guess = gmm.sample(cfg.test_size, rng)
            r["first_point"] = float(np.mean(np.linalg.norm(guess - Y, axis=1) <= cfg.radius))
        out[name] = r
    extra = {"X": X, "labels": lab, "gmm": gmm, "fit_s": fit_s,
             "belief": belief.as_dict() if belief is not None else None}
    return out, extra


def _ci95(v: np.ndarray) -> list[float]:
    m, half = float(np.mean(v)), _half_width(v)
    return [m - half, m + half]


def _half_width(v: np.ndarray) -> float:
    """Half width of the t 95% interval of the mean of v (0 for fewer than two values)."""
    v = np.asarray(v, float)
    if len(v) < 2:
        return 0.0
    from scipy.stats import t

    return float(t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / np.sqrt(len(v)))


def _interval(v: np.ndarray) -> dict[str, Any]:
    m, half = float(np.mean(v)), _half_width(v)
    return {"mean": m, "ci95": [m - half, m + half], "half_width": half}


def _watched(first: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """What the adaptive repeats must pin down: every policy's first-try success per repeat and,
    with the ideal learner run, every other policy's paired gap to it."""
    out = {f"first_try_success.{p}": v for p, v in first.items()}
    if "ideal" in first:
        out.update({f"gap_to_ideal.{p}": first["ideal"] - v for p, v in first.items() if p != "ideal"})
    return out


def _more_repeats(first: dict[str, np.ndarray], cfg: SearchConfig) -> int:
    """How many repeats to have in all before looking again: 0 when done."""
    r = len(next(iter(first.values())))
    if cfg.repeats is not None:
        return cfg.repeats if r < cfg.repeats else 0
    if r < cfg.min_repeats:
        return cfg.min_repeats
    worst = max(_half_width(v) for v in _watched(first).values())
    if worst <= cfg.target_half_width or r >= cfg.max_repeats:
        return 0
    # The half width shrinks like 1/sqrt(r): aim 10% past the estimate, at least 10 more.
    need = math.ceil(1.1 * r * (worst / cfg.target_half_width) ** 2)
    return min(cfg.max_repeats, max(need, r + 10))


def run_sweep(habits: Sequence[PointHabit], cfg: SearchConfig, *, keep_size: int | None = 100,
              progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Every habit x training size x repeat; summary in the JSON layout of issue 5, plus per
    (distribution, size) the repeats run, the widest half width and `gap_to_ideal`. Each trial
    has its own seed (cfg.seed, habit, size, repeat), so results do not depend on what else ran
    (more repeats only add trials)."""
    t_start = time.perf_counter()
    results, points, kept, fit_times = [], [], {}, {}
    for hi, habit in enumerate(habits):
        places = habit.places(cfg.place_half_extent, cfg.radius)
        for size in cfg.sizes:
            t_size = time.perf_counter()
            per: dict[str, list[dict[str, float]]] = {p: [] for p in cfg.policies}
            ncomp = []
            rep = 0
            while True:
                first = {p: np.array([r["first"] for r in per[p]]) for p in cfg.policies}
                upto = _more_repeats(first, cfg) if rep else (cfg.repeats or cfg.min_repeats)
                if upto <= rep:
                    break
                for i in range(rep, upto):
                    rng = np.random.default_rng([cfg.seed, hi, int(size), i])
                    trial, extra = run_trial(habit, int(size), cfg, rng, places)
                    for p, r in trial.items():
                        per[p].append(r)
                    if extra["gmm"] is not None:
                        ncomp.append(extra["gmm"].n_components_)
                        fit_times.setdefault(int(size), []).append(extra["fit_s"])
                    if i == 0 and keep_size is not None and int(size) == keep_size and extra["gmm"] is not None:
                        kept[habit.name] = extra
                rep = upto
            for p in cfg.policies:
                checks = np.array([r["checks"] for r in per[p]])
                row = {
                    "distribution": habit.name, "policy": p, "train_size": int(size), "repeats": rep,
                    "first_try_success": _interval(first[p]),
                    "expected_checks": float(checks.mean()),
                    "expected_checks_ci95": _ci95(checks),
                    "expected_checks_half_width": _half_width(checks),
                    "expected_distance": float(np.mean([r["distance"] for r in per[p]])),
                    "found_rate": float(np.mean([r["found"] for r in per[p]])),
                    "expected_time_s": float(np.mean([r["distance"] / cfg.speed
                                                      + r["checks"] * cfg.open_time for r in per[p]])),
                    "gmm_components_mean": float(np.mean(ncomp)) if ncomp else None,
                }
                pts = [r["first_point"] for r in per[p] if "first_point" in r]
                if pts:
                    row["first_try_success_point"] = _interval(np.array(pts))
                results.append(row)
            point: dict[str, Any] = {
                "distribution": habit.name, "train_size": int(size), "repeats": rep,
                "max_half_width": max(_half_width(v) for v in _watched(first).values()),
                "wall_s": time.perf_counter() - t_size}
            if "ideal" in first:
                point["gap_to_ideal"] = {p: _interval(first["ideal"] - v)
                                         for p, v in first.items() if p != "ideal"}
            points.append(point)
            if progress:
                best = {p: round(float(first[p].mean()), 3) for p in cfg.policies}
                progress(f"{habit.name} n={size} ({rep} repeats, +-{point['max_half_width']:.3f}): {best}")
    wall = time.perf_counter() - t_start
    config = asdict(cfg)
    config["habits"] = [{"name": h.name, "clusters": [asdict(c) for c in h.clusters]} for h in habits]
    timing = {"gmm_fit_ms_by_size": {s: {"mean": 1000 * float(np.mean(v)), "max": 1000 * float(np.max(v))}
                                     for s, v in fit_times.items()}}
    return {"results": results, "points": points, "config": config, "wall_s": wall, "timing": timing,
            "_kept": kept}


def bound_table(summary: dict[str, Any], policies: Sequence[str] = ("oracle", "ideal", "gmm-map", "bayes",
                                                                     "gmm-sample", "random"),
                gaps: Sequence[str] = ("gmm-map", "bayes"), metric: str = "first_try_success",
                digits: int = 3) -> str:
    """Markdown, one table per distribution: per training size the repeats, each policy's mean
    +- 95% half width of `metric` (first_try_success or expected_checks) and, for first-try
    success, the gaps ideal - policy. Everything comes from the JSON summary of `run_sweep`."""
    rows = {(r["distribution"], r["policy"], r["train_size"]): r for r in summary["results"]}
    pts = {(p["distribution"], p["train_size"]): p for p in summary.get("points", [])}
    have = {r["policy"] for r in summary["results"]}
    pols = [p for p in policies if p in have]
    gaps = [g for g in gaps if metric == "first_try_success" and g in have and "ideal" in have]

    def cell(d: dict | None) -> str:
        if d is None:
            return ""
        m = d["mean"] if round(d["mean"], digits) != 0 else 0.0  # no "-0.000"
        return f"{m:.{digits}f} ± {d['half_width']:.{digits}f}"

    def value(r: dict | None) -> dict | None:
        if r is None:
            return None
        if metric == "first_try_success":
            return r[metric]
        return {"mean": r[metric], "half_width": r.get(metric + "_half_width", 0.0)}

    out = []
    for dname in dict.fromkeys(r["distribution"] for r in summary["results"]):
        sizes = sorted({r["train_size"] for r in summary["results"] if r["distribution"] == dname})
        head = ["n", "repeats", *pols, *(f"ideal − {g}" for g in gaps)]
        lines = [f"**distribution {dname}**: {metric.replace('_', ' ')}, mean ± 95% half width", "",
                 "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for n in sizes:
            p = pts.get((dname, n), {})
            reps = p.get("repeats", next((rows[(dname, q, n)].get("repeats", "") for q in pols
                                          if (dname, q, n) in rows), ""))
            cells = [str(n), str(reps), *(cell(value(rows.get((dname, q, n)))) for q in pols),
                     *(cell(p.get("gap_to_ideal", {}).get(g)) for g in gaps)]
            lines.append("| " + " | ".join(cells) + " |")
        out.append("\n".join(lines))
    return "\n\n".join(out) + "\n"


# -- plots ----------------------------------------------------------------------------------------
_COLORS = {"random": "tab:gray", "gmm-sample": "tab:orange", "gmm-map": "tab:blue",
           "bayes": "tab:green", "ideal": "tab:purple", "oracle": "black"}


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
            ax.plot(x, y, "-." if pol == "ideal" else "-", marker="o", ms=3,
                    label="ideal learner (bound)" if pol == "ideal" else pol, **style)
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
    return save_figure(fig, path, dpi=80)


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
    return save_figure(fig, path, dpi=80)
