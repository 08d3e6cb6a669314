"""Whether the robot can see an object where a habit puts it (tasks/visibility.py), and the habit
check that says so before any simulator."""
from __future__ import annotations

import numpy as np
import pytest

from tasks.habit_check import check_habit, unseeable_clusters
from tasks.habits import DEFAULT_HABIT, Habit
from tasks.layout import generate_layout
from tasks.receptacles import layout_receptacles
from tasks.visibility import EYE_HEIGHTS, MIN_ROWS, PX_PER_RAD, best_sightline, visible_rows

KEYS_ON_SHELF = Habit.from_dict({"objects": {"keys": [{"receptacle": "shelf_0", "weight": 1.0,
                                                        "mean": [0.0, 0.3, 0.0], "std": 0.05}]}})


def _rec(layout: int, rid: str):
    return next(r for r in layout_receptacles(generate_layout(layout)) if r.id == rid)


def test_an_object_below_the_eye_shows_its_whole_side_view():
    # 10 cm tall, 10 cm deep, on a table 0.75 m high, from 1 m at 1.4 m: nothing hides it
    rows = visible_rows(0.1, 0.1, 0.1, 0.75, None, 1.0, 1.4)
    xs, zs = np.array([1.1, 1.1, 1.2, 1.2]), np.array([0.75, 0.85, 0.75, 0.85]) - 1.4
    a = np.arctan2(zs, xs)
    assert rows == pytest.approx((a.max() - a.min()) * PX_PER_RAD)


def test_the_front_edge_of_a_surface_above_the_eye_hides_a_flat_object():
    free = visible_rows(0.1, 0.008, 0.06, 1.51, None, 1.0, 1.6)  # the eye above the shelf: seen from above
    hidden = visible_rows(0.1, 0.008, 0.06, 1.51, None, 1.0, 1.45)  # 6 cm below its floor
    assert hidden < 0.5 * free and hidden < MIN_ROWS
    assert visible_rows(0.1, 0.1, 0.1, 1.51, None, 1.0, 1.45) > 10 * MIN_ROWS  # a mug's side still shows


def test_the_board_above_a_shelf_behind_a_door_hides_the_back_from_above():
    open_top = visible_rows(0.3, 0.05, 0.05, 0.2, None, 0.8, 1.45)
    under_board = visible_rows(0.3, 0.05, 0.05, 0.2, 0.45, 0.8, 1.45)
    assert under_board < open_top


def test_keys_on_the_wall_shelf_of_layout_0_are_unseeable_and_a_mug_there_is_not():
    shelf = _rec(0, "shelf_0")
    keys = best_sightline(shelf, 0.008, 0.04, (0.0, 0.3))
    assert not keys.seeable and "highest eye" in keys.reason and keys.rows < MIN_ROWS
    assert best_sightline(shelf, 0.1, 0.045, (0.0, -0.2)).seeable


def test_habit_check_names_an_unseeable_cluster_and_the_default_habit_has_none():
    res = check_habit(KEYS_ON_SHELF, 0, 20)
    assert [(u.object, u.receptacle) for u in res.unseeable] == [("keys", "shelf_0")]
    assert res.to_json()["unseeable"][0]["seeable"] is False
    for layout in range(20):
        recs = layout_receptacles(generate_layout(layout))
        assert unseeable_clusters(DEFAULT_HABIT, recs, list(DEFAULT_HABIT.clusters)) == [], layout


@pytest.mark.sim
def test_the_eye_heights_are_the_robots(state_env):
    from tasks.camera import joint_limits

    u = state_env.unwrapped
    lim = joint_limits(state_env, ("torso_lift_joint", "head_tilt_joint"))
    zs = []
    for torso, tilt in ((0.0, 0.5), (lim["torso_lift_joint"][1], lim["head_tilt_joint"][0])):
        u.set_robot_pose(0.0, 0.0, 0.0, head=(0.0, tilt), torso=torso)
        zs.append(float(u.agent.head_camera_link.pose.sp.p[2]))
    assert zs[0] == pytest.approx(EYE_HEIGHTS[0], abs=0.005) and zs[1] == pytest.approx(EYE_HEIGHTS[1], abs=0.005)
    state_env.reset(seed=0)


def test_a_drawers_front_wall_hides_the_floor_just_behind_it_from_low_and_far():
    # keys 8 mm tall, 2 cm behind a 13 cm front wall on a floor at 0.72 m
    low_far = visible_rows(0.02, 0.008, 0.08, 0.72, None, 1.0, 1.1, wall=0.85)
    high_near = visible_rows(0.02, 0.008, 0.08, 0.72, None, 0.3, 1.479, wall=0.85)
    assert low_far < high_near and low_far < MIN_ROWS < high_near
    no_wall = visible_rows(0.02, 0.008, 0.08, 0.72, None, 1.0, 1.1)
    assert no_wall > low_far


def test_keys_in_a_drawer_are_seeable_near_its_front_wall_from_above():
    drawer = _rec(1, "drawer_0")
    for x in (0.15, 0.0, -0.15):
        assert best_sightline(drawer, 0.008, 0.04, (x, 0.0)).seeable
