"""KitchenSearch-v1 in the simulator: builds, settles, opens, and hides what is inside."""
import numpy as np
import pytest
import torch

from tests.sim_util import aim_head, drive_joint, hold_action, pixels_of

pytestmark = pytest.mark.sim
SEEDS = range(10)


@pytest.mark.parametrize("seed", SEEDS)
def test_kitchen_builds_settles_and_opens(state_env, seed):
    env = state_env
    env.reset(seed=seed, options={"layout_seed": seed})
    u = env.unwrapped
    assert u.layout_seed == seed and len(u.receptacles) >= 8
    before = u.ground_truth()
    assert all(g["receptacle"] is not None for g in before.values())
    for _ in range(20):  # 1 s
        env.step(hold_action(env))
    after = u.ground_truth()
    for name, g in after.items():
        assert g["receptacle"] == before[name]["receptacle"], name
        assert np.linalg.norm(g["position"] - before[name]["position"]) < 0.03, name
    for c in u.scene.sub_scenes[0].get_contacts():
        for p in c.points:
            assert p.separation > -0.005, (c.bodies[0].entity.name, c.bodies[1].entity.name, p.separation)
    # every articulated joint opens when driven, and closes again
    for name, rec_joint in u.joints.items():
        lo, hi = rec_joint.limits.reshape(-1, 2)[0].tolist()
        assert lo == 0.0
        reached = drive_joint(env, name, hi, steps=30)
        assert reached >= 0.8 * hi, (seed, name, reached, hi)
        assert drive_joint(env, name, 0.0, steps=30) < 0.1 * hi, (seed, name)


def test_joint_positions_name_every_joint_with_its_own_value(state_env):
    u = state_env.unwrapped
    state_env.reset(seed=0, options={"layout_seed": 3})
    names = list(u.joints)
    u.set_joint_positions({n: 0.01 * (k + 1) for k, n in enumerate(names)})  # a distinct value per joint
    q = u.joint_positions()
    assert list(q) == names
    for n, j in u.joints.items():
        assert q[n] == float(j.qpos.reshape(-1)[0]), n


# Fetch's control modes: whether the lean drive covers them (the rest step through ManiSkill's)
LEAN = {"pd_joint_pos": True, "pd_joint_delta_pos": True, "pd_joint_target_delta_pos": False, "pd_joint_vel": False}


@pytest.mark.parametrize("mode", list(LEAN))
def test_advance_steps_the_physics_as_step_does_and_counts_the_step(state_env, mode):
    """`advance` (the skills' step: no observation, the lean drive of tasks.drive) leaves the scene
    where `step` (ManiSkill's controllers) does, bit for bit, across a reset that builds a fresh
    scene: arm targets, the gripper beyond its normalised range (clipped) and its mimic finger,
    head and torso deltas, the base driven and turned. Where the lean drive does not cover the
    controllers, `advance` goes through ManiSkill's."""
    u = state_env.unwrapped
    rng = np.random.default_rng(0)
    episodes = []
    for layout, n in ((3, 10), (5, 30)):
        state_env.reset(seed=2, options={"layout_seed": layout})
        _control_mode(u, mode)
        dim = u.agent.controller.single_action_space.shape[0]
        base = hold_action(state_env) if mode == "pd_joint_pos" else np.zeros(dim, np.float32)
        episodes.append([base + rng.normal(0, 0.8, dim).astype(np.float32) for _ in range(n)])
    try:
        states = []
        for step in (state_env.step, u.advance):
            for (layout, _), actions in zip(((3, 10), (5, 30)), episodes):
                state_env.reset(seed=2, options={"layout_seed": layout})
                _control_mode(u, mode)
                start = int(u.elapsed_steps)
                for a in actions:
                    step(a)
                assert int(u.elapsed_steps) == start + len(actions)
            states.append(u.get_state_dict())
        assert (u._drive is not None) == LEAN[mode]
        robot = u.agent.robot.name
        before = _robot_state_after_reset(state_env, 5)
        assert not torch.equal(states[0]["articulations"][robot], before)  # it moved
        for kind in ("articulations", "actors"):
            assert states[0][kind].keys() == states[1][kind].keys()
            for name, value in states[0][kind].items():
                assert torch.equal(value, states[1][kind][name]), (kind, name)
    finally:
        state_env.reset(seed=0, options={"layout_seed": 0})  # a fresh agent in the env's own mode


def _control_mode(u, mode: str) -> None:
    u.agent.set_control_mode(mode)
    u.agent.controller.reset()  # as ManiSkill's step does when an action names another mode


def test_advance_refuses_a_misshapen_action_as_step_does(state_env):
    state_env.reset(seed=0, options={"layout_seed": 3})
    with pytest.raises(AssertionError):
        state_env.unwrapped.advance(np.zeros(3, np.float32))


def _robot_state_after_reset(env, layout: int) -> torch.Tensor:
    env.reset(seed=2, options={"layout_seed": layout})
    return env.unwrapped.get_state_dict()["articulations"][env.unwrapped.agent.robot.name]


def test_the_robot_steps_a_recording_wrapper_through_its_step(state_env, monkeypatch):
    """Past wrappers that only pass steps on the skills `advance`; any other wrapper sees every step."""
    import gymnasium as gym

    from policies.robot.skills.robot import Robot

    class Counting(gym.Wrapper):
        steps = 0

        def step(self, action):
            self.steps += 1
            return self.env.step(action)

    u = state_env.unwrapped
    advanced = []
    monkeypatch.setattr(u, "advance", lambda a: (advanced.append(1), type(u).advance(u, a)))
    state_env.reset(seed=0, options={"layout_seed": 3})
    counting = Counting(state_env)
    Robot(counting).step(n=4)
    assert counting.steps == 4 and not advanced
    start = int(u.elapsed_steps)
    Robot(state_env).step(n=3)
    assert len(advanced) == 3 and int(u.elapsed_steps) == start + 3
    limited = gym.wrappers.TimeLimit(state_env, 100)  # counts steps itself: not passed by
    limited.reset(seed=0, options={"layout_seed": 3})
    Robot(limited).step(n=2)
    assert len(advanced) == 3


def test_ground_truth_in_info_and_explicit_placement(state_env):
    env = state_env
    _, info = env.reset(seed=1, options={"layout_seed": 0, "placement": {"apple": "drawer_1", "keys": "fridge_shelf_0"}})
    gt = env.unwrapped.ground_truth()
    assert gt["apple"]["receptacle"] == "drawer_1" and gt["keys"]["receptacle"] == "fridge_shelf_0"
    assert set(gt) == set(env.unwrapped.object_names)
    x, y, yaw = env.unwrapped.robot_pose()
    assert env.unwrapped.floorplan.is_free((x, y))


def test_same_seed_same_episode(state_env):
    env = state_env
    env.reset(seed=5, options={"layout_seed": 0})
    a = env.unwrapped.ground_truth(), env.unwrapped.robot_pose()
    env.reset(seed=5)
    b = env.unwrapped.ground_truth(), env.unwrapped.robot_pose()
    assert np.allclose(a[1], b[1])
    assert all(np.allclose(a[0][n]["position"], b[0][n]["position"]) for n in a[0])


@pytest.mark.parametrize("obj,rid", [("apple", "drawer_0"), ("potato", "cabinet_0"), ("tomato", "fridge_shelf_1")])
def test_hidden_until_opened(camera_env, obj, rid):
    env = camera_env
    env.reset(seed=0, options={"layout_seed": 0, "placement": {obj: {"receptacle": rid, "local": [0.05, 0.0]}}})
    u = env.unwrapped
    rec = u.receptacle(rid)
    env.reset(seed=0, options={"placement": {obj: {"receptacle": rid, "local": [0.05, 0.0]}},
                               "robot_pose": rec.standoff(1.0 if rec.kind == "drawer" else 1.3)})
    inside = u.ground_truth()[obj]["position"]
    obs = aim_head(env, inside)
    assert pixels_of(obs, env, obj) == 0, "visible through a closed front"
    reached = drive_joint(env, rec.joint, rec.joint_range[1], steps=40)
    assert reached > 0.8 * rec.joint_range[1]
    obs = aim_head(env, u.ground_truth()[obj]["position"])
    assert pixels_of(obs, env, obj) > 30, "not visible in the open receptacle"
