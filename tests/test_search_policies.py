"""Search policies: one interface; `next`, `plan` and `order_distribution` agree; all find."""
import numpy as np
import pytest

from memory.belief import Belief
from memory.boxes import Box
from policies.robot.search import POLICY_NAMES, CostModel, make_policy, search

PLACES = {"a": (0, 0, 0), "b": (1, 0, 0), "c": (5, 0, 0), "d": (0, 3, 0)}
BELIEF = {"a": 0.1, "b": 0.5, "c": 0.4, "d": 0.0}
TRUTH = {"a": 0.7, "b": 0.1, "c": 0.1, "d": 0.1}


def policy(name, **kw):
    return make_policy(name, PLACES, truth=TRUTH, **kw)


@pytest.mark.parametrize("name", POLICY_NAMES)
@pytest.mark.parametrize("hidden", list(PLACES))
def test_every_policy_finds_the_object_eventually(name, hidden):
    for seed in range(5):
        seq = search(policy(name), BELIEF, (0, 0, 0), lambda r: r == hidden, rng=seed)
        assert seq[-1] == hidden
        assert len(seq) == len(set(seq)) <= len(PLACES)  # never searches a place twice


def test_deterministic_choices():
    start = (0, 0, 0)
    assert policy("gmm-map").next(BELIEF, start) == "b"
    assert policy("oracle").next(BELIEF, start) == "a"  # ignores the learned belief
    assert policy("gmm-map").next(BELIEF, start, searched={"b"}) == "c"
    # bayes: p/c with c = d/0.5 + 2: a 0.1/2, b 0.5/4, c 0.4/12 -> b; then from b: a 0.1/4, c 0.4/10
    bayes = policy("bayes")
    assert bayes.plan(BELIEF, start)[0].tolist() == [1, 2, 0, 3]
    cheap_open = policy("bayes", cost=CostModel(speed=0.5, open_time=0.0))
    assert cheap_open.next(BELIEF, (0.1, 0, 0)) == "a"  # standing next to a: 0.1/0.2 beats 0.5/1.8
    # ties in probability go to the closer place
    assert make_policy("gmm-map", PLACES).next({"a": 0.5, "b": 0.0, "c": 0.5, "d": 0.0}, (4, 0, 0)) == "c"


def test_accepts_boxes_and_belief_objects():
    boxes = [Box(k, v, (0.1, 0.1, 0.1)) for k, v in PLACES.items()]
    b = Belief(list(BELIEF), list(BELIEF.values()))
    assert make_policy("bayes", boxes).next(b, (0, 0, 0)) == "b"
    with pytest.raises(ValueError, match="unknown search policy"):
        make_policy("greedy", boxes)
    with pytest.raises(ValueError, match="truth"):
        make_policy("oracle", boxes)
    with pytest.raises(KeyError, match="not given"):
        make_policy("gmm-map", {"a": (0, 0, 0)}).next(BELIEF, (0, 0, 0))


@pytest.mark.parametrize("name", ["random", "gmm-sample"])
def test_plan_next_and_order_law_agree(name):
    """The vectorised plan, the exact order law and the one-step-at-a-time loop are one policy."""
    pol = policy(name)
    orders, probs = pol.order_distribution(BELIEF, (0, 0, 0))
    assert np.isclose(probs.sum(), 1)
    law = {tuple(o): p for o, p in zip(orders.tolist(), probs)}
    n = 20000
    drawn = pol.plan(BELIEF, (0, 0, 0), rng=0, n=n)
    ids = list(BELIEF)
    rng = np.random.default_rng(1)
    looped = [tuple(ids.index(r) for r in search(pol, BELIEF, (0, 0, 0), lambda r: False, rng=rng,
                                                 max_steps=4)) for _ in range(3000)]
    for sample, tol in ((drawn, 0.015), (np.array(looped), 0.035)):
        u, c = np.unique(sample, axis=0, return_counts=True)
        for o, f in zip(map(tuple, u.tolist()), c / c.sum()):
            assert abs(f - law.get(o, 0.0)) < tol, (o, f, law.get(o))
    if name == "gmm-sample":  # d has zero probability: always last
        assert np.all(drawn[:, -1] == 3)
        # Plackett-Luce by hand for (b, c, a, d): 0.5 * 0.4/0.5 * 0.1/0.1 * 1
        assert law[(1, 2, 0, 3)] == pytest.approx(0.4)


def test_the_cost_aware_oracle_is_bayes_told_the_truth():
    truth = {"a": 0.1, "b": 0.5, "c": 0.4, "d": 0.0}
    cost = make_policy("oracle-cost", PLACES, truth=truth)
    bayes = make_policy("bayes", PLACES)
    assert cost.plan(BELIEF, (0, 0, 0))[0].tolist() == bayes.plan(truth, (0, 0, 0))[0].tolist()
    assert cost.next({"a": 1.0, "b": 0.0, "c": 0.0, "d": 0.0}, (0, 0, 0)) == bayes.next(truth, (0, 0, 0))  # ignores the belief
    with pytest.raises(ValueError, match="true distribution"):
        make_policy("oracle-cost", PLACES)
