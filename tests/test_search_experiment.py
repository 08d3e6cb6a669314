"""The abstract search experiment: closed forms on a toy case, the paper's qualitative result,
the exact (pattern-counting) scorer against per-placement scoring, the ideal learner against an
exact multinomial computation, adaptive repeats and the gaps, input checks, the command."""
import argparse
import itertools
import json

import numpy as np
import pytest

from policies.robot.search import make_policy
from policies.evaluation.search_experiment import (PointCluster, PointHabit, SearchConfig, bound_table, default_point_habits,
                                                   expected_outcomes, ideal_order_distribution, load_point_habit,
                                                   run_sweep, run_trial, score_orders)

# Far-apart places, no placement noise: every placement is found exactly at its own place.
TOY = PointHabit("toy", (PointCluster((0, 0, 0), 0.6, 0.0), PointCluster((4, 0, 0), 0.3, 0.0), PointCluster((0, 3, 0), 0.1, 0.0)))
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
    habit = default_point_habits()[0]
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
    out = run_sweep(default_point_habits(), cfg, keep_size=None)
    r = {(x["distribution"], x["policy"], x["train_size"]): x for x in out["results"]}
    ft = lambda d, p, n: r[(d, p, n)]["first_try_success"]["mean"]
    assert ft("one", "gmm-sample", 50) > ft("one", "random", 50) + 0.1  # learned beats random
    assert abs(ft("two", "gmm-sample", 50) - ft("two", "random", 50)) < 0.03  # ... not on uniform
    assert ft("one", "oracle", 50) - ft("one", "gmm-map", 50) < 0.03
    assert ft("one", "gmm-map", 50) > ft("one", "gmm-sample", 50) + 0.1
    assert r[("one", "bayes", 50)]["expected_checks"] <= 1.05 * r[("one", "oracle", 50)]["expected_checks"]
    lo, hi = r[("one", "random", 1)]["first_try_success"]["ci95"]
    assert lo <= ft("one", "random", 1) <= hi
    again = run_sweep(default_point_habits(), cfg, keep_size=None)
    assert again["results"] == out["results"]  # same seed, same numbers


def test_load_habit_and_bad_input(tmp_path):
    good = tmp_path / "keys.json"
    good.write_text(json.dumps({"clusters": [{"center": [0, 0, 1], "weight": 3, "std": 0.02},
                                             {"center": [2, 0, 1], "weight": 1}]}))
    h = load_point_habit(good, default_std=0.04)
    assert h.name == "keys" and np.allclose(h.weights, [0.75, 0.25]) and np.allclose(h.stds[1], 0.04)
    for text, msg in (("{", "not valid JSON"), ('{"clusters": []}', "non-empty"),
                      ('{"clusters": [{"center": [0, 0]}]}', "3 finite"),
                      ('{"clusters": [{"center": [0, 0, 0], "std": -1}]}', "std"),
                      ('{"clusters": [{"center": [0, 0, 0]}, {"center": [0, 0, 0]}]}', "distinct")):
        bad = tmp_path / "bad.json"
        bad.write_text(text)
        with pytest.raises(ValueError, match=msg):
            load_point_habit(bad)
    with pytest.raises(FileNotFoundError):
        load_point_habit(tmp_path / "nope.json")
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
    args = parser.parse_args(["search", "--point-habit", str(habit), "--sizes", "1,5", "--repeats", "2",
                              "--test-size", "2000", "--start", "0,1,0", "--projection-size", "5",
                              "--json", str(tmp_path / "out.json"), "--plots", str(tmp_path / "plots"),
                              "--table", str(tmp_path / "table.md"), "--quiet"])
    assert args.func(args) == 0
    out = json.loads((tmp_path / "out.json").read_text())
    assert {"results", "config", "wall_s"} <= set(out)
    row = out["results"][0]
    assert {"distribution", "policy", "train_size", "first_try_success", "expected_checks",
            "expected_distance"} <= set(row)
    assert len(out["results"]) == 2 * 6 and out["config"]["start"] == [0.0, 1.0, 0.0]
    assert {r["repeats"] for r in out["results"]} == {2}
    assert set(out["points"][0]["gap_to_ideal"]) == {"random", "gmm-sample", "gmm-map", "bayes", "oracle"}
    for png in ("search_success.png", "search_projection.png"):
        assert (tmp_path / "plots" / png).stat().st_size > 1000
    assert (tmp_path / "table.md").read_text() == bound_table(out) + "\n" + bound_table(out, metric="expected_checks")
    bad = parser.parse_args(["search", "--start", "1,2", "--quiet"])
    with pytest.raises(ValueError, match="--start"):
        bad.func(bad)


# -- the ideal learner --------------------------------------------------------------------------
def exact_ideal(w, n):
    """First-try success and expected checks of the ideal learner, by summing over every count
    vector of n multinomial training placements: places by decreasing count, ties at random."""
    from scipy.stats import multinomial

    w = np.asarray(w, float)
    first = checks = 0.0
    for c in itertools.product(range(n + 1), repeat=len(w) - 1):
        if sum(c) > n:
            continue
        c = np.array([*c, n - sum(c)])
        p = multinomial.pmf(c, n, w)
        first += p * w[c == c.max()].mean()
        # a place's expected position: after every place with more counts, in the middle of its ties
        pos = 1 + (c[None, :] > c[:, None]).sum(1) + ((c[None, :] == c[:, None]).sum(1) - 1) / 2
        checks += p * float(w @ pos)
    return first, checks


def test_ideal_order_distribution_respects_counts_and_ties():
    orders, probs = ideal_order_distribution([3, 1, 3, 0])
    assert {tuple(o) for o in orders} == {(0, 2, 1, 3), (2, 0, 1, 3)} and np.allclose(probs, 0.5)
    orders, probs = ideal_order_distribution([0, 0, 0])  # nothing seen: every order, as random
    assert len(orders) == 6 and np.allclose(probs, 1 / 6)
    c = np.array([2] + [0] * 8)  # 8! tied orders: sampled
    orders, probs = ideal_order_distribution(c, rng=0, n_sampled=8000)
    assert np.all(orders[:, 0] == 0) and probs.sum() == pytest.approx(1.0)
    second = np.bincount(orders[:, 1], weights=probs, minlength=9)[1:]
    assert np.allclose(second, 1 / 8, atol=0.02)


def test_ideal_learner_matches_exact_multinomial():
    w = (0.5, 0.3, 0.2)
    exact = {n: exact_ideal(w, n) for n in (10, 20, 50)}
    for n, issue in ((10, 0.436), (20, 0.462), (50, 0.489)):  # the issue's Monte Carlo
        assert exact[n][0] == pytest.approx(issue, abs=1e-3)
    # Three well-separated places, 2 m apart with 2 cm noise: a check finds exactly its cluster's.
    habit = PointHabit("w532", (PointCluster((0, 0, 0), w[0], 0.02), PointCluster((2, 0, 0), w[1], 0.02),
                           PointCluster((0, 2, 0), w[2], 0.02)))
    cfg = SearchConfig(sizes=(10, 20, 50), policies=("ideal", "oracle"), test_size=5000)
    out = run_sweep([habit], cfg, keep_size=None)
    rows = {(r["policy"], r["train_size"]): r for r in out["results"]}
    for n, (first, checks) in exact.items():
        r = rows[("ideal", n)]
        assert r["repeats"] >= cfg.min_repeats and r["first_try_success"]["half_width"] <= cfg.target_half_width
        lo, hi = r["first_try_success"]["ci95"]
        assert lo <= first <= hi
        lo, hi = r["expected_checks_ci95"]
        assert lo <= checks <= hi
        assert rows[("oracle", n)]["first_try_success"]["mean"] == pytest.approx(0.5, abs=0.01)
        gap = next(p for p in out["points"] if p["train_size"] == n)["gap_to_ideal"]["oracle"]
        assert gap["mean"] == pytest.approx(first - 0.5, abs=gap["half_width"] + 0.01)
        assert gap["half_width"] <= cfg.target_half_width


def test_adaptive_repeats_gaps_and_table():
    habit = default_point_habits()[0]
    cfg = SearchConfig(sizes=(20,), test_size=5000, target_half_width=0.03, min_repeats=5, max_repeats=60)
    out = run_sweep([habit], cfg, keep_size=None)
    (point,) = out["points"]
    assert 5 <= point["repeats"] <= 60
    assert point["max_half_width"] <= cfg.target_half_width or point["repeats"] == cfg.max_repeats
    for r in out["results"]:
        assert r["repeats"] == point["repeats"]
        ft = r["first_try_success"]
        assert ft["ci95"] == pytest.approx([ft["mean"] - ft["half_width"], ft["mean"] + ft["half_width"]])
    gap = point["gap_to_ideal"]
    rows = {r["policy"]: r["first_try_success"]["mean"] for r in out["results"]}
    for p in ("gmm-map", "bayes"):
        assert gap[p]["mean"] == pytest.approx(rows["ideal"] - rows[p])
        assert gap[p]["ci95"][0] <= gap[p]["mean"] <= gap[p]["ci95"][1]
    # a fixed number of repeats is exactly that many; more repeats only add trials
    fixed = run_sweep([habit], SearchConfig(sizes=(20,), test_size=5000, repeats=3), keep_size=None)
    assert fixed["points"][0]["repeats"] == 3
    # the ideal learner draws nothing: the other rows are those of a run without it
    without = run_sweep([habit], SearchConfig(sizes=(20,), test_size=5000, repeats=3,
                                              policies=("random", "gmm-sample", "gmm-map", "bayes", "oracle")),
                        keep_size=None)
    assert without["results"] == [r for r in fixed["results"] if r["policy"] != "ideal"]
    # the table is rendered from the JSON: its cells are the summary's numbers
    text = bound_table(json.loads(json.dumps(out)))
    head, rule, line = text.splitlines()[2:5]
    assert head.split(" | ")[:3] == ["| n", "repeats", "oracle"] and "ideal − gmm-map" in head
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[:2] == ["20", str(point["repeats"])]
    assert cells[3] == f"{rows['ideal']:.3f} ± {next(r for r in out['results'] if r['policy'] == 'ideal')['first_try_success']['half_width']:.3f}"
    assert cells[-2] == f"{gap['gmm-map']['mean']:.3f} ± {gap['gmm-map']['half_width']:.3f}"
    assert "expected checks" in bound_table(out, metric="expected_checks")
