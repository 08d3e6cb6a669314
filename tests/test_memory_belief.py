"""Belief over receptacles: GMM mass per box, prior, negative evidence by hand."""

import numpy as np
import pytest

from memory.belief import Belief, as_belief, gmm_mass
from memory.boxes import Box
from memory.gmm import LocationGMM


def test_miss_update_matches_hand_computation():
    b = Belief(["a", "b", "c"], [0.5, 0.3, 0.2])
    b.update_miss("a", q=0.8)
    # a: 0.5 * 0.2 = 0.1; total 0.1 + 0.3 + 0.2 = 0.6
    assert np.allclose(b.p, [0.1 / 0.6, 0.3 / 0.6, 0.2 / 0.6])
    b.update_miss("b", q=1.0)
    assert np.allclose(b.p, [1 / 3, 0, 2 / 3])
    b.update_miss("a", 1.0).update_miss("c", 1.0)
    assert np.allclose(b.p, 1 / 3)  # everything ruled out: back to uniform
    with pytest.raises(ValueError):
        b.update_miss("a", 1.5)
    with pytest.raises(KeyError, match="unknown receptacle"):
        b.update_miss("zzz")


def test_from_gmm_mass_and_prior():
    boxes = [Box("drawer_0", (0, 0, 0), (0.2, 0.2, 0.2)), Box("drawer_1", (1, 0, 0), (0.2, 0.2, 0.2)),
             Box("fridge_0", (3, 0, 0), (0.3, 0.3, 0.5))]
    rng = np.random.default_rng(0)
    X = np.concatenate([0.03 * rng.standard_normal((75, 3)), [1, 0, 0] + 0.03 * rng.standard_normal((25, 3))])
    g = LocationGMM().fit(X)
    m = gmm_mass(g, boxes, n_samples=40000, rng=1)
    assert np.allclose(m, [0.75, 0.25, 0.0], atol=0.02)
    b = Belief.from_gmm(g, boxes, prior_weight=0.03, n_samples=40000, rng=1)
    assert np.isclose(b.p.sum(), 1)
    assert b["fridge_0"] == pytest.approx(0.01, abs=1e-3)  # never seen there: prior only
    assert b.most_likely() == "drawer_0"
    empty = Belief.from_gmm(LocationGMM().fit(np.zeros((0, 3))), boxes, prior={"fridge_0": 3, "drawer_0": 1})
    assert np.allclose(empty.p, [0.25, 0, 0.75])
    assert as_belief({"a": 1, "b": 3})["b"] == 0.75


def test_a_belief_restricted_to_some_receptacles():
    b = Belief(["a", "b", "c"], [0.5, 0.3, 0.2])
    r = b.restricted(["b", "c"])
    assert r.as_dict() == pytest.approx({"a": 0.0, "b": 0.6, "c": 0.4})
    assert Belief(["a", "b", "c"], [1.0, 0.0, 0.0]).restricted(["b", "c"]).as_dict() == \
        pytest.approx({"a": 0.0, "b": 0.5, "c": 0.5})  # no mass there: uniform over them
