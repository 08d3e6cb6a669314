"""The robot as the simulator holds it: its SAPIEN articulation (for a kinematic model of the arm)
and what it touches (for skills to say what blocked a motion)."""
from __future__ import annotations

import numpy as np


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
