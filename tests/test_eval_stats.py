"""Closed-loop statistics: clustered bootstrap intervals and paired differences (no simulator)."""
import numpy as np
import pytest

from policies.evaluation.stats import bootstrap_mean, paired, report


def _rows(policy, opened, layouts, correct=True):
    return [{"layout": l, "object": "keys", "seed": i, "policy": policy, "found": True, "correct": correct,
             "opened": o, "searched": o, "sim_s": 1.0, "wall_s": 1.0, "skill_failures": 0, "truth_kind": "drawer"}
            for i, (o, l) in enumerate(zip(opened, layouts))]


def test_interval_covers_the_mean_and_clusters_widen_it():
    rng = np.random.default_rng(0)
    layouts = np.repeat(np.arange(10), 20)
    # a strong per-layout effect: episodes of one kitchen move together
    values = rng.normal(0, 1, 10)[layouts] + rng.normal(0, 0.1, layouts.size)
    clustered = bootstrap_mean(values, layouts)
    naive = bootstrap_mean(values, np.arange(values.size))
    assert clustered["ci95"][0] < clustered["mean"] < clustered["ci95"][1]
    width = lambda s: s["ci95"][1] - s["ci95"][0]  # noqa: E731
    assert width(clustered) > 2 * width(naive)
    assert bootstrap_mean([], [])["mean"] is None


def test_paired_difference_is_exact_on_matched_episodes():
    layouts = [0, 0, 1, 1, 2, 2]
    rows = _rows("bayes", [1, 2, 1, 1, 2, 1], layouts) + _rows("random", [3, 4, 3, 3, 4, 3], layouts)
    d = paired(rows, "bayes", "random")
    assert d["episodes"] == 6
    assert d["mean_opened"]["mean"] == -2.0 and d["mean_opened"]["ci95"] == [-2.0, -2.0]


def test_wrong_finds_are_failures_and_skips_are_counted_apart():
    rows = _rows("bayes", [1, 1], [0, 1]) + _rows("bayes", [2], [2], correct=False)
    rows[0]["seed"], rows[1]["seed"], rows[2]["seed"] = 0, 1, 2
    rows.append({"layout": 3, "object": "keys", "seed": 9, "policy": "bayes", "skipped": True, "reason": "no spot"})
    out = report(rows, ["bayes"])
    s = out["policies"]["bayes"]
    assert s["episodes"] == 3 and out["skipped"] == 1
    assert np.isclose(s["success_rate"]["mean"], 2 / 3) and np.isclose(s["wrong_found_rate"]["mean"], 1 / 3)
    assert set(out["by_object"]) == {"keys"} and set(out["by_kind"]) == {"drawer"}


def test_tables_render_from_a_summary():
    from policies.evaluation.suite import Suite
    from policies.evaluation.tables import estimate_table, scaling_table, suite_tables

    rows = _rows("bayes", [1, 2], [0, 1]) + _rows("random", [3, 4], [0, 1])
    for r in rows:
        r["wall_s"] = 10.0
    summary = {"suite": Suite(layouts="0-1", objects="keys", policies="random,bayes").to_json(), "episodes": rows,
               **report(rows, ["random", "bayes"], [("bayes", "random")]), "workers": 1, "wall_s": 100.0,
               "training": {"0": [{"wall_seconds": 60.0}], "1": [{"wall_seconds": 60.0}]}}
    text = suite_tables(summary, "s.json")
    assert "| bayes | 2 | 100.0%" in text and "| bayes-random | 2 | -2.00 [-2.00, -2.00]" in text
    two = {**summary, "workers": 2, "wall_s": 50.0}
    assert "| 2 | 4 | 50 | 288 | 1.00 |" in scaling_table([("a", summary), ("b", two)])
    est = estimate_table(summary, Suite(layouts="0-3", objects="keys", policies="random,bayes", train_days=2), (1, 4))
    # 1 core: 4 layouts x 2 days x 60 s + 4 x 2 episodes x 10 s = 560 s; 4 cores: 120 s + 20 s
    assert "| 1 | 0.13 h | 0.02 h | 0.16 h |" in est and "| 4 | 0.03 h | 0.01 h | 0.04 h |" in est


def test_backends_table_compares_the_same_episodes():
    from policies.evaluation.stats import report
    from policies.evaluation.tables import backends_table

    def rec(layout, obj, policy, opened, correct=True):
        return {"layout": layout, "object": obj, "seed": 0, "policy": policy, "found": True, "correct": correct,
                "opened": opened, "searched": opened + 1, "sim_s": 1.0, "wall_s": 1.0, "skill_failures": 0,
                "truth_kind": "drawer"}

    def summary(relevancy, recs, min_score):
        return {"suite": {"name": "s", "relevancy": relevancy}, **report(recs, ["bayes"]), "episodes": recs,
                "training_sightings": {"sightings": 10, "false": 2, "used": 8, "used_false": 0, "used_false_rate": 0.0,
                                       "min_score": min_score}}

    gt = summary("groundtruth", [rec(100, "keys", "bayes", 1), rec(101, "mug", "bayes", 2)], {"keys": 0.5, "mug": 0.5})
    le = summary("learned", [rec(100, "keys", "bayes", 2), rec(101, "mug", "bayes", 2, correct=False)],
                 {"keys": 0.76, "mug": 0.78})
    text = backends_table([("gt.json", gt), ("le.json", le)], ap={"per_class": {"keys": {"ap": 0.54}}})
    row = next(line for line in text.splitlines() if line.startswith("| bayes"))
    assert "| 0.50 |" in row  # success ratio: 50% against 100%
    assert "| 1.33 |" in row  # opened ratio 2.0 / 1.5
    assert "0.50 [" in row.split("|")[-2]  # paired opened difference: (+1 + 0) / 2
    assert "| keys | 0.54 | 100% / 100% | 1.00 / 2.00 |" in text
    assert "0 (0.0%)" in text  # false sightings among those memory used
    assert "(min 0.5)" in text and "(min 0.76-0.78 by object)" in text  # one shared threshold, or their range
    with pytest.raises(ValueError):
        backends_table([("gt.json", gt)])


def test_efficiency_curve_and_its_area():
    """Success within a budget of simulated seconds rises in steps to the success rate; the area is the
    mean of success x (1 - t / horizon), the horizon being the longest search of any policy."""
    from policies.evaluation.stats import efficiency

    fast = _rows("bayes", [1, 1, 1, 1], [0, 0, 1, 1])
    slow = _rows("random", [5, 5, 5, 5], [0, 0, 1, 1])
    for r, t in zip(fast, (10.0, 10.0, 30.0, 30.0)):
        r["sim_s"] = t
    for r, t in zip(slow, (40.0, 60.0, 100.0, 100.0)):
        r["sim_s"] = t
    slow[3]["correct"] = False  # found in the wrong place: never a success, whatever the time
    e = efficiency(fast + slow, ["bayes", "random"], budgets=11)
    assert e["horizon_s"] == 100.0 and e["budgets_s"][1] == pytest.approx(10.0)
    b, r = e["policies"]["bayes"], e["policies"]["random"]
    assert b["success_within"][:4] == [0.0, 0.5, 0.5, 1.0] and b["success_within"][-1] == 1.0
    assert r["success_within"][-1] == 0.75 and r["success_within"][3] == 0.0
    assert b["auc"]["mean"] == pytest.approx((0.9 + 0.9 + 0.7 + 0.7) / 4)
    assert r["auc"]["mean"] == pytest.approx((0.6 + 0.4 + 0.0 + 0.0) / 4)
    assert b["auc"]["ci95"][0] <= b["auc"]["mean"] <= b["auc"]["ci95"][1]
    assert efficiency([], ["bayes"]) == {}
    assert "efficiency" in report(fast + slow, ["bayes", "random"])


def test_axes_table_has_a_row_per_run_and_refuses_other_json():
    from policies.evaluation.relevancy_bench import AXES
    from policies.evaluation.tables import axes_table

    def axis(ap):
        return {"mean_ap": ap, "mean_ap_ci95": [ap - 0.1, ap + 0.1], "mean_ap_heldout_phrases": ap / 2,
                "per_class": {"apple": {"ap": ap}, "keys": {"ap": ap / 3}}}

    run = {"weights": "runs/recipe/s9.pt", "layout_seeds": [0, 15], "localization": {"receptacle_accuracy": 0.5},
           "axes": {a: axis(0.3 + 0.1 * i) for i, a in enumerate(AXES)}}
    run["axes"]["layouts"]["recolour"] = {"mean_ap_recoloured": 0.1, "difference": -0.2, "difference_ci95": [-0.3, -0.1]}
    every = {**run, "axes": {**run["axes"], "all": {**run["axes"]["all"], "categories": 26,
                                                     "objects": {"mean_ap": 0.123}}}}
    text = axes_table([("a.json", run), ("b.json", {**run, "weights": None}), ("c.json", every)])
    rows = text.strip().splitlines()
    assert len(rows) == 5 and "s9.pt" in rows[2] and "shipped" in rows[3]
    assert "0.300 [0.20, 0.40]" in rows[2] and "-0.200" in rows[2] and "keys 0.20" in rows[2]
    assert all(len(r.split("|")) == len(rows[0].split("|")) for r in rows)
    assert "| – | – |" in rows[2] and "| 26 | 0.123 |" in rows[4]  # runs before every category was scored: –
    with pytest.raises(ValueError, match="no 'axes'"):
        axes_table([("c.json", {"layout_seeds": [0, 1]})])


def test_paired_simulated_seconds_and_their_ratio():
    from policies.evaluation.stats import bootstrap_ratio, paired

    rows = []
    for lay in range(4):
        for obj in ("keys", "mug"):
            for pol, t in (("bayes", 20.0 + lay), ("random", 60.0 + 3 * lay)):
                rows.append({"layout": lay, "object": obj, "query": obj, "seed": 0, "policy": pol, "found": True,
                             "correct": True, "opened": 1, "searched": 1, "sim_s": t, "wall_s": 1.0})
    d = paired(rows, "bayes", "random")
    assert d["mean_sim_s"]["mean"] == pytest.approx(np.mean([(20 + k) - (60 + 3 * k) for k in range(4)]))
    r = d["sim_s_ratio"]
    assert r["mean"] == pytest.approx(sum(20 + k for k in range(4)) / sum(60 + 3 * k for k in range(4)))
    assert r["ci95"][0] <= r["mean"] <= r["ci95"][1] and r["n"] == 8
    assert bootstrap_ratio([], [], [])["mean"] is None and bootstrap_ratio([1.0], [0.0], [0])["mean"] is None
