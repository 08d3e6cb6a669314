"""HomeSearch-v1: the search task in a procedural home of 2-5 rooms (tasks/home.py) instead of one kitchen.

Everything but the scene is KitchenSearch-v1's (tasks/kitchen_env.py): the robot, the objects, the
habit's law, success and fail, the observations, the ground truth on request. The home of
`layout_seed` is its floor plan (rooms joined by doorways), the kitchen of that seed as its kitchen,
and each other room's furniture; its receptacles are named by room (`kitchen_drawer_0`,
`bedroom_nightstand_drawer_0`). Each room wears its own style and lights in the new world (the
style split as the kitchen's), its own colours in the classic one. A robot starts anywhere on the
home's free floor. Its gymnasium id is `tasks.home_env:HomeSearch-v1` (`GYM_ID`); the kitchen keeps
`tasks.kitchen_env:KitchenSearch-v1`.
"""
from __future__ import annotations

from typing import Any

import numpy as np
import sapien
from mani_skill.sensors.camera import CameraConfig
from mani_skill.utils import sapien_utils
from mani_skill.utils.registration import register_env

from tasks.floorplan import FloorPlan
from tasks.habits import DEFAULT_HOME_HABIT
from tasks.furniture import Look, build_home_rooms, build_surface_bodies, build_units
from tasks.home import HomeLayout, generate_home, home_receptacles
from tasks.kitchen_env import KitchenSearchEnv
from tasks.styles import Style, style_for_room
from tasks.world import kitchen_things

ENV_ID = "HomeSearch-v1"
GYM_ID = f"{__name__}:{ENV_ID}"
# A search's horizon: twice the kitchen's 180 s, for the walks between rooms. The skills' homes
# (policies.evaluation.closed_loop.make_kitchen) are made with HOME_SWEEP_EPISODE_STEPS: a day's
# sweep of every room; truncation only flags `truncated`, the skills step past it.
MAX_EPISODE_STEPS = 7200
HOME_SWEEP_EPISODE_STEPS = 60000
LIGHT_HEIGHT = 2.3  # m: the rooms' point lights, under where a ceiling would be


@register_env(ENV_ID, max_episode_steps=MAX_EPISODE_STEPS)
class HomeSearchEnv(KitchenSearchEnv):
    """KitchenSearch-v1's task in the home of `layout_seed` (tasks/home.py): see the module docstring.
    Args as KitchenSearch-v1's; `env.unwrapped.layout` is the home's `HomeLayout` (rooms, doorways),
    `room_styles` each room's style (None in the classic world)."""

    GYM_ID = GYM_ID
    DEFAULT_HABIT = DEFAULT_HOME_HABIT
    SCENE = "home"
    layout: HomeLayout

    def _set_layout(self, layout_seed: int) -> None:
        """The home of `layout_seed`: its plan, receptacles, floor plan, things and looks."""
        self.layout_seed = layout_seed
        self.layout = generate_home(layout_seed)
        self.receptacles = home_receptacles(self.layout)
        self.floorplan = FloorPlan.from_home(self.layout)
        things = kitchen_things(layout_seed, self.object_names, self.receptacles, self.world)
        self.instances, self.distractors, self.shapes = things.instances, things.distractors, things.shapes
        self.room_styles: dict[str, Style | None] = {
            r.name: None if self.world.classic else style_for_room(layout_seed, k, self.world.styles)
            for k, r in enumerate(self.layout.rooms)}
        self.style = self.room_styles["kitchen"]

    @property
    def _default_human_render_camera_configs(self):
        # the whole home from above, a little from the south (a home has no ceiling), and the video's
        # camera, placed each frame (tasks.follow_camera.aim)
        e = self.layout.extent()
        (cx, cy), (sx, sy) = e.center, e.size
        fovy = 0.9
        height = 1.15 * max(sy, sx * 480 / 640) / (2 * np.tan(fovy / 2)) + 1.0
        pose = sapien_utils.look_at([cx, cy - 0.25 * height, height], [cx, cy, 0.0])
        follow = sapien_utils.look_at([cx, cy, 2.2], [cx + 1.0, cy, 0.6])
        return [CameraConfig("render_camera", pose, 640, 480, fovy, 0.05, 2 * height + 10),
                CameraConfig("follow", follow, 640, 480, 1.1, 0.05, 20)]

    def _load_lighting(self, options: dict):
        """Per room: its style's ambient share and lights (at most two point lights a room), or the
        classic kitchen's light, under a common ambient and sun."""
        kitchen_style = self.room_styles["kitchen"]
        if kitchen_style is not None:
            light = kitchen_style.lighting
            self.scene.set_ambient_light([light.ambient] * 3)
            self.scene.add_directional_light(list(light.sun_direction), light.color(light.sun), shadow=False)
        else:
            self.scene.set_ambient_light([0.45, 0.45, 0.45])
            self.scene.add_directional_light([0.3, 0.4, -1.0], [0.6, 0.6, 0.58], shadow=False)
        for room in self.layout.rooms:
            r = room.rect
            (cx, cy), (sx, sy) = r.center, r.size
            style = self.room_styles[room.name]
            n = 2 if max(sx, sy) > 3.2 else 1
            if style is not None:
                n = min(n, style.lighting.ceiling_lights)
                color = style.lighting.color(style.lighting.ceiling)
            else:
                color = [1.2, 1.2, 1.1]
            for k in range(n):
                t = 0.0 if n == 1 else (-0.25, 0.25)[k]
                x, y = (cx + t * sx, cy) if sx >= sy else (cx, cy + t * sy)
                self.scene.add_point_light([x, y, LIGHT_HEIGHT], color, shadow=False)

    def _load_furniture(self, scene, wood) -> Any:
        """The home's floor and walls, then each room's units and surfaces in that room's look."""
        looks = {r.name: Look(self.room_styles[r.name]) for r in self.layout.rooms}
        rooms = build_home_rooms(scene, self.layout, wood, looks)
        self.articulations = {}
        self.static_bodies = []
        for room in self.layout.rooms:
            units = [u for u in self.layout.units if u.room == room.name]
            recs = [r for r in self.receptacles if r.room == room.name]
            self.articulations.update(build_units(scene, units, recs, wood, looks[room.name]))
            self.static_bodies += build_surface_bodies(scene, self.layout, wood, looks[room.name],
                                                       surfaces=[s for s in self.layout.surfaces if s.room == room.name])
        return rooms[0]

    def _parking(self, k: int) -> sapien.Pose:
        """Outside the home's walls, on the floor, east of it."""
        e = self.layout.extent()
        return sapien.Pose(p=[e.x1 + 1.0 + 0.3 * (k % 10), e.y0 + 0.3 * (k // 10), 0.15])

    def _start_facing(self, x: float, y: float) -> np.ndarray:
        """The receptacles of the room the robot starts in (their mean), or every one."""
        room = self.layout.room_at((x, y))
        mine = [r for r in self.receptacles if room is not None and r.room == room.name] or self.receptacles
        return np.mean([r.box.center[:2] for r in mine], axis=0)


__all__ = ["ENV_ID", "GYM_ID", "HomeSearchEnv", "MAX_EPISODE_STEPS", "HOME_SWEEP_EPISODE_STEPS"]
