"""KitchenSearch-v1: a procedurally built articulated kitchen with a Fetch robot and household objects.

The layout (room, cabinets, drawers, fridge, surfaces) comes from `layout_seed`; the objects'
placement and the robot's start come from the episode seed and the habit. Changing the layout
seed at reset (`options={"layout_seed": s}`) rebuilds the scene.

Ground truth for the rest of the system, on request (not in `info`, which every step would pay for):
`env.receptacles` (stable ids, interior boxes, joints, handles, standoff poses), `env.ground_truth()`
(object poses and the receptacle each is in), `env.joint_positions()` and `env.segmentation_labels()`.

Other programs make it as `gym.make(GYM_ID)` ("tasks.kitchen_env:KitchenSearch-v1"), which imports
this module first; trajectories record that id, so ManiSkill's `replay_trajectory` replays them.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import sapien
import torch
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils import seeding
from mani_skill.agents.robots.fetch import FETCH_WHEELS_COLLISION_BIT, FETCH_BASE_COLLISION_BIT, Fetch
from mani_skill.envs.sapien_env import BaseEnv
from mani_skill.sensors.camera import CameraConfig
from mani_skill.utils import sapien_utils
from mani_skill.utils.registration import TimeLimitWrapper, register_env
from mani_skill.utils.structs.pose import Pose
from mani_skill.utils.structs.types import SimConfig
from transforms3d.euler import euler2quat

from tasks.camera import HEAD_FAR, HEAD_FOVY, HEAD_NEAR, in_head_frame
from tasks.catalogue import Instance
from tasks.drive import LeanDrive
from tasks.floorplan import FloorPlan
from tasks.furniture import Look, build_room, build_surface_bodies, build_units
from tasks.habits import DEFAULT_HABIT, Habit, Placement, Shape, place_objects
from tasks.layout import KitchenLayout, generate_layout
from tasks.objects import OBJECT_NAMES, get_spec, mesh_file
from tasks.object_actors import build_instance_actor
from tasks.receptacles import Receptacle, layout_receptacles, locate
from tasks.robot_model import KitchenFetch  # noqa: F401  registers the kitchen_fetch robot
from tasks.styles import Style, style_for_layout
from tasks.world import Distractor, World, kitchen_things, place_clutter

ENV_ID = "KitchenSearch-v1"
GYM_ID = f"{__name__}:{ENV_ID}"  # gymnasium imports the module of a "module:id" before making it
# The horizon of one search, 180 s of simulated time at 20 Hz: an agent that knows where the object is
# (the oracle policy) needed at most 168 s in every episode of the perception suite (156 episodes,
# layouts 102-105, docs/results.md), so a search still going at the horizon has lost to it; the bayes
# policy ended 90% of its searches within 115 s. A whole-kitchen sweep by the scripted robot is
# ~650 s, 13000 steps: the skills' kitchens (policies.evaluation.closed_loop.make_kitchen) are made
# with SWEEP_EPISODE_STEPS. Truncation only flags `truncated`; stepping goes on, and the skills'
# Robot steps past it.
MAX_EPISODE_STEPS = 3600
SWEEP_EPISODE_STEPS = 20000
# (the skills open further, policies.robot.skills.articulate.SKILL_OPEN_FRACTION, to see inside)
# m, fail: a target out of every receptacle with its centre lower than this is on the floor (the tallest
# object, the bottle, stands with its centre at 0.125 m; receptacle floors are 0.118 m and higher)
FLOOR_Z = 0.13



@register_env(ENV_ID, max_episode_steps=MAX_EPISODE_STEPS)
class KitchenSearchEnv(BaseEnv):
    """An articulated kitchen to search for hidden objects in.

    **Reward:** `sparse` (the default): ManiSkill's +1 on success, -1 on fail, 0 otherwise; or `none`.
    There is no dense reward: a shaped reward for search is not defined here, and a mode that returned
    zeros could not be told from a real one.

    **Task:** find the target object (`target`): bring it into the head camera's view, which for an
    object in a drawer, a cabinet or the fridge means opening that first.

    **Randomizations:**
    - the kitchen (room, units, receptacles, colours) from `layout_seed`; the `layout_seed` reset
      option rebuilds the scene. In the new world (`world`, tasks/world.py) the layout seed also fixes
      each query object's instance, the kitchen's style (materials, lights) and its clutter
    - from the episode seed: each object's receptacle and spot in it, drawn from the habit (`habit`
      kwarg or reset option; the `placement` reset option pins objects), and the robot's start: a free
      floor spot out of every door's swing and drawer's travel, facing the receptacles +-0.4 rad
      (the `robot_pose` reset option gives (x, y, yaw) instead). Doors and drawers start closed.

    **Success:** the target's centre is inside a receptacle that is open (a surface; a door or drawer
    past SUCCESS_OPEN_FRACTION of its range) and inside the head camera's view frustum (its field of view,
    HEAD_NEAR to HEAD_FAR m). Geometry only, no render: occlusion (by a door edge, another object or
    the arm) is not checked.

    **Fail:** the target is out of every receptacle and on the floor (its centre below FLOOR_Z).

    **Observations:** ManiSkill's `agent` (qpos, qvel) and camera parts, and `extra`: `target`, a
    one-hot over `object_names`, and in state obs modes `target_pose` (position, quaternion wxyz: like
    ManiSkill's tasks, object poses only where the mode is privileged state). With `sensors_enabled`
    False the cameras are not rendered: `sensor_data` holds blank images (zeros: no colour, depth or
    ids) and `sensor_param` the last render's parameters, so every observation has one structure.

    Args beyond BaseEnv's: `layout_seed` (the kitchen), `objects` (names, default all 13), `target`
    (default the first object; a reset option overrides it for the episode), `habit` (a Habit, a dict
    in the JSON form or a path; default DEFAULT_HABIT), `camera_width` / `camera_height` of the head
    camera (default 640x480), `world` (a tasks.world.World or its dict; default the classic world).
    One environment per process (`num_envs` 1).

    Episodes draw from gymnasium's `np_random`, seeded with ManiSkill's episode seed whenever ManiSkill
    sets one (a seeded reset): a seeded episode replays exactly from its recorded seed.
    """

    SUPPORTED_ROBOTS = ["kitchen_fetch", "fetch"]
    GYM_ID = GYM_ID  # the id this env reports (a subclass registered elsewhere reports its own)
    DEFAULT_HABIT = DEFAULT_HABIT  # the habit placements follow when none is given
    SCENE = "kitchen"  # tasks.scenes' name of what this env builds
    SUPPORTED_REWARD_MODES = ("sparse", "none")  # the first is the default; see the class docstring
    agent: Fetch
    _spec: EnvSpec | None = None

    def __init__(self, *args, robot_uids: str = "kitchen_fetch", layout_seed: int = 0,
                 objects: list[str] | tuple[str, ...] | None = None, target: str | None = None,
                 habit: Habit | dict | str | Path | None = None, camera_width: int = 640, camera_height: int = 480,
                 obs_mode: str = "rgb+depth+segmentation", num_envs: int = 1, world: World | dict | str | None = None,
                 **kwargs):
        if num_envs != 1:
            raise ValueError(f"{ENV_ID} runs one environment per process, not num_envs={num_envs} "
                             "(vectorise with gymnasium's AsyncVectorEnv)")
        self.object_names: tuple[str, ...] = tuple(objects) if objects is not None else OBJECT_NAMES
        for n in self.object_names:
            get_spec(n)
        self.default_target = self._check_target(target if target is not None else self.object_names[0])
        self.target = self.default_target
        self.habit = _as_habit(habit) or self.DEFAULT_HABIT
        self.world = World.of(world)
        if camera_width < 16 or camera_height < 16:
            raise ValueError("camera_width and camera_height must be at least 16 pixels")
        sensor_configs = dict(kwargs.pop("sensor_configs", {}) or {})
        sensor_configs.setdefault("fetch_head", dict(width=int(camera_width), height=int(camera_height)))
        tan_y = float(np.tan(HEAD_FOVY / 2))
        self._head_tan = (tan_y * camera_width / camera_height, tan_y)  # half-angle tangents, across and up
        self._set_layout(int(layout_seed))
        self.placements: list[Placement] = []
        self.clutter_placements: list[Placement] = []
        # When False, steps skip rendering the cameras (the skills step a lot and look rarely);
        # `capture()` renders them on demand.
        self.sensors_enabled = True
        self._drive: LeanDrive | None = None  # `advance`'s drive, made for `_drive_controller`
        self._drive_controller = None
        super().__init__(*args, robot_uids=robot_uids, obs_mode=obs_mode, sensor_configs=sensor_configs,
                         num_envs=num_envs, **kwargs)

    # Trajectories record `spec.id` and ManiSkill's replay_trajectory makes the env from it, in a fresh
    # process. Gymnasium >= 1.0 loads no plugin entry points, but makes a "module:id" after importing the
    # module: so the id this env reports is GYM_ID, whichever id it was made with.
    @property
    def spec(self) -> EnvSpec | None:
        return self._spec

    @spec.setter
    def spec(self, spec: EnvSpec | None) -> None:
        self._spec = spec if spec is None or spec.id == self.GYM_ID else dataclasses.replace(spec, id=self.GYM_ID)

    def _set_layout(self, layout_seed: int) -> None:
        """The kitchen of `layout_seed`: layout, receptacles and floor plan (the scene is built from them)."""
        self.layout_seed = layout_seed
        self.layout: KitchenLayout = generate_layout(layout_seed)
        self.receptacles: list[Receptacle] = layout_receptacles(self.layout)
        self.floorplan = FloorPlan.from_layout(self.layout)
        # the new world's things and look, fixed by the layout seed (tasks/world.py)
        things = kitchen_things(layout_seed, self.object_names, self.receptacles, self.world)
        self.instances: dict[str, Instance] = things.instances
        self.distractors: list[Distractor] = things.distractors
        self.shapes: dict[str, Shape] = things.shapes
        self.style: Style | None = None if self.world.classic else style_for_layout(layout_seed, self.world.styles)

    def _check_target(self, name: str) -> str:
        if name not in self.object_names:
            raise ValueError(f"target {name!r} is not one of the objects: {', '.join(self.object_names)}")
        return name

    # ------------------------------------------------------------------ configuration
    @property
    def _default_sim_config(self):
        return SimConfig(sim_freq=100, control_freq=20)

    @property
    def _default_sensor_configs(self):
        return []

    @property
    def _default_human_render_camera_configs(self):
        lx, ly = self.layout.room
        eye = [-lx / 2 + 0.25, -ly / 2 + 0.25, 2.25]
        pose = sapien_utils.look_at(eye, [lx / 4, ly / 8, 0.55])
        # "follow", the video's camera, is placed in the room each frame (tasks.follow_camera.aim)
        follow = sapien_utils.look_at([-lx / 2 + 0.3, 0.0, 2.2], [lx / 4, 0.0, 0.6])
        return [CameraConfig("render_camera", pose, 640, 480, 1.2, 0.05, 20),
                CameraConfig("follow", follow, 640, 480, 1.1, 0.05, 20)]

    # ------------------------------------------------------------------ scene
    def _load_agent(self, options: dict):
        super()._load_agent(options, sapien.Pose(p=[0, 0, 0]))

    def _load_lighting(self, options: dict):
        lx, ly = self.layout.room
        if self.style is not None:
            light = self.style.lighting
            self.scene.set_ambient_light([light.ambient] * 3)
            self.scene.add_directional_light(list(light.sun_direction), light.color(light.sun), shadow=False)
            n = light.ceiling_lights
            cols = 1 if n == 1 else 2
            rows = -(-n // cols)
            for k in range(n):
                r, c = divmod(k, cols)
                x = 0.0 if cols == 1 else (-lx / 4, lx / 4)[c]
                y = 0.0 if rows == 1 else (-ly / 4, ly / 4)[r]
                self.scene.add_point_light([x, y, 2.3], light.color(light.ceiling), shadow=False)
            return
        self.scene.set_ambient_light([0.45, 0.45, 0.45])
        self.scene.add_directional_light([0.3, 0.4, -1.0], [0.6, 0.6, 0.58], shadow=False)
        for x in (-lx / 4, lx / 4):
            for y in (-ly / 4, ly / 4):
                self.scene.add_point_light([x, y, 2.3], [1.2, 1.2, 1.1], shadow=False)

    def _load_scene(self, options: dict):
        if "layout_seed" in options:
            self._set_layout(int(options["layout_seed"]))
        scene = self.scene
        wood = sapien.physx.PhysxMaterial(static_friction=0.6, dynamic_friction=0.5, restitution=0.0)
        floor = self._load_furniture(scene, wood)
        # The base moves on planar joints: its wheels must not touch the floor.
        floor.set_collision_group_bit(group=2, bit_idx=FETCH_WHEELS_COLLISION_BIT, bit=1)
        floor.set_collision_group_bit(group=2, bit_idx=FETCH_BASE_COLLISION_BIT, bit=1)
        self.joints: dict[str, Any] = {}
        for art in self.articulations.values():
            for j in art.active_joints:
                self.joints[_strip_scene_prefix(j.name)] = j
        # each articulation's joint names in its qpos order: joint_positions reads one qpos per
        # articulation instead of one tensor per joint (it runs in every step's evaluate)
        self._qpos_names = [(art, [_strip_scene_prefix(j.name) for j in art.active_joints])
                            for art in self.articulations.values()]
        self.objects: dict[str, Any] = {}
        for i, name in enumerate(self.object_names):
            if name in self.instances:
                self.objects[name] = build_instance_actor(scene, self.instances[name], name, self._parking(i))
            else:
                self.objects[name] = _build_object(scene, name, i)
        self.clutter: dict[str, Any] = {
            d.name: build_instance_actor(scene, d.instance, d.name, self._parking(len(self.object_names) + k))
            for k, d in enumerate(self.distractors)}

    def _load_furniture(self, scene, wood) -> Any:
        """The room and its furniture: `articulations` (unit id -> articulation) and `static_bodies`;
        returns the floor's actor."""
        look = Look(self.style)
        room = build_room(scene, self.layout, wood, look)
        self.articulations: dict[str, Any] = build_units(scene, self.layout.units, self.receptacles, wood, look)
        self.static_bodies = build_surface_bodies(scene, self.layout, wood, look)
        return room[0]

    def _parking(self, k: int) -> sapien.Pose:
        """Where the k-th object waits when an episode does not place it: on the floor outside the
        room, behind the walls (below the floor, PhysX's ground plane would push it up)."""
        lx, ly = self.layout.room
        return sapien.Pose(p=[lx / 2 + 1.0 + 0.3 * (k % 10), -ly / 2 + 0.3 * (k // 10), 0.15])

    # ------------------------------------------------------------------ episodes
    def reset(self, seed=None, options=None):
        # BaseEnv.reset rebuilds the scene only when options["reconfigure"] is set, and has no hook to
        # decide that: a new `layout_seed` asks for it here (`_load_scene` builds that kitchen). A seeded
        # reset rebuilds it too (a quarter of a second): PhysX keeps contact and solver state across
        # resets, so without a fresh scene the same seed gave episodes that differ after what ran before.
        options = dict(options or {})
        if seed is not None or ("layout_seed" in options and int(options["layout_seed"]) != self.layout_seed):
            options["reconfigure"] = True
        return super().reset(seed=seed, options=options)

    def _set_episode_rng(self, seed, env_idx: torch.Tensor):
        # gymnasium's np_random, which episodes draw from, is seeded whenever ManiSkill seeds its own
        # episode RNG (a seeded reset, or enhanced_determinism) with the episode seed trajectories record.
        super()._set_episode_rng(seed, env_idx)
        if seed is not None or self._enhanced_determinism:
            self._np_random, self._np_random_seed = seeding.np_random(int(self._episode_seed[0]))

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        # one environment (num_envs 1): one placement, applied to the envs being reset
        with torch.device(self.device):
            b = len(env_idx)
            rng = self.np_random
            self.target = self._check_target(options.get("target", self.default_target))
            habit = _as_habit(options.get("habit")) or self.habit
            self.placements = place_objects(list(self.object_names), self.receptacles, rng, habit=habit,
                                            explicit=options.get("placement"), shapes=self.shapes)
            self.clutter_placements = place_clutter(self.distractors, self.receptacles, self.placements,
                                                    self.shapes, rng) if self.distractors else []
            for art in self.articulations.values():
                art.set_qpos(torch.zeros((b, art.max_dof)))
                art.set_qvel(torch.zeros((b, art.max_dof)))
            for k, d in enumerate(self.distractors):
                park = self._parking(len(self.object_names) + k)
                self.clutter[d.name].set_pose(Pose.create_from_pq(torch.tensor([list(park.p)] * b, dtype=torch.float32)))
            for p in [*self.placements, *self.clutter_placements]:
                obj = self.objects[p.name] if p.name in self.objects else self.clutter[p.name]
                obj.set_pose(Pose.create_from_pq(torch.tensor(p.position, dtype=torch.float32).repeat(b, 1),
                                                 torch.tensor(euler2quat(0, 0, p.yaw), dtype=torch.float32)))
                obj.set_linear_velocity(torch.zeros((b, 3)))
                obj.set_angular_velocity(torch.zeros((b, 3)))
            if "robot_pose" in options:
                x, y, yaw = map(float, options["robot_pose"])
                if not self.floorplan.is_free((x, y)):
                    raise ValueError(f"robot_pose ({x:.2f}, {y:.2f}) is not on free floor")
            else:
                x, y = self._sample_start(rng)
                # face the kitchen's receptacles, roughly: a start view that shows something
                c = self._start_facing(x, y)
                yaw = float(np.arctan2(c[1] - y, c[0] - x) + rng.uniform(-0.4, 0.4))
            self.agent.reset(self.agent.keyframes["tuck" if "tuck" in self.agent.keyframes else "rest"].qpos)
            self.agent.robot.set_pose(Pose.create_from_pq(torch.tensor([[x, y, 0.0]]).repeat(b, 1),
                                                          torch.tensor(euler2quat(0, 0, yaw), dtype=torch.float32)))

    def _start_facing(self, x: float, y: float) -> np.ndarray:
        """The point (x, y) a robot starting at (x, y) faces, roughly: the receptacles' mean."""
        return np.mean([r.box.center[:2] for r in self.receptacles], axis=0)

    def _sample_start(self, rng: np.random.Generator) -> np.ndarray:
        """A free floor spot out of every door's swing and every drawer's travel."""
        keep_out = []
        for r in self.receptacles:
            if r.articulated:
                pivot = r.handle_world(0.0) if r.joint_type == "prismatic" else r.hinge_world
                reach = r.joint_range[1] if r.joint_type == "prismatic" else r.handle_radius
                keep_out.append((pivot[:2], reach + 0.45))
        for _ in range(500):
            xy = self.floorplan.sample_free(rng)
            if all(np.linalg.norm(xy - c) > d for c, d in keep_out):
                return xy
        return self.floorplan.sample_free(rng)

    # ------------------------------------------------------------------ observations
    def _get_obs_extra(self, info: dict) -> dict:
        target = torch.zeros((self.num_envs, len(self.object_names)), device=self.device)
        target[:, self.object_names.index(self.target)] = 1.0
        obs = dict(target=target)
        if "state" in self.obs_mode:
            obs.update(target_pose=self.objects[self.target].pose.raw_pose.clone())
        return obs

    def _get_obs_with_sensor_data(self, info: dict, apply_texture_transforms: bool = True) -> dict:
        """BaseEnv's, or with `sensors_enabled` False (no render) blank images and the last render's
        camera parameters. Parameters are copies: ManiSkill hands out its cached intrinsics tensor, and
        gymnasium wants new data in every observation. The blank images are one zero broadcast to
        the image's shape (`_blank`), not allocated and zeroed at every step."""
        if self.sensors_enabled:
            obs = super()._get_obs_with_sensor_data(info, apply_texture_transforms)
            obs["sensor_param"] = _tree_map(torch.clone, obs["sensor_param"])
            self._last_sensor_param = _tree_map(torch.clone, obs["sensor_param"])
            self._last_sensor_data = obs["sensor_data"]  # for the blank images' shapes and types
            return obs
        return dict(agent=self._get_obs_agent(), extra=self._get_obs_extra(info),
                    sensor_param=_tree_map(torch.clone, self._last_sensor_param),
                    sensor_data=_tree_map(_blank, self._last_sensor_data))

    def advance(self, action) -> None:
        """One control step that computes no observation, info or reward: for a caller that reads
        the state it needs itself, as the skills do. The step is counted (truncation, trajectories)
        and leaves the scene where `step` would. A float32 action of the action space's shape
        ((dim,) or (1, dim), array or tensor) has its drive targets written by
        `tasks.drive.LeanDrive`, where that covers the robot's controllers, then the same substeps
        and hooks as ManiSkill's `_step_action`; any other action (None, a dict, another dtype)
        or controller goes through `_step_action` itself. What it skips (`evaluate`, the
        observation, the controllers' per-joint tensors) was two thirds of a bare step on the CPU."""
        controller = self.agent.controller
        if self._drive_controller is not controller:  # a fresh scene, or another control mode
            self._drive, self._drive_controller = LeanDrive.of(self.agent, self.scene), controller
        a = _float32_action(action)
        if self._drive is None or a is None or a.shape[-1] != self._drive.dim:
            self._step_action(action)
        else:
            self._drive(a)
            self._before_control_step()
            for _ in range(self._sim_steps_per_control):  # BaseEnv._step_action's loop, less the
                self._before_simulation_step()            # agent's per-substep call (interpolation,
                self.scene.step()                         # which LeanDrive does not cover)
                self._after_simulation_step()
            self._after_control_step()
        self._elapsed_steps += 1

    def _clear(self) -> None:
        """BaseEnv's, and the lean drive let go of: it holds the old scene's joints, which the
        collection ManiSkill runs here is meant to free."""
        self._drive = self._drive_controller = None
        super()._clear()

    def capture(self) -> dict:
        """A full observation with freshly rendered sensor data, whatever `sensors_enabled` says."""
        enabled, self.sensors_enabled = self.sensors_enabled, True
        try:
            return self.get_obs()
        finally:
            self.sensors_enabled = enabled

    # ------------------------------------------------------------------ direct setters
    # For data generation and tests only: the agent moves things through its controllers.
    def set_joint_positions(self, q: dict[str, float]) -> None:
        """Teleport receptacle joints (by joint name) to positions, clipped to their limits."""
        for name, value in q.items():
            if name not in self.joints:
                raise KeyError(f"no joint {name!r}; have: {', '.join(self.joints)}")
        for art in self.articulations.values():
            qpos = art.get_qpos().clone()
            for k, j in enumerate(art.active_joints):
                name = _strip_scene_prefix(j.name)
                if name in q:
                    lo, hi = j.limits.reshape(-1, 2)[0].tolist()
                    qpos[0, k] = float(np.clip(q[name], lo, hi))
            art.set_qpos(qpos)
            art.set_qvel(torch.zeros_like(qpos))

    def set_robot_pose(self, x: float, y: float, yaw: float, head: tuple[float, float] | None = None,
                       torso: float | None = None) -> None:
        """Teleport the base (and optionally head pan/tilt and torso height)."""
        self.agent.robot.set_pose(sapien.Pose(p=[x, y, 0.0], q=euler2quat(0, 0, yaw)))
        robot = self.agent.robot
        names = [j.name for j in robot.active_joints]
        qpos = robot.get_qpos().clone()
        qpos[0, :3] = 0.0
        for jn, v in (("head_pan_joint", head[0] if head else None), ("head_tilt_joint", head[1] if head else None),
                      ("torso_lift_joint", torso)):
            if v is not None:
                qpos[0, names.index(jn)] = float(v)
        robot.set_qpos(qpos)
        robot.set_qvel(torch.zeros_like(qpos))
        self.agent.controller.reset()

    # ------------------------------------------------------------------ ground truth
    def joint_positions(self) -> dict[str, float]:
        """Current position of every receptacle joint, by joint name (metres or radians)."""
        out: dict[str, float] = {}
        for art, names in self._qpos_names:
            out.update(zip(names, art.get_qpos()[0].tolist()))
        return out

    def current_floorplan(self, joints: dict[str, float] | None = None) -> FloorPlan:
        """The floor plan with open doors and pulled-out drawers as obstacles (`joints`: positions to
        use instead of the current ones, e.g. where a door will be)."""
        q = {**self.joint_positions(), **(joints or {})}
        segments, seen = [], set()
        for r in self.receptacles:
            if not r.articulated or r.joint in seen or q[r.joint] < 0.02:
                continue
            seen.add(r.joint)
            if r.joint_type == "revolute":
                hinge = r.hinge_world[:2]
                edge = r.handle_world(q[r.joint])[:2]
                segments.append((hinge, hinge + (edge - hinge) * 1.12, 0.09))  # the handle stands 8 cm off the door
            else:
                h = r.handle_world(q[r.joint])[:2]
                n = r.front_normal()[:2]
                lat = np.array([-n[1], n[0]]) * r.local_half[1]
                segments.append((h - lat, h + lat, 0.04))
        return self.floorplan.with_obstacles(segments) if segments else self.floorplan

    def receptacle(self, rid: str) -> Receptacle:
        for r in self.receptacles:
            if r.id == rid:
                return r
        raise KeyError(f"no receptacle {rid!r} in layout {self.layout_seed}; have: "
                       f"{', '.join(r.id for r in self.receptacles)}")

    def ground_truth(self) -> dict[str, dict]:
        """Per object: world position, quaternion (wxyz) and the receptacle that contains it (or None)."""
        names = list(self.objects)
        poses = [self.objects[n].pose for n in names]
        p = np.stack([pose.p.reshape(-1).cpu().numpy() for pose in poses]).astype(float)
        where = locate(self.receptacles, p, self.joint_positions())
        return {n: {"position": p[i], "quaternion": poses[i].q.reshape(-1).cpu().numpy().astype(float),
                    "receptacle": where[i]} for i, n in enumerate(names)}

    def robot_pose(self) -> tuple[float, float, float]:
        """The base's world (x, y, yaw)."""
        pose = self.agent.base_link.pose
        p = pose.p.reshape(-1).cpu().numpy()
        w, x, y, z = pose.q.reshape(-1).cpu().numpy()
        return float(p[0]), float(p[1]), float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))

    def segmentation_labels(self) -> dict[int, str]:
        """Segmentation id -> name: objects by their label, links and bodies by their names."""
        out = {}
        name_of = {obj: name for name, obj in [*self.objects.items(), *self.clutter.items()]}
        for sid, entity in self.segmentation_id_map.items():
            out[int(sid)] = name_of.get(entity, _strip_scene_prefix(entity.name))
        return out

    def evaluate(self) -> dict:
        """`success` and `fail` as the class docstring defines them, as (num_envs,) bool tensors. Geometry
        of the one env only, and containment (about 50 us a receptacle) only where it can decide."""
        p = self.objects[self.target].pose.p[0].cpu().numpy().astype(float)
        q = self.joint_positions()
        opened = [r for r in self.receptacles if r.counts_open(r.joint_in(q))]
        success = self._in_head_view(p) and locate(opened, p, q)[0] is not None
        fail = p[2] < FLOOR_Z and locate(self.receptacles, p, q)[0] is None
        return dict(success=torch.tensor([bool(success)], device=self.device),
                    fail=torch.tensor([bool(fail)], device=self.device))

    def _in_head_view(self, p: np.ndarray) -> bool:
        """Whether world point `p` is inside the head camera's view frustum (SAPIEN's camera looks along
        its link's +x, +z up)."""
        x, y, z = in_head_frame(self, p)
        tan_x, tan_y = self._head_tan
        return bool(HEAD_NEAR <= x <= HEAD_FAR and abs(y) <= x * tan_x and abs(z) <= x * tan_y)


# Wrappers whose `step` only passes the step on (ManiSkill's time limit reads the env's own step
# count). Any other wrapper (a recording; gymnasium's TimeLimit, which counts steps itself) must
# see every step through its `step`.
_PASS_THROUGH = (gym.wrappers.OrderEnforcing, gym.wrappers.PassiveEnvChecker, TimeLimitWrapper)


def steps_pass_through(env) -> bool:
    """Whether every wrapper around the kitchen `env` only passes steps on, so that a caller that
    ignores what a step returns may step the kitchen itself with `advance`."""
    while isinstance(env, gym.Wrapper):
        if type(env) not in _PASS_THROUGH:  # a subclass may do more in its step
            return False
        env = env.env
    return True


def _float32_action(action) -> np.ndarray | None:
    """A float32 action of one env as a flat array, or None for anything else."""
    if isinstance(action, torch.Tensor) and action.dtype == torch.float32:
        action = action.detach().cpu().numpy()
    if not isinstance(action, np.ndarray) or action.dtype != np.float32 or action.ndim not in (1, 2):
        return None
    if action.ndim == 2 and action.shape[0] != 1:
        return None
    return action.reshape(-1)


def _blank(t: torch.Tensor) -> torch.Tensor:
    """Zeros of `t`'s shape and type: one fresh zero broadcast (stride 0), nothing to allocate and
    fill; each observation has its own."""
    return t.new_zeros(()).expand(t.shape)


def _tree_map(fn, tree):
    """`fn` applied to every tensor of a nested dict."""
    return {k: _tree_map(fn, v) for k, v in tree.items()} if isinstance(tree, dict) else fn(tree)


def _strip_scene_prefix(name: str) -> str:
    # ManiSkill names sub-scene entities "scene-0-<name>"
    return name.split("-", 2)[2] if name.startswith("scene-") else name


def _as_habit(habit) -> Habit | None:
    if habit is None or isinstance(habit, Habit):
        return habit
    if isinstance(habit, dict):
        return Habit.from_dict(habit)
    return Habit.load(habit)


def _build_object(scene, name: str, index: int):
    spec = get_spec(name)
    b = scene.create_actor_builder()
    phys = sapien.physx.PhysxMaterial(static_friction=spec.friction, dynamic_friction=spec.friction * 0.8, restitution=0.0)
    parts = spec.parts()
    for part in parts:
        mat = sapien.render.RenderMaterial(base_color=list(part.color), roughness=part.roughness, metallic=part.metallic)
        if part.transmission:
            mat.transmission = part.transmission
        b.add_visual_from_file(mesh_file(part.mesh), material=mat)
    if spec.boxes:
        vol = sum(8 * np.prod(bx[1]) for bx in spec.boxes)
        for bx in spec.boxes:
            yaw = bx[2] if len(bx) > 2 else 0.0
            b.add_box_collision(sapien.Pose(p=list(bx[0]), q=euler2quat(0, 0, yaw)), half_size=list(bx[1]), material=phys,
                                density=spec.mass / vol)
    else:
        import trimesh
        hull = trimesh.util.concatenate([p.mesh for p in parts]).convex_hull
        b.add_convex_collision_from_file(mesh_file(hull), material=phys, density=spec.mass / hull.volume)
    b.initial_pose = sapien.Pose(p=[0.0, 0.0, -5.0 - index])
    return b.build(name=name)
