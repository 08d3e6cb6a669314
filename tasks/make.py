"""Making the environment the way every entry point does it (its head camera is read in tasks.camera)."""
from __future__ import annotations

import os
from typing import Any

import gymnasium as gym


def make_env(layout_seed: int = 0, **kwargs: Any) -> gym.Env:
    """`gym.make(GYM_ID)` (KitchenSearch-v1) with the CPU simulator and renderer (set
    HIDESEEK_RENDER_BACKEND=gpu on a machine with a GPU Vulkan driver)."""
    from tasks.kitchen_env import GYM_ID

    kwargs.setdefault("render_backend", os.environ.get("HIDESEEK_RENDER_BACKEND", "cpu"))
    kwargs.setdefault("sim_backend", "physx_cpu")
    return gym.make(GYM_ID, layout_seed=layout_seed, **kwargs)
