"""Photographs of an object alone, as a person would take them to show the robot their things.

`hideseek enroll` teaches the robot a household's own objects: for each, a few views of that one
instance on a neutral grey surface, from several sides. Here they are rendered in the catalogue
showcase (tasks.object_actors: a floor, a grey table, Fetch looking at it with its head camera): the
instance alone at the table's middle, turned to a new side for each view and at alternating
distances, the head tilted to centre it. A view is the rgb and the instance's mask (from the
segmentation); perception/exemplars.py stores and matches them, never knowing where they came from.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from tasks.catalogue import Instance
from tasks.object_actors import TABLE_X

DISTANCES = (TABLE_X - 0.15, TABLE_X + 0.15)  # m from the robot's base to the object, alternating view by view
PARK_Z = -5.0  # where the instances not being photographed wait, below the floor
MIN_MASK_PX = 12  # a view showing fewer of the object's pixels is a failed photograph


@dataclass(frozen=True)
class Photo:
    """One photograph of an instance: rgb (H, W, 3) uint8 and the instance's mask (H, W) bool."""

    rgb: np.ndarray
    mask: np.ndarray
    yaw: float  # rad, the side shown
    distance: float  # m from the base


def _yaw_quat(yaw: float) -> list[float]:
    return [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]


def photograph(instances: Sequence[Instance], views: int, width: int = 320, height: int = 240,
               seed: int = 0) -> dict[str, list[Photo]]:
    """`views` photographs of each instance (by instance id), each alone on the showcase table: sides
    evenly around it with a random turn from `seed`, distances alternating over DISTANCES."""
    from mani_skill.utils.structs.pose import Pose

    from tasks.camera import capture_view, head_errors, max_zoom
    from tasks.object_actors import make_showcase

    if views < 1:
        raise ValueError(f"views must be at least 1, got {views}")
    rng = np.random.default_rng(seed)
    env = make_showcase(list(instances), sensor_configs=dict(fetch_head=dict(width=width, height=height)))
    try:
        env.reset(seed=seed)
        u = env.unwrapped
        robot = u.agent.robot
        names = [j.name for j in robot.active_joints]
        tilt_i = names.index("head_tilt_joint")
        seg_ids = {v: k for k, v in u.segmentation_labels().items()}
        out: dict[str, list[Photo]] = {}
        for inst in instances:
            for other in u.objects.values():
                other.set_pose(Pose.create_from_pq([0.0, 0.0, PARK_Z]))
            obj = u.objects[inst.id]
            photos = []
            start = rng.uniform(0, 2 * np.pi)
            for k in range(views):
                yaw = float(start + 2 * np.pi * k / views + rng.uniform(-0.2, 0.2))
                dist = DISTANCES[k % len(DISTANCES)]
                z = 0.4 + inst.extents[2] / 2 + 0.002  # resting on the table top (object_actors.showcase_spots)
                obj.set_pose(Pose.create_from_pq([dist, 0.0, z], _yaw_quat(yaw)))
                q = robot.get_qpos().clone()
                for _ in range(3):  # the camera sits off the tilt axis: a few corrections centre it
                    q[..., tilt_i] += head_errors(env, [dist, 0.0, z])[1]
                    robot.set_qpos(q)
                view = capture_view(env, zoom=max_zoom(env))  # close: the sensor's full density
                mask = view.segmentation == seg_ids[inst.id]
                if int(mask.sum()) < MIN_MASK_PX:
                    raise RuntimeError(f"photograph {k} of {inst.id} shows {int(mask.sum())} of its pixels")
                photos.append(Photo(view.rgb, mask, yaw, dist))
            out[inst.id] = photos
        return out
    finally:
        env.close()


__all__ = ["Photo", "photograph", "DISTANCES"]
