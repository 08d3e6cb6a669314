"""Scenarios of the closed-loop benchmark without the simulator: their definitions in a suite, the
habit change (moved, drift) reproducible from seeds, the days of a sequence chained on one memory
in the real worker (with a stand-in for the episode), the runner's sequences and resumption with a
stand-in worker, and the static scenario calling the episode exactly as before scenarios existed.
"""
import json
from pathlib import Path
from types import SimpleNamespace

import pytest

from memory.store import Observation, ObservationStore
from policies.evaluation import closed_loop
from memory.jsonfiles import read_jsonl
from policies.evaluation.runner import KitchenWorker, day_seed, reset_seed, run_suite, summary
from policies.evaluation.suite import (Scenario, Suite, drifted_habit, layout_receptacles_of, move_target,
                                       policy_half_life, split_policy)
from tasks.habits import DEFAULT_HABIT, effective_law, fits

MOVED = dict(layouts="0-1", objects=["keys", "apple"], policies=["bayes@forget", "bayes@static", "oracle"],
             train_days=2, scenario={"kind": "moved", "days": 3, "seed": 0},
             pairs=[["bayes@forget", "bayes@static"], ["bayes@forget", "oracle"]])


# ------------------------------------------------------------------------------------ definitions
def test_scenarios_and_policy_memories_parse_and_bad_ones_are_refused():
    assert Suite(layouts="1", objects="keys").scenario == Scenario()  # a suite without one is static
    s = Suite(**MOVED)
    assert s.scenario.kind == "moved" and s.scenario.days == 3 and s.days_after() == [1, 2, 3]
    assert Suite(**{**MOVED, "scenario": "drift"}).scenario.kind == "drift"
    assert Suite(**s.to_json()) == s and json.loads(json.dumps(s.to_json())) == s.to_json()
    assert Suite(layouts="1", objects="keys").days_after() == [None]
    assert split_policy("bayes@static") == ("bayes", "static") and split_policy("random") == ("random", None)
    assert policy_half_life("bayes") == (False, None) and policy_half_life("bayes@static") == (True, None)
    assert policy_half_life("bayes@2.5") == (True, 2.5)
    from memory.recall import DEFAULT_HALF_LIFE

    assert policy_half_life("bayes@forget") == (True, DEFAULT_HALF_LIFE)
    for bad, msg in [({"scenario": "teleported"}, "unknown scenario"),
                     ({"scenario": {"kind": "moved", "when": 3}}, "unknown scenario field"),
                     ({"scenario": {"kind": "moved", "days": 0}}, "days must be"),
                     ({"scenario": {"kind": "moved", "to": "attic"}}, "'to' must be"),
                     ({"policies": ["bayes@often"]}, "bad memory"), ({"policies": ["bayes@-1"]}, "bad memory"),
                     ({"policies": ["magic@static"]}, "unknown search policy"),
                     ({"policies": ["bayes", "bayes"]}, "named twice"),
                     ({"pairs": [["bayes@forget", "random"]]}, "pairs name policies"),
                     ({"episodes": 200}, "seeds below")]:
        with pytest.raises(ValueError, match=msg):
            Suite(**{**MOVED, **bad})


def test_shipped_dynamic_suites_load_and_tune_on_training_layouts():
    moved, tune, drift, drift_tune = (Suite.load(n) for n in ("hideseek-moved", "hideseek-moved-tune", "hideseek-drift",
                                                               "hideseek-drift-tune"))
    assert moved.scenario.kind == "moved" and drift.scenario.kind == "drift"
    assert all(100 <= lay <= 199 for lay in moved.layouts + drift.layouts)
    for t, held in ((tune, moved), (drift_tune, drift)):  # tuned like the held-out run, on training kitchens
        assert all(lay <= 99 or lay >= 1000 for lay in t.layouts)
        assert (t.scenario.kind, t.scenario.days, t.train_days) == (held.scenario.kind, held.scenario.days, held.train_days)
    assert {"bayes@forget", "bayes@static", "oracle", "random"} <= set(moved.policies)
    assert ["bayes@forget", "bayes@static"] in moved.pairs


# ------------------------------------------------------------------------------------ habit changes
def test_moved_objects_go_to_one_new_closed_receptacle_after_training_only():
    sc = Scenario(kind="moved", seed=0)
    for lay in (0, 100):
        recs = {r.id: r for r in layout_receptacles_of(lay)}
        assert sc.habit_on(DEFAULT_HABIT, lay, 1, 2, ["keys", "apple"]) is DEFAULT_HABIT  # a training day
        after = sc.habit_on(DEFAULT_HABIT, lay, 2, 2, ["keys in drawer", "apple"])  # queries name their object
        for name in ("keys", "apple"):
            old = set(effective_law(DEFAULT_HABIT, list(recs.values()), [name]).distribution(name))
            new = after.distribution(name)
            assert len(new) == 1, "the object stays in one receptacle"
            (rid,) = new
            assert rid not in old and recs[rid].articulated and fits(name, recs[rid])
        assert after.clusters["mug"] == DEFAULT_HABIT.clusters["mug"], "objects outside the suite stay"
        # the same day, and every later day, the same move: it stays
        assert sc.habit_on(DEFAULT_HABIT, lay, 4, 2, ["keys", "apple"]).to_dict() == after.to_dict()
    recs0 = layout_receptacles_of(0)
    targets = {move_target(DEFAULT_HABIT, recs0, "keys", 0, seed) for seed in range(8)}
    assert len(targets) > 1, "the seed draws the destination"
    anywhere = {move_target(DEFAULT_HABIT, recs0, "keys", 0, seed, to="any") for seed in range(30)}
    assert any(not r.articulated for r in recs0 if r.id in anywhere)


def test_drift_changes_the_weights_a_little_every_day_reproducibly():
    base = DEFAULT_HABIT
    assert drifted_habit(base, 100, 0, 0, 0.3).to_dict() == base.to_dict()
    d1, d2 = (drifted_habit(base, 100, 0, t, 0.3) for t in (1, 2))
    assert d1.to_dict() == drifted_habit(base, 100, 0, 1, 0.3).to_dict()
    for name in ("keys", "apple", "bread"):
        w0, w1, w2 = ([c.weight for c in h.clusters[name]] for h in (base, d1, d2))
        assert [c.receptacle for c in d1.clusters[name]] == [c.receptacle for c in base.clusters[name]]
        assert sum(w1) == pytest.approx(sum(w0)) and w1 != w0 and w2 != w1
        assert max(abs(a / b - 1) for a, b in zip(w1, w0)) < 1.5, "a little, not a new habit"
    # day 2 is day 1's weights walked one more step
    assert drifted_habit(base, 101, 0, 1, 0.3).to_dict() != d1.to_dict(), "each layout drifts its own way"
    sc = Scenario(kind="drift", drift=0.3)
    assert sc.habit_on(base, 100, 1, 10, []).to_dict() == d1.to_dict()


# ------------------------------------------------------------------------------------ the worker's days
class _FakeEnv:
    def __init__(self, layout):
        self.unwrapped = SimpleNamespace(receptacles=layout_receptacles_of(layout))


def _fake_worker(suite: Suite, monkeypatch, calls: list) -> KitchenWorker:
    """The real KitchenWorker, with run_episode replaced by a stand-in that writes a sighting and a
    miss to the memory (as a search does) and says what the memory held before it."""

    def fake_run_episode(env, path, policy, query, seed, layout, habit, backend, *, config=None, day=None, **kw):
        store = ObservationStore(path)
        try:
            held = [(o.label, o.episode, o.time) for o in store.observations()]
            law = effective_law(habit, env.unwrapped.receptacles, ["keys"]).distribution("keys")
            truth = max(law, key=law.get)
            store.add_observations([Observation("keys", (0.0, 0.0, 0.0), truth, 1.0, float(day or 0) + 0.01,
                                                f"find-{seed}")])
            store.add_miss("table_0", time=float(day or 0) + 0.005, episode=f"find-{seed}", label="keys")
        finally:
            store.close()
        calls.append({"policy": policy, "seed": seed, "day": day, "held": held, "truth": truth,
                      "half_life": config.half_life, "config": config})
        return {"truth": {"receptacle": truth}, "steps": [], "found": True, "correct": True, "receptacle": truth,
                "opened": 1, "searched": 1, "skill_failures": 0, "sim_seconds": 1.0, "wall_seconds": 0.1,
                "reason": "fake"}

    monkeypatch.setattr(closed_loop, "run_episode", fake_run_episode)
    w = KitchenWorker(suite.to_json(), DEFAULT_HABIT.to_dict())
    monkeypatch.setattr(w, "_kitchen", lambda layout: _FakeEnv(layout))
    return w


def _trained_memory(tmp_path: Path, layout: int, days: int) -> bytes:
    p = tmp_path / "trained.sqlite"
    store = closed_loop.open_memory(p, layout)
    store.add_observations([Observation("keys", (0.0, 0.0, 0.0), "drawer_1", 1.0, float(d), f"day-{d}")
                            for d in range(days)])
    store.close()
    return p.read_bytes()


def test_a_sequence_chains_the_days_on_one_memory(tmp_path, monkeypatch):
    suite = Suite(**MOVED)
    calls: list = []
    w = _fake_worker(suite, monkeypatch, calls)
    sweeps = [{"day": k + 1, "memory_day": 2 + k, "sightings": [
        {"label": "keys", "xyz": [0, 0, 0], "receptacle_id": "drawer_0", "score": 0.9, "time": 2 + k + 0.5,
         "episode": f"sweep-{k}", "view_id": None}]} for k in range(3)]
    recs = w.sequence(0, "keys", 0, "bayes@forget", _trained_memory(tmp_path, 0, 2), sweeps)
    assert [r["day"] for r in recs] == [1, 2, 3] and [r["memory_day"] for r in recs] == [2, 3, 4]
    assert [c["day"] for c in calls] == [2, 3, 4], "each search runs on its own memory day, in order"
    assert [c["seed"] for c in calls] == [day_seed(0, 0, t) for t in (2, 3, 4)] == [r["reset_seed"] for r in recs]
    held = [c["held"] for c in calls]
    assert [e for _, e, _ in held[0]] == ["day-0", "day-1"], "day 1 starts from the trained memory"
    assert [e for _, e, _ in held[1]] == ["day-0", "day-1", f"find-{day_seed(0, 0, 2)}", "sweep-0"]
    assert [e for _, e, _ in held[2]][-2:] == [f"find-{day_seed(0, 0, 3)}", "sweep-1"]
    moved_to = move_target(DEFAULT_HABIT, layout_receptacles_of(0), "keys", 0, 0)
    assert all(c["truth"] == moved_to for c in calls), "the episode (and its oracle) gets the new habit"
    from memory.recall import DEFAULT_HALF_LIFE

    assert {c["half_life"] for c in calls} == {DEFAULT_HALF_LIFE} and calls[0]["policy"] == "bayes"
    assert all(r["policy"] == "bayes@forget" for r in recs)
    calls.clear()
    w.sequence(0, "keys", 0, "bayes@static", _trained_memory(tmp_path, 0, 2), None)  # no sweeps: searches only
    assert calls[2]["held"][-1][1] == f"find-{day_seed(0, 0, 3)}" and calls[0]["half_life"] is None


def test_static_episodes_call_the_search_as_before_scenarios(tmp_path, monkeypatch):
    """Static records stay today's: the same reset seed, habit, configuration and day (None: the
    day after the memory) as the runner passed before scenarios existed."""
    from policies.robot.agent import AgentConfig

    suite = Suite(layouts="100", objects=["keys"], policies=["random", "bayes"], train_days=2, max_searches=4)
    calls: list = []
    w = _fake_worker(suite, monkeypatch, calls)
    rec = w.episode(100, "keys", 3, "bayes", _trained_memory(tmp_path, 100, 2))
    (c,) = calls
    assert c["seed"] == reset_seed(100, 3) == rec["reset_seed"] and c["day"] is None and c["policy"] == "bayes"
    assert c["config"] == AgentConfig(max_searches=4, prior="uniform")
    assert "day" not in rec and rec["policy"] == "bayes"
    assert c["truth"] == "drawer_1", "the default habit's likeliest receptacle: no move"


# ------------------------------------------------------------------------------------ the runner
class SequenceWorker:
    """A stand-in worker whose sequences say what they were given; records depend only on the task."""

    def __init__(self, suite: dict, habit: dict | None = None) -> None:
        self.suite = Suite(**suite)

    def train(self, layout):
        return {"layout": layout, "days": [{"day": 0, "skipped": False}], "memory": f"mem-{layout}".encode()}

    def days(self, layout, seed):
        return {"layout": layout, "seed": seed, "days": [{"day": k + 1, "sightings": [f"s{layout}-{seed}-{k}"]}
                                                        for k in range(self.suite.scenario.days)]}

    def sequence(self, layout, query, seed, policy, memory, days):
        out = []
        for k in range(self.suite.scenario.days):
            opened = 3 if k == 0 else (1 if "forget" in policy or policy == "oracle" else 2)
            out.append({"layout": layout, "object": query, "query": query, "seed": seed, "policy": policy,
                        "day": k + 1, "memory": memory.decode(), "sweep": days[k]["sightings"][0],
                        "found": True, "correct": True, "opened": opened, "searched": opened,
                        "skill_failures": 0, "sim_s": 1.0, "wall_s": 0.0, "truth_kind": "drawer"})
        return out


def test_the_runner_runs_whole_sequences_and_resumes_them(tmp_path):
    suite = Suite(**MOVED)
    recs = run_suite(suite, tmp_path, workers=1, worker_cls=SequenceWorker, progress=False)
    assert len(recs) == 2 * 2 * 3 * 3
    assert all(r["memory"] == f"mem-{r['layout']}" and r["sweep"] == f"s{r['layout']}-0-{r['day'] - 1}" for r in recs)
    assert (tmp_path / "layouts" / "1" / "after-0.json").exists()
    lines = (tmp_path / "episodes.jsonl").read_text().splitlines()
    (tmp_path / "episodes.jsonl").write_text("\n".join(lines[:4]) + "\n" + lines[4][:7])  # killed mid-sequence
    again = run_suite(suite, tmp_path, workers=1, worker_cls=SequenceWorker, progress=False)
    assert again == recs
    keys = {(r["layout"], r["query"], r["seed"], r["policy"], r["day"]) for r in read_jsonl(tmp_path / "episodes.jsonl")}
    assert len(keys) == len(recs)
    out = summary(suite, recs, tmp_path, 1.0, 1)
    day2 = out["by_day"]["2"]
    assert day2["policies"]["bayes@forget"]["mean_opened"]["mean"] == 1.0
    assert day2["paired"]["bayes@forget-bayes@static"]["mean_opened"]["mean"] == -1.0
    assert day2["paired"]["bayes@forget-bayes@static"]["episodes"] == 4, "paired within the day"
    assert out["by_day"]["1"]["opened_over_oracle"]["bayes@static"] == 1.0
    assert list(out["changes"]["0"]["keys"]["after"][0].values()) == [1.0]
    with pytest.raises(ValueError, match="another suite"):
        run_suite(Suite(**{**MOVED, "scenario": {"kind": "moved", "days": 2}}), tmp_path, workers=1,
                  worker_cls=SequenceWorker, progress=False)
