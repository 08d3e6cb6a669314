"""The kitchen's collision geometry as a point cloud, for the arm's motion planner (mplib).

Every collision shape of the furniture (static bodies and receptacle articulations, not the robot
nor the small objects) is a box here, so its surface is sampled on a regular grid. Taken from the
physics scene at planning time, so an open door is where the physics has it.
"""
from __future__ import annotations

import numpy as np


def _box_surface(half: np.ndarray, spacing: float) -> np.ndarray:
    """Points on the surface of a box centred at the origin, about `spacing` apart."""
    pts = []
    for axis in range(3):
        others = [a for a in range(3) if a != axis]
        grids = [np.linspace(-half[a], half[a], max(2, int(np.ceil(2 * half[a] / spacing)) + 1)) for a in others]
        u, v = np.meshgrid(*grids, indexing="ij")
        for sign in (-1, 1):
            p = np.zeros((u.size, 3))
            p[:, others[0]], p[:, others[1]] = u.ravel(), v.ravel()
            p[:, axis] = sign * half[axis]
            pts.append(p)
    return np.concatenate(pts)


def scene_point_cloud(env, spacing: float = 0.025, skip: tuple[str, ...] = ("floor",)) -> np.ndarray:
    """World points (N, 3) on the furniture and walls (not the robot, objects or floor)."""
    import sapien

    u = env.unwrapped
    robot_entities = {l._objs[0].entity for l in u.agent.robot.links}
    object_entities = {o._objs[0] for o in u.objects.values()}
    out = []
    for entity in u.scene.sub_scenes[0].entities:
        if entity in robot_entities or entity in object_entities or any(s in entity.name for s in skip):
            continue
        body = entity.find_component_by_type(sapien.physx.PhysxRigidBaseComponent)
        if body is None:
            continue
        pose = entity.pose
        for shape in body.collision_shapes:
            if not isinstance(shape, sapien.physx.PhysxCollisionShapeBox):
                continue
            T = (pose * shape.local_pose).to_transformation_matrix()
            p = _box_surface(np.asarray(shape.half_size, float), spacing)
            out.append(p @ T[:3, :3].T + T[:3, 3])
    return np.concatenate(out) if out else np.zeros((0, 3))
