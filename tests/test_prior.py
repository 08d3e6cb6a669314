"""The language prior for cold start: MiniLM kind scores, the spread over receptacles, the mixing
with memory by evidence, the prior option end to end, and `eval prior` (exact, no simulator)."""
import itertools
import json

import numpy as np
import pytest

from memory.boxes import Box
from memory.recall import belief_for, mix_prior
from memory.store import ObservationStore

BOXES = [Box(f"drawer_{i}", [0.6 * i, 0, 0.5], [0.2, 0.25, 0.08], kind="drawer") for i in range(4)] + [
    Box("cabinet_0", [3, 0, 0.4], [0.25, 0.3, 0.3], kind="cabinet"),
    Box("fridge_shelf_0", [4, 0, 0.8], [0.25, 0.3, 0.15], kind="fridge"),
    Box("fridge_shelf_1", [4, 0, 1.2], [0.25, 0.3, 0.15], kind="fridge"),
    Box("countertop_0", [1, 1, 0.95], [0.3, 0.8, 0.1], kind="surface"),
    Box("shelf_0", [2, 2, 1.5], [0.15, 0.5, 0.1], kind="surface"),
    Box("table_0", [2, -2, 0.8], [0.4, 0.4, 0.1], kind="surface")]


@pytest.fixture(scope="module")
def kinds():
    """Kind probabilities of a few phrases with the real MiniLM (loaded once, ~6 s)."""
    from perception.text import kind_prior

    return {w: kind_prior(w) for w in ("keys", "milk", "fork", "sponge")}


def test_keys_rank_a_drawer_above_the_fridge_and_milk_ranks_the_fridge_first(kinds):
    assert kinds["keys"]["drawer"] > kinds["keys"]["fridge"]
    assert max(kinds["milk"], key=kinds["milk"].get) == "fridge"
    assert all(np.isclose(sum(p.values()), 1) for p in kinds.values())


def test_language_prior_spreads_a_kind_over_its_receptacles(kinds):
    from perception.text import embed, language_prior, receptacle_kind

    p = language_prior("keys", BOXES)
    assert np.isclose(p.sum(), 1) and np.allclose(p[:4], p[0])  # four drawers share the drawer kind
    assert p[0] == pytest.approx(kinds["keys"]["drawer"] / 4)
    assert [receptacle_kind(b) for b in BOXES[-3:]] == ["countertop", "shelf", "table"]
    e = embed(["keys", "keys"])
    assert e.shape == (2, 384) and e.dtype == np.float32 and np.allclose(np.linalg.norm(e, axis=1), 1, atol=1e-5)
    with pytest.raises(ValueError, match="no description"):
        receptacle_kind(Box("garage_0", [0, 0, 0], [1, 1, 1]))


def test_mixing_weights_go_to_the_memory_as_evidence_grows(tmp_path):
    pm, pp = np.array([0.9, 0.05, 0.05]), np.array([0.1, 0.1, 0.8])
    assert np.allclose(mix_prior(pm, pp, 0), pp)
    assert np.allclose(mix_prior(pm, pp, 2, strength=2), 0.5 * pm + 0.5 * pp)
    gaps = [np.abs(mix_prior(pm, pp, n) - pm).sum() for n in (0, 1, 3, 10, 100)]
    assert all(a > b for a, b in zip(gaps, gaps[1:])) and gaps[-1] < 0.05
    prior = np.full(len(BOXES), 0.01)
    prior[5] = 1.0  # "the fridge", say
    shares = []
    with ObservationStore(tmp_path / "m.sqlite") as store:
        b, ev = belief_for(store, "keys", BOXES, now=0, prior=prior)
        assert b.most_likely() == "fridge_shelf_0" and ev.prior_share == 1.0  # cold start: the prior alone
        for day in range(6):
            store.add_observation("keys", BOXES[1].center, receptacle_id="drawer_1", time=day)
            b, ev = belief_for(store, "keys", BOXES, now=day + 1, half_life=None, prior=prior)
            shares.append(ev.prior_share)
        assert shares == pytest.approx([2 / (n + 2) for n in range(1, 7)])
        assert b.most_likely() == "drawer_1"


def test_the_prior_option_reaches_the_agent_and_the_suite(kinds):
    from policies.evaluation.suite import Suite
    from policies.robot.agent import AgentConfig, belief_from_memory

    uniform, n = belief_from_memory(None, "milk", BOXES)
    semantic, _ = belief_from_memory(None, "milk", BOXES, AgentConfig(prior="semantic"))
    assert n.sightings == 0 and np.allclose(uniform.p, 1 / len(BOXES))
    assert semantic.most_likely().startswith("fridge")
    with pytest.raises(ValueError, match="unknown prior"):
        AgentConfig(prior="psychic")
    s = Suite(layouts="100", objects="keys", prior="semantic")
    assert s.to_json()["prior"] == "semantic" and Suite(layouts="100", objects="keys").prior == "uniform"
    with pytest.raises(ValueError, match="unknown prior"):
        Suite(layouts="100", objects="keys", prior="psychic")


def test_expected_opened_is_the_mean_over_random_tie_orders():
    from policies.evaluation.prior_eval import expected_opened

    # two drawers, a fridge door with two shelves, a surface; ties among the first four
    stops, opened = [[0], [1], [2, 3], [4]], [True, True, True, False]
    belief, truth = [0.2, 0.2, 0.2, 0.2, 0.1], [0.1, 0.3, 0.0, 0.4, 0.2]
    stop_of = {r: k for k, s in enumerate(stops) for r in s}
    brute = []
    for perm in itertools.permutations(range(4)):  # every order of the tied four, then the surface
        seen, n, cost = set(), 0, np.zeros(5)
        for r in list(perm) + [4]:
            k = stop_of[r]
            if k in seen:
                continue
            seen.add(k)
            n += opened[k]
            for x in stops[k]:
                cost[x] = n
        brute.append(float(np.dot(truth, cost)))
    assert expected_opened(belief, truth, stops, opened) == pytest.approx(np.mean(brute))
    # fridge (shelf 3, shelf 2 with it), drawer 1, the surface (nothing to open), drawer 0
    assert expected_opened([0.1, 0.3, 0.0, 0.4, 0.2], truth, stops, opened) == pytest.approx(
        0.4 * 1 + 0.3 * 2 + 0.2 * 2 + 0.1 * 3)


def test_eval_prior_on_one_layout_runs_and_has_the_keys(kinds, tmp_path, capsys):
    from policies.evaluation.prior_eval import kitchen
    from scripts.cli import main

    out = tmp_path / "prior.json"
    table = tmp_path / "prior.md"
    assert main(["eval", "prior", "--layouts", "100", "--json", str(out), "--table", str(table)]) == 0
    s = json.loads(out.read_text())
    assert s["layouts"] == [100] and len(s["objects"]) == 13
    doors_and_drawers = sum(kitchen(100)[2])
    for name, row in s["objects"].items():
        assert {"uniform", "semantic", "oracle", "gap_closed"} <= set(row)
        assert all(0 <= row[p] <= doors_and_drawers for p in ("uniform", "semantic", "oracle")), name
    assert isinstance(s["gap_closed"], float)
    assert set(s["unseen_objects"]) == {"milk", "spoon", "cereal box"}
    assert "| keys |" in table.read_text()
