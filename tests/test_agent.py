"""The closed loop on the simulator: the robot opens a drawer with its gripper and finds the object
inside; a memory makes `bayes` open fewer receptacles than the worst order."""
from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.sim


def _agent(env, store, policy="bayes", episode="test"):
    from perception.relevancy import get_backend
    from policies.robot.agent import Agent
    from policies.robot.skills.robot import Robot

    return Agent(Robot(env), store, policy, get_backend("groundtruth", noise="none"), episode=episode)


def test_finds_object_in_a_drawer_it_must_open(skills_env, tmp_path):
    from policies.evaluation.closed_loop import open_memory

    env = skills_env
    env.reset(seed=1, options={"layout_seed": 0, "placement": {"keys": "drawer_2"}})
    u = env.unwrapped
    assert u.joint_positions()["drawer_2"] < 0.01  # closed: it must be opened to be seen
    with open_memory(tmp_path / "m.sqlite", 0) as store:  # empty memory: the prior
        res = _agent(env, store).find("keys in drawer_2", seed=0)
        assert res.found and res.receptacle == "drawer_2" and res.correct, res.reason
        assert res.opened == 1 and res.skill_failures == 0
        look = res.steps[0].detection["second_look"]  # the find survived a second, closer look
        assert look["visible"] and look["score"] >= 0.5 and look["winner"] == "keys"
        assert res.steps[0].skills[0]["skill"] == "open" and res.steps[0].skills[0]["success"]
        truth = u.ground_truth()["keys"]["position"]  # now, the drawer open
        assert np.linalg.norm(np.array(res.seen_at) - truth) < 0.06  # seen where it is, drawer open
        # reported in the memory frame, as the truth at the start (drawer closed)
        assert np.linalg.norm(np.array(res.position) - res.truth["position"]) < 0.06
        obs = store.observations("keys")
        assert len(obs) == 1 and obs[0].receptacle_id == "drawer_2"
        # memory keeps it in the closed drawer's frame: inside the closed interior box
        b = u.receptacle("drawer_2").box
        local = b.rotation.T @ (np.array(obs[0].xyz) - b.center)
        assert np.all(np.abs(local) <= b.half_extents + 0.02)


def test_memory_makes_bayes_open_fewer_than_the_worst_order(skills_env, tmp_path):
    from policies.evaluation.closed_loop import open_memory
    from policies.robot.sweep import stops

    env = skills_env
    env.reset(seed=2, options={"layout_seed": 0, "placement": {"keys": "drawer_3"}})
    u = env.unwrapped
    with open_memory(tmp_path / "m.sqlite", 0) as store:
        b = u.receptacle("drawer_3").box
        for k in range(4):  # four earlier days saw the keys in drawer_3
            store.add_observation("keys", b.center + np.array([0.02 * k, 0.01 * k, 0.0]), receptacle_id="drawer_3",
                                  episode=f"day-{k}", time=float(k))
        res = _agent(env, store).find("keys", seed=0)
        assert res.found and res.receptacle == "drawer_3", res.reason
        assert res.memory_sightings == 4
        worst = len(stops(list(u.receptacles)))  # every other stop searched first
        assert res.searched == 1 < worst
        assert res.steps[0].belief["drawer_3"] > 0.5
        assert store.misses(episode="test") == []


def test_a_receptacle_that_will_not_open_is_reported_and_the_search_goes_on(skills_env, tmp_path, monkeypatch):
    import policies.robot.sweep as sweep_mod
    from policies.evaluation.closed_loop import open_memory
    from policies.robot.skills.robot import SkillResult

    real_open = sweep_mod.open_receptacle  # every visit of a stop opens through policies.robot.sweep.visit

    def stuck_drawer_2(robot, rec, **kw):
        if rec.id == "drawer_2":
            return SkillResult("open", rec.id, False, reason="joint stuck at q=0.00 (simulated)")
        return real_open(robot, rec, **kw)

    monkeypatch.setattr(sweep_mod, "open_receptacle", stuck_drawer_2)
    env = skills_env
    env.reset(seed=3, options={"layout_seed": 0, "placement": {"keys": "drawer_3"}})
    u = env.unwrapped
    with open_memory(tmp_path / "m.sqlite", 0) as store:
        for k, rid in enumerate(["drawer_2", "drawer_2", "drawer_2", "drawer_3", "drawer_3"]):
            store.add_observation("keys", u.receptacle(rid).box.center + 0.01 * k, receptacle_id=rid,
                                  episode=f"day-{k}", time=float(k))
        res = _agent(env, store).find("keys", seed=0)
        assert res.steps[0].chosen == "drawer_2" and res.steps[0].opened is False
        assert res.skill_failures >= 1
        assert res.found and res.receptacle == "drawer_3", res.reason
        # a receptacle it could not look into is not evidence of absence
        assert all(m.receptacle_id != "drawer_2" for m in store.misses(episode="test"))


class LookAlike:
    """groundtruth relevancy, except that "keys" also lights the mug at 0.9 (a look-alike)."""

    name = "lookalike"

    def __init__(self):
        from perception.relevancy import get_backend

        self.gt = get_backend("groundtruth", noise="none")

    def relevancy(self, rgb, phrases, view=None):
        rel = self.gt.relevancy(rgb, list(phrases) + ["mug"], view=view)
        out = rel[:-1].copy()
        for i, p in enumerate(phrases):
            if p == "keys":
                out[i] = np.maximum(out[i], 0.9 * rel[-1])
        return out


def test_a_look_alike_does_not_stop_the_search(skills_env, tmp_path):
    from policies.evaluation.closed_loop import open_memory
    from policies.robot.agent import Agent
    from policies.robot.skills.robot import Robot

    env = skills_env
    env.reset(seed=4, options={"layout_seed": 0, "placement": {"keys": "drawer_2", "mug": "drawer_1"}})
    with open_memory(tmp_path / "m.sqlite", 0) as store:
        for k in range(3):  # memory sends the robot to the mug's drawer first
            store.add_observation("keys", env.unwrapped.receptacle("drawer_1").box.center, receptacle_id="drawer_1",
                                  episode=f"day-{k}", time=float(k))
        res = Agent(Robot(env), store, "bayes", LookAlike(), episode="t").find("keys", seed=0)
        first = res.steps[0]
        assert first.chosen == "drawer_1" and first.detection is not None and first.rejected and not first.found
        assert first.reject_reason.startswith("low score"), first.reject_reason  # the record says why
        assert first.detection["second_look"]["winner"] == "mug"
        assert res.found and res.receptacle == "drawer_2" and res.correct, res.reason
        # the doubtful sighting is stored with its low evidence, and recall rejects it
        weak = [o for o in store.observations("keys") if o.receptacle_id == "drawer_1" and o.episode == "t"]
        assert weak and all(o.score < 0.5 for o in weak)


def test_the_wall_shelf_episode_of_layout_0_is_found(skills_env):
    """Seed 9900 of layout 0 once put the keys flat on the wall shelf, above the robot's eyes, where no
    vantage shows them (tasks/visibility.py) and every policy, the oracle too, searched everything and
    gave up. The default habit no longer uses that place; the oracle finds the keys where they are,
    and the mug on the same shelf (a place the robot can see) is found there too."""
    from perception.relevancy import get_backend
    from policies.evaluation.closed_loop import habit_truth, reset_kitchen
    from policies.robot.agent import Agent
    from policies.robot.skills.robot import Robot
    from tasks.habits import DEFAULT_HABIT

    env = skills_env
    gt = get_backend("groundtruth", noise="none")
    for placement, target in ((None, "keys"), ({"mug": "shelf_0"}, "mug")):
        reset_kitchen(env, 9900, 0, DEFAULT_HABIT, placement, target=target)
        u = env.unwrapped
        truth = u.ground_truth()[target]["receptacle"]
        assert target != "keys" or truth != "shelf_0"
        res = Agent(Robot(env), None, "oracle", gt, truth={target: {truth: 1.0}}).find(target, seed=9900)
        assert res.found and res.correct and res.receptacle == truth and res.searched == 1, res.reason


def test_a_doubtful_day_sighting_is_looked_at_again_where_it_may_be(skills_env):
    """A training day's sighting that no crop confirmed: the robot reopens each stop holding one of
    its clusters, looks closely, and keeps the cluster that verifies; the drawers end closed."""
    from perception.relevancy import get_backend
    from perception.verify import SecondLook
    from policies.robot.sightings import Sighting, revisit_doubtful
    from policies.robot.skills.robot import Robot

    env = skills_env
    env.reset(seed=5, options={"layout_seed": 0, "placement": {"keys": "drawer_2"}})
    u = env.unwrapped

    def doubtful(rid: str) -> Sighting:
        p = np.asarray(u.receptacle(rid).box.center, float)
        return Sighting("keys", p, p, rid, 0.3, check=SecondLook("keys", 0.0, True, 10, "bowl"))

    s = doubtful("drawer_1")  # the heaviest cluster a look-alike, the keys' own the next
    s.alternatives = [doubtful("drawer_2")]
    found = {"keys": s, "mug": None}
    robot, logs = Robot(env), []
    tour, skills = revisit_doubtful(robot, found, list(u.object_names), get_backend("groundtruth", noise="none"),
                                    log=logs.append)
    assert sorted(tour) == ["drawer_1", "drawer_2"], logs
    assert [s.skill for s in skills] == ["open", "close"] * 2 and all(s.success for s in skills), logs
    k = found["keys"]
    assert k.receptacle == "drawer_2" and k.evidence >= 0.5 and k.check is not None and k.check.visible
    assert np.linalg.norm(k.position - u.ground_truth()["keys"]["position"]) < 0.06
    q = u.joint_positions()
    assert all(abs(u.receptacle(r).joint_in(q)) < 0.02 for r in tour), q
    # a day that swept only drawer_1 goes back there only
    s = doubtful("drawer_1")
    s.alternatives = [doubtful("drawer_2")]
    found = {"keys": s}
    tour, _ = revisit_doubtful(robot, found, list(u.object_names), get_backend("groundtruth", noise="none"),
                               receptacles=["drawer_1"])
    assert tour == ["drawer_1"] and found["keys"].receptacle == "drawer_1" and found["keys"].evidence < 0.5
