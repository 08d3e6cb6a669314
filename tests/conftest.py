"""Shared fixtures. Simulator fixtures are session-scoped: the first render of a process costs
7-9 s (shader compilation), so tests share one environment rather than making one each."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def state_env():
    """KitchenSearch-v1 without cameras (physics only), layout seed 0; tests reconfigure it."""
    env = _session_env(obs_mode="state")
    yield env
    env.close()


def _session_env(**kwargs):
    from tasks.make import make_env

    env = make_env(0, control_mode="pd_joint_pos", **kwargs)
    env.reset(seed=0)
    return env


@pytest.fixture(scope="session")
def camera_env():
    """KitchenSearch-v1 with the head RGB-D + segmentation camera at 320x240, layout seed 0."""
    env = _session_env(camera_width=320, camera_height=240)
    yield env
    env.close()


@pytest.fixture(scope="session")
def skills_env():
    """KitchenSearch-v1 for the robot's skills, head camera 320x240, layout seed 0. Apart from
    camera_env because a skills Robot switches per-step rendering off on its environment."""
    env = _session_env(camera_width=320, camera_height=240)
    yield env
    env.close()
