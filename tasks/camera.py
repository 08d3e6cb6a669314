"""The head camera: the one conversion from a ManiSkill observation to a `perception.View`, and
where to turn the head so that a world point sits at the image centre.

ManiSkill gives each camera as `obs["sensor_data"][uid]` (rgb uint8, depth int16 millimetres,
segmentation ids; each with a batch dimension) and `obs["sensor_param"][uid]` (`intrinsic_cv`,
`extrinsic_cv` camera-from-world 3x4 in OpenCV axes). They are converted here, once, at the
simulator's border: downstream code sees metres, world-from-camera 4x4 matrices and no batch.
Aiming reads the head camera link's pose (forward kinematics, no render): SAPIEN's camera looks
along its link's +x with +z up. The robot's look skill and the staging tools both aim with it.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from perception.camera import View, invert_pose

HEAD_CAMERA = "fetch_head"
# int16 depth saturates at this value: such a pixel is "too far", not a point at 32.767 m
INT16_DEPTH_SATURATED = np.iinfo(np.int16).max


def to_numpy(x: Any) -> np.ndarray:
    """A tensor or array without its batch dimension of 1, as numpy."""
    x = x.cpu().numpy() if hasattr(x, "cpu") else np.asarray(x)
    return x[0] if x.ndim > 0 and x.shape[0] == 1 else x


def depth_metres(depth_mm: np.ndarray) -> np.ndarray:
    """int16 millimetres (H, W[, 1]) to float32 metres; invalid (<= 0) and saturated pixels -> 0."""
    d = np.asarray(depth_mm)
    d = d[..., 0] if d.ndim == 3 else d
    invalid = (d <= 0) | (d >= INT16_DEPTH_SATURATED)
    return np.where(invalid, 0.0, d.astype(np.float32) / 1000.0).astype(np.float32)


def world_from_camera(extrinsic_cv: np.ndarray) -> np.ndarray:
    """ManiSkill's `extrinsic_cv` (3x4 camera-from-world, OpenCV axes) as world-from-camera 4x4."""
    E = np.asarray(extrinsic_cv, dtype=np.float64)
    return invert_pose(np.vstack([E[:3], [0.0, 0.0, 0.0, 1.0]]))


def view_from_obs(env, obs: dict, metadata: dict | None = None, camera: str = HEAD_CAMERA) -> View:
    """The camera `camera` of observation `obs` as a View, with the scene's id -> name labels."""
    if camera not in obs.get("sensor_data", {}):
        raise ValueError(f"the observation has no images of camera {camera!r}: make the env with an obs_mode "
                         "that renders (e.g. 'rgb+depth+segmentation') and take it with capture_view()")
    data, param = obs["sensor_data"][camera], obs["sensor_param"][camera]
    seg = to_numpy(data["segmentation"])[..., 0].astype(np.int32) if "segmentation" in data else None
    return View(rgb=to_numpy(data["rgb"])[..., :3].astype(np.uint8),
                depth=depth_metres(to_numpy(data["depth"])),
                K=to_numpy(param["intrinsic_cv"]),
                world_from_camera=world_from_camera(to_numpy(param["extrinsic_cv"])),
                segmentation=seg,
                labels=env.unwrapped.segmentation_labels() if seg is not None else {},
                metadata=dict(metadata or {}))


# The head camera's sensor resolution (Fetch's Primesense; tasks.kitchen_env's CameraConfig). Runs
# render it smaller (320x240 by default) for speed; a zoomed render may go back up to this density.
HEAD_NATIVE_SIZE = (640, 480)
HEAD_NEAR, HEAD_FAR = 0.05, 8.0  # m: the head camera's clipping planes, also the depth range of "in view"
HEAD_FOVY = 0.785  # 45 degrees vertical, about 58 horizontal at 4:3, like Fetch's Primesense head camera


def max_zoom(env, camera: str = HEAD_CAMERA) -> float:
    """The largest zoom whose pixels the real sensor has: its native width over the rendered one."""
    return max(1.0, HEAD_NATIVE_SIZE[0] / env.unwrapped.scene.sensors[camera].config.width)


def capture_view(env, metadata: dict | None = None, zoom: float = 1.0) -> View:
    """Render the head camera now (whatever `sensors_enabled` says) and return its View.

    `zoom` > 1 narrows the field of view by that factor for this one render, the image size kept:
    the centre of the scene at `zoom` times the pixel density, with the intrinsics to match. Up to
    `max_zoom` this is what a crop of the native-resolution sensor would show.
    """
    if zoom == 1.0:
        return view_from_obs(env, env.unwrapped.capture(), metadata)
    if not 1.0 < zoom <= max_zoom(env) + 1e-9:
        raise ValueError(f"zoom must be in [1, {max_zoom(env):g}] (the sensor's native density), got {zoom}")
    cam = env.unwrapped.scene.sensors[HEAD_CAMERA].camera
    fovy = cam.fovy
    try:
        cam.set_fovy(float(2 * np.arctan(np.tan(fovy / 2) / zoom)), compute_x=True)
        cam._cached_intrinsic_matrix = None  # ManiSkill caches K and set_fovy does not clear it
        return view_from_obs(env, env.unwrapped.capture(), {**(metadata or {}), "zoom": zoom})
    finally:
        cam.set_fovy(fovy, compute_x=True)
        cam._cached_intrinsic_matrix = None


HEAD_JOINTS = ("head_pan_joint", "head_tilt_joint")


def in_head_frame(env, point) -> np.ndarray:
    """World `point` in the head camera link's frame (forward kinematics, no render); SAPIEN's
    camera looks along the link's +x with +z up."""
    link = env.unwrapped.agent.head_camera_link.pose.sp
    return (link.inv().to_transformation_matrix() @ np.append(np.asarray(point, float), 1.0))[:3]


def head_errors(env, point) -> tuple[float, float]:
    """Pan and tilt corrections (rad) that would put world `point` at the head camera's centre."""
    x, y, z = in_head_frame(env, point)
    return float(np.arctan2(y, x)), float(np.arctan2(-z, np.hypot(x, y)))


def joint_limits(env, names: tuple[str, ...] = HEAD_JOINTS) -> dict[str, tuple[float, float]]:
    """The robot's (lower, upper) limits of the named joints, read from its articulation."""
    joints = env.unwrapped.agent.robot.active_joints_map
    return {n: tuple(float(v) for v in to_numpy(joints[n].limits).reshape(-1)[:2]) for n in names}
