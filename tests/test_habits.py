"""Habits and placements (no simulator): the law placements follow, clusters a layout cannot hold,
habit files refused field by field, collisions redrawn in the drawn cluster's receptacle, and a
placement that cannot be made skipping a day or an episode instead of ending the run."""
import json
from dataclasses import replace

import numpy as np
import pytest

from tasks.habit_check import check_habit
from tasks.habits import DEFAULT_HABIT, Habit, PlacementError, effective_law, fits, place_objects
from tasks.layout import generate_layout
from tasks.objects import OBJECT_NAMES, get_spec
from tasks.receptacles import layout_receptacles, locate


def _recs(seed=0):
    return layout_receptacles(generate_layout(seed))


def _habit(objects: dict) -> Habit:
    return Habit.from_dict({"objects": objects})


# ------------------------------------------------------------------------------------ the law
@pytest.mark.parametrize("layout", [0, 5, 7, 100])
def test_realised_frequencies_follow_the_effective_law(layout):
    res = check_habit(DEFAULT_HABIT, layout, 2000)
    assert res.failed == 0, res.failures
    assert res.max_abs_deviation <= 0.03, max(res.rows, key=lambda r: abs(r.deviation))
    keys = {r.receptacle: r for r in res.rows if r.object == "keys"}
    assert keys["drawer_1"].effective_weight == pytest.approx(0.6)


def test_a_cluster_that_cannot_fit_is_dropped_and_renormalised():
    recs = _recs(0)
    assert not fits("bottle", next(r for r in recs if r.id == "drawer_0"))  # too tall for a drawer
    habit = _habit({"bottle": [{"receptacle": "drawer_0", "weight": 0.5}, {"receptacle": "table_0", "weight": 0.3},
                               {"receptacle": "countertop_0", "weight": 0.2}]})
    law = effective_law(habit, recs)
    assert law.distribution("bottle") == pytest.approx({"table_0": 0.6, "countertop_0": 0.4})
    [d] = law.dropped
    assert (d.object, d.receptacle, d.weight) == ("bottle", "drawer_0", 0.5) and "too tall" in d.reason
    rng = np.random.default_rng(0)
    hits = [place_objects(["bottle"], recs, rng, habit=habit)[0].receptacle for _ in range(400)]
    assert "drawer_0" not in hits and abs(hits.count("table_0") / 400 - 0.6) < 0.08
    # nowhere left: said before anything is placed, with the reasons
    with pytest.raises(PlacementError, match="fits in none of its habit's receptacles; too tall"):
        effective_law(_habit({"bottle": [{"receptacle": "drawer_0"}]}), recs)


def test_a_too_narrow_receptacle_is_reported_as_too_wide():
    recs = _recs(0)
    table = next(r for r in recs if r.id == "table_0")
    narrow = replace(table, local_half=np.array([0.05, 0.05, table.local_half[2]]))
    assert not fits("bowl", narrow) and fits("fork", table)
    law = effective_law(_habit({"bowl": [{"receptacle": "table_0"}, {"receptacle": "countertop_0"}]}),
                        [narrow if r.id == "table_0" else r for r in recs])
    assert "too wide" in law.dropped[0].reason and law.distribution("bowl") == {"countertop_0": 1.0}


def test_the_oracle_is_told_the_effective_law():
    from policies.evaluation.closed_loop import habit_truth

    recs = _recs(0)
    truth = habit_truth(DEFAULT_HABIT, recs, OBJECT_NAMES)
    law = effective_law(DEFAULT_HABIT, recs, OBJECT_NAMES)
    for name in OBJECT_NAMES:
        assert sum(truth[name].values()) == pytest.approx(1.0)
        assert {k: v for k, v in truth[name].items() if v > 0} == pytest.approx(law.distribution(name))
    for d in law.dropped:
        assert truth[d.object][d.receptacle] == 0.0


# ------------------------------------------------------------------------------------ redraws
def test_a_collision_redraw_stays_in_the_drawn_receptacle():
    recs = _recs(0)
    # the same exact spot for both (std 0): the second always collides there; a mean outside the interior
    habit = _habit({"apple": [{"receptacle": "drawer_0", "std": 0}], "tomato": [{"receptacle": "drawer_0", "std": 0}],
                    "lettuce": [{"receptacle": "table_0", "mean": [5.0, 5.0, 0.0], "std": 0.01}],
                    "potato": [{"receptacle": "drawer_0", "weight": 0.5}, {"receptacle": "cabinet_0", "weight": 0.5}]})
    for seed in range(20):
        p = {x.name: x for x in place_objects(["apple", "tomato", "lettuce"], recs, np.random.default_rng(seed),
                                              habit=habit)}
        assert p["apple"].receptacle == p["tomato"].receptacle == "drawer_0"
        assert np.linalg.norm(p["apple"].position[:2] - p["tomato"].position[:2]) >= \
            get_spec("apple").footprint_radius() + get_spec("tomato").footprint_radius()
        assert p["lettuce"].receptacle == "table_0"
        assert locate(recs, np.stack([x.position for x in p.values()])) == [x.receptacle for x in p.values()]


def test_a_crowded_receptacle_is_packed_again_not_swapped():
    recs = _recs(0)
    habit = _habit({"bowl": [{"receptacle": "cabinet_1"}], "bread": [{"receptacle": "cabinet_1"}]})
    for seed in range(10):  # bowl and bread both near the centre cannot be; in opposite corners they can
        assert {p.receptacle for p in place_objects(["bowl", "bread"], recs, np.random.default_rng(seed),
                                                    habit=habit)} == {"cabinet_1"}
    table = next(r for r in recs if r.id == "table_0")
    small = [replace(table, local_half=np.array([0.15, 0.15, table.local_half[2]])) if r.id == "table_0" else r
             for r in recs]
    with pytest.raises(PlacementError, match=r"no free spot for '(bowl|bread)' in 'table_0' beside (bowl|bread) "
                                             r"\(packed 4 times\)"):
        place_objects(["bowl", "bread"], small, np.random.default_rng(0), max_repacks=3,
                      habit=_habit({"bowl": [{"receptacle": "table_0"}], "bread": [{"receptacle": "table_0"}]}))


@pytest.mark.parametrize("seed", range(5))
def test_placements_stay_inside_and_apart(seed):
    recs = _recs(seed)
    by_id = {r.id: r for r in recs}
    placements = place_objects(list(OBJECT_NAMES), recs, np.random.default_rng(seed))
    assert [p.name for p in placements] == list(OBJECT_NAMES)
    for p in placements:
        assert locate(recs, p.position[None])[0] == p.receptacle
        assert p.receptacle in DEFAULT_HABIT.distribution(p.name)
        assert by_id[p.receptacle].box.contains(p.position[None])[0]
    for i, p in enumerate(placements):
        for q in placements[i + 1:]:
            if p.receptacle == q.receptacle:
                d = np.linalg.norm(p.position[:2] - q.position[:2])
                assert d >= get_spec(p.name).footprint_radius() + get_spec(q.name).footprint_radius(), (p.name, q.name)


def test_same_seed_same_placement():
    recs = _recs(0)
    a = place_objects(list(OBJECT_NAMES), recs, np.random.default_rng(3))
    b = place_objects(list(OBJECT_NAMES), recs, np.random.default_rng(3))
    assert all(x.receptacle == y.receptacle and np.allclose(x.position, y.position) for x, y in zip(a, b))


def test_explicit_placement_and_bad_input():
    recs = _recs(0)
    rng = np.random.default_rng(0)
    p = place_objects(["apple", "keys"], recs, rng, explicit={"apple": "drawer_2", "keys": {"receptacle": "table_0", "local": [0.1, 0.0]}})
    assert [x.receptacle for x in p] == ["drawer_2", "table_0"]
    table = next(r for r in recs if r.id == "table_0")
    assert np.allclose(p[1].position[:2], (table.box.center + table.box.rotation @ [0.1, 0.0, 0.0])[:2])
    with pytest.raises(PlacementError, match="does not fit"):
        place_objects(["bottle"], recs, rng, explicit={"bottle": "drawer_0"})
    with pytest.raises(PlacementError, match="unknown receptacle"):
        place_objects(["apple"], recs, rng, explicit={"apple": "oven_9"})
    with pytest.raises(ValueError, match="does not have"):
        place_objects(["apple"], recs, rng, habit=_habit({"apple": [{"receptacle": "oven"}]}))


# ------------------------------------------------------------------------------------ habit files
@pytest.mark.parametrize("cluster, field", [
    ({"receptacle": "table_0", "weight": float("nan")}, "weight"),
    ({"receptacle": "table_0", "weight": float("inf")}, "weight"),
    ({"receptacle": "table_0", "weight": -1}, "weight"),
    ({"receptacle": "table_0", "weight": "heavy"}, "weight"),
    ({"receptacle": "table_0", "std": float("nan")}, "std"),
    ({"receptacle": "table_0", "std": float("inf")}, "std"),
    ({"receptacle": "table_0", "mean": "abc"}, "mean"),
    ({"receptacle": "table_0", "mean": [0.0, 0.1]}, "mean"),
    ({"receptacle": "table_0", "mean": [0.0, "x", 0.0]}, "mean"),
    ({"receptacle": "table_0", "mean": [0.0, float("nan"), 0.0]}, "mean"),
    ({"weight": 1}, "receptacle"),
    ({"receptacle": 3}, "receptacle"),
    ({"receptacle": "table_0", "wieght": 0.5}, "wieght"),
])
def test_bad_habit_fields_are_refused_naming_object_and_field(cluster, field):
    with pytest.raises(ValueError, match=rf"bad cluster for 'apple'.*'{field}'") as e:
        _habit({"apple": [{"receptacle": "table_0"}, cluster]})
    assert "\n" not in str(e.value)


def test_habit_files(tmp_path):
    bad = tmp_path / "h.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        Habit.load(bad)
    bad.write_text('{"objects": {"apple": [{"receptacle": "table_0", "weight": NaN}]}}')  # json reads NaN
    with pytest.raises(ValueError, match="'apple'.*'weight'.*nan"):
        Habit.load(bad)
    with pytest.raises(ValueError, match="'apple'.*non-empty list"):
        _habit({"apple": {"receptacle": "table_0"}})
    with pytest.raises(ValueError, match="weights sum to zero"):
        _habit({"apple": [{"receptacle": "table_0", "weight": 0}]})
    with pytest.raises(FileNotFoundError):
        Habit.load(tmp_path / "missing.json")
    assert Habit.from_dict(DEFAULT_HABIT.to_dict()).clusters == DEFAULT_HABIT.clusters


def test_habit_check_command(tmp_path, capsys):
    from scripts.cli import main

    out = tmp_path / "check.json"
    assert main(["habit", "check", "--layout-seed", "3", "--samples", "40", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert {"max_abs_deviation", "rows", "dropped", "failed", "samples"} <= set(res) and res["samples"] == 40
    assert {"object", "receptacle", "habit_weight", "effective_weight", "frequency", "deviation"} <= set(res["rows"][0])
    assert res["max_abs_deviation"] == pytest.approx(max(abs(r["deviation"]) for r in res["rows"]), abs=1e-3)
    assert capsys.readouterr().out == ""  # with --json the JSON goes to the file only
    assert main(["habit", "check", "--layout-seed", "3", "--samples", "40"]) == 0
    assert json.loads(capsys.readouterr().out)["samples"] == 40  # without it, to stdout
    assert main(["habit", "check", "--samples", "0"]) == 2
    assert "samples must be at least 1" in capsys.readouterr().err


# ------------------------------------------------------------------------------------ skipping
class _Unplaceable:
    """A stand-in kitchen whose reset fails to place the objects for the seeds in `bad`."""

    def __init__(self, bad=()):
        self.bad = set(bad)
        self.unwrapped = self
        self.receptacles = _recs(0)

    def reset(self, seed=None, options=None):
        if seed in self.bad or not self.bad:
            raise PlacementError(f"no free spot for 'phone' in 'drawer_2' (seed {seed})")

    def close(self):
        pass


def test_a_day_whose_placement_cannot_be_made_is_skipped():
    from policies.evaluation.closed_loop import explore

    logs = []
    days = explore(_Unplaceable(), None, DEFAULT_HABIT, 2, 0, None, first_seed=7, log=logs.append)
    assert [(d.seed, d.skipped) for d in days] == [(7, True), (8, True)]
    assert "'phone'" in days[0].note and days[0].to_json()["skipped"] is True and "skipped" in logs[0]


def test_an_episode_whose_placement_cannot_be_made_is_skipped(tmp_path, monkeypatch, capsys):
    import policies.evaluation.closed_loop as cl
    from scripts.cli import main

    def fake_episode(env, memory, policy, query, seed, layout_seed, habit, backend, **kw):
        cl.reset_kitchen(env, seed, layout_seed, habit)  # raises for the unplaceable seed
        return {"policy": policy, "seed": seed, "found": True, "correct": True, "receptacle": "drawer_1", "opened": 1,
                "searched": 1, "skill_failures": 0, "sim_seconds": 1.0, "wall_seconds": 1.0, "reason": "",
                "truth": {"receptacle": "drawer_1"}, "steps": [{"chosen": "drawer_1"}]}

    monkeypatch.setattr(cl, "make_kitchen", lambda *a, **k: _Unplaceable(bad={1}))
    monkeypatch.setattr(cl, "run_episode", fake_episode)
    args = ["eval", "closed-loop", "--layouts", "0", "--objects", "keys", "--episodes", "3", "--train-days", "0",
            "--policies", "random,oracle", "--workers", "1",
            "--run-dir", str(tmp_path / "run"), "--json", str(tmp_path / "summary.json")]
    assert main(args) == 0
    rows = [json.loads(s) for s in (tmp_path / "run" / "episodes.jsonl").read_text().splitlines()]
    skipped = [r for r in rows if r.get("skipped")]
    assert sorted((r["policy"], r["seed"]) for r in skipped) == [("oracle", 1), ("random", 1)]
    assert "'phone'" in skipped[0]["reason"]
    summary = json.loads((tmp_path / "summary.json").read_text())["policies"]
    assert summary["random"]["episodes"] == 2 and summary["random"]["skipped"] == 1
    assert summary["oracle"]["success_rate"]["mean"] == 1.0
    capsys.readouterr()
    assert main(args) == 0  # resumed: the skipped seed is not tried again
    assert "0 to run" in capsys.readouterr().err
