"""Recall: the belief over receptacles for one object, built from the store at a time `now`, with a
memory that forgets, and mixed with a prior by how much evidence the memory holds.

Forgetting has one switch, `half_life` (days, the store's clock; None: a static memory, every
sighting counting the same forever and nothing else read back: the belief the project had before
forgetting). With a half-life, in this order:

1. Recency: the location GMM is fitted with weight 2^(-age / half_life) per sighting (1 for a
   sighting made now, 1/2 one half-life ago), so a new habit outweighs an old one within days.
2. The newest sighting: its receptacle gets at least `newest_floor * 2^(-age / half_life)` of the
   mass (the others scaled down to make room). Objects stay where they were left until someone
   moves them, so after a move the last place seen is the best guess even while the old place
   still holds most of the weighted sightings; a floor (rather than a mixture) leaves a memory that
   already agrees with its newest sighting as it is, and it fades with the same half-life because a
   sighting that old says little about now. The default, 0.7, keeps a sighting made a day ago (half
   life 3 days: floor 0.56) ahead of any single older place.
3. The prior, if one is given (an array over the receptacles, such as the language prior):
   p = lam * p_memory + (1 - lam) * prior, lam = n / (n + prior_strength) with n the effective
   number of sightings (the sum of their recency weights), so the prior decides an empty memory
   and fades as sightings accumulate (`mix_prior`).
4. Misses: a receptacle opened without finding the object, after it was last seen there, is
   evidence against it: its mass is scaled by 1 - miss_weight * 2^(-age / half_life) per miss,
   then renormalised (Bayes with a detection probability that decays: a miss of an hour ago nearly
   rules the receptacle out, one of a week ago hardly matters, the object may be back). A miss
   older than a sighting in the same receptacle is stale and ignored. Misses come last because
   they are likelihoods of the present belief, not part of it.

Pure numpy and scikit-learn: the prior arrives as an array; whatever made it (text) lives outside.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from memory.belief import Belief
from memory.boxes import Box
from memory.gmm import LocationGMM, recency_weights

# days; chosen on training layouts 0-1 (hideseek-moved-tune and hideseek-drift-tune, 10 training
# days): the fewest opens over both among 1, 3 and 10 days (docs/closed_loop.md, "The half-life")
DEFAULT_HALF_LIFE = 10.0
DEFAULT_MISS_WEIGHT = 0.95  # the agent's detection probability q
DEFAULT_NEWEST_FLOOR = 0.7
DEFAULT_PRIOR_STRENGTH = 2.0  # the prior counts as this many sightings


@dataclass(frozen=True)
class Evidence:
    """What the memory held about one object at `now`, and how much of it the belief used."""

    sightings: int  # sightings of the object recorded up to now and used (not rejected)
    weight: float  # effective number of sightings: the sum of their recency and score weights
    rejected: int = 0  # sightings whose score was below min_score
    newest: str | None = None  # receptacle of the newest sighting (None: no sighting in a receptacle)
    floor: float = 0.0  # mass the newest sighting's receptacle was guaranteed
    prior_share: float = 0.0  # weight of the prior in the mixture (0: no prior)
    miss_factor: dict[str, float] = field(default_factory=dict)  # receptacle -> product of (1 - q) applied
    receptacles: tuple[str | None, ...] = ()  # of each sighting used, oldest first (None: in no receptacle)


def mix_prior(p_memory: Any, p_prior: Any, n: float, strength: float = DEFAULT_PRIOR_STRENGTH) -> np.ndarray:
    """lam * p_memory + (1 - lam) * p_prior with lam = n / (n + strength): the memory's share grows
    with its evidence n (effective sightings); both inputs are normalised first."""
    if strength <= 0:
        raise ValueError(f"prior strength must be positive, got {strength}")
    if n < 0:
        raise ValueError(f"evidence must be non-negative, got {n}")
    pm, pp = (_normalised(v, what) for v, what in ((p_memory, "memory belief"), (p_prior, "prior")))
    if pm.shape != pp.shape:
        raise ValueError(f"memory belief has {pm.size} values, prior {pp.size}")
    lam = n / (n + strength)
    return lam * pm + (1.0 - lam) * pp


def floor_mass(p: Any, i: int, floor: float) -> np.ndarray:
    """p with entry i raised to at least `floor` of the mass, the others scaled to share the rest."""
    if not 0.0 <= floor <= 1.0:
        raise ValueError(f"floor must lie in [0, 1], got {floor}")
    p = _normalised(p, "belief")
    if p[i] >= floor:
        return p
    rest = 1.0 - p[i]
    out = p * ((1.0 - floor) / rest) if rest > 0 else np.zeros_like(p)
    out[i] = floor
    return out


def belief_for(store: Any, target: str, boxes: Sequence[Box], *, now: float | None = None,
               half_life: float | None = DEFAULT_HALF_LIFE, miss_weight: float = DEFAULT_MISS_WEIGHT,
               newest_floor: float = DEFAULT_NEWEST_FLOOR, prior: Any = None,
               prior_strength: float = DEFAULT_PRIOR_STRENGTH, prior_weight: float = 0.05,
               max_components: int = 6, min_score: float | None = None, seed: int = 0) -> tuple[Belief, Evidence]:
    """The belief over `boxes` that `target` is in each, from what `store` (an ObservationStore, or
    None: no memory) recorded up to `now` (days; None: everything), and the evidence behind it.

    The GMM's mass per box is mixed with a uniform `prior_weight` (no receptacle is ruled out), then
    forgetting, the prior and misses apply as the module docstring says. `half_life` None is a
    static memory: recency, the newest sighting and misses play no part.

    Sightings carry a score (the evidence the perception gave them): those below `min_score` are
    rejected (counted in `Evidence.rejected`), the others weigh in the fit by their score, so a
    doubtful sighting counts less than a sure one.
    """
    if half_life is not None and half_life <= 0:
        raise ValueError(f"half_life must be positive (days) or None, got {half_life}")
    if not 0.0 <= miss_weight <= 1.0:
        raise ValueError(f"miss_weight must lie in [0, 1], got {miss_weight}")
    ids = [b.id for b in boxes]
    known = set(ids)
    if store is None:
        xyz, times, rids, scores = np.zeros((0, 3)), np.zeros(0), [], np.zeros(0)
    else:
        xyz, times, rids, scores = store.positions(target, until=now, scores=True)
        rids = [r if r in known else None for r in rids]
    keep = np.ones(len(xyz), bool) if min_score is None else scores >= min_score
    rejected = int((~keep).sum())
    xyz, times, scores = xyz[keep], times[keep], scores[keep]
    rids = [r for r, k in zip(rids, keep) if k]
    n = len(xyz)
    at = float(times.max()) if now is None and n else float(now or 0.0)
    w = recency_weights(times, at, half_life) if half_life is not None else np.ones(n)
    score_w = np.clip(scores, 1e-3, 1.0)
    w = w * score_w
    ev = {"sightings": n, "weight": float(w.sum()), "rejected": rejected, "receptacles": tuple(rids)}
    if n == 0:
        belief = Belief.uniform(ids)
    else:
        gmm = LocationGMM(max_components=max_components, half_life=half_life, random_state=seed)
        gmm.fit(xyz, times=times, now=at, sample_weight=score_w, receptacles=boxes, receptacle_ids=rids)
        belief = Belief.from_gmm(gmm, boxes, prior_weight=prior_weight, rng=seed)
    p = belief.p
    if half_life is not None:
        placed = [k for k, r in enumerate(rids) if r is not None]
        if placed:
            k = placed[-1]  # the store lists sightings oldest first
            ev["newest"] = rids[k]
            ev["floor"] = newest_floor * float(w[k])
            p = floor_mass(p, belief.index(rids[k]), ev["floor"])
    if prior is not None:
        ev["prior_share"] = prior_strength / (ev["weight"] + prior_strength)
        p = mix_prior(p, prior, ev["weight"], prior_strength)
    belief = Belief(ids, p)
    if half_life is not None and store is not None and miss_weight > 0:
        ev["miss_factor"] = _apply_misses(belief, store.misses(label=target, until=now), rids, times, at,
                                          half_life, miss_weight)
    return belief, Evidence(**ev)


def _apply_misses(belief: Belief, misses: Sequence[Any], rids: Sequence[str | None], times: np.ndarray,
                  now: float, half_life: float, miss_weight: float) -> dict[str, float]:
    """Scale each receptacle missed since the object was last seen there (in place); returns the
    factor applied per receptacle."""
    last_seen: dict[str, float] = {}
    for r, t in zip(rids, times):
        if r is not None:
            last_seen[r] = max(last_seen.get(r, -np.inf), float(t))
    factor: dict[str, float] = {}
    for m in misses:
        r = m.receptacle_id
        if r not in belief.ids or m.time <= last_seen.get(r, -np.inf):
            continue
        q = miss_weight * float(recency_weights([m.time], now, half_life)[0])
        belief.update_miss(r, q)
        factor[r] = factor.get(r, 1.0) * (1.0 - q)
    return factor


def _normalised(v: Any, what: str) -> np.ndarray:
    v = np.asarray(v, dtype=float).reshape(-1)
    if v.size == 0 or np.any(v < 0) or not np.all(np.isfinite(v)) or v.sum() <= 0:
        raise ValueError(f"{what} must be finite, non-negative and not all zero")
    return v / v.sum()
