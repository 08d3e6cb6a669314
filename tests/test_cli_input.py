"""Bad input is refused early: one line naming the file, flag or field, exit status 2, before any
simulator starts and with nothing written; old flag spellings still work, with one warning line.
No simulator: every case is caught from the files and the layout alone."""
from __future__ import annotations

import json
import sqlite3
import sys

import pytest

from scripts.cli import build_parser, main


@pytest.fixture(scope="module", autouse=True)
def _imported():
    import policies.evaluation.closed_loop  # noqa: F401  (ManiSkill, torch: what every check imports first)
    import policies.robot.agent  # noqa: F401


def _refused(capsys, tmp_path, argv, *words) -> str:
    """Run `hideseek argv` in tmp_path: exit 2, one line containing `words`, no new file, and no
    simulator started (a refusal comes before any kitchen is built)."""
    import tasks.make

    before = set(tmp_path.rglob("*"))
    built = []
    real = tasks.make.make_env
    tasks.make.make_env = lambda *a, **kw: built.append(a) or real(*a, **kw)
    try:
        code = main(argv)
    finally:
        tasks.make.make_env = real
    err = "\n".join(x for x in capsys.readouterr().err.strip().splitlines()
                    if not x.startswith("hideseek: warning:"))  # an old spelling's warning may come first
    assert code == 2, err
    assert len(err.splitlines()) == 1 and err.startswith("hideseek: error:"), err
    for w in words:
        assert w in err, err
    assert not built, f"a kitchen was built before refusing {argv}"
    assert set(tmp_path.rglob("*")) == before, "bad input writes nothing"
    return err


def _habit(tmp_path, cluster: dict | str) -> str:
    p = tmp_path / "habit.json"
    if isinstance(cluster, str):
        p.write_text(cluster)
    else:
        p.write_text(json.dumps({"objects": {"keys": [{"receptacle": "drawer_0", "weight": 1.0,
                                                        "mean": [0, 0, 0], "std": 0.05, **cluster}]}}))
    return str(p)


def _damaged_memory(path) -> None:
    """A real memory of many pages, with three B-tree page headers overwritten (what a torn write
    or a bad disk leaves): SELECT COUNT(*) still answers, PRAGMA quick_check does not pass."""
    from policies.evaluation.closed_loop import open_memory

    with open_memory(path, layout_seed=0) as store:
        store.add_observation("keys", [1.0, 0.5, 0.5], receptacle_id="drawer_1")
    con = sqlite3.connect(path)
    for _ in range(11):  # 2048 rows: some 40 pages
        con.execute("INSERT INTO observations(label, x, y, z, receptacle_id, score, time, episode, view_id) "
                    "SELECT label, x + 0.001, y, z, receptacle_id, score, time, episode, view_id FROM observations")
    con.commit()
    con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    page = con.execute("PRAGMA page_size").fetchone()[0]
    assert con.execute("PRAGMA page_count").fetchone()[0] > 30
    con.close()
    data = bytearray(path.read_bytes())
    for n in (10, 20, 30):
        data[(n - 1) * page:(n - 1) * page + 8] = b"\x0d" + b"\xff" * 7
    path.write_bytes(bytes(data))


def test_damaged_memory_page(capsys, tmp_path):
    mem = tmp_path / "memory.sqlite"
    _damaged_memory(mem)
    from memory.store import ObservationStore

    with ObservationStore(mem, create=False) as store:
        assert store.count() == 2048  # what the old pre-check read: it passed
    damaged = mem.read_bytes()
    _refused(capsys, tmp_path, ["find", "keys", "--memory", str(mem), "--json", str(tmp_path / "out.json")],
             "--memory", str(mem), "damaged")
    assert mem.read_bytes() == damaged


def test_memory_check_passes_a_sound_file_and_writes_nothing(tmp_path):
    from memory.store import check_file
    from policies.evaluation.closed_loop import open_memory

    mem = tmp_path / "m.sqlite"
    with open_memory(mem, layout_seed=0) as store:
        store.add_observation("keys", [1.0, 0.5, 0.5], receptacle_id="drawer_1")
    before = sorted(p.name for p in tmp_path.iterdir())
    check_file(mem)
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no -wal or -shm left beside it


def test_clip_without_open_clip(capsys, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "open_clip", None)  # as if not installed
    _refused(capsys, tmp_path, ["find", "keys", "--relevancy", "clip", "--json", str(tmp_path / "out.json")],
             "--relevancy clip", "open_clip")
    _refused(capsys, tmp_path, ["perceive", "--query", "apple", "--relevancy", "clip", "--out", str(tmp_path / "p")],
             "open_clip")


@pytest.mark.parametrize("cluster,words", [
    ({"receptacle": "drawer_99"}, ["drawer_99", "kitchen layout 0"]),
    ('{"objects": {"keys": [{"receptacle": "drawer_0", "weight": NaN}]}}', ["'weight'", "nan"]),
    ({"std": float("inf")}, ["'std'", "inf"]),
    ({"mean": "abc"}, ["'mean'", "'abc'"]),
    ({"weight": "abc"}, ["'weight'", "'abc'"]),
], ids=["unknown-receptacle", "nan-weight", "inf-std", "mean-abc", "weight-abc"])
def test_bad_habit_file(capsys, tmp_path, cluster, words):
    habit = _habit(tmp_path, cluster)
    _refused(capsys, tmp_path, ["find", "keys", "--habit", habit, "--json", str(tmp_path / "out.json")],
             f"habit file {habit}", *words)


def test_bad_habit_file_in_a_suite_and_in_explore(capsys, tmp_path):
    habit = _habit(tmp_path, {"receptacle": "drawer_99"})
    _refused(capsys, tmp_path, ["eval", "closed-loop", "--habit", habit, "--layouts", "100-101", "--workers", "1",
                                "--json", str(tmp_path / "s.json")], "drawer_99", "kitchen layout 100")
    _refused(capsys, tmp_path, ["explore", "--memory", str(tmp_path / "new.sqlite"), "--habit", habit], "drawer_99")


def test_place_unknown_receptacle_or_object(capsys, tmp_path):
    _refused(capsys, tmp_path, ["find", "keys", "--place", "keys=drawer_99", "--json", str(tmp_path / "out.json")],
             "--place", "drawer_99")
    _refused(capsys, tmp_path, ["find", "keys", "--place", "unicorn=drawer_0"], "--place", "unicorn")


def test_place_where_the_camera_cannot_see_is_said_before_the_search(capsys, monkeypatch):
    """Keys forced onto layout 0's wall shelf: a warning names the place and why, before any kitchen
    is built (here the build is stopped); a drawer draws none. In a home too, by its own ids."""
    import policies.evaluation.closed_loop as closed_loop

    class Built(Exception):
        pass

    def stop(*a, **kw):
        raise Built

    monkeypatch.setattr(closed_loop, "make_kitchen", stop)
    main(["find", "keys", "--place", "keys=shelf_0", "--relevancy", "groundtruth"])
    err = capsys.readouterr().err
    assert "crashed (Built)" in err and err.index("warning") < err.index("building kitchen layout 0"), err
    assert "--place keys=shelf_0: keys in shelf_0 may not be seen" in err and "highest eye" in err, err
    main(["find", "keys", "--place", "keys=drawer_2", "--relevancy", "groundtruth"])
    err = capsys.readouterr().err
    assert "warning" not in err and "crashed (Built)" in err, err
    main(["find", "keys", "--scene", "home", "--layout-seed", "100", "--place", "keys=kitchen_drawer_0",
          "--relevancy", "groundtruth"])
    err = capsys.readouterr().err
    assert "warning" not in err and "building home layout 100" in err and "crashed (Built)" in err, err


def test_unseeable_placement_everywhere_or_at_the_back():
    from tasks.habit_check import unseeable_placement
    from tasks.scenes import scene_receptacles

    recs = scene_receptacles("kitchen", 0)
    (keys,) = unseeable_placement({"keys": "shelf_0"}, recs)
    assert 0 < keys.share < 1 and not keys.sightline.seeable and keys.to_json()["seeable"] is False
    assert unseeable_placement({"mug": "shelf_0", "keys": "drawer_2"}, recs) == []
    assert "may not be seen from 60% of the spots" in keys.message(), keys.message()
    everywhere = type(keys)("keys", "shelf_0", keys.sightline, 1.0)
    assert "cannot be seen wherever it lies in it" in everywhere.message()


def test_explore_leaves_no_empty_memory(capsys, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "open_clip", None)
    _refused(capsys, tmp_path, ["explore", "--memory", str(tmp_path / "new.sqlite"), "--relevancy", "clip"],
             "open_clip")


def test_failed_explore_removes_the_memory_it_created(tmp_path):
    """What explore does when a run fails after the memory was created (the simulator, a backend):
    an empty memory it made is removed with its kitchen note; one with sightings is kept."""
    from policies.evaluation.closed_loop import meta_path, open_memory
    from policies.evaluation.closed_loop import forget_if_empty

    empty, full = tmp_path / "empty.sqlite", tmp_path / "full.sqlite"
    open_memory(empty, layout_seed=0).close()
    with open_memory(full, layout_seed=0) as store:
        store.add_observation("keys", [1.0, 0.5, 0.5], receptacle_id="drawer_1")
    forget_if_empty(str(empty), created=True)
    forget_if_empty(str(full), created=True)
    assert not empty.exists() and not meta_path(empty).exists()
    assert full.exists()
    open_memory(empty, layout_seed=0).close()
    forget_if_empty(str(empty), created=False)  # not this run's: left alone
    assert empty.exists()


def test_max_searches_zero(capsys, tmp_path):
    _refused(capsys, tmp_path, ["eval", "closed-loop", "--max-searches", "0", "--workers", "1",
                                "--json", str(tmp_path / "s.json")], "--max-searches must be at least 1")


@pytest.mark.parametrize("policy,words", [("bayes@soon", "bad memory in policy"), ("greedy@forget", "unknown search policy")])
def test_find_policy_with_a_bad_memory(capsys, tmp_path, policy, words):
    _refused(capsys, tmp_path, ["find", "keys", "--policy", policy, "--json", str(tmp_path / "f.json")], words)


def test_bench_verify_tiny_camera(capsys, tmp_path):
    _refused(capsys, tmp_path, ["bench", "verify", "--width", "8", "--json", str(tmp_path / "v.json")],
             "--width and --height must be at least 16")


@pytest.mark.parametrize("argv,words", [
    (["--input-size", "480"], "WIDTHxHEIGHT"),
    (["--input-size", "16x16"], "at least 32x32"),
    (["--input-size", "480x360", "--relevancy", "groundtruth"], "only with --relevancy learned"),
])
def test_bench_relevancy_bad_input_size(capsys, tmp_path, argv, words):
    _refused(capsys, tmp_path, ["bench", "relevancy", *argv, "--json", str(tmp_path / "r.json")], "--input-size", words)


def test_bench_verify_enroll_needs_the_new_world(capsys, tmp_path):
    _refused(capsys, tmp_path, ["bench", "verify", "--enroll", "4", "--relevancy", "pretrained",
                                "--json", str(tmp_path / "v.json")], "--enroll", "--world new")


def test_bench_verify_from_run_needs_a_verify_run_of_the_backend(capsys, tmp_path):
    import json

    (tmp_path / "s.json").write_text(json.dumps({"suite": {}, "policies": {}}))
    _refused(capsys, tmp_path, ["bench", "verify", "--from-run", str(tmp_path / "s.json"), "--json",
                                str(tmp_path / "v.json")], "--from-run", "not a `bench verify --json` run")
    (tmp_path / "r.json").write_text(json.dumps({"relevancy": "learned", "per_case": []}))
    _refused(capsys, tmp_path, ["bench", "verify", "--from-run", str(tmp_path / "r.json"), "--relevancy", "pretrained",
                                "--json", str(tmp_path / "v.json")], "--from-run", "relevancy 'learned', not 'pretrained'")
    _refused(capsys, tmp_path, ["bench", "verify", "--from-run", str(tmp_path / "none.json")], "--from-run")


def test_bench_relevancy_threads_at_least_one(capsys, tmp_path):
    _refused(capsys, tmp_path, ["bench", "relevancy", "--threads", "0", "--json", str(tmp_path / "r.json")],
             "--threads must be at least 1")


def test_bench_relevancy_speed_only_times_views_without_a_world(tmp_path, monkeypatch):
    import policies.evaluation.relevancy_bench as rb

    monkeypatch.setattr(rb, "speed", lambda b: {"ms_per_view": 1.0, "backend_seen": b.name})
    monkeypatch.setattr("tasks.make.make_env", lambda *a, **k: pytest.fail("--speed-only built a world"))
    out = tmp_path / "r.json"
    assert main(["bench", "relevancy", "--speed-only", "--threads", "2", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["speed_only"] and res["backend_seen"] == "learned" and res["ms_per_view"] == 1.0
    assert res["weights_used"]["relevancy"]["sha256"]


@pytest.mark.parametrize("weights,words", [
    (["one.pt"], "at least two"),
    (["missing_a.pt", "missing_b.pt"], "not found"),
])
def test_train_average_bad_weights(capsys, tmp_path, weights, words):
    _refused(capsys, tmp_path, ["train", "average", "--weights", *[str(tmp_path / w) for w in weights],
                                "--out", str(tmp_path / "soup.pt")], words)


def test_huge_test_size(capsys, tmp_path):
    err = _refused(capsys, tmp_path, ["eval", "search", "--test-size", str(10**12), "--quiet",
                                      "--json", str(tmp_path / "s.json")], "--test-size", "too large", "at most")
    assert "MemoryError" not in err
    _refused(capsys, tmp_path, ["eval", "search", "--test-size", "0", "--quiet"], "--test-size must be at least 1")


def test_bad_choice_is_one_line(capsys, tmp_path):
    _refused(capsys, tmp_path, ["find", "keys", "--noise", "loud"], "--noise", "invalid choice")
    _refused(capsys, tmp_path, ["find", "keys", "--relevancy", "nope"], "--relevancy", "unknown relevancy backend 'nope'")


# ------------------------------------------------------------------ old spellings
@pytest.mark.parametrize("argv,field,value", [
    (["bench", "open", "--seeds", "3", "--first-seed", "100"], "layouts", [100, 101, 102]),
    (["bench", "localize", "--seeds", "2"], "layouts", [0, 1]),
    (["dataset", "views", "--scenes", "2", "--out", "x"], "layouts", [1000, 1001]),
    (["bench", "relevancy", "--backend", "groundtruth"], "relevancy", "groundtruth"),
    (["bench", "relevancy", "--objects", "2"], "objects_per_layout", 2),
    (["bench", "localize", "--objects-per-seed", "5"], "objects_per_layout", 5),
    (["bench", "sim", "--seed", "4"], "layout_seed", 4),
    (["explore", "--memory", "m.sqlite", "--first-seed", "7"], "seed", 7),
    (["dataset", "episodes", "--out", "x", "--first-seed", "7"], "seed", 7),
    (["eval", "closed-loop", "--first-seed", "7"], "seed", 7),
    (["eval", "closed-loop", "--query", "keys"], "_old_query", "keys"),
    (["perceive", "--query", "apple", "--episode-seed", "3"], "_old_episode_seed", 3),
    (["eval", "search", "--habit", "h.json"], "point_habit", "h.json"),
])
def test_old_spelling_still_works_with_one_warning(capsys, argv, field, value):
    from scripts.options import layouts_from_args

    args = build_parser().parse_args(argv)
    got = layouts_from_args(args) if field == "layouts" else getattr(args, field)
    assert got == value
    err = capsys.readouterr().err.strip().splitlines()
    assert err and all(line.startswith("hideseek: warning:") and "is deprecated; use --" in line for line in err), err
    assert len(err) == (2 if "--first-seed" in argv and "--seeds" in argv else 1)  # one line per old flag


def test_old_spelling_runs_a_command(capsys, tmp_path):
    """Through main: the old --first-seed of explore is taken (warned), and the command goes on to
    its own checks (here --days 0, refused)."""
    assert main(["explore", "--memory", str(tmp_path / "m.sqlite"), "--first-seed", "5", "--days", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0] == "hideseek: warning: --first-seed is deprecated; use --seed"
    assert "--days must be at least 1" in err[1]


def test_new_and_old_layout_flags_together_are_refused(capsys, tmp_path):
    _refused(capsys, tmp_path, ["bench", "open", "--layouts", "1-2", "--seeds", "2"], "not both")


def test_seed_is_the_episode_where_it_was_the_kitchen(capsys):
    """scene, sweep and perceive: --seed alone meant the kitchen too; it is the episode now, and
    a note says where the kitchen went."""
    from scripts.options import kitchen_and_episode

    args = build_parser().parse_args(["scene", "--seed", "3"])
    assert kitchen_and_episode(args) == (0, 3)
    assert "--layout-seed" in capsys.readouterr().err
    args = build_parser().parse_args(["sweep", "--layout-seed", "2", "--seed", "3"])
    assert kitchen_and_episode(args) == (2, 3)
    assert capsys.readouterr().err == ""


def test_help_shows_defaults_and_exit_codes(capsys):
    assert main(["bench", "localize", "--help"]) == 0
    out = capsys.readouterr().out
    assert "(default: 0-19)" in out and "(default: 0.5)" in out and "clip, groundtruth, learned" in out
    assert main(["--help"]) == 0
    assert "130 interrupted" in capsys.readouterr().out


# ------------------------------------------------------------------ interruption
def test_ctrl_c_writes_what_is_done_and_exits_130(capsys, tmp_path, monkeypatch):
    """eval search is cut after its first training size: the JSON holds that size's rows and
    "interrupted": true; the exit status is 130."""
    import policies.evaluation.search_run as se

    real, calls = se.run_sweep, []

    def cut(*a, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*a, **kw)

    monkeypatch.setattr(se, "run_sweep", cut)
    out = tmp_path / "search.json"
    assert main(["eval", "search", "--sizes", "1,5", "--repeats", "2", "--test-size", "500", "--quiet",
                 "--json", str(out)]) == 130
    part = json.loads(out.read_text())
    assert part["interrupted"] is True
    assert {r["train_size"] for r in part["results"]} == {1}
    assert "interrupted" in capsys.readouterr().err


def test_find_takes_the_query_either_way(capsys, tmp_path):
    _refused(capsys, tmp_path, ["find", "--query", "unicorn"], "unknown object 'unicorn'")
    _refused(capsys, tmp_path, ["find"], "give the query once")
    _refused(capsys, tmp_path, ["find", "keys", "--query", "keys"], "give the query once")


def test_interrupted_closed_loop_keeps_the_finished_episodes(tmp_path):
    """eval closed-loop cut short: the partial summary holds the episodes in episodes.jsonl (a line
    cut by the interruption is skipped) and says how to resume."""
    from policies.evaluation.runner import partial_summary
    from scripts.cmd_eval_closed_loop import suite_from_args

    suite = suite_from_args(build_parser().parse_args(["eval", "closed-loop", "--layouts", "100", "--json", "x.json"]))
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    rec = {"layout": 100, "query": "keys", "seed": 0, "policy": "random", "found": True, "correct": True}
    (run_dir / "episodes.jsonl").write_text(json.dumps(rec) + "\n" + '{"layout": 100, "que')
    out = partial_summary(suite, run_dir, 1.0, 1)
    assert out["episodes"] == [rec] and "run the same command again" in out["resume"]


def test_policies_on_a_suite_keep_only_the_pairs_they_run(capsys):
    """--policies over a shipped suite with pairs: the pairs of the policies run stay, the others go
    with a line saying so (not a refusal of the suite's own pairs)."""
    from scripts.cmd_eval_closed_loop import suite_from_args

    def suite(*flags):
        return suite_from_args(build_parser().parse_args(["eval", "closed-loop", "--suite", "hideseek-world", *flags]))

    assert suite().pairs == [["bayes", "random"], ["bayes", "oracle"]]
    assert suite("--policies", "bayes,random").pairs == [["bayes", "random"]]
    assert "bayes vs oracle" in capsys.readouterr().err
    assert suite("--policies", "bayes").pairs == [] and suite("--policies", "bayes").policies == ["bayes"]


# ------------------------------------------------------------------ refusal or crash
def test_a_bug_is_a_crash_with_its_traceback_not_bad_input(capsys, tmp_path, monkeypatch):
    """A KeyError deep in a command (a bug, not the user's input) exits 1 with its traceback and a
    line naming where the partial results are; it is never "hideseek: error:" with exit 2."""
    import policies.evaluation.prior_eval as prior_eval

    def broken(*a, **kw):
        raise KeyError("drawer_7")

    monkeypatch.setattr(prior_eval, "evaluate_prior", broken)
    out = tmp_path / "prior.json"
    assert main(["eval", "prior", "--layouts", "100", "--json", str(out)]) == 1
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "KeyError: 'drawer_7'" in err
    assert f"partial results, if any: --json {out}" in err
    assert "hideseek: error:" not in err


def test_a_refusal_is_one_line_and_exit_2(capsys, tmp_path):
    err = _refused(capsys, tmp_path, ["eval", "prior", "--layouts", "9-3"], "--layouts", "runs backwards")
    assert "Traceback" not in err


def test_verify_and_loop_flags_of_one_backend_or_physics_are_checked(capsys, tmp_path):
    _refused(capsys, tmp_path, ["bench", "verify", "--relevancy", "groundtruth", "--calibrate", "x.pt"],
             "--calibrate", "learned and pretrained backends only")
    _refused(capsys, tmp_path, ["bench", "verify", "--weights", str(tmp_path / "none.pt")], "--weights", "no weights file")
    _refused(capsys, tmp_path, ["bench", "loop", "--solver-iterations", "0"], "--solver-iterations", "at least 1")


def test_a_run_is_resumed_only_with_the_weights_it_began_with(tmp_path, monkeypatch):
    """The run folder keeps the weights its backend loaded (weights.json): resuming with other
    learned weights is refused; a cluster's workers are told the weights as absolute paths."""
    from perception.relevancy.learned import WEIGHTS_ENV, RelevancyNet, load_weights, save_weights
    from policies.evaluation.runner import check_run_dir, prepare_run_dir, weights_env
    from scripts.cmd_eval_closed_loop import suite_from_args

    suite = suite_from_args(build_parser().parse_args(["eval", "closed-loop", "--layouts", "3", "--run-dir", "x"]))
    run_dir = tmp_path / "run"
    prepare_run_dir(run_dir, suite)  # the shipped weights
    check_run_dir(run_dir, suite)
    _, cache, meta = load_weights()
    other = save_weights(tmp_path / "other.pt", RelevancyNet(), cache, meta)  # a network of its own
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv(WEIGHTS_ENV, "other.pt")
    with pytest.raises(ValueError, match="other weights"):
        check_run_dir(run_dir, suite)
    assert weights_env() == {WEIGHTS_ENV: str(other)}


def test_demo_takes_a_request_like_find(capsys, tmp_path):
    """The query clean-up is perception.query's: `demo --query "find the unicorn"` is refused for the
    unicorn, as `find "find the unicorn"` is, not for an object called "find the unicorn"."""
    for argv in (["demo", "--query", "find the unicorn", "--out", str(tmp_path / "d")],
                 ["find", "find the unicorn"]):
        _refused(capsys, tmp_path, argv, "unknown object 'unicorn'")


def test_the_demo_sweeps_where_the_habit_keeps_the_object():
    """The demo's default sweep: a kitchen's keys in their four drawers, in the layout's order (what
    `make demo` always swept); a home's, the places of the home habit this home has; and a home's ids
    in --receptacles."""
    from scripts.cmd_demo import habit_places
    from scripts.options import habit_from_args
    from tasks.scenes import scene_receptacles

    kitchen = habit_from_args(None, 0)
    assert habit_places(kitchen, "keys in a drawer", 0, "kitchen") == ["drawer_0", "drawer_1", "drawer_2", "drawer_3"]
    home = habit_from_args(None, 100, "home")
    places = habit_places(home, "keys", 100, "home")
    ids = [r.id for r in scene_receptacles("home", 100)]
    assert places and set(places) <= set(ids) and places == [i for i in ids if i in places]
    assert set(places) <= set(home.distribution("keys"))  # rooms home 100 lacks are not swept


def test_closed_loop_into_another_suites_run_dir(capsys, tmp_path):
    """A run folder that holds another suite is refused up front (one line), not mid-run."""
    from policies.evaluation.runner import prepare_run_dir
    from scripts.cmd_eval_closed_loop import suite_from_args

    run_dir = tmp_path / "run"
    other = suite_from_args(build_parser().parse_args(["eval", "closed-loop", "--layouts", "101", "--run-dir", "x"]))
    prepare_run_dir(run_dir, other)
    _refused(capsys, tmp_path, ["eval", "closed-loop", "--layouts", "100", "--workers", "1", "--run-dir", str(run_dir)],
             "--run-dir", "another suite")


def test_datasets_resuming_a_run_made_with_other_flags_are_refused(capsys, tmp_path):
    import json

    views = tmp_path / "views"
    (views / "views.h5.parts").mkdir(parents=True)
    (views / "views.h5.parts" / "config.json").write_text(json.dumps({"scenes": 1, "views": 99}))
    _refused(capsys, tmp_path, ["dataset", "views", "--layouts", "1000", "--views", "2", "--workers", "1",
                                "--out", str(views)], "--out", "other settings")
    eps = tmp_path / "eps"
    (eps / "parts").mkdir(parents=True)
    (eps / "parts" / "config.json").write_text(json.dumps({"episodes": 7}))
    _refused(capsys, tmp_path, ["dataset", "episodes", "--episodes", "1", "--workers", "1", "--out", str(eps)],
             "--out", "other settings")


@pytest.mark.parametrize("argv, words", [
    (["scene", "--clutter", "2"], ["--clutter needs --world new"]),
    (["bench", "open", "--instances", "heldout"], ["--instances needs --world new"]),
    (["habit", "check", "--world", "new", "--clutter", "9"], ["clutter must be an integer 0..6"]),
    (["scene", "--world", "new", "--sheet", "x.png"], ["--sheet and --layouts go together"]),
    (["bench", "relevancy", "--axes"], ["--axes", "add --world new"]),
    (["bench", "relevancy", "--axes", "--world", "new", "--styles", "train"], ["--axes chooses", "--styles"]),
])
def test_bad_world_flags(capsys, tmp_path, argv, words):
    _refused(capsys, tmp_path, argv, *words)


def test_bench_open_does_not_resume_another_worlds_trials(capsys, tmp_path):
    (tmp_path / "open.jsonl").write_text(json.dumps({"layout_seed": 0, "joint": "drawer_0", "world": {
        "name": "classic", "instances": "train", "styles": "train", "clutter": 0}}) + "\n")
    _refused(capsys, tmp_path, ["bench", "open", "--layouts", "0", "--world", "new",
                                "--json", str(tmp_path / "open.json")], "another world")


def test_bench_open_does_not_resume_another_scenes_trials(capsys, tmp_path):
    (tmp_path / "open.jsonl").write_text(json.dumps({"layout_seed": 100, "joint": "drawer_0"}) + "\n")  # a kitchen's
    _refused(capsys, tmp_path, ["bench", "open", "--layouts", "100", "--scene", "home",
                                "--json", str(tmp_path / "open.json")], "made in a kitchen, not a home")


@pytest.mark.parametrize("argv, words", [
    (["bench", "sim", "--world", "new"], ["go with --worlds"]),
    (["bench", "sim", "--layouts", "3-4"], ["go with --worlds"]),
    (["bench", "sim", "--worlds", "--world", "classic"], ["leave out --world classic"]),
    (["bench", "sim", "--worlds", "--scene", "home"], ["leave out --scene home"]),
])
def test_bench_sim_world_flags(capsys, tmp_path, argv, words):
    _refused(capsys, tmp_path, argv, *words)


def test_bench_verify_names_the_objects_it_can_never_accept():
    from scripts.cmd_bench_verify import never_accepted

    assert never_accepted({"wallet": 1.0, "apple": 0.86, "potato": 1.2, "fork": 0.999}) == ["potato", "wallet"]
    assert never_accepted({"apple": 0.5}) == []


def test_enrollment_flags_are_checked_before_any_kitchen(capsys, tmp_path):
    mem = str(tmp_path / "k.sqlite")
    _refused(capsys, tmp_path, ["enroll", "--memory", mem], "--world new")
    _refused(capsys, tmp_path, ["enroll", "--memory", mem, "--world", "new", "--views", "0"], "--views")
    _refused(capsys, tmp_path, ["enroll", "--memory", mem, "--world", "new", "--objects", "keys,unicorn"],
             "--objects", "unicorn")
    _refused(capsys, tmp_path, ["enroll", "--memory", mem, "--object", "keys", "--image", "a.png"], "--mask")
    _refused(capsys, tmp_path, ["enroll", "--memory", mem, "--object", "keys", "--image", "a.png", "--mask", "b.png"],
             "--image")
    _refused(capsys, tmp_path, ["find", "find the keys", "--enroll", "2"], "--enroll", "--world new")
    _refused(capsys, tmp_path, ["find", "find the keys", "--enroll", "-1", "--world", "new"], "--enroll", "at least 0")
    _refused(capsys, tmp_path, ["find", "find the keys", "--enroll", "2", "--world", "new", "--relevancy", "groundtruth"],
             "--enroll", "pretrained")
    _refused(capsys, tmp_path, ["train", "fusion", "--weights", str(tmp_path / "no.pt"), "--data", str(tmp_path / "no.h5"),
                                "--out", str(tmp_path / "o.pt")], "--data")
    _refused(capsys, tmp_path, ["train", "fusion", "--weights", "w.pt", "--data", "d.h5", "--out", "o.pt",
                                "--kitchens", "0"], "--kitchens")


def test_dataset_episodes_takes_a_home(capsys, tmp_path):
    """--scene home: the home's receptacle ids (named by room), and a kitchen's cut-short parts are not
    resumed as a home's."""
    _refused(capsys, tmp_path, ["dataset", "episodes", "--scene", "home", "--layout-seed", "100",
                                "--receptacles", "drawer_0", "--out", str(tmp_path / "h")],
             "--receptacles: this home has no drawer_0", "living_room_")
    from policies.datasets.episodes import run_config
    from scripts.options import habit_from_args

    eps = tmp_path / "eps"
    (eps / "parts").mkdir(parents=True)
    kitchen = run_config(1, 100, habit_from_args(None, 100), 0, None, 320, 240, False)
    (eps / "parts" / "config.json").write_text(json.dumps(kitchen))
    assert "scene" not in kitchen  # a kitchen's runs are as before
    _refused(capsys, tmp_path, ["dataset", "episodes", "--scene", "home", "--layout-seed", "100", "--workers", "1",
                                "--no-trajectory", "--out", str(eps)], "--out", "other settings")


def test_dataset_views_takes_a_home(capsys, tmp_path):
    """--scene home: a kitchen's cut-short parts are not resumed as a home's, and a kitchen's settings
    are as before (no "scene" key)."""
    from policies.datasets.views import output_paths, run_config
    from tasks.world import CLASSIC

    kitchen = run_config(2, 3, 1000, 320, 240, 0, CLASSIC)
    assert "scene" not in kitchen and run_config(2, 3, 1000, 320, 240, 0, CLASSIC, "home")["scene"] == "home"
    parts = output_paths(tmp_path / "v")[1]
    parts.mkdir(parents=True)
    (parts / "config.json").write_text(json.dumps(kitchen))
    _refused(capsys, tmp_path, ["dataset", "views", "--scene", "home", "--layouts", "1000-1001", "--views", "3",
                                "--workers", "1", "--out", str(tmp_path / "v")], "--out", "other settings")


@pytest.mark.parametrize("argv, words", [
    (["perceive", "--scene", "home", "--layout-seed", "100", "--query", "keys in the garage"],
     ["reference 'garage' names no receptacle or room of this home", "living_room"]),
    (["perceive", "--scene", "home", "--layout-seed", "100", "--query", "keys", "--place", "keys=drawer_0"],
     ["--place: this home has no drawer_0"]),
])
def test_perceive_checks_a_homes_query_and_places(capsys, tmp_path, argv, words):
    _refused(capsys, tmp_path, argv, *words)
