"""Training views for the learned relevancy model: head-camera-like RGB-D views of many kitchens.

Each scene is one layout seed with a random habit (every object in one of two random receptacles
it fits), receptacles in random open states, and views from random free-floor base poses, torso
heights and head directions aimed at an object, a receptacle or somewhere near the kitchen. This is
data generation, not the agent: joints, objects and the robot are set directly.

HDF5 schema (one file, N views, H x W pixels; `schema` attribute = SCHEMA):
    rgb               (N, H, W, 3) uint8
    depth_mm          (N, H, W) int16   millimetres, 0 = invalid (ManiSkill's convention)
    label             (N, H, W) uint8   class index per pixel into attrs["class_names"]; 0 = "other"
    K                 (N, 3, 3) float32 OpenCV intrinsics
    world_from_camera (N, 4, 4) float32 OpenCV camera to world
    layout_seed       (N,) int32        the kitchen each view comes from
    open_joints       (N,) JSON string  joint positions of the scene at that view
attrs: class_names (JSON list: "other", the 13 objects, then furniture kinds), schema, layout_seeds
       (those written), skipped_layout_seeds (no random habit could be placed), width, height,
       object_names.
"""
from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

SCHEMA = "hideseek-views-v1"
FURNITURE = ("cabinet", "drawer", "fridge", "countertop", "shelf", "table", "floor", "wall", "robot")
TRAIN_FIRST_SEED = 1000  # training kitchens start here; evaluation uses 0.. (disjoint)


def class_names() -> list[str]:
    from tasks.objects import OBJECT_NAMES

    return ["other", *OBJECT_NAMES, *FURNITURE]


def furniture_class(name: str) -> str | None:
    """Which furniture kind a segmentation entity name belongs to (None: not furniture)."""
    n = name.lower()
    if re.match(r"cabinet_\d+_(body|door_link)", n):
        return "cabinet"
    if re.match(r"drawers?_\d+_(body|link)", n):
        return "drawer"
    if n.startswith("fridge"):
        return "fridge"
    for k in ("countertop", "shelf", "table", "floor"):
        if n.startswith(k):
            return k
    if n.startswith("wall"):
        return "wall"
    return None


def label_lut(seg_labels: dict[int, str], names: list[str], robot_ids: set[int] = frozenset()) -> np.ndarray:
    """Segmentation id -> class index lookup table (uint8)."""
    index = {n: i for i, n in enumerate(names)}
    lut = np.zeros(max(seg_labels, default=0) + 2, dtype=np.uint8)
    for sid, lab in seg_labels.items():
        if lab in index:
            lut[sid] = index[lab]
        elif (f := furniture_class(lab)) is not None:
            lut[sid] = index[f]
        elif sid in robot_ids:
            lut[sid] = index["robot"]
    return lut


def random_habit(receptacles, rng: np.random.Generator) -> dict:
    """A habit dict: each object in one or two random receptacles it fits, spread widely."""
    from tasks.habits import _fits
    from tasks.objects import OBJECT_NAMES

    objects = {}
    for name in OBJECT_NAMES:
        ok = [r for r in receptacles if _fits(name, r)]
        pick = rng.choice(len(ok), size=min(len(ok), int(rng.integers(1, 3))), replace=False)
        objects[name] = [{"receptacle": ok[i].id, "weight": float(rng.uniform(0.3, 1.0)),
                          "mean": [0.0, 0.0, 0.0], "std": 0.25} for i in pick]
    return {"objects": objects}


@dataclass
class ViewSample:
    rgb: np.ndarray
    depth_mm: np.ndarray
    label: np.ndarray
    K: np.ndarray
    world_from_camera: np.ndarray
    layout_seed: int
    joints: dict


def _yaw_to(xy_from, xy_to) -> float:
    d = np.asarray(xy_to, float) - np.asarray(xy_from, float)
    return float(np.arctan2(d[1], d[0]))


def aim_head(u, x: float, y: float, yaw: float, target, torso: float, iterations: int = 4) -> tuple[float, float]:
    """Set the base pose and turn the head at `target` from the head camera link's kinematics
    (no rendering): the link frame has x forward, y left, z up. Returns (pan, tilt)."""
    link = u.agent.robot.links_map["head_camera_link"]
    pan, tilt = 0.0, 0.5
    for _ in range(iterations):
        u.set_robot_pose(x, y, yaw, head=(pan, tilt), torso=torso)
        p = link.pose.raw_pose[0].cpu().numpy().astype(float)
        from transforms3d.quaternions import quat2mat

        R = quat2mat(p[3:7])
        loc = R.T @ (np.asarray(target, float) - p[:3])
        pan += float(np.arctan2(loc[1], loc[0]))
        tilt += float(np.arctan2(-loc[2], np.hypot(loc[0], loc[1])))
        pan = float(np.clip(pan, -1.57, 1.57))
        tilt = float(np.clip(tilt, -0.76, 1.45))
    u.set_robot_pose(x, y, yaw, head=(pan, tilt), torso=torso)
    return pan, tilt


def _carry_drawer_objects(u, joints: dict[str, float]) -> None:
    """Teleporting a drawer open leaves its contents behind: move them with the drawer."""
    import torch
    from mani_skill.utils.structs.pose import Pose

    recs = {r.id: r for r in u.receptacles}
    for p in u.placements:
        r = recs[p.receptacle]
        if r.joint_type != "prismatic" or joints.get(r.joint, 0.0) == 0.0:
            continue
        shift = r.box_at(joints[r.joint]).center - r.box_at(0.0).center
        obj = u.objects[p.name]
        pose = obj.pose.raw_pose[0].cpu().numpy().astype(np.float32)
        obj.set_pose(Pose.create_from_pq(pose[:3] + shift.astype(np.float32), pose[3:7]))
        obj.set_linear_velocity(torch.zeros(3))


def scene_views(env, layout_seed: int, views: int, rng: np.random.Generator, names: list[str],
                p_open: float = 0.6) -> Iterator[ViewSample]:
    """Rebuild the kitchen for `layout_seed` with a random habit and yield `views` views of it."""
    from perception.camera import world_from_camera_from_extrinsic_cv
    from tasks.habits import PlacementError
    from tasks.layout import generate_layout
    from tasks.make import head_arrays
    from tasks.receptacles import layout_receptacles

    u = env.unwrapped
    receptacles = layout_receptacles(generate_layout(layout_seed))  # the layout's, before it is built
    for attempt in range(5):
        try:  # layout and random habit in one reset: the default habit may not fit a cramped layout
            episode = int(rng.integers(1 << 30))
            env.reset(seed=episode, options={"layout_seed": layout_seed, "habit": random_habit(receptacles, rng)})
            break
        except PlacementError:
            continue
    else:
        raise PlacementError(f"layout {layout_seed}: no random habit could be placed in 5 tries")
    joints = {}
    for r in u.receptacles:
        if r.joint and r.joint not in joints:
            lo, hi = r.joint_range
            joints[r.joint] = float(rng.uniform(0.3 * hi, hi)) if rng.random() < p_open else 0.0
    u.set_joint_positions(joints)
    _carry_drawer_objects(u, joints)
    robot_ids = {int(l.per_scene_id.reshape(-1)[0]) for l in u.agent.robot.links}
    lut = label_lut(u.segmentation_labels(), names, robot_ids)
    gt = u.ground_truth()
    centres = [r.box_at(joints.get(r.joint, 0.0)).center for r in u.receptacles]
    for _ in range(views):
        kind = rng.random()
        if kind < 0.75:
            target = np.asarray(gt[names[1 + int(rng.integers(len(gt)))]]["position"], float)
        elif kind < 0.93:
            target = np.asarray(centres[int(rng.integers(len(centres)))], float)
        else:
            target = np.asarray(centres[int(rng.integers(len(centres)))], float) + [0, 0, rng.uniform(-0.6, 0.6)]
        target = target + rng.normal(0, 0.1, 3)
        for _ in range(50):  # a free spot 0.8-2.2 m from the target
            xy = u.floorplan.sample_free(rng)
            if 0.8 <= np.hypot(*(xy - target[:2])) <= 2.2:
                break
        yaw = _yaw_to(xy, target[:2]) + float(rng.uniform(-0.5, 0.5))
        aim_head(u, float(xy[0]), float(xy[1]), yaw, target, torso=float(rng.uniform(0.0, 0.38)))
        u.scene.update_render()
        head = head_arrays(u.get_obs())
        seg = head["segmentation"]
        yield ViewSample(
            rgb=head["rgb"], depth_mm=np.maximum(head["depth_mm"], 0).astype(np.int16),
            label=lut[np.clip(seg, 0, len(lut) - 1)],
            K=head["intrinsic_cv"].astype(np.float32),
            world_from_camera=world_from_camera_from_extrinsic_cv(head["extrinsic_cv"]).astype(np.float32),
            layout_seed=layout_seed, joints=joints)


def generate(out: str | Path, scenes: int, views_per_scene: int = 20, first_seed: int = TRAIN_FIRST_SEED,
             width: int = 320, height: int = 240, seed: int = 0, progress: bool = True) -> Path:
    """Write `scenes` x `views_per_scene` views of layouts first_seed.. to `out` (a folder or .h5 path)."""
    import h5py
    from tqdm import tqdm

    from tasks.habits import PlacementError
    from tasks.make import make_env
    from tasks.objects import OBJECT_NAMES

    out = Path(out)
    path = out if out.suffix in (".h5", ".hdf5") else out / "views.h5"
    path.parent.mkdir(parents=True, exist_ok=True)
    names = class_names()
    rng = np.random.default_rng(seed)
    seeds = list(range(first_seed, first_seed + scenes))
    env = make_env(seeds[0], camera_width=width, camera_height=height, obs_mode="rgb+depth+segmentation")
    env.reset(seed=seeds[0])
    n = scenes * views_per_scene
    with h5py.File(path, "w") as f:
        kw = dict(compression="lzf")

        def dataset(name, shape, dtype, **more):
            return f.create_dataset(name, (n, *shape), dtype, maxshape=(None, *shape), **more)

        d_rgb = dataset("rgb", (height, width, 3), np.uint8, chunks=(1, height, width, 3), **kw)
        d_dep = dataset("depth_mm", (height, width), np.int16, chunks=(1, height, width), **kw)
        d_lab = dataset("label", (height, width), np.uint8, chunks=(1, height, width), **kw)
        d_K = dataset("K", (3, 3), np.float32)
        d_T = dataset("world_from_camera", (4, 4), np.float32)
        d_s = dataset("layout_seed", (), np.int32)
        d_j = dataset("open_joints", (), h5py.string_dtype())
        i = 0
        skipped = []
        bar = tqdm(total=n, desc="views", unit="view", disable=not progress)
        for s in seeds:
            try:
                for v in scene_views(env, s, views_per_scene, rng, names):
                    d_rgb[i], d_dep[i], d_lab[i] = v.rgb, v.depth_mm, v.label
                    d_K[i], d_T[i], d_s[i] = v.K, v.world_from_camera, v.layout_seed
                    d_j[i] = json.dumps(v.joints)
                    i += 1
                    bar.update(1)
            except PlacementError as e:  # one cramped kitchen must not end a long run
                skipped.append(s)
                bar.write(f"skipped: {e}")
        bar.close()
        for d in (d_rgb, d_dep, d_lab, d_K, d_T, d_s, d_j):
            d.resize(i, axis=0)
        kept = [s for s in seeds if s not in skipped]
        f.attrs.update(schema=SCHEMA, class_names=json.dumps(names), layout_seeds=json.dumps(kept),
                       skipped_layout_seeds=json.dumps(skipped), width=width, height=height,
                       object_names=json.dumps(list(OBJECT_NAMES)))
    env.close()
    return path
