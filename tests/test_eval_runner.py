"""The benchmark runner without the simulator: suites, resumption, the same records for 1 and 2
workers, and a worker killed mid-episode (kill -9) retried with nothing lost or written twice.

A stand-in worker replaces the kitchen (its records are a deterministic function of the task), so
these tests exercise the executors and the run folder, not the robot.
"""
import json
import os
import signal
import sys
from pathlib import Path

import pytest

from memory.jsonfiles import read_jsonl
from policies.evaluation.runner import add_wall_time, check_address, run_suite
from policies.evaluation.suite import Suite, parse_layouts, parse_objects

ray = pytest.importorskip("ray")


class FakeWorker:
    """Records that depend only on the task; `kill_marker` makes the first episode call of the
    whole run kill its own process (as `kill -9` would)."""

    def __init__(self, suite: dict, habit: dict | None = None, kill_marker: str | None = None) -> None:
        self.kill_marker = kill_marker

    def train(self, layout: int) -> dict:
        return {"layout": layout, "days": [{"day": 0, "skipped": False}], "memory": f"mem-{layout}".encode()}

    def episode(self, layout, query, seed, policy, memory) -> dict:
        if self.kill_marker and not os.path.exists(self.kill_marker):
            Path(self.kill_marker).write_text("killed once")
            os.kill(os.getpid(), signal.SIGKILL)
        opened = (layout + seed + len(query) + len(policy)) % 4 + 1
        return {"layout": layout, "object": query, "query": query, "seed": seed, "policy": policy,
                "memory": memory.decode(), "found": True, "correct": opened < 4, "opened": opened, "searched": opened,
                "skill_failures": 0, "sim_s": float(opened), "wall_s": 0.0, "truth_kind": "drawer"}


def killing_worker(marker: Path) -> type:
    class KillingWorker(FakeWorker):
        def __init__(self, suite: dict, habit: dict | None = None) -> None:
            super().__init__(suite, habit, kill_marker=str(marker))

    return KillingWorker


@pytest.fixture(scope="module")
def local_ray():
    from ray import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # workers need no import path to this file
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


SUITE = dict(layouts="100-102", objects=["keys", "apple"], episodes=2, policies=["random", "bayes"], train_days=1)


def _records(path: Path) -> list[dict]:
    return read_jsonl(path)


def test_suite_parsing_and_bad_input():
    assert parse_layouts("100-102,105") == [100, 101, 102, 105]
    assert parse_layouts([3, 1]) == [1, 3]
    assert len(parse_objects("all")) == 13 and parse_objects("keys, apple") == ["keys", "apple"]
    for bad in ("", "100-", "abc", "5-3"):
        with pytest.raises(ValueError):
            parse_layouts(bad)
    with pytest.raises(ValueError, match="unknown object"):
        Suite(layouts="1", objects="keys,unicorn")
    with pytest.raises(ValueError, match="unknown search policy"):
        Suite(layouts="1", objects="keys", policies="bayes,magic")
    s = Suite.load("hideseek-smoke")
    assert s.layouts == [100, 101] and min(Suite.load("hideseek-v1").layouts) >= 100
    with pytest.raises(ValueError, match="no Ray cluster answers"):
        check_address("127.0.0.1:1", timeout=1.0)


def test_in_process_resumes_and_refuses_another_suite(tmp_path):
    suite = Suite(**SUITE)
    first = run_suite(suite, tmp_path, workers=1, worker_cls=FakeWorker, progress=False)
    assert len(first) == 3 * 2 * 2 * 2
    lines = (tmp_path / "episodes.jsonl").read_text().splitlines()
    (tmp_path / "episodes.jsonl").write_text("\n".join(lines[:5]) + "\n" + lines[5][:10])  # killed mid-write
    again = run_suite(suite, tmp_path, workers=1, worker_cls=FakeWorker, progress=False)
    assert again == first
    assert {(r["layout"], r["query"], r["seed"], r["policy"]) for r in _records(tmp_path / "episodes.jsonl")
            if "policy" in r} >= {(r["layout"], r["query"], r["seed"], r["policy"]) for r in first}
    with pytest.raises(ValueError, match="another suite"):
        run_suite(Suite(**{**SUITE, "train_days": 3}), tmp_path, workers=1, worker_cls=FakeWorker, progress=False)
    with pytest.raises(ValueError, match="differs in world"):
        run_suite(Suite(**{**SUITE, "world": {"name": "new"}}), tmp_path, workers=1, worker_cls=FakeWorker, progress=False)


def test_a_resumed_run_reports_the_wall_time_of_every_invocation(tmp_path):
    assert add_wall_time(tmp_path, 100.04) == pytest.approx(100.0)
    assert add_wall_time(tmp_path, 0.3) == pytest.approx(100.3)  # the resume that found all done
    assert json.loads((tmp_path / "wall.json").read_text()) == {"invocations_s": [100.0, 0.3], "wall_s": 100.3}


def test_a_suite_names_its_world():
    w = Suite.load("hideseek-world").world
    assert w == {"name": "new", "instances": "heldout", "styles": "heldout", "clutter": 2}
    assert Suite.load("hideseek-smoke").world["name"] == "classic"  # older suites: the classic world
    with pytest.raises(ValueError, match="unknown world"):
        Suite(layouts="1", objects="keys", world={"name": "moon"})


def closing_worker(folder: Path) -> type:
    class ClosingWorker(FakeWorker):
        def close(self) -> None:
            (folder / f"closed-{os.getpid()}-{id(self)}").write_text("")

    return ClosingWorker


@pytest.mark.parametrize("workers", [1, 2])
def test_workers_are_closed_at_the_end(tmp_path, local_ray, workers):
    run_suite(Suite(**SUITE), tmp_path / "run", workers=workers, worker_cls=closing_worker(tmp_path), progress=False)
    assert len(list(tmp_path.glob("closed-*"))) == workers


def test_the_executor_says_how_many_workers_a_cluster_gave(tmp_path, local_ray):
    """With no count asked (a cluster's --address), the summary's workers come from the executor."""
    seen = []
    run_suite(Suite(**SUITE), tmp_path / "run", workers=None, worker_cls=FakeWorker, progress=False,
              on_executor=lambda ex: seen.append(ex.workers))
    assert seen == [2]  # the local test cluster's two CPUs


def test_kitchen_worker_close_removes_its_scratch_folder():
    from policies.evaluation.runner import KitchenWorker

    w = KitchenWorker(Suite(**SUITE).to_json())
    (w.tmp / "sweep.sqlite").write_bytes(b"x")
    w.close()
    assert not w.tmp.exists()


def test_two_ray_workers_give_the_same_records(tmp_path, local_ray):
    suite = Suite(**SUITE)
    one = run_suite(suite, tmp_path / "one", workers=1, worker_cls=FakeWorker, progress=False)
    two = run_suite(suite, tmp_path / "two", workers=2, worker_cls=FakeWorker, progress=False)
    assert one == two
    assert sorted((tmp_path / "two" / "layouts").iterdir()) and \
        (tmp_path / "two" / "layouts" / "101" / "memory.sqlite").read_bytes() == b"mem-101"


def test_a_worker_killed_mid_episode_is_retried(tmp_path, local_ray):
    marker = tmp_path / "killed"
    suite = Suite(**SUITE)
    recs = run_suite(suite, tmp_path / "run", workers=2, worker_cls=killing_worker(marker), progress=False)
    assert marker.exists(), "no worker was killed"
    written = _records(tmp_path / "run" / "episodes.jsonl")
    keys = [(r["layout"], r["query"], r["seed"], r["policy"]) for r in written]
    assert len(keys) == len(set(keys)) == 24, "an episode was lost or written twice"
    assert recs == run_suite(suite, tmp_path / "ref", workers=1, worker_cls=FakeWorker, progress=False)


@pytest.mark.parametrize("flags,message", [
    (["--objects", "keys,unicorn"], "unknown object 'unicorn'"),
    (["--layouts", ""], "bad layouts"),
    (["--layouts", "100-"], "bad layouts"),
    (["--workers", "0"], "--workers must be at least 1"),
    (["--address", "127.0.0.1:1"], "no Ray cluster answers"),
    (["--suite", "no-such-suite"], "suite file not found"),
])
def test_bad_closed_loop_input_is_one_line_before_anything_starts(tmp_path, capsys, flags, message):
    from scripts.cli import main

    assert main(["eval", "closed-loop", *flags, "--run-dir", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not (tmp_path / "run").exists(), "nothing is written for bad input"
