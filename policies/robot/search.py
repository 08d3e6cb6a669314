"""Search policies: which place to look in next, given a belief over places.

One interface serves the closed-loop agent (real receptacles, one decision at a time through
`next`) and the abstract experiment (points, 100,000 placements at once through `plan`). Searches
return only "not found" until they succeed, so the order a policy would check places in is fixed
by the belief, the start and the random draws: `plan` returns that order, for many placements at
once, and is built from the same choice rule `next` uses.

Policies: `random` (uniform over the places not yet searched: the seed paper's baseline),
`gmm-sample` (probability matching: a place drawn with the probability the model gives it, as if
drawing a point from the GMM and opening the receptacle it falls in: the paper's method),
`gmm-map` (the most probable place), `bayes` (search theory: the largest p*q/c, c the travel plus
opening time from where the robot stands) and `oracle` (the most probable place under the true
distribution; the upper limit of any policy over the same places). The literature's baselines
search by a belief of their own, made from what the memory recorded rather than from its GMM
(`initial_belief`, closed loop only): `last-seen` (the receptacle of the newest sighting first,
then by the language prior: what a person asked "where are my keys" does), `counts` (receptacles
by how often the object was seen in each: the abstract experiment's ideal learner, in the loop)
and `semantic` (the language prior alone: the cold-start baseline). All three take the most
probable place first, ties to the cheapest.

Users' own policies subclass `SearchPolicy` and are named by a spec wherever a policy name goes:
`module:Class`, `file.py:Class` or an entry point of the group `hideseek.policies`
(perception/plugins.py, docs/plugins.md).
"""
from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass, field
from typing import Any, Callable, ClassVar, Iterable, Mapping, Sequence

import numpy as np

from memory.belief import Belief, as_belief

POLICY_NAMES = ("random", "gmm-sample", "gmm-map", "bayes", "last-seen", "counts", "semantic", "oracle", "oracle-cost")
GROUP = "hideseek.policies"  # the entry-point group installed packages register policies in
RngLike = np.random.Generator | int | None


@dataclass(frozen=True)
class SearchContext:
    """What the agent knows as a search starts, for a policy that makes its own belief from it."""

    target: str  # the object searched for
    boxes: tuple  # the receptacles (memory.boxes.Box: id, centre, interior), the belief's places
    memory: Belief  # the memory's belief (memory.recall, with the agent's forgetting and prior)
    history: tuple[str | None, ...] = ()  # receptacle of each sighting recall used, oldest first; None: in none

    @functools.cached_property
    def ids(self) -> list[str]:
        return [b.id for b in self.boxes]

    @functools.cached_property
    def prior(self) -> np.ndarray:
        """The language prior over the receptacles (perception.text), computed when first asked for."""
        from perception.text import language_prior

        return language_prior(self.target, self.boxes)


@dataclass
class CostModel:
    """Seconds to search a place from a position: travel distance / speed + opening time. `travel`:
    seconds of travel from a position to each place, measured otherwise (a home's floor plan, through
    its doorways: policies.robot.travel.FloorTravel) instead of the straight line."""

    speed: float = 0.5  # m/s, Fetch's base drives at about this
    open_time: float = 2.0  # s to open, look and close a receptacle
    open_times: Mapping[str, float] = field(default_factory=dict)  # per-receptacle overrides
    travel: Callable[[Any, Sequence[str]], np.ndarray] | None = None

    def __post_init__(self) -> None:
        if self.speed <= 0:
            raise ValueError(f"speed must be positive, got {self.speed}")
        if self.open_time < 0 or any(v < 0 for v in self.open_times.values()):
            raise ValueError("opening times must be non-negative")

    def costs(self, position: Any, ids: Sequence[str], centers: np.ndarray) -> np.ndarray:
        opening = np.array([self.open_times.get(i, self.open_time) for i in ids], dtype=float)
        if self.travel is not None:
            return np.asarray(self.travel(position, list(ids)), float) + opening
        travel = np.linalg.norm(np.asarray(centers, float) - np.asarray(position, float), axis=-1)
        return travel / self.speed + opening


class Places:
    """Named search locations with a point each (receptacle centre, or a cluster centre)."""

    def __init__(self, places: Any) -> None:
        if isinstance(places, Places):
            self.ids, self.centers = list(places.ids), places.centers.copy()
        elif isinstance(places, Mapping):
            self.ids = [str(k) for k in places]
            self.centers = np.array([np.asarray(v, float).reshape(3) for v in places.values()])
        else:
            records = list(places)
            self.ids = [str(r.id) for r in records]
            self.centers = np.array([np.asarray(r.center, float).reshape(3) for r in records])
        self.centers = self.centers.reshape(-1, 3)
        if len(set(self.ids)) != len(self.ids):
            raise ValueError(f"place ids must be unique, got {self.ids}")
        self._index = {k: i for i, k in enumerate(self.ids)}

    def centers_for(self, ids: Sequence[str]) -> np.ndarray:
        try:
            return self.centers[[self._index[i] for i in ids]]
        except KeyError as exc:
            raise KeyError(f"belief names place {exc.args[0]!r}, which the policy was not given") from None


class SearchPolicy:
    """Base class. Subclasses define `_scores` (higher is better) or override `_choose`."""

    name: ClassVar[str] = ""
    stochastic: ClassVar[bool] = False
    needs_truth: ClassVar[bool] = False  # built with the true law of places (truth=...), as the oracle is

    def __init__(self, places: Any, *, cost: CostModel | None = None,
                 q: float | Mapping[str, float] = 1.0) -> None:
        self.places = Places(places)
        self.cost = cost or CostModel()
        self.q = q

    # -- the interface -------------------------------------------------------------------------
    def initial_belief(self, context: SearchContext) -> Belief:
        """The belief a closed-loop search starts from: the memory's, unless a policy knows better.
        The agent takes each miss into it (Belief.update_miss) and asks `next` for each place."""
        return context.memory

    def next(self, belief: Belief | Mapping[str, float], position: Any,
             searched: Iterable[str] = (), rng: RngLike = None) -> str:
        """The id of the next place to search; never one in `searched` (unless all are)."""
        b = self._belief(belief)
        mask = self._candidates(b, searched)
        i = self._choose(b.p, mask, np.asarray(position, float), self.places.centers_for(b.ids),
                         b.ids, np.random.default_rng(rng))
        return b.ids[i]

    def plan(self, belief: Belief | Mapping[str, float], position: Any,
             searched: Iterable[str] = (), rng: RngLike = None, n: int = 1) -> np.ndarray:
        """Check order over the unsearched places if every search so far missed: an int array
        of indices into the belief's ids, shape (n, m) for stochastic policies, (1, m) else."""
        b = self._belief(belief).copy()
        centers = self.places.centers_for(b.ids)
        mask = self._candidates(b, searched)
        if self.stochastic:
            return self._plan_many(b.p, mask, np.random.default_rng(rng), n)
        pos = np.asarray(position, float)
        order = []
        gen = np.random.default_rng(rng)
        while mask.any():
            i = self._choose(b.p, mask, pos, centers, b.ids, gen)
            order.append(i)
            b.update_miss(b.ids[i], self.q_of(b.ids[i]))
            mask[i] = False
            pos = centers[i]
        return np.array(order, dtype=np.int64)[None, :]

    def order_distribution(self, belief: Belief | Mapping[str, float], position: Any,
                           searched: Iterable[str] = (), rng: RngLike = None,
                           max_orders: int = 720, n_sampled: int = 4096
                           ) -> tuple[np.ndarray, np.ndarray]:
        """The law of `plan`: distinct check orders (K, m) and their probabilities (K,).

        Exact for deterministic policies (K = 1) and, while m! <= max_orders, for stochastic
        ones; beyond that an empirical law from `n_sampled` draws of `plan`."""
        if not self.stochastic:
            return self.plan(belief, position, searched, rng), np.ones(1)
        b = self._belief(belief)
        cand = np.flatnonzero(self._candidates(b, searched))
        if math.factorial(len(cand)) <= max_orders:
            orders = np.array(list(itertools.permutations(cand.tolist())), dtype=np.int64)
            return orders, self._order_probs(b.p, orders)
        drawn = self.plan(b, position, searched, rng, n_sampled)
        orders, counts = np.unique(drawn, axis=0, return_counts=True)
        return orders, counts / counts.sum()

    def _order_probs(self, p: np.ndarray, orders: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    # -- helpers -------------------------------------------------------------------------------
    def q_of(self, rid: str) -> float:
        return float(self.q.get(rid, 1.0)) if isinstance(self.q, Mapping) else float(self.q)

    def _belief(self, belief: Any) -> Belief:
        return as_belief(belief)

    @staticmethod
    def _candidates(b: Belief, searched: Iterable[str]) -> np.ndarray:
        mask = np.ones(len(b), dtype=bool)
        for s in searched:
            if s in b.ids:
                mask[b.index(s)] = False
        if not mask.any():  # everything searched and still not found: start over
            mask[:] = True
        return mask

    def _scores(self, p, pos, centers, ids) -> np.ndarray:
        raise NotImplementedError

    def _choose(self, p, mask, pos, centers, ids, rng) -> int:
        """Highest score among candidates; ties go to the cheapest place, then the first."""
        s = np.where(mask, self._scores(p, pos, centers, ids), -np.inf)
        best = np.flatnonzero(s >= s.max() - 1e-12 * max(1.0, abs(s.max())))
        if len(best) > 1:
            c = self.cost.costs(pos, [ids[i] for i in best], centers[best])
            best = best[np.argsort(c, kind="stable")]
        return int(best[0])

    def _plan_many(self, p, mask, rng, n) -> np.ndarray:
        raise NotImplementedError


class RandomPolicy(SearchPolicy):
    """Uniform over the known places not yet searched (the seed paper's baseline)."""

    name = "random"
    stochastic = True

    def _choose(self, p, mask, pos, centers, ids, rng) -> int:
        return int(rng.choice(np.flatnonzero(mask)))

    def _plan_many(self, p, mask, rng, n) -> np.ndarray:
        cand = np.flatnonzero(mask)
        return cand[np.argsort(rng.random((n, len(cand))), axis=1)]

    def _order_probs(self, p, orders):
        return np.full(len(orders), 1.0 / len(orders))


class GMMSamplePolicy(SearchPolicy):
    """Probability matching: a place drawn with its belief probability among the unsearched."""

    name = "gmm-sample"
    stochastic = True

    def _choose(self, p, mask, pos, centers, ids, rng) -> int:
        w = np.where(mask, p, 0.0)
        if w.sum() <= 0:
            w = mask.astype(float)
        return int(rng.choice(len(w), p=w / w.sum()))

    def _plan_many(self, p, mask, rng, n) -> np.ndarray:
        # Gumbel top-k: sorting log p + Gumbel noise draws without replacement proportionally to
        # p, the same law as calling `_choose` after each miss. Zero-probability places come
        # last, in random order.
        cand = np.flatnonzero(mask)
        keys = np.log(np.maximum(p[cand], 1e-300)) + rng.gumbel(size=(n, len(cand)))
        return cand[np.argsort(-keys, axis=1)]

    def _order_probs(self, p, orders):
        # Plackett-Luce: each pick is proportional to p among the places still left; when all
        # that is left has zero probability the pick is uniform (as in `_choose`).
        w = p[orders]  # (K, m)
        left = np.cumsum(w[:, ::-1], axis=1)[:, ::-1]
        n_left = np.arange(orders.shape[1], 0, -1)
        step = np.where(left > 0, w / np.where(left > 0, left, 1.0), 1.0 / n_left)
        return np.prod(step, axis=1)


class GMMMapPolicy(SearchPolicy):
    """The most probable place first (the mode of the learned model)."""

    name = "gmm-map"

    def _scores(self, p, pos, centers, ids):
        return p


class BayesPolicy(SearchPolicy):
    """Search theory: the largest p*q/c, c = travel + opening time from the current position."""

    name = "bayes"

    def _scores(self, p, pos, centers, ids):
        q = np.array([self.q_of(i) for i in ids])
        return p * q / np.maximum(self.cost.costs(pos, ids, centers), 1e-9)


class LastSeenPolicy(GMMMapPolicy):
    """The receptacle of the newest sighting first, then the others by the language prior."""

    name = "last-seen"

    def initial_belief(self, context: SearchContext) -> Belief:
        p = context.prior / context.prior.sum()
        newest = next((r for r in reversed(context.history) if r in context.ids), None)
        if newest is not None:  # half the mass: ahead of every other place whatever the prior says
            p = 0.5 * p
            p[context.ids.index(newest)] += 0.5
        return Belief(context.ids, p)


class CountsPolicy(GMMMapPolicy):
    """Receptacles by how often the object was seen in each, most first; never seen: nearest first."""

    name = "counts"

    def initial_belief(self, context: SearchContext) -> Belief:
        c = np.array([sum(r == i for r in context.history) for i in context.ids], float)
        return Belief(context.ids, c) if c.sum() > 0 else Belief.uniform(context.ids)


class SemanticPolicy(GMMMapPolicy):
    """The language prior alone (perception.text): where such an object usually is; memory unused."""

    name = "semantic"

    def initial_belief(self, context: SearchContext) -> Belief:
        return Belief(context.ids, context.prior)


class OraclePolicy(GMMMapPolicy):
    """Knows the true distribution over places and searches its most probable place first."""

    name = "oracle"
    needs_truth = True

    def __init__(self, places: Any, truth: Belief | Mapping[str, float], **kw: Any) -> None:
        super().__init__(places, **kw)
        self.truth = as_belief(truth)

    def _belief(self, belief: Any) -> Belief:
        # Ignores the learned belief; keeps the learned belief's misses out of it too: with
        # searched places excluded and q the same everywhere, the order is unaffected.
        return self.truth


class OracleCostPolicy(BayesPolicy):
    """Knows the true distribution and searches by its p*q/c (c: travel + opening from where the robot
    stands): what `bayes` would do with the truth for its belief. In a kitchen the travel term is small
    beside the opening and it orders much as `oracle` does; in a home, where a walk to another room costs tens of seconds, most-probable-
    first is no longer the cheapest order in expectation (policies/evaluation/home_orders.py)."""

    name = "oracle-cost"
    needs_truth = True

    def __init__(self, places: Any, truth: Belief | Mapping[str, float], **kw: Any) -> None:
        super().__init__(places, **kw)
        self.truth = as_belief(truth)

    def _belief(self, belief: Any) -> Belief:
        return self.truth


POLICIES: dict[str, type[SearchPolicy]] = {
    c.name: c for c in (RandomPolicy, GMMSamplePolicy, GMMMapPolicy, BayesPolicy, LastSeenPolicy, CountsPolicy,
                        SemanticPolicy, OraclePolicy, OracleCostPolicy)}


def policy_class(spec: str) -> type[SearchPolicy]:
    """The policy class `spec` names: a built-in name, an entry point of `GROUP`, `module:Class` or
    `file.py:Class` (perception/plugins.py); a PluginError (a ValueError) if it names none."""
    spec = str(spec).strip()
    if spec in POLICIES:
        return POLICIES[spec]
    # imported here: the search experiment uses this module without perception (tests/test_memory_border.py)
    from perception.plugins import PluginError, entry_point_names, load

    obj = load(spec, GROUP, "search policy")
    if obj is None:
        plugins = entry_point_names(GROUP)
        raise PluginError(f"unknown search policy {spec!r}; choose from {', '.join(POLICY_NAMES + tuple(plugins))}, "
                          "or a plug-in as module:Class")
    if not (isinstance(obj, type) and issubclass(obj, SearchPolicy)):
        raise PluginError(f"search policy {spec!r} is {obj!r}, not a subclass of policies.robot.search.SearchPolicy")
    return obj


def check_policy_names(names: Sequence[str]) -> list[str]:
    """`names` if each names a policy (`policy_class`) and there is one, else a one-line ValueError."""
    names = list(names)
    if not names:
        raise ValueError(f"no search policy given; choose from {', '.join(POLICY_NAMES)}")
    for n in names:
        policy_class(n)
    return names


def make_policy(name: str, places: Any, *, cost: CostModel | None = None,
                q: float | Mapping[str, float] = 1.0,
                truth: Belief | Mapping[str, float] | None = None) -> SearchPolicy:
    """A policy by name or spec (`policy_class`); one that `needs_truth` (the oracle) gets `truth`,
    the true probability of each place."""
    cls = policy_class(name)
    if cls.needs_truth:
        if truth is None:
            raise ValueError(f"the {name} policy needs the true distribution (truth=...)")
        return cls(places, truth=truth, cost=cost, q=q)
    return cls(places, cost=cost, q=q)


def search(policy: SearchPolicy, belief: Belief | Mapping[str, float], position: Any,
           found: Callable[[str], bool], rng: RngLike = None, max_steps: int | None = None
           ) -> list[str]:
    """Run the loop a closed-loop agent runs: choose, look, update on a miss; returns the places
    searched in order, the last one being where `found` said yes (or `max_steps` reached)."""
    b = as_belief(belief).copy()
    gen = np.random.default_rng(rng)
    pos = np.asarray(position, float)
    searched: list[str] = []
    limit = max_steps if max_steps is not None else 10 * len(b)
    while len(searched) < limit:
        rid = policy.next(b, pos, set(searched), gen)
        searched.append(rid)
        if found(rid):
            break
        b.update_miss(rid, policy.q_of(rid))
        pos = policy.places.centers_for([rid])[0]
    return searched
