"""Making the environment the way every entry point does it (its head camera is read in tasks.camera)."""
from __future__ import annotations

import os
from typing import Any

import gymnasium as gym


def make_env(layout_seed: int = 0, scene: str = "kitchen", **kwargs: Any) -> gym.Env:
    """`gym.make` of the scene's environment (tasks.scenes: KitchenSearch-v1, the default, or
    HomeSearch-v1) with the CPU simulator and renderer (set HIDESEEK_RENDER_BACKEND=gpu on a machine
    with a GPU Vulkan driver)."""
    from tasks.scenes import gym_id

    kwargs.setdefault("render_backend", os.environ.get("HIDESEEK_RENDER_BACKEND", "cpu"))
    kwargs.setdefault("sim_backend", "physx_cpu")
    return gym.make(gym_id(scene), layout_seed=layout_seed, **kwargs)
