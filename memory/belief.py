"""Belief over receptacles: the probability that the object is in each one, now.

It starts from the location model (the GMM's probability mass inside each receptacle's interior
box, plus a small prior so that a receptacle never seen holding the object is not ruled out) and
takes negative evidence: searching a receptacle without finding the object scales its mass by
(1 - q), q the probability that a search there would have found the object, then renormalises.
"""
from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from memory.boxes import containing


class Belief:
    """Probabilities over named places (receptacle ids), kept normalised. Cheap to copy."""

    __slots__ = ("ids", "p", "_index")

    def __init__(self, ids: Sequence[str], p: Any) -> None:
        ids = [str(i) for i in ids]
        p = np.asarray(p, dtype=float).reshape(-1).copy()
        if len(ids) != len(p):
            raise ValueError(f"{len(ids)} ids but {len(p)} probabilities")
        if len(set(ids)) != len(ids):
            raise ValueError(f"belief ids must be unique, got {ids}")
        if len(ids) == 0:
            raise ValueError("a belief needs at least one place")
        if np.any(p < 0) or not np.all(np.isfinite(p)):
            raise ValueError("probabilities must be finite and non-negative")
        s = p.sum()
        self.ids = ids
        self.p = p / s if s > 0 else np.full(len(p), 1.0 / len(p))
        self._index = {k: i for i, k in enumerate(ids)}

    # -- construction --------------------------------------------------------------------------
    @classmethod
    def uniform(cls, ids: Sequence[str]) -> "Belief":
        return cls(ids, np.ones(len(ids)))

    @classmethod
    def from_mapping(cls, probs: Mapping[str, float]) -> "Belief":
        return cls(list(probs.keys()), list(probs.values()))

    @classmethod
    def from_gmm(cls, gmm: Any, receptacles: Sequence[Any], *, prior: Any = None,
                 prior_weight: float = 0.05, n_samples: int = 20000,
                 rng: np.random.Generator | int | None = 0) -> "Belief":
        """Mix the GMM's mass per receptacle (Monte Carlo, `n_samples` draws) with a prior.

        p = (1 - prior_weight) * mass / sum(mass) + prior_weight * prior, prior uniform unless
        given (sequence aligned with `receptacles`, or a mapping id -> weight). A model fitted on
        no observations, or one whose mass falls outside every box, gives the prior alone.
        """
        if not 0.0 <= prior_weight <= 1.0:
            raise ValueError(f"prior_weight must lie in [0, 1], got {prior_weight}")
        ids = [str(r.id) for r in receptacles]
        pr = _prior_vector(ids, prior)
        mass = gmm_mass(gmm, receptacles, n_samples=n_samples, rng=rng)
        if mass.sum() <= 0:
            return cls(ids, pr)
        return cls(ids, (1.0 - prior_weight) * mass / mass.sum() + prior_weight * pr)

    # -- access --------------------------------------------------------------------------------
    def __getitem__(self, rid: str) -> float:
        return float(self.p[self._index[rid]])

    def __len__(self) -> int:
        return len(self.ids)

    def index(self, rid: str) -> int:
        try:
            return self._index[rid]
        except KeyError:
            raise KeyError(f"unknown receptacle {rid!r}; the belief holds {self.ids}") from None

    def as_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in zip(self.ids, self.p)}

    def copy(self) -> "Belief":
        b = object.__new__(Belief)
        b.ids, b.p, b._index = self.ids, self.p.copy(), self._index
        return b

    def most_likely(self) -> str:
        return self.ids[int(np.argmax(self.p))]

    def restricted(self, ids: Sequence[str]) -> "Belief":
        """The belief conditioned on the object being in one of `ids` (what "in the fridge" means);
        uniform over them when it gives them no mass."""
        keep = np.array([i in set(ids) for i in self.ids])
        p = np.where(keep, self.p, 0.0)
        return Belief(self.ids, p if p.sum() > 0 else keep.astype(float))

    # -- evidence ------------------------------------------------------------------------------
    def update_miss(self, rid: str, q: float = 1.0) -> "Belief":
        """Searched `rid`, not found, with detection probability q: p_rid *= 1 - q; renormalise.

        Updates in place and returns self. If every place has been ruled out (q = 1 everywhere)
        the belief falls back to uniform: the model was wrong, not the world.
        """
        if not 0.0 <= q <= 1.0:
            raise ValueError(f"detection probability q must lie in [0, 1], got {q}")
        i = self.index(rid)
        p = self.p
        p[i] *= 1.0 - q
        s = p.sum()
        if s > 0:
            p /= s
        else:
            p[:] = 1.0 / len(p)
        return self

    def apply_misses(self, misses: Any, q: float | Mapping[str, float] = 1.0) -> "Belief":
        """Apply a sequence of misses (store `Miss` records or receptacle ids) in order."""
        for m in misses:
            rid = getattr(m, "receptacle_id", m)
            self.update_miss(rid, q[rid] if isinstance(q, Mapping) else q)
        return self

    def __repr__(self) -> str:
        inner = ", ".join(f"{k}: {v:.3f}" for k, v in zip(self.ids, self.p))
        return f"Belief({{{inner}}})"


def as_belief(b: Any) -> Belief:
    """A `Belief` from a Belief or a mapping id -> probability."""
    if isinstance(b, Belief):
        return b
    if isinstance(b, Mapping):
        return Belief.from_mapping(b)
    raise TypeError(f"expected a Belief or a mapping id -> probability, got {type(b).__name__}")


def gmm_mass(gmm: Any, receptacles: Sequence[Any], *, n_samples: int = 20000,
             rng: np.random.Generator | int | None = 0) -> np.ndarray:
    """Fraction of the GMM's draws inside each receptacle box, (m,). A draw inside two
    overlapping boxes counts half to each, so the masses never exceed 1 in total."""
    if gmm is None or getattr(gmm, "n_components_", 0) == 0:
        return np.zeros(len(receptacles))
    pts = gmm.sample(n_samples, rng)
    inside = containing(receptacles, pts).astype(float)
    k = inside.sum(axis=1, keepdims=True)
    share = np.divide(inside, k, out=np.zeros_like(inside), where=k > 0)
    return share.sum(axis=0) / n_samples


def _prior_vector(ids: list[str], prior: Any) -> np.ndarray:
    if prior is None:
        return np.full(len(ids), 1.0 / len(ids))
    if isinstance(prior, Mapping):
        v = np.array([float(prior.get(i, 0.0)) for i in ids])
    else:
        v = np.asarray(prior, dtype=float).reshape(-1)
        if len(v) != len(ids):
            raise ValueError(f"prior has {len(v)} values for {len(ids)} receptacles")
    if np.any(v < 0) or v.sum() <= 0:
        raise ValueError("prior weights must be non-negative and not all zero")
    return v / v.sum()
