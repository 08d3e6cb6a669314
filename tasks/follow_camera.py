"""The video's camera ("follow"): high in the room, behind the robot, looking down at the midpoint of
the robot and the receptacle it is searching, so that both stay in the picture.

It is placed, never mounted: an eye on the robot's base went through walls and the fridge whenever
the robot stood with its back to them (28% of a `find` video's frames). The eye is kept inside the
room's walls and above every piece of furniture (the tallest, the fridge, is under 1.9 m), so that
nothing stands between it and the floor in front of the runs. `visible_fraction` measures it: the
share of the picture the robot's (or a receptacle's) pixels cover, from the camera's segmentation.
"""
from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils import sapien_utils

from tasks.layout import WALL_HEIGHT

FOLLOW_CAMERA = "follow"
EYE_HEIGHT = WALL_HEIGHT - 0.2  # under the ceiling, above the fridge
WALL_MARGIN = 0.3  # the eye stays this far inside the walls
BACK = 1.6  # horizontal distance of the eye behind the midpoint, out from the receptacle's front
SIDE = 0.8  # and this far to the side, over the robot's shoulder
LOOK_HEIGHT = 0.6  # the height looked at: the robot's middle, a drawer's or shelf's front
MIN_VISIBLE = 0.002  # a share of the picture under this (600 pixels at 640x480) does not count as "in view"


def follow_eye(room: tuple[float, float], robot_xy, front=None, normal=None) -> tuple[np.ndarray, np.ndarray]:
    """(eye, look-at point) in world coordinates. `front`: the searched receptacle's closed front
    (world xyz) and `normal` its outward normal; without them the camera looks at the robot from the
    room's centre side. The eye is behind the robot seen from the receptacle, inside the walls."""
    r = np.array([robot_xy[0], robot_xy[1]], float)
    lx, ly = room
    if front is None:
        mid = r  # look at the robot from the room's centre side
        n = -r / np.linalg.norm(r) if np.linalg.norm(r) > 0.3 else np.array([-1.0, 0.0])
        height = LOOK_HEIGHT
    else:
        f = np.asarray(front, float)
        mid = (r + f[:2]) / 2
        n = np.asarray(normal, float)[:2]
        n = n / (np.linalg.norm(n) + 1e-9)
        height = float(np.clip((LOOK_HEIGHT + f[2]) / 2, 0.3, 1.2))
    # far enough back that a robot still walking up to the receptacle is in front of the eye
    behind = max(BACK, float((r - mid) @ n) + 1.0)
    # over the robot's shoulder, on the room's side, so that the robot does not hide what it opens
    t = np.array([-n[1], n[0]])
    t = t if t @ -mid >= 0 else -t
    eye = mid + n * behind + t * (SIDE if front is not None else 0.0)
    eye = np.clip(eye, [-lx / 2 + WALL_MARGIN, -ly / 2 + WALL_MARGIN], [lx / 2 - WALL_MARGIN, ly / 2 - WALL_MARGIN])
    return np.array([eye[0], eye[1], EYE_HEIGHT]), np.array([mid[0], mid[1], height])


def aim(env, receptacle: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Place the follow camera for the robot's pose now and the receptacle being searched (None: the
    robot alone). Returns (eye, look-at point)."""
    u = env.unwrapped
    x, y, _ = u.robot_pose()
    front = normal = None
    if receptacle is not None:
        rec = u.receptacle(receptacle)
        front = rec.to_world(np.array([rec.front_x, rec.local_center[1], rec.local_center[2]]))
        normal = rec.front_normal(0.0)
    eye, look = follow_eye(u.layout.room, (x, y), front, normal)
    pose = sapien_utils.look_at(eye.tolist(), look.tolist())
    _camera(env).camera.set_local_pose(sapien.Pose(p=pose.p.reshape(-1).cpu().numpy(), q=pose.q.reshape(-1).cpu().numpy()))
    return eye, look


def _camera(env):
    cams = env.unwrapped.scene.human_render_cameras
    if FOLLOW_CAMERA not in cams:
        raise ValueError(f"the env has no {FOLLOW_CAMERA!r} camera (render cameras: {', '.join(cams)})")
    return cams[FOLLOW_CAMERA]


def render(env, segmentation: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """The follow camera now: rgb uint8 (H, W, 3) and segmentation ids int32 (H, W) (None if not asked)."""
    from tasks.camera import to_numpy

    u = env.unwrapped
    u.scene.update_render(update_sensors=False, update_human_render_cameras=True)
    cam = _camera(env)
    cam.capture()
    obs = cam.get_obs(rgb=True, depth=False, position=False, segmentation=segmentation)
    rgb = np.ascontiguousarray(to_numpy(obs["rgb"])[..., :3]).astype(np.uint8)
    seg = to_numpy(obs["segmentation"])[..., 0].astype(np.int32) if segmentation else None
    return rgb, seg


def robot_ids(env) -> set[int]:
    from tasks.robot_model import robot_segmentation_ids

    return robot_segmentation_ids(env)


def receptacle_ids(env, receptacle: str) -> set[int]:
    """Segmentation ids of the body a receptacle belongs to (its unit's links; a surface: none)."""
    u = env.unwrapped
    art = u.articulations.get(u.receptacle(receptacle).unit_id)
    return set() if art is None else {int(link.per_scene_id.reshape(-1)[0]) for link in art.links}


def visible_fraction(seg: np.ndarray, ids: set[int]) -> float:
    """The share of the picture covered by the segments `ids`."""
    return float(np.isin(seg, list(ids)).mean()) if ids else 0.0
