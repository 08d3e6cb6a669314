"""The benchmark runner on the real kitchen: one worker in process and two Ray workers give the
same episode records (timings apart)."""
import pytest

from policies.evaluation.runner import RECORD_TIMINGS, run_suite
from policies.evaluation.suite import Suite

pytestmark = pytest.mark.sim
ray = pytest.importorskip("ray")


def test_records_identical_for_one_and_two_workers(tmp_path):
    suite = Suite(layouts="100", objects=["keys"], episodes=1, policies=["random", "bayes"], train_days=0,
                  max_searches=1)  # one search each: the test is about the executors, not the search
    one = run_suite(suite, tmp_path / "one", workers=1, progress=False)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        two = run_suite(suite, tmp_path / "two", workers=2, progress=False)
    finally:
        ray.shutdown()
    strip = lambda rs: [{k: v for k, v in r.items() if k not in RECORD_TIMINGS} for r in rs]  # noqa: E731
    assert len(one) == 2 and not any(r.get("skipped") for r in one)
    assert strip(one) == strip(two)
    for r in one:  # the stops considered: the one it stopped at (if any) is the record's find
        stopped = [c for c in r["candidates"] if c["stopped"]]
        assert len(stopped) == int(r["found"])
        assert all(c["receptacle"] == r["receptacle"] and c["right"] == r["correct"] for c in stopped)
        assert all(0.0 <= c["evidence"] <= 1.0 for c in r["candidates"])


def test_a_kitchen_for_the_loop_is_built_after_the_freeze_and_its_resets_free_their_scenes():
    """make_kitchen freezes what lives before it (so ManiSkill's collection at every reset is short)
    and nothing of the kitchen: scenes that resets replace are collected, not kept; what died
    after a freeze is collected by the next make_kitchen."""
    import gc
    import weakref

    from policies.evaluation.closed_loop import make_kitchen, reset_kitchen
    from tasks.habits import DEFAULT_HABIT

    class Node:
        pass

    node = Node()
    node.cycle = node  # only the cyclic collector frees it
    node_ref = weakref.ref(node)
    env = make_kitchen(3)
    try:
        tracked = {id(o) for o in gc.get_objects()}  # the permanent generation is not listed
        assert id(env.unwrapped) in tracked and id(node) not in tracked
        counts = []
        for seed in range(4):
            reset_kitchen(env, seed, 3, DEFAULT_HABIT)
            env.unwrapped.advance(None)
            gc.collect()
            counts.append(len(gc.get_objects()))
        assert max(counts[1:]) < 1.1 * counts[0], counts
        scene_ref = weakref.ref(env.unwrapped.scene)
    finally:
        env.close()
    del node, env  # a closed kitchen still holds its last scene's actors
    gc.collect()
    assert node_ref() is not None and scene_ref() is None  # frozen garbage stays; the kitchen's went
    make_kitchen(3).close()
    assert node_ref() is None
