"""KitchenSearch-v1 against the Gymnasium and ManiSkill contracts: gymnasium's env checker, success and
fail, the observation with sensors off, and trajectories that ManiSkill's replay makes in a fresh process."""
from __future__ import annotations

import json
import subprocess
import sys

import h5py
import numpy as np
import pytest
import sapien

from tests.sim_util import hold_action

pytestmark = pytest.mark.sim
ON_TABLE = {"target": "mug", "placement": {"mug": {"receptacle": "table_0", "local": [0.05, 0.0]}}}


def _check_env(env) -> None:
    # Gymnasium's checker compares numpy data and wants Python bools: ManiSkill's gymnasium view of one
    # CPU env is CPUGymWrapper (the raw env's batched torch tensors make the checker raise "Boolean value
    # of Tensor with more than one value is ambiguous"). Its seed checks need reset to seed `np_random`,
    # which ManiSkill's BaseEnv never does: ManiSkill's own PickCube-v1 fails check_reset_seed_determinism
    # in every obs mode ("state" and "rgb" alike); KitchenSearch draws its episodes from a seeded
    # np_random, so the whole check runs. Skipped: render modes ("human" needs a display) and the close
    # check (it builds another env).
    from gymnasium.utils.env_checker import check_env
    from mani_skill.utils.wrappers.gymnasium import CPUGymWrapper

    check_env(CPUGymWrapper(env), skip_render_check=True, skip_close_check=True)


def test_check_env_state(state_env):
    _check_env(state_env)


def test_check_env_default_obs_mode(camera_env):
    assert camera_env.unwrapped.obs_mode == "rgb+depth+segmentation"
    _check_env(camera_env)


def test_success_needs_an_open_receptacle_in_view_and_fail_is_the_floor(state_env):
    env, u = state_env, state_env.unwrapped
    _, info = env.reset(seed=0, options={"layout_seed": 0, **ON_TABLE, "robot_pose": u.receptacle("table_0").standoff(1.0)})
    assert info["success"].tolist() == [True] and info["fail"].tolist() == [False]
    x, y, yaw = u.robot_pose()
    u.set_robot_pose(x, y, yaw + np.pi)  # turned away
    assert u.evaluate()["success"].tolist() == [False]

    cab = u.receptacle("cabinet_1")
    env.reset(seed=0, options={"target": "potato", "placement": {"potato": {"receptacle": cab.id, "local": [0.05, 0.0]}},
                               "robot_pose": cab.standoff(1.3)})
    assert u.evaluate()["success"].tolist() == [False], "seen through a closed door"
    u.set_joint_positions({cab.joint: 0.4 * cab.joint_range[1]})
    assert u.evaluate()["success"].tolist() == [False], "a door ajar is not open"
    u.set_joint_positions({cab.joint: 0.9 * cab.joint_range[1]})
    assert u.evaluate()["success"].tolist() == [True]

    fx, fy = u.floorplan.sample_free(np.random.default_rng(0))
    u.objects["potato"].set_pose(sapien.Pose(p=[fx, fy, 0.04]))
    _, reward, terminated, _, info = env.step(hold_action(env))
    assert info["fail"].tolist() == [True] and info["success"].tolist() == [False] and terminated.tolist() == [True]
    assert reward.tolist() == [-1.0]  # the sparse reward, the default and only one


def test_only_the_rewards_the_task_defines_are_offered():
    from tasks.make import make_env

    with pytest.raises(NotImplementedError, match="dense"):
        make_env(0, obs_mode="state", reward_mode="dense")


def test_target_is_in_extra_and_a_reset_option(state_env):
    env, u = state_env, state_env.unwrapped
    env.reset(seed=0, options={"layout_seed": 0})
    extra = u.get_obs(unflattened=True)["extra"]
    assert u.target == u.object_names[0] and extra["target"][0].tolist() == [1.0] + [0.0] * (len(u.object_names) - 1)
    env.reset(seed=0, options={"target": "keys"})
    extra = u.get_obs(unflattened=True)["extra"]
    assert extra["target"][0, u.object_names.index("keys")] == 1.0 and extra["target"].sum() == 1.0
    assert np.allclose(extra["target_pose"][0, :3].numpy(), u.ground_truth()["keys"]["position"])
    env.reset(seed=0)
    assert u.target == u.object_names[0], "the option holds for its episode only"
    with pytest.raises(ValueError, match="not one of the objects"):
        env.reset(seed=0, options={"target": "spoon"})
    env.reset(seed=0)


def test_one_environment_per_process():
    from tasks.kitchen_env import KitchenSearchEnv

    with pytest.raises(ValueError, match="one environment per process"):
        KitchenSearchEnv(num_envs=2)


def test_sensors_off_observation_keeps_its_structure(camera_env):
    from mani_skill.utils import common

    env, u = camera_env, camera_env.unwrapped
    env.reset(seed=0, options={"layout_seed": 0})
    u.sensors_enabled = False
    try:
        obs, *_ = env.step(hold_action(env))
    finally:
        u.sensors_enabled = True
    assert env.observation_space.contains(common.to_numpy(obs))
    assert not any(v.any() for v in obs["sensor_data"]["fetch_head"].values()), "blank images: nothing rendered"
    assert u.capture()["sensor_data"]["fetch_head"]["depth"].any()


def _states(group: h5py.Group, prefix: str = "") -> dict[str, np.ndarray]:
    out = {}
    for k, v in group.items():
        out.update(_states(v, f"{prefix}{k}/") if isinstance(v, h5py.Group) else {prefix + k: v[:]})
    return out


def test_recorded_trajectory_replays_in_a_fresh_process(tmp_path):
    from mani_skill.utils.wrappers import RecordEpisode

    from tasks.kitchen_env import GYM_ID
    from tasks.make import make_env

    env = RecordEpisode(make_env(0, control_mode="pd_joint_pos", obs_mode="state"), str(tmp_path),
                        trajectory_name="trajectory", save_video=False)
    env.reset(seed=3, options={**ON_TABLE, "robot_pose": env.unwrapped.receptacle("table_0").standoff(1.0)})
    for _ in range(5):
        env.step(hold_action(env))
    env.close()
    assert json.loads((tmp_path / "trajectory.json").read_text())["env_info"]["env_id"] == GYM_ID

    def replay(*flags: str) -> str:
        # a fresh interpreter outside the repository: only the installed package can register the env
        cmd = [sys.executable, "-m", "mani_skill.trajectory.replay_trajectory",
               "--traj-path", str(tmp_path / "trajectory.h5"), "--count", "1", *flags]
        run = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=240)
        assert run.returncode == 0, run.stderr[-3000:]
        return run.stdout

    # the episode ends in success; the replay keeps only replays that end in success ("1/1")
    assert "Replayed 1 episodes, 1/1=100.00% demos saved" in replay("--use-env-states")
    assert "Replayed 1 episodes, 1/1=100.00% demos saved" in replay("--save-traj")
    with h5py.File(tmp_path / "trajectory.h5") as a, h5py.File(tmp_path / "trajectory.state.pd_joint_pos.physx_cpu.h5") as b:
        assert a["traj_0/success"][:].all() and not a["traj_0/fail"][:].any()
        np.testing.assert_array_equal(a["traj_0/success"][:], b["traj_0/success"][:])
        np.testing.assert_array_equal(a["traj_0/obs"][:], b["traj_0/obs"][:])
        sa, sb = _states(a["traj_0/env_states"]), _states(b["traj_0/env_states"])
        assert sa.keys() == sb.keys() and all(np.array_equal(sa[k], sb[k]) for k in sa), "action replay not exact"


def test_a_recorded_sweep_converts_to_lerobot_through_an_rgb_replay(tmp_path, camera_env):
    """The datasets' recording (tasks.recording: obs/agent/qpos, no images) replayed by ManiSkill with
    `-o rgb --save-traj --use-env-states` renders the head camera at every step; ManiSkill's
    convert_to_lerobot turns that into a LeRobot dataset: an MP4 per episode and parquet frames."""
    pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    from tasks.recording import recording

    env = recording(camera_env, tmp_path, "a short recording (tests)")
    env.reset(seed=3, options={**ON_TABLE, "layout_seed": 0,
                               "robot_pose": camera_env.unwrapped.receptacle("table_0").standoff(1.0)})
    for _ in range(4):
        env.step(hold_action(env))
    env.close()
    with h5py.File(tmp_path / "trajectory.h5") as f:
        assert f["traj_0/obs/agent/qpos"].shape[0] == 5 and "sensor_data" not in f["traj_0/obs"]

    def run(module: str, *flags: str) -> subprocess.CompletedProcess:
        done = subprocess.run([sys.executable, "-m", module, *flags], cwd=tmp_path, capture_output=True, text=True,
                              timeout=300)
        assert done.returncode == 0, done.stderr[-3000:]
        return done

    run("mani_skill.trajectory.replay_trajectory", "--traj-path", str(tmp_path / "trajectory.h5"), "-o", "rgb",
        "--save-traj", "--use-env-states", "--allow-failure")
    replayed = tmp_path / "trajectory.rgb.pd_joint_pos.physx_cpu.h5"
    with h5py.File(replayed) as f:
        rgb = f["traj_0/obs/sensor_data/fetch_head/rgb"]
        assert rgb.shape[0] == 5 and rgb[:].any(), "the replay rendered the head camera"
    out = tmp_path / "lerobot"
    run("mani_skill.trajectory.convert_to_lerobot", "--traj-path", str(replayed), "--output-dir", str(out),
        "--image-size", "160x120", "--fps", "20")
    import pandas as pd

    frames = pd.read_parquet(out / "data" / "chunk-000" / "file-000.parquet")
    assert len(frames) == 4 and len(frames["observation.state"][0]) == _qpos_dim(replayed)
    assert (out / "videos" / "observation.images.fetch_head" / "chunk-000" / "file-000.mp4").stat().st_size > 0
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["total_episodes"] == 1 and info["fps"] == 20 and "observation.images.fetch_head" in info["features"]


def _qpos_dim(path) -> int:
    with h5py.File(path) as f:
        return int(f["traj_0/obs/agent/qpos"].shape[1])
