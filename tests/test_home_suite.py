"""The shipped home suite (hideseek-home) and what a home's suite adds: its field, the refusals, the
report's plans with the robot's path per search, the estimate's warning on kitchen costs. No simulator."""
from __future__ import annotations

import pytest

from policies.evaluation.suite import Suite


def test_the_shipped_home_suite():
    s = Suite.load("hideseek-home")
    assert s.scene == "home" and s.layouts == list(range(100, 116)) and len(s.objects) >= 3
    assert s.train_days == 3 and s.relevancy == "groundtruth" and s.episodes == 1
    baselines = Suite.load("hideseek-baselines")
    assert set(baselines.policies) <= set(s.policies) and "oracle" in s.policies and "random" in s.policies
    assert ("bayes", "random") in s.pair_list() and ("bayes", "oracle") in s.pair_list()
    assert Suite.load("hideseek-baselines").scene == "kitchen"  # the kitchen stays the default


def test_a_home_suite_refuses_what_is_made_for_kitchens_only():
    with pytest.raises(ValueError, match="not made for the home scene"):
        Suite(layouts="100", objects="keys", scene="home", scenario="moved")
    with pytest.raises(ValueError, match="unknown scene"):
        Suite(layouts="100", objects="keys", scene="flat")


def test_a_home_enrolls_the_objects_of_its_kitchen():
    """A home's objects are its layout seed's instances, as its kitchen's are: the photographs
    `--enroll` shows are of the very things searched for in every room."""
    from policies.robot.enrollment import enrolled_instances
    from tasks.catalogue import QUERY_CATEGORIES
    from tasks.home import generate_home, home_receptacles
    from tasks.world import World, kitchen_things

    world = World.of({"name": "new", "instances": "heldout", "styles": "heldout", "clutter": 2})
    s = Suite(layouts="100", objects="keys,mug", scene="home", enroll=8, world=world.to_dict(), relevancy="pretrained")
    assert s.enroll == 8 and s.scene == "home"
    for seed in (100, 103):
        home = kitchen_things(seed, list(QUERY_CATEGORIES), home_receptacles(generate_home(seed)), world)
        assert {k: v.id for k, v in home.instances.items()} == {k: v.id for k, v in enrolled_instances(seed, world).items()}


def test_an_old_run_folder_without_a_scene_resumes_as_a_kitchen(tmp_path):
    import json

    from policies.evaluation.runner import check_run_dir

    suite = Suite(layouts="100", objects="keys", relevancy="groundtruth")
    cfg = {k: v for k, v in suite.to_json().items() if k != "scene"}  # written before suites had a scene
    (tmp_path / "config.json").write_text(json.dumps(cfg))
    check_run_dir(tmp_path, suite, weights={})
    with pytest.raises(ValueError, match="scene"):
        check_run_dir(tmp_path, Suite(layouts="100", objects="keys", relevancy="groundtruth", scene="home"), weights={})


def _records():
    from tasks.scenes import scene_receptacles

    ids = [r.id for r in scene_receptacles("home", 100)]
    out = []
    for q in ("keys", "phone"):
        for k, pol in enumerate(("random", "bayes")):
            out.append({"layout": 100, "object": q, "query": q, "seed": 0, "policy": pol, "truth": ids[3],
                        "order": ids[k:k + 3], "found": True, "correct": k == 1, "opened": 2, "searched": 3,
                        "sim_s": 60.0 + k, "wall_s": 1.0, "path": [[-1.0, -1.5], [-0.5, -1.2], [-3.5, 0.5]]})
    return out


def test_the_report_of_a_home_suite_draws_each_homes_paths(tmp_path):
    from policies.evaluation.plots import home_paths_plot
    from policies.evaluation.report import closed_loop_sections

    png = home_paths_plot(tmp_path / "p.png", 100, _records())
    assert png.stat().st_size > 5000
    html = closed_loop_sections({"suite": {"name": "hideseek-home", "scene": "home"}, "episodes": _records()})
    assert "the robot&#x27;s path per search" in html or "the robot's path per search" in html
    assert html.count("data:image/png;base64") == 1  # one home, one episode seed
    kitchen = closed_loop_sections({"suite": {"name": "x"}, "episodes": _records()})
    assert "path per search" not in kitchen


def test_a_home_finds_map_is_the_homes_plan(tmp_path):
    from policies.evaluation.plots import search_map_plot

    r = _records()[1]
    res = {"scene": "home", "layout_seed": 100, "policy": "bayes", "path": r["path"],
           "steps": [{"chosen": c} for c in r["order"]], "truth": {"receptacle": r["truth"], "position": [0, 0, 0]}}
    assert search_map_plot(tmp_path / "m.png", res).stat().st_size > 5000


def test_the_estimate_says_when_its_costs_come_from_another_scene():
    from policies.evaluation.tables import estimate_table

    summary = {"suite": {"scene": "kitchen"}, "training": {"100": [{"wall_seconds": 100.0}]},
               "episodes": [{"policy": "bayes", "wall_s": 10.0}]}
    home = Suite.load("hideseek-home")
    text = estimate_table(summary, home)
    assert "measured in a kitchen" in text and "| 2 |" in text and "| 64 |" in text
    same = estimate_table({**summary, "suite": {"scene": "home"}}, home)
    assert "measured in a kitchen" not in same


def test_bench_open_in_a_home_sums_up_its_trips_and_a_kitchens_summary_is_as_before():
    from policies.evaluation.bench_open import summarise

    def trial(rid, room, trip, ok=True):
        skill = lambda s: {"success": s, "reason": "" if s else "x; no base pose", "sim_seconds": 10.0, "wall_seconds": 1.0}  # noqa: E731
        t = {"receptacle": rid, "joint": rid, "kind": "drawer", "open": skill(True), "close": skill(ok),
             "objects_inside": [], "objects_displaced": [], "layout_seed": 100}
        if room:
            t.update(room=room, scene="home", trip=trip)
        return t

    trip = {"success": True, "sim_seconds": 12.0, "info": {"path_m": 5.0, "plan_s": 0.004}}
    home = summarise([trial("kitchen_drawer_0", "kitchen", None), trial("bedroom_dresser_drawer_0", "bedroom", trip),
                      trial("bedroom_dresser_drawer_1", "bedroom", None, ok=False)])
    assert home["scene"] == "home" and home["close_success_rate"] == 2 / 3
    assert home["trips"] == {"trips": 1, "arrived": 1, "path_m_median": 5.0, "plan_s_median": 0.004,
                             "plan_s_max": 0.004, "sim_s_median": 12.0}
    kitchen = summarise([trial("drawer_0", "", None)])
    assert "scene" not in kitchen and "trips" not in kitchen


def test_a_kitchen_receptacle_in_a_home_is_named_by_its_room():
    from tasks.scenes import kitchen_receptacle, scene_receptacles

    assert kitchen_receptacle("kitchen", "fridge_shelf_0") == "fridge_shelf_0"
    home = {r.id for r in scene_receptacles("home", 100)}
    for kid in ("fridge_shelf_0", "table_0", "drawer_0"):
        assert kitchen_receptacle("home", kid) in home
    with pytest.raises(ValueError, match="unknown scene"):
        kitchen_receptacle("flat", "table_0")
