"""Travel over the floor plan (tasks.floorplan.FloorPlan.distances, policies.robot.travel): path lengths
through doorways, points snapped in their own room, the cost model and the sweep's tour in a home;
the kitchen keeps its straight lines. No simulator."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from policies.robot.agent import FindResult
from policies.robot.search import CostModel
from policies.robot.skills.navigate import grid_path
from policies.robot.sweep import greedy_order, stops
from policies.robot.travel import HOME_SPEED, FloorTravel, home_travel
from tasks.floorplan import FloorPlan
from tasks.scenes import scene_floorplan, scene_layout, scene_receptacles

HOMES = (2, 100, 101, 102, 103)


def _walled_plan() -> FloorPlan:
    """20x20 cells of 0.1 m: a wall along column 10 with a gap in rows 0-2, a sealed box at the corner."""
    free = np.ones((20, 20), bool)
    free[3:, 10] = False
    free[15:20, 15] = free[15, 15:20] = False  # cells (16..19, 16..19) cut off
    return FloorPlan(np.zeros(2), 0.1, free)


@pytest.fixture(scope="module")
def travels():
    return {s: (scene_layout("home", s), scene_receptacles("home", s),
                FloorTravel(scene_floorplan("home", s), scene_receptacles("home", s), scene_layout("home", s)))
            for s in HOMES}


def test_distances_go_round_a_wall_and_match_the_planner():
    plan = _walled_plan()
    d = plan.distances((0.5, 1.5))  # cell (15, 5)
    assert d[15, 5] == 0.0
    assert d[15, 0] == pytest.approx(0.5)  # a straight free line
    assert d[15, 14] > 1.0 + 0.9  # around the wall's end, not through it (0.9 m straight)
    assert np.isinf(d[18, 18]) and np.isinf(d[~plan.free]).all()
    cells = grid_path(plan.free, (15, 5), (15, 14))
    length = sum(np.hypot(*np.subtract(b, a)) for a, b in zip(cells[:-1], cells[1:])) * plan.resolution
    assert d[15, 14] == pytest.approx(length)  # the navigation skill's own shortest path
    # a start on an obstacle is snapped to the nearest free cell first (the wall's west side: ties go first)
    d2 = plan.distances((1.0, 1.5))  # cell (15, 10), in the wall
    assert d2[15, 9] == 0.0 and d2[15, 5] == pytest.approx(0.4)


def test_snapped_points_stay_in_their_room_and_everything_is_reached(travels):
    for seed, (layout, recs, ft) in travels.items():
        plan = ft.plan
        for r in recs:
            cell = ft._cells[r.id]
            assert plan.free[cell], (seed, r.id)
            assert layout.room_at(plan.to_world(cell)).name == r.room, (seed, r.id)
        start = plan.sample_free(np.random.default_rng(seed))
        m = ft.metres(start, [r.id for r in recs])
        assert np.isfinite(m).all(), seed
        straight = np.array([np.hypot(*(plan.to_world(ft._cells[r.id]) - start)) for r in recs])
        assert np.all(m >= straight - 1e-9), seed  # never shorter than the straight line
        assert ft(start, [r.id for r in recs]) == pytest.approx(m / HOME_SPEED)


def test_another_room_is_reached_through_its_doorway(travels):
    layout, recs, ft = travels[2]  # a kitchen and a bedroom, one doorway
    (door,) = layout.doorways
    start = ft.plan.to_world(ft._cell(layout.room_named("kitchen").rect.center))
    for r in (r for r in recs if r.room == "bedroom"):
        goal = ft.plan.to_world(ft._cells[r.id])
        via = np.hypot(*(np.subtract(door.center, start))) + np.hypot(*(goal - np.asarray(door.center)))
        assert ft.metres(start, [r.id])[0] >= via - 0.1, r.id  # the walk passes the doorway
        assert ft.metres(start, [r.id])[0] > np.hypot(*(goal - start)) + 0.2, r.id


def test_the_cost_model_charges_the_floor_in_a_home_and_the_line_in_a_kitchen(travels):
    layout, recs, ft = travels[100]
    ids = [r.id for r in recs]
    centers = np.array([r.box.center for r in recs])
    pos = np.array([*ft.plan.sample_free(np.random.default_rng(0)), 0.8])
    home = CostModel(open_time=40.0, open_times={ids[0]: 2.0}, travel=ft).costs(pos, ids, centers)
    opening = np.array([2.0] + [40.0] * (len(ids) - 1))
    assert home == pytest.approx(ft(pos, ids) + opening)
    line = CostModel(open_time=40.0, open_times={ids[0]: 2.0}).costs(pos, ids, centers)
    assert line == pytest.approx(np.linalg.norm(centers - pos, axis=1) / 0.5 + opening)
    with pytest.raises(ValueError):
        FloorTravel(ft.plan, recs, layout, speed=0.0)


def test_a_home_sweep_finishes_a_room_before_the_next(travels):
    for seed, (layout, recs, ft) in travels.items():
        start = ft.plan.to_world(ft._cell(layout.rooms[0].rect.center))
        tour = greedy_order(stops(recs), start, ft)
        assert sorted(r.id for g in tour for r in g) == sorted(r.id for r in recs)
        rooms = [g[0].room for g in tour]
        runs = [k for i, k in enumerate(rooms) if i == 0 or rooms[i - 1] != k]
        assert len(runs) == len(set(rooms)) == len(layout.rooms), (seed, rooms)


def test_home_travel_only_in_a_home_and_one_per_scene(travels):
    assert home_travel(SimpleNamespace(unwrapped=SimpleNamespace(SCENE="kitchen"))) is None
    assert home_travel(SimpleNamespace(unwrapped=SimpleNamespace())) is None
    layout, recs, ft = travels[2]
    u = SimpleNamespace(SCENE="home", floorplan=ft.plan, receptacles=recs, layout=layout)
    env = SimpleNamespace(unwrapped=u)
    a = home_travel(env)
    assert isinstance(a, FloorTravel) and home_travel(env) is a
    assert home_travel(env, speed=1.0) is not a and home_travel(env, speed=1.0).speed == 1.0


def test_a_find_result_keeps_its_path():
    r = FindResult("keys", "keys", "bayes", True, "", path=[[0.0, 1.0], [0.5, 1.2]])
    assert r.to_json()["path"] == [[0.0, 1.0], [0.5, 1.2]]


def test_expected_search_time_and_the_orders_in_a_home():
    from policies.evaluation.home_orders import OrderCosts, check_orders

    c = OrderCosts.__new__(OrderCosts)  # a toy: three places in a row, 10 s apart, 1 s to open
    c.between = np.array([[0.0, 10.0, 20.0], [10.0, 0.0, 10.0], [20.0, 10.0, 0.0]])
    c.opening = np.ones(3)
    p, start = np.array([0.2, 0.3, 0.5]), np.array([0.0, 10.0, 20.0])
    assert c.expected([0, 1, 2], p, start) == pytest.approx(0.2 * 1 + 0.3 * 12 + 0.5 * 23)
    res = check_orders([100, 101], ["keys", "phone"], starts=2)
    assert res["searches"] == res["with_best"] == 8
    for r in res["rows"]:
        assert r["best_s"] <= min(r["oracle_s"], r["p_over_c_s"]) + 0.01
    assert res["p_over_c_over_best"]["mean"] <= res["oracle_over_best"]["mean"]


def test_a_days_rooms_in_the_order_its_sweep_went():
    from policies.evaluation.closed_loop import DayResult, rooms_in_order

    layout, recs = scene_layout("home", 100), scene_receptacles("home", 100)
    tour = greedy_order(stops(recs), (0.0, 0.0), FloorTravel(scene_floorplan("home", 100), recs, layout))
    order = [g[0].joint or g[0].id for g in tour]
    assert rooms_in_order(recs, order) == ["kitchen", "bathroom", "living_room"]
    assert rooms_in_order(scene_receptacles("kitchen", 100), ["drawer_0", "countertop_0"]) == []
    day = DayResult(0, 1, order, 3, {}, {}, 0, 1.0, 1.0)
    assert "rooms" not in day.to_json()  # a kitchen's day, as before
    day.rooms = ["kitchen", "bathroom"]
    assert day.to_json()["rooms"] == ["kitchen", "bathroom"]
