"""Where an object is usually kept: a Gaussian mixture over the world positions it was seen at.

`LocationGMM` follows scikit-learn's estimator shape (hyper-parameters in the constructor, `fit`
learns, learned attributes end in `_`) and uses `GaussianMixture` / `BayesianGaussianMixture` for
the fitting itself. What it adds is what the seed paper needed and did not finish: the number of
components chosen by BIC, a candidate started at the receptacles the object was seen in, a
Dirichlet-process option for small data, recency weighting, and sane answers on degenerate input.
"""
from __future__ import annotations

import warnings
from typing import Any, Sequence

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.mixture import BayesianGaussianMixture, GaussianMixture

from memory.boxes import containing

_LOG_2PI = np.log(2.0 * np.pi)
_THREADS = None  # threadpoolctl controller, made on first fit


def _one_blas_thread():
    """Run the fit with one BLAS thread: the matrices are 3x3, and on a busy 2-core machine
    OpenBLAS's second thread turned a 60 ms fit into 2-3 s (measured)."""
    global _THREADS
    if _THREADS is None:
        from threadpoolctl import ThreadpoolController

        _THREADS = ThreadpoolController()
    return _THREADS.limit(limits=1, user_api="blas")


def recency_weights(times: Any, now: float, half_life: float) -> np.ndarray:
    """Weight 1 for an observation made `now`, 1/2 one half-life earlier, and so on."""
    if half_life <= 0:
        raise ValueError(f"half_life must be positive, got {half_life}")
    age = np.maximum(float(now) - np.asarray(times, dtype=float), 0.0)
    return np.power(0.5, age / half_life)


def _check_points(X: Any) -> np.ndarray:
    X = np.asarray(X, dtype=float)
    if X.ndim == 1 and X.size == 0:
        X = X.reshape(0, 3)
    if X.ndim != 2:
        raise ValueError(f"observations must be an (n, d) array, got shape {X.shape}")
    bad = ~np.all(np.isfinite(X), axis=1)
    if bad.any():
        rows = np.flatnonzero(bad)
        raise ValueError(f"{len(rows)} observation row(s) contain NaN or inf (rows {rows[:5].tolist()}"
                         f"{'...' if len(rows) > 5 else ''}); drop them before fitting")
    return X


class LocationGMM:
    """A mixture of full-covariance Gaussians over an object's observed positions.

    method: "bic" fits k = 1..max_components with EM (n_init k-means++ starts each) and keeps the
        lowest BIC; "dirichlet" fits a truncated Dirichlet-process mixture (variational), which
        prunes unneeded components itself and is steadier on a handful of points.
    reg_covar: added to every covariance diagonal (m^2): the floor on placement spread, so one
        sighting is a blob of about sqrt(reg_covar) metres, not a spike.
    half_life: if given (days, the store's clock), older observations count less (needs `times`
        in `fit`; `now` defaults to the newest time). `memory.recall` uses it.
    receptacle_init: when receptacles are given to `fit`, also try one component per receptacle
        the object was seen in, started at those receptacles (compared by BIC with the rest).
    """

    def __init__(self, max_components: int = 6, *, method: str = "bic", n_init: int = 2,
                 reg_covar: float = 1e-3, half_life: float | None = None,
                 receptacle_init: bool = True, max_iter: int = 200, tol: float = 1e-3,
                 random_state: int | None = 0) -> None:
        self.max_components = max_components
        self.method = method
        self.n_init = n_init
        self.reg_covar = reg_covar
        self.half_life = half_life
        self.receptacle_init = receptacle_init
        self.max_iter = max_iter
        self.tol = tol
        self.random_state = random_state

    # -- fitting -------------------------------------------------------------------------------
    def fit(self, X: Any, *, times: Any = None, now: float | None = None,
            sample_weight: Any = None, receptacles: Sequence[Any] | None = None,
            receptacle_ids: Sequence[str | None] | None = None) -> "LocationGMM":
        """Fit to positions X (n, d). `receptacles` are `Box`es (memory.boxes); `receptacle_ids` names
        the receptacle each sighting was in (None: open surface); without ids, points are
        assigned to the boxes that contain them."""
        if self.method not in ("bic", "dirichlet"):
            raise ValueError(f"unknown method {self.method!r}; use 'bic' or 'dirichlet'")
        if self.max_components < 1:
            raise ValueError("max_components must be at least 1")
        X = _check_points(X)
        n, d = X.shape
        w = np.ones(n) if sample_weight is None else np.asarray(sample_weight, dtype=float).reshape(-1)
        if self.half_life is not None:
            if times is None:
                raise ValueError("half_life needs the observation times")
            times = np.asarray(times, dtype=float).reshape(-1)
            w = w * recency_weights(times, times.max() if now is None and n else (now or 0.0),
                                    self.half_life)
        if len(w) != n or np.any(w < 0) or not np.all(np.isfinite(w)):
            raise ValueError("sample weights must be one finite non-negative number per observation")
        self.n_features_in_ = d
        self.n_obs_ = n
        self.bic_: dict[str, float] = {}
        self.init_ = "none"
        keep = w > 0
        X, w = X[keep], w[keep]
        if receptacle_ids is not None:
            receptacle_ids = [r for r, k in zip(receptacle_ids, keep) if k]
        if len(X) == 0:
            self._set_params(np.zeros(0), np.zeros((0, d)), np.zeros((0, d, d)))
            return self
        self.n_eff_ = float(w.sum() ** 2 / np.sum(w ** 2))
        self.sample_weight_ = w
        weighted = not np.allclose(w, w[0])
        n_distinct = len(np.unique(X, axis=0))
        kmax = min(self.max_components, n_distinct)
        if n_distinct == 1:  # one sighting, or the same spot again and again: one blob there
            self.init_ = "single"
            self._set_params(np.ones(1), X[:1].copy(), self.reg_covar * np.eye(d)[None])
            return self
        with warnings.catch_warnings(), _one_blas_thread():
            warnings.simplefilter("ignore", ConvergenceWarning)
            if self.method == "dirichlet":
                self._fit_dirichlet(X, w, kmax, weighted)
            else:
                self._fit_bic(X, w, kmax, weighted, receptacles, receptacle_ids)
        return self

    def _fit_bic(self, X, w, kmax, weighted, receptacles, receptacle_ids) -> None:
        best = None
        for k in range(1, kmax + 1):
            # k = 1 has one optimum (the sample mean and covariance): one start is enough.
            gm = GaussianMixture(k, covariance_type="full", reg_covar=self.reg_covar,
                                 n_init=1 if k == 1 else self.n_init, init_params="k-means++", max_iter=self.max_iter,
                                 tol=self.tol, random_state=self.random_state).fit(X)
            params = self._refine(X, w, gm) if weighted else _full_params(gm)
            bic = self._bic(X, w, *params)
            self.bic_[f"k={k}"] = bic
            if best is None or bic < best[0]:
                best = (bic, params, "k-means++")
        means0 = self._receptacle_means(X, receptacles, receptacle_ids) if self.receptacle_init else None
        if means0 is not None and len(means0) <= len(X):
            # One component per receptacle the object was seen in, started at its centre. The
            # spherical variant costs 4 parameters per receptacle, so a handful of sightings can
            # afford it where k full covariances (10 each) lose to one broad blob under BIC.
            for cov_type in ("full", "spherical"):
                gm = GaussianMixture(len(means0), covariance_type=cov_type, reg_covar=self.reg_covar,
                                     means_init=means0, max_iter=self.max_iter, tol=self.tol,
                                     random_state=self.random_state).fit(X)
                params = _full_params(gm)
                if weighted:
                    params = self._refine(X, w, gm, spherical=cov_type == "spherical")
                bic = self._bic(X, w, *params, spherical=cov_type == "spherical")
                self.bic_[f"receptacles k={len(means0)} {cov_type}"] = bic
                if bic < best[0]:
                    best = (bic, params, f"receptacles-{cov_type}")
        bic, params, self.init_ = best
        self.bic_best_ = bic
        self._set_params(*params)

    def _fit_dirichlet(self, X, w, kmax, weighted) -> None:
        bgm = BayesianGaussianMixture(
            n_components=max(1, min(self.max_components, len(X))), covariance_type="full",
            weight_concentration_prior_type="dirichlet_process", reg_covar=self.reg_covar,
            n_init=self.n_init, init_params="k-means++", max_iter=max(self.max_iter, 300),
            tol=self.tol, random_state=self.random_state).fit(X)
        params = self._refine(X, w, bgm, iters=20) if weighted else \
            _full_params(bgm)
        keep = params[0] > 1e-3  # drop components the process has switched off
        params = (params[0][keep] / params[0][keep].sum(), params[1][keep], params[2][keep])
        self.init_ = "dirichlet"
        self._set_params(*params)

    def _receptacle_means(self, X, receptacles, receptacle_ids) -> np.ndarray | None:
        """Means of a candidate model: the centres of the receptacles the object was seen in."""
        if not receptacles:
            return None
        by_id = {str(r.id): r for r in receptacles}
        if receptacle_ids is not None:
            used = [r for r in dict.fromkeys(receptacle_ids) if r is not None]
            unknown = [r for r in used if r not in by_id]
            if unknown:
                raise ValueError(f"sightings name receptacles not given to fit: {unknown}")
        else:
            inside = containing(receptacles, X)
            used = [str(receptacles[j].id) for j in np.flatnonzero(inside.any(axis=0))]
        if not used:
            return None
        return np.array([np.asarray(by_id[r].center, dtype=float) for r in used])

    def _refine(self, X, w, gm, iters: int | None = None, spherical: bool = False):
        """Weighted EM from a scikit-learn fit: its E-step, a weighted M-step (recency weights)."""
        weights, means, covs = _full_params(gm)
        d = X.shape[1]
        prev = -np.inf
        for _ in range(iters or self.max_iter):
            log_r = _component_log_density(X, weights, means, covs)
            ll_point = np.logaddexp.reduce(log_r, axis=1)
            resp = np.exp(log_r - ll_point[:, None]) * w[:, None]
            nk = resp.sum(axis=0) + 10 * np.finfo(float).eps
            means = resp.T @ X / nk[:, None]
            for k in range(len(nk)):
                diff = X - means[k]
                scatter = (resp[:, k, None] * diff).T @ diff / nk[k]
                if spherical:
                    scatter = np.trace(scatter) / d * np.eye(d)
                covs[k] = scatter + self.reg_covar * np.eye(d)
            weights = nk / nk.sum()
            ll = float(np.sum(w * ll_point) / w.sum())
            if abs(ll - prev) < self.tol:
                break
            prev = ll
        return weights, means, covs

    def _bic(self, X, w, weights, means, covs, spherical: bool = False) -> float:
        k, d = means.shape
        n_params = k * (1 if spherical else d * (d + 1) / 2) + k * d + (k - 1)
        scale = self.n_eff_ / w.sum()  # weights rescaled so that they sum to the effective n
        ll = float(np.sum(scale * w * self._log_density(X, weights, means, covs)))
        return n_params * np.log(self.n_eff_) - 2.0 * ll

    def _set_params(self, weights, means, covs) -> None:
        self.weights_ = np.asarray(weights, dtype=float)
        self.means_ = np.asarray(means, dtype=float)
        self.covariances_ = np.asarray(covs, dtype=float)
        self.n_components_ = len(self.weights_)
        self.cholesky_ = np.linalg.cholesky(self.covariances_) if self.n_components_ else self.covariances_

    # -- using the model -----------------------------------------------------------------------
    @property
    def is_empty(self) -> bool:
        """True when fitted on no observations: callers fall back to a prior."""
        self._check_fitted()
        return self.n_components_ == 0

    def _check_fitted(self) -> None:
        if not hasattr(self, "weights_"):
            raise ValueError("LocationGMM is not fitted yet; call fit first")

    @staticmethod
    def _log_density(X, weights, means, covs) -> np.ndarray:
        return np.logaddexp.reduce(_component_log_density(X, weights, means, covs), axis=1)

    def score_samples(self, X: Any) -> np.ndarray:
        """Log density of each point (n,); -inf everywhere for a model fitted on nothing."""
        self._check_fitted()
        X = _check_points(X)
        if self.n_components_ == 0:
            return np.full(len(X), -np.inf)
        return self._log_density(X, self.weights_, self.means_, self.covariances_)

    def sample(self, n: int, rng: np.random.Generator | int | None = None) -> np.ndarray:
        """n points drawn from the mixture, (n, d). Refuses an empty model."""
        self._check_fitted()
        if self.n_components_ == 0:
            raise ValueError("cannot sample from a location model fitted on no observations")
        rng = np.random.default_rng(rng)
        comp = rng.choice(self.n_components_, size=n, p=self.weights_)
        z = rng.standard_normal((n, self.means_.shape[1]))
        return self.means_[comp] + np.einsum("nij,nj->ni", self.cholesky_[comp], z)

    def map_component(self) -> int:
        """Index of the heaviest component (the mode the paper's `gmm-map` looks at)."""
        self._check_fitted()
        if self.n_components_ == 0:
            raise ValueError("empty location model has no components")
        return int(np.argmax(self.weights_))


def _full_params(gm: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(weights, means, full covariances) of a fitted scikit-learn mixture, copies."""
    cov = np.asarray(gm.covariances_, dtype=float)
    d = gm.means_.shape[1]
    if gm.covariance_type == "spherical":
        cov = cov[:, None, None] * np.eye(d)[None]
    elif gm.covariance_type == "diag":
        cov = np.stack([np.diag(c) for c in cov])
    elif gm.covariance_type == "tied":
        cov = np.repeat(cov[None], len(gm.weights_), axis=0)
    return gm.weights_.copy(), gm.means_.copy(), cov.copy()


def _component_log_density(X, weights, means, covs) -> np.ndarray:
    """log(w_k N(x | mu_k, S_k)) for every point and component, (n, k)."""
    n, d = X.shape
    L = np.linalg.cholesky(covs)
    out = np.empty((n, len(weights)))
    for k in range(len(weights)):
        sol = np.linalg.solve(L[k], (X - means[k]).T)  # L^-1 (x - mu)
        logdet = 2.0 * np.sum(np.log(np.diag(L[k])))
        out[:, k] = np.log(weights[k] + 1e-300) - 0.5 * (d * _LOG_2PI + logdet + np.sum(sol ** 2, axis=0))
    return out
