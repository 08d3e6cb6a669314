"""The findability bench without the simulator: which pairs a habit produces, how a pair's habit
places it, why a search that did not stop right failed, the summary, and its refusals."""
from __future__ import annotations

import pytest

from policies.evaluation.findable_bench import Pair, _why, habit_pairs, summarise
from tasks.habits import DEFAULT_HABIT, effective_law, place_objects
from tasks.layout import generate_layout
from tasks.objects import OBJECT_NAMES
from tasks.receptacles import layout_receptacles

RECS = layout_receptacles(generate_layout(0))


def test_every_cluster_the_layout_keeps_is_one_pair_and_all_are_seeable():
    pairs = habit_pairs(DEFAULT_HABIT, RECS, 0, list(OBJECT_NAMES))
    law = effective_law(DEFAULT_HABIT, RECS, list(OBJECT_NAMES))
    assert len(pairs) == sum(len(c) for c in law.clusters.values())
    assert [p.index for p in pairs] == list(range(len(pairs)))
    assert {p.kind for p in pairs} == {"drawer", "cabinet", "fridge", "surface"}
    for name in OBJECT_NAMES:  # the weights are the layout's law
        assert sum(p.weight for p in pairs if p.object == name) == pytest.approx(1.0)
    assert all(p.seeable and p.rows >= 4 for p in pairs)
    assert len({p.seed(0) for p in pairs} | {p.seed(1) for p in pairs}) == 2 * len(pairs)


def test_a_pair_places_its_object_in_its_receptacle_and_the_rest_by_the_habit():
    pair = next(p for p in habit_pairs(DEFAULT_HABIT, RECS, 0, ["bread"]) if p.receptacle == "drawer_2")
    for seed in range(20):
        placed = {p.name: p.receptacle for p in place_objects(list(OBJECT_NAMES), RECS,
                                                              __import__("numpy").random.default_rng(seed),
                                                              habit=pair.habit(DEFAULT_HABIT))}
        assert placed["bread"] == "drawer_2"
    assert pair.habit(DEFAULT_HABIT).clusters["apple"] == DEFAULT_HABIT.clusters["apple"]


def _result(**kw):
    base = {"found": False, "correct": None, "receptacle": None, "reason": "not found", "steps": [
        {"chosen": "drawer_1", "opened": True, "rejected": False, "reject_reason": "", "detection": None,
         "skills": [{"skill": "open", "success": True, "reason": ""}]}]}
    for k, v in kw.items():
        if k in base:
            base[k] = v
        else:
            base["steps"][0][k] = v
    return base


def test_why_a_pair_failed():
    assert _why(_result(found=True, correct=True)) == ""
    assert _why(_result(found=True, correct=False, receptacle="drawer_0")) == "wrong receptacle: found in drawer_0"
    assert _why(_result()) == "not seen"
    assert _why(_result(rejected=True, reject_reason="occluded", detection={"receptacle": "drawer_1"})) == \
        "second look: occluded"
    assert _why(_result(opened=False, skills=[{"skill": "open", "success": False, "reason": "no reach"}])) == \
        "could not open: no reach"
    assert _why(_result(detection={"receptacle": "drawer_0"})) == "seen in drawer_0, not in drawer_1"


def test_the_summary_gives_rates_per_kind_with_intervals_over_layouts():
    rows = []
    for layout in (0, 1):
        for k, (kind, right) in enumerate([("drawer", True), ("surface", layout == 0)]):
            rows.append({"layout_seed": layout, "index": k, "sample": 0, "seed": k, "backend": "groundtruth",
                         "object": "keys", "receptacle": f"r{k}", "kind": kind, "found": right, "right": right,
                         "found_in": None, "reason": "" if right else "not seen", "rows": 5.0, "seeable": True,
                         "sim_seconds": 10.0, "wall_seconds": 2.0})
    s = summarise(rows, ["groundtruth", "learned"])
    g = s["backends"]["groundtruth"]
    assert "learned" not in s["backends"] and s["layouts"] == [0, 1]
    assert g["pairs"] == 4 and g["right"]["mean"] == 0.75
    assert g["by_kind"]["drawer"]["right"]["mean"] == 1.0 and g["by_kind"]["surface"]["right"]["mean"] == 0.5
    assert g["right"]["ci95"][0] <= 0.75 <= g["right"]["ci95"][1]
    assert [(f["layout_seed"], f["reason"]) for f in g["failures"]] == [(1, "not seen")]


@pytest.mark.parametrize("argv,words", [
    (["--relevancy", "nope"], ["nope"]),
    (["--objects", "keys,unicorn"], ["unicorn"]),
    (["--samples", "0"], ["--samples"]),
    (["--layouts", "x"], ["x"]),
])
def test_bench_findable_refuses_bad_input_in_one_line(capsys, tmp_path, argv, words):
    from scripts.cli import main

    code = main(["bench", "findable", "--workers", "1", "--json", str(tmp_path / "f.json"), *argv])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and err.startswith("hideseek: error:"), err
    assert all(w in err for w in words), err
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("argv,words", [
    (["--instances", "heldout"], ["--instances needs --world new"]),
    (["--clutter", "9", "--world", "new"], ["clutter"]),
    (["--scene", "flat"], ["--scene", "invalid choice"]),
])
def test_bench_findable_takes_the_world_and_scene_flags(capsys, tmp_path, argv, words):
    test_bench_findable_refuses_bad_input_in_one_line(capsys, tmp_path, argv, words)


def test_bench_findable_resumes_only_rows_of_the_same_world_and_scene(capsys, tmp_path):
    import json

    from scripts.cli import main

    (tmp_path / "f.jsonl").write_text(json.dumps({"layout_seed": 100, "index": 0, "sample": 0}) + "\n")  # a classic kitchen's
    for argv, made in ((["--scene", "home"], "kitchen, world classic"), (["--world", "new"], "kitchen, world classic")):
        code = main(["bench", "findable", "--workers", "1", "--layouts", "100", "--json", str(tmp_path / "f.json"), *argv])
        err = capsys.readouterr().err.strip().splitlines()[-1]
        assert code == 2 and "another scene or world" in err and made in err, err
    assert not (tmp_path / "f.json").exists()


def test_a_homes_pairs_are_its_habits_in_its_rooms_and_a_new_world_its_instances_shapes():
    from policies.evaluation.closed_loop import load_habit
    from tasks.objects import OBJECT_NAMES
    from tasks.scenes import scene_receptacles
    from tasks.world import World, kitchen_things

    habit = load_habit(None, "home")
    recs = scene_receptacles("home", 100)
    pairs = habit_pairs(habit, recs, 100, list(habit.clusters))
    rooms = {r.id: r.room for r in recs}
    assert len({rooms[p.receptacle] for p in pairs}) >= 3  # places in several rooms, not only the kitchen
    world = World("new", "heldout", "heldout")
    shapes = kitchen_things(100, OBJECT_NAMES, recs, world).shapes
    new = habit_pairs(habit, recs, 100, list(habit.clusters), shapes)
    assert new and {p.object for p in new} <= set(habit.clusters)
    assert [p.rows for p in new] != [p.rows for p in pairs]  # other shapes, other sightlines
