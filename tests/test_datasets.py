"""The episodes dataset (marked sim): each view's trajectory_step indexes ManiSkill's trajectory."""
from __future__ import annotations

import json

import numpy as np
import pytest


@pytest.mark.sim
def test_episode_views_name_their_trajectory_step(tmp_path, camera_env):
    """Restoring env_states[trajectory_step] of the view's trajectory renders that very view."""
    import h5py
    from mani_skill.trajectory.utils import index_dict

    from policies.datasets.episodes import generate
    from policies.datasets.schema import iter_views
    from tasks.camera import capture_view
    from tasks.habits import DEFAULT_HABIT

    res = generate(tmp_path, 1, 0, DEFAULT_HABIT, receptacles=["table_0"])
    views = list(iter_views(res["views_file"]))
    meta = json.loads((tmp_path / "trajectory.json").read_text())["episodes"][0]
    assert len(views) == res["views"] >= 1 and {v.episode for v in views} == {0}

    def load(g):
        return {k: load(g[k]) if isinstance(g[k], h5py.Group) else g[k][:] for k in g}

    with h5py.File(res["trajectory"]) as f:
        states, n = load(f["traj_0"]["env_states"]), len(f["traj_0"]["actions"])
    env = camera_env
    env.reset(seed=meta["episode_seed"], options=meta["reset_kwargs"]["options"])
    for v in views:
        assert 0 < v.trajectory_step <= n == meta["elapsed_steps"]
        env.unwrapped.set_state_dict(index_dict(states, v.trajectory_step))
        again = capture_view(env)
        assert np.abs(again.world_from_camera - v.world_from_camera).max() < 1e-4
        assert np.abs(again.rgb.astype(int) - v.rgb).mean() < 0.5
    env.reset(seed=0, options={"layout_seed": 0})


def test_views_label_distractors_by_their_category():
    """The new world's distractors (actors clutter_<k>_<category>) are labelled with their category's
    class, which sits between the 13 objects and the furniture in both worlds' class list."""
    from policies.datasets.views import FURNITURE, class_names, clutter_classes, label_lut
    from tasks.objects import OBJECT_NAMES

    from tasks.catalogue import load_catalogue

    names = class_names()
    clutter = clutter_classes()
    assert len(set(names)) == len(names) and names[0] == "other"
    assert names[1:14] == list(OBJECT_NAMES) and names[-len(FURNITURE):] == list(FURNITURE)
    # every catalogue category is a class, and the new world's distractors are exactly the other ones
    assert set(load_catalogue().categories) <= set(names) and set(clutter) == set(names[14:-len(FURNITURE)])
    assert {"kettle", "cutting_board", "can"} <= set(clutter) and not set(clutter) & set(OBJECT_NAMES)
    lut = label_lut({1: "clutter_3_cutting_board", 2: "apple", 3: "cabinet_0_body", 4: "clutter_0_can",
                     5: "clutter_1_spaceship", 6: "cluttered"}, names)
    assert [names[i] for i in lut[1:7]] == ["cutting_board", "apple", "cabinet", "can", "other", "other"]



def test_views_record_the_extra_asset_folders(tmp_path, monkeypatch):
    """A new-world views run rendered with HIDESEEK_ASSETS (e.g. `assets random`'s training instances)
    names those folders in its config, so a resume under other folders is refused and the file says
    where its objects came from; the classic world and an unset variable add nothing."""
    from policies.datasets.views import run_config
    from tasks.catalogue import ASSETS_ENV
    from tasks.world import CLASSIC, World

    monkeypatch.delenv(ASSETS_ENV, raising=False)
    new = World(name="new")
    assert "asset_folders" not in run_config(2, 3, 1000, 320, 240, 0, new)
    monkeypatch.setenv(ASSETS_ENV, str(tmp_path / "more"))
    assert run_config(2, 3, 1000, 320, 240, 0, new)["asset_folders"] == [str((tmp_path / "more").resolve())]
    assert "asset_folders" not in run_config(2, 3, 1000, 320, 240, 0, CLASSIC)


def test_views_label_a_homes_furniture_by_its_kind():
    """A home's entities carry their room: the kitchen's are labelled as in a kitchen, the other
    rooms' pieces by the kind they are (a sofa or a bed is no kind the labels have); names as
    tasks/furniture.py and tasks/home_env.py set them (a unit's index is there when a room has two)."""
    from policies.datasets.views import furniture_class

    cases = {"kitchen_cabinet_1_door_link": "cabinet", "kitchen_drawers_0_body": "drawer",
             "kitchen_drawer_3_link": "drawer", "kitchen_fridge_body": "fridge", "kitchen_countertop_0": "countertop",
             "living_room_tv_cabinet_0_body": "cabinet", "living_room_tv_cabinet_1_door_link": "cabinet",
             "living_room_tv_cabinet_top_0": "table", "living_room_coffee_table_0": "table",
             "living_room_shelf_0": "shelf", "living_room_sofa_0": None, "bedroom_bed_0": None,
             "bathroom_vanity_body": "cabinet", "bathroom_vanity_door_link": "cabinet",
             "bathroom_vanity_top_0": "countertop", "bedroom_nightstand_drawer_0_link": "drawer",
             "bedroom_nightstand_body": "drawer", "bedroom_wardrobe_door_link": "cabinet",
             "entry_console_0": "table", "hallway_console_drawer_1_link": "drawer", "study_desk_0": "table",
             "study_desk_drawer_0_link": "drawer", "walls": "wall", "wallet": None, "floor": "floor", "cabinet_0_body": "cabinet"}
    assert {n: furniture_class(n) for n in cases} == cases


def test_a_views_worker_of_either_scene_keeps_its_task():
    """The executor calls ViewsWorker.scene(layout_seed) by name: the scene it renders in is another
    attribute, so a home's worker still has its task."""
    from policies.datasets.views import ViewsWorker

    for scene in ("kitchen", "home"):
        w = ViewsWorker(32, 24, 0, 1, None, scene)
        assert callable(w.scene) and w.scene_kind == scene and w.env is None
