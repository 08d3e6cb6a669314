"""The location model: BIC picks the number of clusters; degenerate input; options."""

import numpy as np
import pytest

from memory.boxes import Box
from memory.gmm import LocationGMM, recency_weights


def blobs(centers, n_each, std=0.05, seed=0):
    rng = np.random.default_rng(seed)
    return np.concatenate([np.asarray(c) + std * rng.standard_normal((n_each, 3)) for c in centers])


@pytest.mark.parametrize("centers", [
    [(0, 0, 0)],
    [(0, 0, 0), (1, 0, 0)],
    [(0, 0, 0), (1, 0, 0), (0, 1, 0.5)],
    [(0, 0, 0), (1, 0, 0), (0, 1, 0.5), (1, 1, 1)],
])
def test_bic_recovers_number_of_separated_clusters(centers):
    g = LocationGMM(max_components=6).fit(blobs(centers, 60))
    assert g.n_components_ == len(centers)
    assert np.allclose(g.weights_.sum(), 1)
    # every true centre has a fitted mean within 5 cm
    d = np.linalg.norm(g.means_[:, None] - np.asarray(centers, float)[None], axis=-1)
    assert np.all(d.min(axis=0) < 0.05)


def test_degenerate_inputs():
    empty = LocationGMM().fit(np.zeros((0, 3)))
    assert empty.is_empty and empty.n_components_ == 0
    assert np.all(np.isneginf(empty.score_samples(np.zeros((2, 3)))))
    with pytest.raises(ValueError, match="no observations"):
        empty.sample(3)
    one = LocationGMM().fit([[1.0, 2.0, 3.0]])
    assert one.n_components_ == 1 and np.allclose(one.means_[0], [1, 2, 3])
    two = LocationGMM(max_components=6).fit([[0, 0, 0], [1, 0, 0]])  # two places a metre apart: two blobs
    assert two.n_components_ == 2
    assert np.allclose(sorted(two.means_[:, 0]), [0, 1], atol=1e-6)
    dup = LocationGMM(max_components=6).fit(np.tile([0.5, 0.5, 0.5], (7, 1)))
    assert dup.n_components_ == 1
    assert np.all(np.isfinite(dup.score_samples([[0.5, 0.5, 0.5]])))
    few = LocationGMM(max_components=6).fit(blobs([(0, 0, 0), (2, 0, 0)], 2))  # 4 points, K = 6
    assert few.n_components_ == 2  # one per place, not one per point
    assert np.allclose(sorted(few.means_[:, 0]), [0, 2], atol=0.1)
    with pytest.raises(ValueError, match="NaN"):
        LocationGMM().fit([[0, 0, 0], [np.nan, 1, 1]])
    with pytest.raises(ValueError, match=r"\(n, d\)"):
        LocationGMM().fit(np.zeros((2, 3, 1)))
    with pytest.raises(ValueError, match="not fitted"):
        LocationGMM().score_samples([[0, 0, 0]])


def test_sample_and_score_agree_with_the_fit():
    X = blobs([(0, 0, 0), (1, 0, 0)], 100)
    g = LocationGMM().fit(X)
    S = g.sample(20000, rng=1)
    assert abs(np.mean(S[:, 0] > 0.5) - np.mean(X[:, 0] > 0.5)) < 0.03
    # density is higher at a centre than between the clusters
    ll = g.score_samples([[0, 0, 0], [0.5, 0, 0]])
    assert ll[0] > ll[1] + 10


def test_dirichlet_option_prunes_components():
    X = blobs([(0, 0, 0), (1, 0, 0)], 5)
    g = LocationGMM(max_components=6, method="dirichlet").fit(X)
    assert np.isclose(g.weights_.sum(), 1)
    heavy = np.argsort(g.weights_)[-2:]  # ten points of two places: two components carry them
    assert g.weights_[heavy].sum() > 0.95
    assert np.allclose(sorted(g.means_[heavy, 0]), [0, 1], atol=0.1)
    big = LocationGMM(max_components=6, method="dirichlet").fit(blobs([(0, 0, 0), (1, 0, 0)], 100))
    assert np.sum(big.weights_ > 0.05) == 2


def test_recency_weighting_follows_the_recent_habit():
    old = blobs([(0, 0, 0)], 60, seed=1)
    new = blobs([(2, 0, 0)], 20, seed=2)
    X = np.concatenate([old, new])
    times = np.concatenate([np.zeros(60), np.full(20, 100.0)])
    plain = LocationGMM().fit(X)
    recent = LocationGMM(half_life=10.0).fit(X, times=times)
    near_new = lambda g: g.weights_[np.argmin(np.abs(g.means_[:, 0] - 2))]
    assert near_new(plain) < 0.4
    assert near_new(recent) > 0.95
    assert np.allclose(recency_weights([0, 10, 20], now=20, half_life=10), [0.25, 0.5, 1.0])
    with pytest.raises(ValueError, match="times"):
        LocationGMM(half_life=5).fit(X)


def test_receptacle_informed_candidate():
    boxes = [Box("drawer_0", (0, 0, 0), (0.2, 0.2, 0.1)), Box("drawer_1", (0.5, 0, 0), (0.2, 0.2, 0.1)),
             Box("shelf_0", (3, 3, 1), (0.3, 0.2, 0.05))]
    X = blobs([(0, 0, 0), (0.5, 0, 0)], 4, std=0.03)
    g = LocationGMM(max_components=6).fit(X, receptacles=boxes)
    assert "receptacles k=2 spherical" in g.bic_
    assert g.init_ == "receptacles-spherical"  # 4 points a drawer: too few for full covariances
    assert g.n_components_ == 2 and np.allclose(sorted(g.means_[:, 0]), [0, 0.5], atol=0.05)
    ids = ["drawer_0"] * 4 + ["drawer_1"] * 4
    g2 = LocationGMM().fit(X, receptacles=boxes, receptacle_ids=ids)
    assert "receptacles k=2 full" in g2.bic_
    with pytest.raises(ValueError, match="not given"):
        LocationGMM().fit(X, receptacles=boxes, receptacle_ids=["fridge_0"] * 8)


