"""A memory that forgets well (memory.recall): recency after a move, misses read back and fading,
the newest sighting winning a disagreement, and the static memory giving the belief it always gave."""
import numpy as np
import pytest

from memory.belief import Belief
from memory.boxes import Box
from memory.gmm import LocationGMM
from memory.recall import DEFAULT_NEWEST_FLOOR, belief_for, floor_mass
from memory.store import ObservationStore, clock

BOXES = [Box(f"drawer_{i}", [0.6 * i, 0.0, 0.5], [0.2, 0.25, 0.08], kind="drawer") for i in range(4)] + \
    [Box("fridge_shelf_0", [3.0, 1.0, 1.0], [0.25, 0.3, 0.15], kind="fridge")]


def _see(store, rid, days, label="keys"):
    """One sighting of `label` a day in receptacle `rid`, near its centre."""
    c = next(b for b in BOXES if b.id == rid).center
    rng = np.random.default_rng(len(days))
    for d in days:
        store.add_observation(label, c + rng.normal(0, 0.02, 3) * [1, 1, 0], receptacle_id=rid, time=float(d),
                              episode=f"day-{d}")


@pytest.fixture
def store(tmp_path):
    with ObservationStore(tmp_path / "m.sqlite") as s:
        yield s


def test_the_clock_is_days(store):
    assert store.next_day() == 0.0
    assert clock(3, 43200) == 3.5
    _see(store, "drawer_1", [0, 1, 2])
    store.add_miss("drawer_2", time=clock(2, 600), label="keys")
    assert store.next_day() == 3.0  # a new day starts after everything recorded


def test_recency_weights_shift_the_belief_to_the_new_place_after_a_move(store):
    _see(store, "drawer_1", range(8))  # kept in drawer 1 for eight days, then moved to drawer 3
    _see(store, "drawer_3", [8, 9, 10])
    static, ev0 = belief_for(store, "keys", BOXES, now=11, half_life=None)
    recent, ev = belief_for(store, "keys", BOXES, now=11, half_life=3.0, newest_floor=0.0)
    assert static.most_likely() == "drawer_1" and static["drawer_1"] > 0.6
    assert recent.most_likely() == "drawer_3" and recent["drawer_3"] > 0.5
    assert ev0.weight == 11 and ev.sightings == 11
    assert ev.weight == pytest.approx(sum(0.5 ** ((11 - d) / 3) for d in range(11)))


def test_misses_lower_a_receptacle_and_it_recovers_with_time(store):
    _see(store, "drawer_0", [0, 2])
    _see(store, "drawer_2", [1, 3])
    kw = dict(half_life=3.0, newest_floor=0.0)
    before, _ = belief_for(store, "keys", BOXES, now=5.2, **kw)
    store.add_miss("drawer_0", time=5.1, episode="find", label="keys")  # opened, keys not there
    store.add_miss("fridge_shelf_0", time=5.1, episode="find")  # found nothing at all: counts too
    after, ev = belief_for(store, "keys", BOXES, now=5.2, **kw)
    q = 0.95 * 0.5 ** (0.1 / 3)
    assert ev.miss_factor["drawer_0"] == pytest.approx(1 - q)
    assert np.allclose(after.p, before.copy().update_miss("drawer_0", q).update_miss("fridge_shelf_0", q).p)
    assert after["drawer_0"] < 0.15 * before["drawer_0"]
    assert after.most_likely() == "drawer_2"
    later, ev_late = belief_for(store, "keys", BOXES, now=30.0, **kw)  # the miss is old news
    assert ev_late.miss_factor["drawer_0"] > 0.99
    assert later["drawer_0"] == pytest.approx(before["drawer_0"], rel=0.02)
    static, ev_static = belief_for(store, "keys", BOXES, now=5.2, half_life=None)
    assert ev_static.miss_factor == {}  # a static memory does not read misses back
    _see(store, "drawer_0", [6])  # seen there again after the miss: the miss is stale
    _, ev_back = belief_for(store, "keys", BOXES, now=6.5, **kw)
    assert "drawer_0" not in ev_back.miss_factor


def test_the_newest_sighting_wins_a_disagreement(store):
    _see(store, "drawer_1", range(6))
    _see(store, "drawer_3", [6])
    slow = dict(now=6.5, half_life=30.0)  # forgetting so slow that recency alone keeps drawer 1
    without, _ = belief_for(store, "keys", BOXES, newest_floor=0.0, **slow)
    b, ev = belief_for(store, "keys", BOXES, **slow)
    assert without.most_likely() == "drawer_1"
    assert b.most_likely() == "drawer_3" and ev.newest == "drawer_3"
    assert ev.floor == pytest.approx(DEFAULT_NEWEST_FLOOR * 0.5 ** (0.5 / 30))
    assert b["drawer_3"] == pytest.approx(ev.floor)
    # the others keep their proportions, scaled into the rest
    assert b["drawer_1"] / b["drawer_0"] == pytest.approx(without["drawer_1"] / without["drawer_0"])
    _, ev_old = belief_for(store, "keys", BOXES, now=66.0, half_life=30.0)  # the floor fades too
    assert ev_old.floor == pytest.approx(DEFAULT_NEWEST_FLOOR / 4)


def test_a_floor_leaves_an_agreeing_memory_alone(store):
    _see(store, "drawer_1", range(5))
    with_floor, ev = belief_for(store, "keys", BOXES, now=5)
    without, _ = belief_for(store, "keys", BOXES, now=5, newest_floor=0.0)
    assert ev.newest == "drawer_1" and np.allclose(with_floor.p, without.p)
    assert np.allclose(floor_mass([0.2, 0.8], 1, 0.5), [0.2, 0.8])
    assert np.allclose(floor_mass([0.6, 0.3, 0.1], 2, 0.5), [0.5 * 2 / 3, 0.5 / 3, 0.5])


def test_a_static_memory_gives_todays_belief(store):
    _see(store, "drawer_1", range(4))
    _see(store, "drawer_2", [4, 5])
    store.add_observation("keys", [9.0, 9.0, 0.5], receptacle_id="garage_0", time=5.5)  # another kitchen's id
    store.add_miss("drawer_1", time=6.0, label="keys")
    b, ev = belief_for(store, "keys", BOXES, now=7, half_life=None, seed=3)
    # what policies.robot.agent.belief_from_memory computed before forgetting existed
    xyz, _, rids = store.positions("keys")
    rids = [r if r in {x.id for x in BOXES} else None for r in rids]
    gmm = LocationGMM(max_components=6, random_state=3).fit(xyz, receptacles=BOXES, receptacle_ids=rids)
    assert np.array_equal(b.p, Belief.from_gmm(gmm, BOXES, prior_weight=0.05, rng=3).p)
    assert ev.sightings == 7 and ev.newest is None and ev.floor == 0.0 and ev.prior_share == 0.0
    empty, ev_empty = belief_for(None, "keys", BOXES, now=7, half_life=None)
    assert np.allclose(empty.p, 0.2) and ev_empty.sightings == 0


def test_only_what_was_known_by_now_counts(store):
    _see(store, "drawer_1", [0, 1])
    _see(store, "drawer_3", [5])
    b, ev = belief_for(store, "keys", BOXES, now=2, half_life=3.0)
    assert ev.sightings == 2 and b.most_likely() == "drawer_1"
    with pytest.raises(ValueError, match="half_life"):
        belief_for(store, "keys", BOXES, now=2, half_life=0.0)


def _seen(store, rid, score, day, label="keys"):
    c = next(b for b in BOXES if b.id == rid).center
    store.add_observation(label, c, receptacle_id=rid, score=score, time=float(day), episode=f"d{day}")


def test_weak_sightings_are_rejected_and_doubtful_ones_weigh_less(store):
    for d in range(3):
        _seen(store, "drawer_1", 0.9, d)
        _seen(store, "drawer_3", 0.2, d)  # a look-alike, seen weakly every day
    both, ev = belief_for(store, "keys", BOXES, half_life=None)
    assert ev.rejected == 0 and ev.sightings == 6
    assert both["drawer_1"] > 1.5 * both["drawer_3"]  # weighed by score: 0.9 against 0.2
    strict, ev = belief_for(store, "keys", BOXES, half_life=None, min_score=0.5)
    assert ev.rejected == 3 and ev.sightings == 3
    assert strict["drawer_1"] > 0.8 and strict["drawer_3"] < 0.05
    _seen(store, "drawer_0", 0.9, 4, label="mug")
    assert belief_for(store, "mug", BOXES, half_life=None, min_score=0.95)[1].rejected == 1
