"""The robot's own skills in the simulator: navigate, look, and open and close a drawer, a cabinet
door of each hinge side and the fridge door with the gripper, starting from the robot's start pose."""
import numpy as np
import pytest

from policies.robot.skills.articulate import close_receptacle, open_enough, open_receptacle
from policies.robot.skills.look import look_at
from policies.robot.skills.navigate import grid_path, navigate_to, plan_path
from policies.robot.skills.robot import Robot

pytestmark = pytest.mark.sim


def test_grid_path_goes_around_obstacles():
    free = np.ones((20, 20), bool)
    free[5:15, 10] = False
    path = grid_path(free, (10, 2), (10, 18))
    assert path[0] == (10, 2) and path[-1] == (10, 18)
    assert all(free[c] for c in path)
    assert grid_path(np.zeros((3, 3), bool) | np.eye(3, dtype=bool), (0, 0), (2, 2)) == [(0, 0), (1, 1), (2, 2)]
    blocked = free.copy()
    blocked[:, 10] = False
    assert grid_path(blocked, (10, 2), (10, 18)) is None


def test_navigate_and_look(skills_env):
    env = skills_env
    env.reset(seed=0, options={"layout_seed": 0})
    robot = Robot(env)
    rec = env.unwrapped.receptacle("table_0")
    goal = rec.standoff(0.8)
    plan = env.unwrapped.floorplan
    path = plan_path(plan, robot.base_pose()[:2], goal[:2])
    assert np.hypot(*(path[0] - robot.base_pose()[:2])) < 2 * plan.resolution  # from where the robot stands
    assert all(plan.is_free(p) for p in path[:-1]), "every waypoint on free floor"
    res = navigate_to(robot, goal, rec.id)
    assert res.success, res.reason
    x, y, yaw = robot.base_pose()
    assert np.hypot(x - goal[0], y - goal[1]) < 0.06
    res = look_at(robot, rec.box.center, rec.id)
    assert res.success, res.reason
    view = robot.capture()
    pc = (view.camera_from_world @ np.append(rec.box.center, 1.0))[:3]
    u, v = (view.K @ pc)[:2] / pc[2]
    assert abs(u - 160) < 15 and abs(v - 120) < 15
    assert res.sim_steps > 0 and res.wall_seconds > 0


def test_arm_ik_reaches_a_reachable_pose_and_refuses_an_unreachable_one(skills_env):
    env = skills_env
    env.reset(seed=0, options={"layout_seed": 0})
    ik = Robot(env).ik
    here = ik.qpos()
    arm = np.flatnonzero(ik.mask)
    goal = here.copy()
    lo, hi = ik.lower[arm], ik.upper[arm]
    limited = np.isfinite(lo) & np.isfinite(hi)
    goal[arm] = 0.5  # a continuous joint anywhere; a limited one clear of its limits
    goal[arm[limited]] = 0.6 * lo[limited] + 0.4 * hi[limited]
    target = ik.forward(goal)
    q, ok, err = ik.solve(target, here, restarts=4, rng=np.random.default_rng(1))
    assert ok and err < 2e-3
    assert np.allclose(ik.forward(q)[:3, 3], target[:3, 3], atol=2e-3)
    assert np.all(q >= ik.lower) and np.all(q <= ik.upper)
    assert np.array_equal(q[~ik.mask.astype(bool)], here[~ik.mask.astype(bool)])  # base, head, gripper stay
    far = target.copy()
    far[:3, 3] += [5.0, 0.0, 0.0]  # 5 m away: out of the arm's reach
    assert not ik.within_reach(far, here) and not ik.solve(far, here, restarts=2, max_iterations=50)[1]
    # the reach bound is a necessary condition: it never refuses a pose the arm takes (any torso height)
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = here.copy()
        q[arm] = rng.uniform(np.where(np.isfinite(lo), lo, -np.pi), np.where(np.isfinite(hi), hi, np.pi))
        assert ik.within_reach(ik.forward(q), here), q[arm]


def test_skill_budget_is_enforced(skills_env):
    env = skills_env
    env.reset(seed=0, options={"layout_seed": 0})
    robot = Robot(env)
    far = env.unwrapped.receptacle("table_0").standoff(0.8)
    res = navigate_to(robot, far, "table_0", budget=3)
    assert not res.success and "budget" in res.reason and res.sim_steps == 3


@pytest.mark.parametrize("rid", ["drawer_1", "cabinet_0", "cabinet_2", "fridge_shelf_0"])
def test_open_and_close_with_the_gripper(skills_env, rid):
    env = skills_env
    env.reset(seed=0, options={"layout_seed": 0})
    u = env.unwrapped
    rec = u.receptacle(rid)
    assert {u.receptacle("cabinet_0").hinge, u.receptacle("cabinet_2").hinge} == {"left", "right"}
    robot = Robot(env)
    opened = open_receptacle(robot, rec)
    assert opened.success, opened.reason
    assert u.joint_positions()[rec.joint] >= open_enough(rec) - 1e-3
    closed = close_receptacle(robot, rec)
    assert closed.success, closed.reason
    assert u.joint_positions()[rec.joint] <= 0.02 * rec.joint_range[1] + 1e-3



def test_a_standing_base_holds_where_it_stopped(skills_env):
    """Fetch's base joints take a velocity only: given none, a swinging arm pushed the base 10-20 cm
    and 0.15 rad (layouts 105 and 109: the hand missed the fridge handle's pre-grasp by as much). A
    base given no velocity is steered back along its heading and in yaw; here it is shoved there."""
    import torch

    env = skills_env
    env.reset(seed=0, options={"layout_seed": 0})
    robot = Robot(env)
    robot.step()  # standing: the base's place is held from here
    anchor = robot.qpos()[:3].copy()
    art = env.unwrapped.agent.robot
    q = art.get_qpos().clone()
    yaw = float(anchor[2])
    q[0, 0] += 0.08 * np.cos(yaw)
    q[0, 1] += 0.08 * np.sin(yaw)
    q[0, 2] += 0.12
    art.set_qpos(q)
    art.set_qvel(torch.zeros_like(q))
    robot.step(n=40)
    err = robot.qpos()[:3] - anchor
    assert np.hypot(*err[:2]) < 0.015 and abs(err[2]) < 0.01, err
