"""The robot as the simulator holds it: the kitchen's Fetch (its head camera, its tuck), its SAPIEN
articulation (for a kinematic model of the arm) and what it touches (for skills to say what
blocked a motion)."""
from __future__ import annotations

import numpy as np
import sapien
from mani_skill.agents.base_agent import Keyframe
from mani_skill.agents.registration import register_agent
from mani_skill.agents.robots.fetch import Fetch
from mani_skill.sensors.camera import CameraConfig
from mani_skill.utils.structs.pose import Pose

from tasks.camera import HEAD_FAR, HEAD_FOVY, HEAD_NATIVE_SIZE, HEAD_NEAR


@register_agent()
class KitchenFetch(Fetch):
    """ManiSkill's Fetch with a realistic head RGB-D camera (and no hand camera to render)."""

    uid = "kitchen_fetch"
    # Fetch's own "tuck": the arm folded beside the torso, clear of the head camera's view.
    keyframes = dict(
        Fetch.keyframes,
        tuck=Keyframe(pose=sapien.Pose(), qpos=np.array(
            [0, 0, 0, 0.3, 0, 1.32, 0.45, 1.40, -0.2, 1.72, 0.0, 1.66, 0.0, 0.04, 0.04])),  # fmt: skip
    )

    @property
    def _sensor_configs(self):
        return [CameraConfig(uid="fetch_head", pose=Pose.create_from_pq([0, 0, 0], [1, 0, 0, 0]),
                             width=HEAD_NATIVE_SIZE[0], height=HEAD_NATIVE_SIZE[1],
                             fov=HEAD_FOVY, near=HEAD_NEAR, far=HEAD_FAR, entity_uid="head_camera_link")]


def sapien_articulation(env):
    """The robot's SAPIEN articulation (ManiSkill wraps one per sub-scene; there is one scene)."""
    return env.unwrapped.agent.robot._objs[0]


def robot_segmentation_ids(env) -> set[int]:
    """Segmentation ids of the robot's links (to label its pixels "robot")."""
    return {int(link.per_scene_id.reshape(-1)[0]) for link in env.unwrapped.agent.robot.links}


def robot_contacts(env, min_impulse: float = 1e-3) -> set[tuple[str, str]]:
    """(robot link, other body) pairs in contact now with an impulse above `min_impulse`, by the
    names people know them by (no scene prefixes)."""
    u = env.unwrapped
    mine = {}
    for link in u.agent.robot.links:
        for obj in link._objs:  # ManiSkill keeps the per-sub-scene SAPIEN links only here
            mine[obj.entity] = link.name.split("fetch_", 1)[-1]
    out = set()
    for c in u.scene.sub_scenes[0].get_contacts():
        a, b = (body.entity for body in c.bodies)
        if (a in mine) == (b in mine) or not any(np.abs(p.impulse).sum() > min_impulse for p in c.points):
            continue
        link, other = (a, b) if a in mine else (b, a)
        out.add((mine[link], other.name.split("scene-0-", 1)[-1].lstrip("_")))
    return out
