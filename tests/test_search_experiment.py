"""The abstract search experiment: closed forms on a toy case, the paper's qualitative result,
the exact (pattern-counting) scorer against per-placement scoring, input checks, the command."""
import argparse
import itertools
import json

import numpy as np
import pytest

from policies.robot.search import make_policy
from policies.evaluation.search_experiment import (Cluster, Habit, SearchConfig, default_habits, expected_outcomes,
                                        load_habit, run_sweep, run_trial, score_orders)

# Far-apart places, no placement noise: every placement is found exactly at its own place.
TOY = Habit("toy", (Cluster((0, 0, 0), 0.6, 0.0), Cluster((4, 0, 0), 0.3, 0.0), Cluster((0, 3, 0), 0.1, 0.0)))
START = np.array([0.0, -1.0, 0.0])


def closed_form(order, w, pts, start):
    """first-try success, expected checks, expected distance for a fixed order."""
    legs = np.linalg.norm(np.diff(np.vstack([start, pts[list(order)]]), axis=0), axis=1)
    cum = np.cumsum(legs)
    return (w[order[0]], sum((i + 1) * w[o] for i, o in enumerate(order)),
            sum(cum[i] * w[o] for i, o in enumerate(order)))


def test_toy_case_matches_closed_form():
    cfg = SearchConfig(sizes=(2000,), repeats=1, test_size=100_000, start=tuple(START), prior_weight=0.0)
    res, _ = run_trial(TOY, 2000, cfg, np.random.default_rng(5))
    w, pts = TOY.weights, TOY.centers
    tol = 0.01  # 100,000 multinomial placements: sd of a frequency <= 0.0016
    f, k, d = closed_form((0, 1, 2), w, pts, START)
    for name in ("oracle", "gmm-map"):
        assert res[name]["first"] == pytest.approx(f, abs=tol)
        assert res[name]["checks"] == pytest.approx(k, abs=3 * tol)
        assert res[name]["distance"] == pytest.approx(d, abs=0.05)
        assert res[name]["found"] == 1.0
    perms = list(itertools.permutations(range(3)))
    rand = np.mean([closed_form(p, w, pts, START) for p in perms], axis=0)
    assert res["random"]["first"] == pytest.approx(1 / 3, abs=tol)
    assert res["random"]["checks"] == pytest.approx(2.0, abs=3 * tol)
    assert res["random"]["distance"] == pytest.approx(rand[2], abs=0.05)
    # probability matching: first-try success is sum w^2, not max w
    assert res["gmm-sample"]["first"] == pytest.approx(np.sum(w ** 2), abs=tol)
    assert res["gmm-sample"]["first_point"] == pytest.approx(np.sum(w ** 2), abs=tol)


def test_pattern_counting_equals_per_placement_scoring():
    habit = default_habits()[0]
    places = habit.places()
    pts = np.array([p.center for p in places])
    rng = np.random.default_rng(0)
    Y, _ = habit.sample(50_000, rng)
    hit = np.linalg.norm(Y[:, None] - pts[None], axis=-1) <= 0.3
    belief = {p.id: w for p, w in zip(places, (0.5, 0.3, 0.2))}
    for name in ("random", "gmm-sample", "bayes"):
        pol = make_policy(name, places)
        orders, probs = pol.order_distribution(belief, START)
        exact = expected_outcomes(orders, probs, hit, pts, START)
        s = score_orders(pol.plan(belief, START, rng=1, n=len(Y)), hit, pts, START)
        assert s["first"].mean() == pytest.approx(exact["first"], abs=0.01)
        assert s["checks"].mean() == pytest.approx(exact["checks"], abs=0.02)
        assert s["distance"].mean() == pytest.approx(exact["distance"], rel=0.01)


def test_paper_result_and_beating_it_small_sweep():
    cfg = SearchConfig(sizes=(1, 50), repeats=3, test_size=20_000)
    out = run_sweep(default_habits(), cfg, keep_size=None)
    r = {(x["distribution"], x["policy"], x["train_size"]): x for x in out["results"]}
    ft = lambda d, p, n: r[(d, p, n)]["first_try_success"]["mean"]
    assert ft("one", "gmm-sample", 50) > ft("one", "random", 50) + 0.1  # learned beats random
    assert abs(ft("two", "gmm-sample", 50) - ft("two", "random", 50)) < 0.03  # ... not on uniform
    assert ft("one", "oracle", 50) - ft("one", "gmm-map", 50) < 0.03
    assert ft("one", "gmm-map", 50) > ft("one", "gmm-sample", 50) + 0.1
    assert r[("one", "bayes", 50)]["expected_checks"] <= 1.05 * r[("one", "oracle", 50)]["expected_checks"]
    lo, hi = r[("one", "random", 1)]["first_try_success"]["ci95"]
    assert lo <= ft("one", "random", 1) <= hi
    again = run_sweep(default_habits(), cfg, keep_size=None)
    assert again["results"] == out["results"]  # same seed, same numbers


def test_load_habit_and_bad_input(tmp_path):
    good = tmp_path / "keys.json"
    good.write_text(json.dumps({"clusters": [{"center": [0, 0, 1], "weight": 3, "std": 0.02},
                                             {"center": [2, 0, 1], "weight": 1}]}))
    h = load_habit(good, default_std=0.04)
    assert h.name == "keys" and np.allclose(h.weights, [0.75, 0.25]) and np.allclose(h.stds[1], 0.04)
    for text, msg in (("{", "not valid JSON"), ('{"clusters": []}', "non-empty"),
                      ('{"clusters": [{"center": [0, 0]}]}', "3 finite"),
                      ('{"clusters": [{"center": [0, 0, 0], "std": -1}]}', "std"),
                      ('{"clusters": [{"center": [0, 0, 0]}, {"center": [0, 0, 0]}]}', "distinct")):
        bad = tmp_path / "bad.json"
        bad.write_text(text)
        with pytest.raises(ValueError, match=msg):
            load_habit(bad)
    with pytest.raises(FileNotFoundError):
        load_habit(tmp_path / "nope.json")
    with pytest.raises(ValueError, match="unknown policies"):
        SearchConfig(policies=("random", "psychic"))


def test_command_writes_json_and_plots(tmp_path):
    from scripts import cmd_eval_search

    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    cmd_eval_search.register(lambda group, name, help: sub.add_parser(name))
    habit = tmp_path / "h.json"
    habit.write_text(json.dumps({"clusters": [{"center": [0, 0, 0], "weight": 0.8},
                                              {"center": [1, 0, 0], "weight": 0.2}]}))
    args = parser.parse_args(["search", "--habit", str(habit), "--sizes", "1,5", "--repeats", "2",
                              "--test-size", "2000", "--start", "0,1,0", "--projection-size", "5",
                              "--json", str(tmp_path / "out.json"), "--plots", str(tmp_path / "plots"),
                              "--quiet"])
    assert args.func(args) == 0
    out = json.loads((tmp_path / "out.json").read_text())
    assert {"results", "config", "wall_s"} <= set(out)
    row = out["results"][0]
    assert {"distribution", "policy", "train_size", "first_try_success", "expected_checks",
            "expected_distance"} <= set(row)
    assert len(out["results"]) == 2 * 5 and out["config"]["start"] == [0.0, 1.0, 0.0]
    for png in ("search_success.png", "search_projection.png"):
        assert (tmp_path / "plots" / png).stat().st_size > 1000
    bad = parser.parse_args(["search", "--start", "1,2", "--quiet"])
    with pytest.raises(ValueError, match="--start"):
        bad.func(bad)
