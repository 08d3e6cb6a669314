"""Making the environment and reading its head camera, the way every entry point does it."""
from __future__ import annotations

import os
from typing import Any

import gymnasium as gym
import numpy as np


def make_env(layout_seed: int = 0, **kwargs: Any) -> gym.Env:
    """`gym.make(GYM_ID)` (KitchenSearch-v1) with the CPU simulator and renderer (set
    HIDESEEK_RENDER_BACKEND=gpu on a machine with a GPU Vulkan driver)."""
    from tasks.kitchen_env import GYM_ID

    kwargs.setdefault("render_backend", os.environ.get("HIDESEEK_RENDER_BACKEND", "cpu"))
    kwargs.setdefault("sim_backend", "physx_cpu")
    return gym.make(GYM_ID, layout_seed=layout_seed, **kwargs)


def _np(x) -> np.ndarray:
    x = x[0] if hasattr(x, "shape") and len(x.shape) > 0 and x.shape[0] == 1 else x
    return x.cpu().numpy() if hasattr(x, "cpu") else np.asarray(x)


def head_arrays(obs: dict, camera: str = "fetch_head") -> dict[str, np.ndarray]:
    """The head camera's images and parameters from an observation, as numpy arrays without the batch
    dimension: rgb (H, W, 3) uint8, depth_mm (H, W) int16, segmentation (H, W) int32 or absent,
    intrinsic_cv (3, 3), extrinsic_cv (3, 4) camera-from-world, cam2world_gl (4, 4)."""
    data = obs["sensor_data"][camera]
    param = obs["sensor_param"][camera]
    out = {k: _np(param[k]) for k in ("intrinsic_cv", "extrinsic_cv", "cam2world_gl")}
    if "rgb" in data:
        out["rgb"] = _np(data["rgb"])[..., :3].astype(np.uint8)
    if "depth" in data:
        out["depth_mm"] = _np(data["depth"])[..., 0].astype(np.int16)
    if "segmentation" in data:
        out["segmentation"] = _np(data["segmentation"])[..., 0].astype(np.int32)
    return out
