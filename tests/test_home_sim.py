"""HomeSearch-v1 in the simulator: the home's bodies are its plan's, its doorways open, its drawers and
doors hide what they hold; the kitchen keeps its own id."""
from __future__ import annotations

import pytest

from tests.sim_util import drive_joint

pytestmark = pytest.mark.sim


def test_ids_and_the_plan(home_env):
    from tasks.home import generate_home, home_receptacles
    from tasks.home_env import GYM_ID
    from tasks.kitchen_env import GYM_ID as KITCHEN_ID

    assert home_env.spec.id == GYM_ID == "tasks.home_env:HomeSearch-v1"
    assert KITCHEN_ID == "tasks.kitchen_env:KitchenSearch-v1"
    u = home_env.unwrapped
    assert [r.id for r in u.receptacles] == [r.id for r in home_receptacles(generate_home(2))]
    assert {r.joint for r in u.receptacles if r.joint} == set(u.joints)
    gt = u.ground_truth()
    assert all(g["receptacle"] in {r.id for r in u.receptacles} for g in gt.values())
    assert u.layout.room_at(u.robot_pose()[:2]) is not None  # the robot starts in a room


@pytest.mark.parametrize("rid", ["bedroom_nightstand_drawer_0", "bedroom_wardrobe_1"])
def test_a_closed_drawer_or_door_hides_what_it_holds(home_env, rid):
    from tasks.staging import observe_receptacle

    u = home_env.unwrapped
    home_env.reset(seed=1, options={"placement": {"phone": rid}})
    rec = u.receptacle(rid)
    phone = u.objects["phone"].per_scene_id.item()
    views = observe_receptacle(home_env, rid, opened=True, with_closed=True)
    assert views.ground_truth["phone"]["receptacle"] == rid  # it rode out with the drawer
    assert max(int((v.segmentation == phone).sum()) for v in views.open) > 20
    assert all(int((v.segmentation == phone).sum()) == 0 for v in views.closed)
    q = drive_joint(home_env, rec.joint, rec.joint_range[1])  # the joint moves when driven
    assert q > 0.8 * rec.joint_range[1]


def test_a_trip_to_another_room_goes_through_the_doorway(home_env):
    import numpy as np

    from policies.robot.skills.robot import Robot
    from policies.robot.sweep import trip_to
    from policies.robot.travel import home_travel

    home_env.reset(seed=0)
    u = home_env.unwrapped
    robot = Robot(home_env)
    here = u.layout.room_at(robot.base_pose()[:2]).name
    rec = next(r for r in u.receptacles if r.room != here and r.articulated)
    metres = home_travel(home_env).metres(robot.base_pose()[:2], [rec.id])[0]
    res = trip_to(robot, [rec])
    assert res is not None and res.skill == "trip" and res.success, res.reason
    assert u.layout.room_at(robot.base_pose()[:2]).name == rec.room
    assert res.info["plan_s"] >= 0 and abs(res.info["path_m"] - metres) < 0.3 * metres + 0.3
    assert trip_to(robot, [rec]) is None  # already in its room: the opening's own approach does


def test_a_homes_views_for_the_dataset(home_env):
    """`dataset views --scene home`: a random habit over the home's receptacles (named by room),
    and views whose labels show the objects they were aimed at."""
    import numpy as np

    from policies.datasets.views import class_names, scene_views

    names = class_names()
    views = list(scene_views(home_env, 2, 4, np.random.default_rng(3), names))
    u = home_env.unwrapped
    assert len(views) == 4 and all(v.rgb.shape == (120, 160, 3) and v.layout_seed == 2 for v in views)
    placed = {g["receptacle"] for g in u.ground_truth().values()}
    assert placed <= {r.id for r in u.receptacles} and all(p.startswith(("kitchen_", "bedroom_")) for p in placed)
    assert any(((v.label >= 1) & (v.label <= 13)).sum() > 0 for v in views)  # some object in view
    home_env.reset(seed=0)
