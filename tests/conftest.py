"""Shared fixtures. Simulator fixtures are session-scoped: the first render of a process costs
7-9 s (shader compilation), so tests share one environment rather than making one each."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def state_env():
    """KitchenSearch-v1 without cameras (physics only), layout seed 0; tests reconfigure it."""
    from tasks.make import make_env

    env = make_env(0, obs_mode="state", control_mode="pd_joint_pos")
    env.reset(seed=0)
    yield env
    env.close()


@pytest.fixture(scope="session")
def camera_env():
    """KitchenSearch-v1 with the head RGB-D + segmentation camera at 320x240, layout seed 0."""
    from tasks.make import make_env

    env = make_env(0, camera_width=320, camera_height=240, control_mode="pd_joint_pos")
    env.reset(seed=0)
    yield env
    env.close()


@pytest.fixture(scope="session")
def skills_env():
    """KitchenSearch-v1 for the robot's skills (pd_joint_pos), head camera 320x240, layout seed 0."""
    from tasks.make import make_env

    env = make_env(0, camera_width=320, camera_height=240, control_mode="pd_joint_pos")
    env.reset(seed=0)
    yield env
    env.close()
