"""Plug-ins and the literature's baselines: specs resolve (module:Class, file.py:Class, entry points)
or fail in one line; last-seen, counts and semantic search by the belief they make from memory; the
examples run through `eval closed-loop` with two Ray workers."""
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from memory.belief import Belief
from memory.boxes import Box
from perception.plugins import PluginError
from perception.relevancy import calibration, factory, get_backend
from policies.robot.search import SearchContext, SearchPolicy, check_policy_names, make_policy, policy_class

ROOT = Path(__file__).resolve().parents[1]
BOXES = (Box("drawer_0", [0, 0, 0.5], [0.2, 0.25, 0.08], kind="drawer"),
         Box("drawer_1", [3, 0, 0.5], [0.2, 0.25, 0.08], kind="drawer"),
         Box("fridge_shelf_0", [4, 0, 0.8], [0.25, 0.3, 0.15], kind="fridge"),
         Box("countertop_0", [1, 1, 0.95], [0.3, 0.8, 0.1], kind="surface"))
IDS = [b.id for b in BOXES]


@pytest.fixture
def at_root(monkeypatch):
    monkeypatch.chdir(ROOT)


def test_a_policy_spec_names_a_class_by_module_or_by_file(at_root):
    by_module = policy_class("examples.nearest_likely:NearestLikely")
    by_file = policy_class("examples/nearest_likely.py:NearestLikely")
    assert issubclass(by_module, SearchPolicy) and by_module.name == by_file.name == "nearest-likely"
    assert policy_class("examples/nearest_likely.py:NearestLikely") is by_file  # one module per file
    assert check_policy_names(["bayes", "examples.nearest_likely:NearestLikely"])[1].endswith("NearestLikely")


@pytest.mark.parametrize("spec,words", [
    ("examples.nope:X", "importing examples.nope failed: ModuleNotFoundError"),
    ("examples.nearest_likely:Nope", "examples.nearest_likely has no 'Nope'"),
    ("nowhere.py:X", "no file nowhere.py"),
    ("examples.blurred_groundtruth:BlurredGroundTruth", "not a subclass of policies.robot.search.SearchPolicy"),
    (":X", "module:Class"),
    ("greedy", "unknown search policy 'greedy'; choose from random"),
])
def test_bad_policy_specs_say_why_in_one_line(at_root, spec, words):
    with pytest.raises(PluginError, match=None) as err:
        policy_class(spec)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_a_backend_spec_builds_and_borrows_thresholds(at_root):
    b = get_backend("examples.blurred_groundtruth:BlurredGroundTruth", sigma=1.5)
    assert b.name == "blurred-groundtruth" and b.sigma == 1.5
    assert calibration(b) == calibration("examples.blurred_groundtruth:BlurredGroundTruth") == "groundtruth"
    assert calibration("learned") == "learned"
    with pytest.raises(PluginError, match="has no 'Nope'"):
        factory("examples.blurred_groundtruth:Nope")
    with pytest.raises(PluginError, match="is module, not a class or factory"):
        get_backend("examples.nearest_likely:np")
    with pytest.raises(PluginError, match="built a OrderedDict, which lacks a `name`"):
        get_backend("collections:OrderedDict")


def test_installed_packages_register_names_through_entry_points(tmp_path, monkeypatch):
    """A distribution on the path with entry points in both groups: its names resolve like built-ins."""
    pkg = tmp_path / "mine"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(
        "from policies.robot.search import GMMMapPolicy\n"
        "class Mode(GMMMapPolicy):\n    name = 'mode'\n"
        "class Zero:\n    name = 'zero'\n"
        "    def relevancy(self, rgb, phrases, view=None):\n"
        "        import numpy as np\n        return np.zeros((len(phrases),) + rgb.shape[:2], np.float32)\n")
    info = tmp_path / "mine-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: mine\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[hideseek.policies]\nmode = mine:Mode\n\n"
                                           "[hideseek.relevancy]\nzero = mine:Zero\nbroken = mine:Missing\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    from perception.relevancy import available

    assert policy_class("mode").name == "mode"
    assert {"zero", "broken"} <= set(available())
    assert get_backend("zero").relevancy(np.zeros((4, 5, 3), np.uint8), ["keys"]).shape == (1, 4, 5)
    with pytest.raises(PluginError, match="entry point mine:Missing"):
        factory("broken")


def _context(history, target="keys"):
    return SearchContext(target, BOXES, Belief.uniform(IDS), tuple(history))


def test_last_seen_goes_to_the_newest_sighting_then_by_the_prior():
    ctx = _context(["drawer_1", "drawer_1", "countertop_0"])
    pol = make_policy("last-seen", BOXES)
    b = pol.initial_belief(ctx)
    assert b.most_likely() == "countertop_0"
    # the rest in the language prior's order: for keys a drawer before the fridge
    rest, prior = [i for i in IDS if i != "countertop_0"], dict(zip(IDS, ctx.prior))
    assert sorted(rest, key=b.__getitem__) == sorted(rest, key=prior.get)
    assert make_policy("last-seen", BOXES).initial_belief(_context([])).p == pytest.approx(ctx.prior / ctx.prior.sum())


def test_counts_orders_by_frequency_and_semantic_by_the_prior_alone():
    ctx = _context(["drawer_1", "fridge_shelf_0", "drawer_1", None])
    counts = make_policy("counts", BOXES)
    b = counts.initial_belief(ctx)
    assert b.as_dict() == pytest.approx({"drawer_0": 0, "drawer_1": 2 / 3, "fridge_shelf_0": 1 / 3, "countertop_0": 0})
    order = [IDS[i] for i in counts.plan(b, (0, 0, 0.8))[0]]
    # never seen: the nearest first, from where the last search left the robot (the fridge)
    assert order == ["drawer_1", "fridge_shelf_0", "countertop_0", "drawer_0"]
    assert counts.initial_belief(_context([])).p == pytest.approx(np.full(4, 0.25))
    sem = make_policy("semantic", BOXES).initial_belief(_context(["countertop_0"] * 5, target="milk"))
    assert sem.most_likely() == "fridge_shelf_0"  # the memory is not read
    assert make_policy("bayes", BOXES).initial_belief(ctx) is ctx.memory  # the GMM policies keep the memory's


def test_a_bad_plugin_is_refused_before_the_simulator(at_root, capsys, tmp_path):
    from scripts.cli import main

    run = ["eval", "closed-loop", "--layouts", "100", "--objects", "keys", "--workers", "1",
           "--run-dir", str(tmp_path / "r")]
    assert main(run + ["--policies", "bayes,examples.nearest_likely:Nope"]) == 2
    assert "has no 'Nope'" in capsys.readouterr().err
    assert main(run + ["--relevancy", "examples/none.py:Backend"]) == 2
    assert "--relevancy: relevancy backend 'examples/none.py:Backend': no file" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


@pytest.mark.sim
def test_the_examples_run_through_eval_closed_loop_on_two_workers(at_root, tmp_path):
    """The specs travel to two Ray workers as strings and resolve there; one search each."""
    ray = pytest.importorskip("ray")
    from scripts.cli import main

    out = tmp_path / "summary.json"
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        code = main(["eval", "closed-loop", "--layouts", "100", "--objects", "keys", "--train-days", "0",
                     "--max-searches", "1", "--workers", "2", "--policies",
                     "examples.nearest_likely:NearestLikely,examples/nearest_likely.py:NearestLikely,last-seen",
                     "--relevancy", "examples.blurred_groundtruth:BlurredGroundTruth",
                     "--run-dir", str(tmp_path / "run"), "--json", str(out)])
    finally:
        ray.shutdown()
    assert code in (0, 1)  # 1: not found within one search, which the test does not care about
    summary = json.loads(out.read_text())
    assert summary["suite"]["relevancy"] == "examples.blurred_groundtruth:BlurredGroundTruth"
    records = [json.loads(line) for line in (tmp_path / "run" / "episodes.jsonl").read_text().splitlines()]
    assert sorted(r["policy"] for r in records) == sorted(summary["suite"]["policies"])
    assert all(r["searched"] == 1 and not r.get("skipped") for r in records)
    assert len({r["order"][0] for r in records if "nearest_likely" in r["policy"]}) == 1  # one class, two specs


def test_a_spec_becomes_a_file_name_where_the_demo_writes_one_per_policy():
    from policies.evaluation.demo import file_name

    assert file_name("examples/nearest_likely.py:NearestLikely") == "examples_nearest_likely.py_NearestLikely"
    assert file_name("bayes@forget") == "bayes@forget" and file_name("last-seen") == "last-seen"
