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


# Shipped catalogue instances of each kind (tests/test_catalogue_sim.py): robosuite models with their own
# textures (a printed label, printed box art, green glass) and a procedural variant.
SHOWCASE_IDS = ("can_soda", "cereal_box", "bottle_glass", "sponge_blue")


@pytest.fixture(scope="session")
def showcase_env():
    """A tiny scene (floor, table, Fetch) with the SHOWCASE_IDS instances of the shipped catalogue in
    front of the head camera at 320x240 (tasks.object_actors.make_showcase), reset with seed 0."""
    from tasks.catalogue import OBJECTS_DIR, load_catalogue
    from tasks.object_actors import make_showcase

    cat = load_catalogue(OBJECTS_DIR)  # the shipped folder only, whatever HIDESEEK_ASSETS says
    env = make_showcase([cat.instance(i) for i in SHOWCASE_IDS],
                        sensor_configs=dict(fetch_head=dict(width=320, height=240)))
    env.reset(seed=0)
    yield env
    env.close()


@pytest.fixture(scope="session")
def home_env():
    """HomeSearch-v1 for the skills, home 2 (a kitchen and a bedroom), head camera 160x120."""
    from tasks.make import make_env

    env = make_env(2, scene="home", control_mode="pd_joint_pos", camera_width=160, camera_height=120)
    env.reset(seed=0)
    yield env
    env.close()
