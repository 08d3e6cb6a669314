"""From a catalogue instance to a SAPIEN actor: the textured visual straight from its GLB (the file's
own material and texture), collision from its convex pieces, the instance's mass spread over them.

The new world's kitchens build their objects with it (tasks/kitchen_env.py, tasks/world.py). `ShowcaseEnv` is a tiny ManiSkill scene
(floor, Fetch, a few instances in front of its head camera) for checking that instances build and
render, and for looking at them.
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np
import sapien

from tasks.catalogue import Instance


def add_instance(builder, instance: Instance, friction: float | None = None):
    """Add `instance`'s visual and collision to a ManiSkill (or SAPIEN) actor builder; returns it."""
    if instance.visual is None or instance.collision is None:
        raise ValueError(f"instance {instance.id!r} has no built asset files (run `hideseek assets build`)")
    mu = instance.friction if friction is None else friction
    phys = sapien.physx.PhysxMaterial(static_friction=mu, dynamic_friction=mu * 0.8, restitution=0.0)
    volume = collision_volume(instance)
    builder.add_visual_from_file(str(instance.visual))
    builder.add_multiple_convex_collisions_from_file(str(instance.collision), material=phys,
                                                     density=instance.mass / volume)
    return builder


_VOLUMES: dict[str, float] = {}


def collision_volume(instance: Instance) -> float:
    """The summed volume (m^3) of the instance's convex pieces: mass / volume is their density."""
    key = str(instance.collision)
    if key not in _VOLUMES:
        from tasks.asset_build import read_pieces

        _VOLUMES[key] = float(sum(p.convex_hull.volume for p in read_pieces(instance.collision)))
    return max(_VOLUMES[key], 1e-9)


def build_instance_actor(scene, instance: Instance, name: str, pose: sapien.Pose | None = None):
    """A dynamic actor of `instance` named `name` in a ManiSkill scene, at `pose` (default: parked
    below the floor, as tasks/kitchen_env.py parks its objects until an episode places them)."""
    b = scene.create_actor_builder()
    add_instance(b, instance)
    b.initial_pose = pose if pose is not None else sapien.Pose(p=[0.0, 0.0, -5.0])
    return b.build(name=name)


TABLE_X = 1.0  # m in front of the robot; the head camera, tilted HEAD_TILT rad, looks at the table's middle
HEAD_TILT = 0.85


def showcase_spots(instances: Sequence[Instance]) -> list[tuple[float, float, float]]:
    """Where the showcase puts each instance: rows of up to four across the table, resting on it."""
    spots = []
    per_row = 4
    rows = max(1, -(-len(instances) // per_row))
    for k, inst in enumerate(instances):
        r, c = divmod(k, per_row)
        n = min(per_row, len(instances) - r * per_row)
        y = (c - (n - 1) / 2) * 0.14
        x = TABLE_X - 0.1 + (r - (rows - 1) / 2) * 0.16
        spots.append((x, y, 0.4 + inst.extents[2] / 2 + 0.002))
    return spots


def _register_showcase() -> Any:
    from mani_skill.envs.sapien_env import BaseEnv
    from mani_skill.utils.building.ground import build_ground
    from mani_skill.utils.registration import register_env
    from mani_skill.utils.structs.pose import Pose

    import tasks.robot_model  # noqa: F401  registers the kitchen_fetch robot with its head camera

    @register_env("CatalogueShowcase-v1", max_episode_steps=50)
    class ShowcaseEnv(BaseEnv):
        """Fetch on a bare floor with catalogue instances on a low table in front of its head camera,
        which is tilted down at them. `instances`: the Instance records to show."""

        SUPPORTED_ROBOTS = ["kitchen_fetch"]

        def __init__(self, *args, instances: Sequence[Instance] = (), robot_uids: str = "kitchen_fetch", **kwargs):
            self.shown = list(instances)
            super().__init__(*args, robot_uids=robot_uids, **kwargs)

        @property
        def _default_sensor_configs(self):
            return []

        def _load_agent(self, options: dict):
            super()._load_agent(options, sapien.Pose(p=[0, 0, 0]))

        def _load_lighting(self, options: dict):
            self.scene.set_ambient_light([0.5, 0.5, 0.5])
            self.scene.add_directional_light([0.3, 0.4, -1.0], [0.8, 0.8, 0.78], shadow=False)

        def _load_scene(self, options: dict):
            build_ground(self.scene)
            table = self.scene.create_actor_builder()
            top = sapien.render.RenderMaterial(base_color=[0.5, 0.5, 0.5, 1.0])  # grey, unlike any texture
            table.add_box_visual(half_size=[0.3, 0.5, 0.2], material=top)
            table.add_box_collision(half_size=[0.3, 0.5, 0.2])
            table.initial_pose = sapien.Pose(p=[TABLE_X, 0.0, 0.2])
            self.table = table.build_static(name="table")
            self.objects = {inst.id: build_instance_actor(self.scene, inst, inst.id, sapien.Pose(p=list(xyz)))
                            for inst, xyz in zip(self.shown, showcase_spots(self.shown))}

        def _initialize_episode(self, env_idx, options: dict):
            names = [j.name for j in self.agent.robot.active_joints]
            q = np.array(self.agent.keyframes["tuck"].qpos, dtype=np.float32)  # the arm out of the view
            q[names.index("head_tilt_joint")] = HEAD_TILT  # look down at the table
            self.agent.reset(q)
            for xyz, obj in zip(showcase_spots(self.shown), self.objects.values()):
                obj.set_pose(Pose.create_from_pq(list(xyz)))

        def evaluate(self):
            return {}

        def _get_obs_extra(self, info: dict):
            return {}

        def capture(self) -> dict:
            """An observation with freshly rendered sensor data (what tasks.camera.capture_view reads)."""
            return self.get_obs()

        def segmentation_labels(self) -> dict[int, str]:
            return {int(a.per_scene_id.item()): n for n, a in self.objects.items()}

    return ShowcaseEnv


_SHOWCASE: Any = None


def make_showcase(instances: Sequence[Instance], **kwargs: Any):
    """The showcase env with `instances`, on the CPU simulator and renderer (as tasks.make does)."""
    global _SHOWCASE
    import os

    import gymnasium as gym

    if _SHOWCASE is None:
        _SHOWCASE = _register_showcase()
    kwargs.setdefault("render_backend", os.environ.get("HIDESEEK_RENDER_BACKEND", "cpu"))
    kwargs.setdefault("sim_backend", "physx_cpu")
    kwargs.setdefault("obs_mode", "rgb+depth+segmentation")
    kwargs.setdefault("reward_mode", "none")
    return gym.make("CatalogueShowcase-v1", instances=list(instances), **kwargs)


def render_showcase(instances: Sequence[Instance], width: int = 640, height: int = 480,
                    per_table: int = 16) -> list[np.ndarray]:
    """Head-camera RGB frames (uint8 HxWx3) of the instances, `per_table` at a time on the
    showcase table: for looking at a catalogue or a user's import."""
    from tasks.camera import capture_view

    frames = []
    for k in range(0, len(instances), per_table):
        env = make_showcase(instances[k:k + per_table], sensor_configs=dict(fetch_head=dict(width=width, height=height)))
        try:
            env.reset(seed=0)
            frames.append(capture_view(env).rgb)
        finally:
            env.close()
    return frames
