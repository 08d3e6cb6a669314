"""`bench loop`'s accounting: exclusive time per part adds up to the wall time, wrappers come off
afterwards, and on the real kitchen every part of a search is charged and the floor is made of the
run's counts and the bare costs."""
import time

import pytest

from policies.evaluation import loop_profile
from policies.evaluation.loop_profile import PARTS, Ledger, timed


class Box:
    def outer(self):
        time.sleep(0.02)
        self.inner()
        return "out"

    def inner(self):
        time.sleep(0.03)


def helper():
    time.sleep(0.01)
    return 7


def test_inner_time_is_the_inner_parts_and_the_parts_add_up():
    ledger = Ledger()
    t = time.perf_counter()
    with timed(ledger, [(Box, "outer", "physics"), (Box, "inner", "render")], [(helper, "memory")]):
        assert Box().outer() == "out" and loop_profile.__dict__.get("helper") is None
        assert globals()["helper"]() == 7  # patched where it is held by name (this module)
    wall = time.perf_counter() - t
    seconds, calls = ledger.snapshot()
    assert seconds["render"] == pytest.approx(0.03, abs=0.01) and seconds["physics"] == pytest.approx(0.02, abs=0.01)
    assert seconds["memory"] == pytest.approx(0.01, abs=0.01)
    assert sum(seconds.values()) == pytest.approx(wall, abs=0.005)
    assert calls == {"physics": 1, "render": 1, "memory": 1}
    assert "outer" in vars(Box) and not hasattr(Box.outer, "__wrapped__") and not hasattr(helper, "__wrapped__")


def test_an_inherited_method_is_wrapped_on_the_class_and_removed_after():
    class Child(Box):
        pass

    with timed(Ledger(), [(Child, "inner", "env")], []):
        assert "inner" in vars(Child)
    assert "inner" not in vars(Child) and Child.inner is Box.inner


def test_a_bare_step_is_timed_once_the_kitchen_has_settled():
    """A kitchen just reset steps dearly while its objects settle: the bare step is the median of the
    first block of steps that costs what the block before it did, not of the first steps."""
    from policies.evaluation.loop_profile import settled_median

    clock = [0.0]

    def stepper(costs):
        it = iter(costs)
        return lambda: clock.__setitem__(0, clock[0] + next(it))

    now = lambda: clock[0]  # noqa: E731
    # a plateau while the objects settle (as on 777: 60 dear steps), then the still kitchen's cost
    plateau = [2.6e-3] * 60 + [5e-4] * 40 + [5.2e-4] * 20 + [5e-4] * 20 + [5.1e-4] * 20 + [1.0] * 1000
    assert settled_median(stepper(plateau), clock=now) == pytest.approx(5.1e-4)
    assert settled_median(stepper(plateau), rest=0, clock=now) == pytest.approx(2.6e-3)  # without resting first
    # still falling after the rest: blocks until three agree
    falling = [9e-3] * 10 + [5e-3] * 20 + [2e-3] * 20 + [5e-4] * 20 + [5.2e-4] * 20 + [5.1e-4] * 20 + [1.0] * 1000
    assert settled_median(stepper(falling), rest=10, clock=now) == pytest.approx(5.1e-4)
    # never settling: the last of at most max_blocks blocks
    halving = [2.0 ** -k for k in range(100) for _ in range(5)]
    assert settled_median(stepper(halving), block=5, max_blocks=4, rest=0, clock=now) == pytest.approx(2.0 ** -3)


@pytest.mark.sim
def test_a_search_is_charged_to_its_parts_beside_its_floor():
    res = loop_profile.profile_loop(100, ["oracle"], "keys", days=0, seed=0)
    (run,) = res["runs"]
    assert run["run"] == "search oracle" and run["control_steps"] > 0 and run["views"] > 0
    for part in ("physics", "env", "render", "relevancy", "fusion", "control"):
        assert run["parts_s"][part] > 0, part
    assert set(run["parts_s"]) == set(PARTS)
    assert sum(run["parts_share"].values()) == pytest.approx(1.0, abs=0.01)
    # the floor is made of this run's counts and the bare costs (timings themselves are not asserted)
    floor = run["floor_s"]
    assert floor["steps_s"] == pytest.approx(run["control_steps"] * res["bare"]["step_ms"] / 1000, rel=0.02, abs=0.02)
    assert floor["renders_s"] == pytest.approx(run["views"] * res["bare"]["render_ms"] / 1000, rel=0.02, abs=0.02)
    assert floor["perception_s"] == pytest.approx(run["parts_s"]["relevancy"] + run["parts_s"]["fusion"], abs=0.02)
    assert run["wall_over_floor"] == pytest.approx(run["wall_s"] / floor["total_s"], rel=0.02)


def test_eval_table_draws_the_profile_and_refuses_other_json(tmp_path, capsys):
    from scripts.cli import main

    part = {p: 0.1 for p in PARTS}
    run = {"run": "training day 0", "wall_s": 1.0, "sim_s": 20.0, "control_steps": 400, "views": 2,
           "parts_share": part, "floor_s": {"total_s": 0.5}, "wall_over_floor": 2.0}
    good = tmp_path / "loop.json"
    good.write_text(__import__("json").dumps({"layout_seed": 7, "relevancy": "groundtruth", "query": "keys",
                                               "bare": {"step_ms": 2.0, "render_ms": 30.0}, "runs": [run]}))
    assert main(["eval", "table", "--loop", str(good)]) == 0
    out = capsys.readouterr().out
    assert "| training day 0 | 1.0 | 20 | 400 | 2 | 0.5 | 2.00 | 10% |" in out and "| planning |" in out
    bad = tmp_path / "other.json"
    bad.write_text("{}")
    assert main(["eval", "table", "--loop", str(bad)]) == 2
    assert "is not `bench loop --json` output" in capsys.readouterr().err


def test_a_home_over_its_kitchen_per_day_and_per_search():
    def runs(day_wall, day_sim, recs, searches):
        return {"runs": [{"run": "training day 0", "wall_s": day_wall, "sim_s": day_sim, "receptacles": recs}]
                + [{"run": f"search {p}", "policy": p, "wall_s": w, "sim_s": s} for p, (w, s) in searches.items()]}

    home = runs(40.0, 800.0, 24, {"bayes": (3.0, 40.0), "random": (20.0, 600.0)})
    kitchen = runs(25.0, 500.0, 13, {"bayes": (1.0, 10.0), "random": (2.0, 30.0)})
    r = loop_profile.home_over_kitchen(home, kitchen)
    assert r["day_wall"] == 1.6 and r["day_sim"] == 1.6 and r["day_receptacles"] == [24.0, 13.0]
    assert r["search_wall"] == {"bayes": 3.0, "random": 10.0} and r["search_sim"] == {"bayes": 4.0, "random": 20.0}


@pytest.mark.parametrize("argv, words", [
    (["--against-kitchen"], ["add --scene home"]),
    (["--scene", "home", "--against-kitchen", "--habit", "h.json"], ["leave out --habit"]),
])
def test_bench_loop_against_the_kitchen_is_a_homes(capsys, argv, words):
    from scripts.cli import main

    assert main(["bench", "loop", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert all(w in err for w in words) and len(err.splitlines()) == 1, err
