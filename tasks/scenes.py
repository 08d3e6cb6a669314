"""Which scene a task is built in: `kitchen` (one kitchen, KitchenSearch-v1: every result in docs/ was
made there, and it stays the default) or `home` (2-5 rooms joined by doorways, HomeSearch-v1,
tasks/home.py). The layout seed picks the kitchen or the home; the home of seed N has the kitchen
of seed N as its kitchen.

Commands ask this module for a scene's layout and receptacles before any simulator starts (a bad
receptacle id, a habit naming places the scene lacks), and for the gymnasium id to make. No
simulator import.
"""
from __future__ import annotations

from functools import lru_cache

SCENES = ("kitchen", "home")
DEFAULT_SCENE = "kitchen"
GYM_IDS = {"kitchen": "tasks.kitchen_env:KitchenSearch-v1", "home": "tasks.home_env:HomeSearch-v1"}


def check_scene(scene: str) -> str:
    """`scene` if it is one of SCENES, else a one-line ValueError."""
    if scene not in SCENES:
        raise ValueError(f"unknown scene {scene!r}: choose {' or '.join(SCENES)}")
    return scene


def gym_id(scene: str = DEFAULT_SCENE) -> str:
    """The gymnasium id of the scene's environment ("module:id", the module registers it on import)."""
    return GYM_IDS[check_scene(scene)]


@lru_cache(maxsize=64)
def scene_layout(scene: str, layout_seed: int):
    """The layout of `layout_seed` in `scene`: a KitchenLayout, or a HomeLayout (cached: a home is drawn
    once per process and seed)."""
    check_scene(scene)
    if scene == "home":
        from tasks.home import generate_home

        return generate_home(int(layout_seed))
    from tasks.layout import generate_layout

    return generate_layout(int(layout_seed))


def scene_receptacles(scene: str, layout_seed: int) -> list:
    """The receptacles of `layout_seed` in `scene`, without the simulator: what the env will have."""
    layout = scene_layout(scene, layout_seed)
    if scene == "home":
        from tasks.home import home_receptacles

        return home_receptacles(layout)
    from tasks.receptacles import layout_receptacles

    return layout_receptacles(layout)


def scene_floorplan(scene: str, layout_seed: int):
    """The floor plan of `layout_seed` in `scene` (tasks.floorplan.FloorPlan), as the env makes it."""
    from tasks.floorplan import FloorPlan

    layout = scene_layout(scene, layout_seed)
    return FloorPlan.from_home(layout) if scene == "home" else FloorPlan.from_layout(layout)


def kitchen_receptacle(scene: str, kitchen_id: str) -> str:
    """The id a kitchen receptacle has in `scene`: its own in a kitchen, `kitchen_` before it in a home
    (tasks.home.home_receptacles names the home's kitchen so)."""
    return kitchen_id if check_scene(scene) == "kitchen" else f"kitchen_{kitchen_id}"


def scene_name(scene: str) -> str:
    """How a message names one layout of the scene: "kitchen" or "home"."""
    return check_scene(scene)


__all__ = ["SCENES", "DEFAULT_SCENE", "GYM_IDS", "check_scene", "gym_id", "scene_layout", "scene_receptacles",
           "scene_floorplan", "scene_name", "kitchen_receptacle"]
