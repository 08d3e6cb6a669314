"""The procedural home (tasks/home.py), its receptacles, floor plan and habit, without the simulator."""
from __future__ import annotations

import json

import networkx as nx
import numpy as np
import pytest

from tasks.floorplan import FloorPlan
from tasks.habits import DEFAULT_HABIT, DEFAULT_HOME_HABIT, Cluster, Habit, effective_law, place_objects
from tasks.home import (FURNITURE, ROOM_KINDS, WALL, generate_home, home_receptacles, room_of, wall_strips,
                        _reachable_front)
from tasks.layout import generate_layout
from tasks.receptacles import layout_receptacles

SEEDS = list(range(0, 40)) + list(range(100, 116))


@pytest.fixture(scope="module")
def homes():
    return {s: generate_home(s) for s in SEEDS}


def test_rooms_kinds_and_the_kitchen_of_the_same_seed(homes):
    for seed, h in homes.items():
        kinds = [r.kind for r in h.rooms]
        assert 2 <= len(kinds) <= 5 and kinds[0] == "kitchen", (seed, kinds)
        assert len(set(kinds)) == len(kinds) and set(kinds) <= set(ROOM_KINDS)
        assert not {"entry", "hallway"} <= set(kinds)  # an entry or a hallway
        k = generate_layout(seed)
        assert h.kitchen.units == k.units and h.kitchen.surfaces == k.surfaces
        assert h.rooms[0].rect.size == pytest.approx(k.room)
    assert {len(h.rooms) for h in homes.values()} == {2, 3, 4, 5}


def test_rooms_apart_and_joined_by_doorways(homes):
    for seed, h in homes.items():
        rs = h.rooms
        for i, a in enumerate(rs):  # interiors at least a wall apart
            for b in rs[i + 1:]:
                assert not a.rect.overlaps(b.rect, WALL), (seed, a.name, b.name)
        g = nx.Graph()
        g.add_nodes_from(r.name for r in rs)
        for d in h.doorways:
            a, b = (h.room_named(n).rect for n in d.rooms)
            lo, hi = d.span()
            if d.along == "y":  # a west/east wall: the doorway between the two rooms, inside both sides' spans
                assert min(abs(a.x0 - b.x1), abs(b.x0 - a.x1)) == pytest.approx(WALL)
                assert max(a.y0, b.y0) + 0.79 <= lo and hi <= min(a.y1, b.y1) - 0.79
            else:
                assert min(abs(a.y0 - b.y1), abs(b.y0 - a.y1)) == pytest.approx(WALL)
                assert max(a.x0, b.x0) + 0.79 <= lo and hi <= min(a.x1, b.x1) - 0.79
            g.add_edge(*d.rooms)
        assert nx.is_connected(g) and g.number_of_edges() == len(rs) - 1, seed  # a tree of rooms


def test_walls_open_only_at_doorways(homes):
    for seed, h in homes.items():
        strips = wall_strips(h)
        for d in h.doorways:
            assert not any(s.overlaps(d.gap()) for _, s in strips), (seed, d)
        for room in h.rooms:  # the rest of each side is wall: its length less its doorways'
            mine = [s for n, s in strips if n == room.name]
            sx, sy = room.rect.size
            total = sum(max(s.size) for s in mine)
            doors = sum(d.width for d in h.doorways if room.name in d.rooms)
            assert total == pytest.approx(2 * (sx + sy) + 4 * WALL - doors, abs=1e-6), (seed, room.name)


def test_furniture_in_its_room_apart_and_every_front_reachable(homes):
    for seed, h in homes.items():
        recs = home_receptacles(h)
        plan = FloorPlan.from_home(h)
        reach = plan.reachable_from(h.kitchen_door_side())
        for r in recs:
            assert _reachable_front(plan, reach, r), (seed, r.id)
        for room in h.rooms[1:]:
            feet = [c for c, uid in h.footprints() if uid.startswith(room.name + "_")]
            assert len(feet) == sum(p.count for p in FURNITURE[room.kind])
            for c in feet:
                assert room.rect.contains(c.min(0), 1e-6) and room.rect.contains(c.max(0), 1e-6)
            boxes = [(c.min(0), c.max(0)) for c in feet]
            for i, (lo, hi) in enumerate(boxes):
                for lo2, hi2 in boxes[i + 1:]:
                    assert not (np.all(lo < hi2 - 1e-6) and np.all(lo2 < hi - 1e-6)), (seed, room.name)
        # every doorway's gap is free floor: the robot drives through
        for d in h.doorways:
            assert plan.is_free(d.center), (seed, d)


def test_ids_named_by_room_unique_and_the_kitchen_as_it_is(homes):
    for seed, h in homes.items():
        recs = home_receptacles(h)
        ids = [r.id for r in recs]
        assert len(set(ids)) == len(ids)
        assert all(room_of(r.id) == r.room for r in recs)
        by_joint: dict = {}
        for r in recs:
            if r.joint:
                by_joint.setdefault(r.joint, set()).add(r.unit_id)
        assert all(len(u) == 1 for u in by_joint.values())  # a joint is one unit's (shelves behind a door share it)
        kitchen = layout_receptacles(generate_layout(seed))
        mine = [r for r in recs if r.room == "kitchen"]
        assert [r.id for r in mine] == [f"kitchen_{k.id}" for k in kitchen]
        for a, b in zip(mine, kitchen):
            assert np.allclose(a.box.center, b.box.center) and a.joint == (f"kitchen_{b.joint}" if b.joint else None)
        for room in h.rooms[1:]:
            there = [r for r in recs if r.room == room.name]
            assert any(r.articulated for r in there) and any(not r.articulated for r in there)
    h = homes[0]
    ids = [r.id for r in home_receptacles(h)]
    assert {"bedroom_nightstand_drawer_0", "bedroom_nightstand_top_0", "bedroom_wardrobe_0", "bedroom_wardrobe_1",
            "bedroom_bed_0", "study_desk_drawer_1", "living_room_tv_cabinet_1"} <= set(ids)
    assert {r.box.kind for r in home_receptacles(h) if r.room != "kitchen"} <= {"drawer", "cabinet", "table", "shelf",
                                                                                  "countertop"}


def test_same_seed_same_home():
    a, b, c = generate_home(7), generate_home(7), generate_home(8)
    assert a == b and a.plan_json() == b.plan_json()
    assert a.plan_json() != c.plan_json()
    json.dumps(a.plan_json())


def test_home_habit_drops_rooms_a_home_lacks_and_places_everything(homes):
    for seed, h in homes.items():
        recs = home_receptacles(h)
        law = effective_law(DEFAULT_HOME_HABIT, recs)
        rooms = {r.room for r in recs}
        for d in law.dropped:
            if d.reason.startswith("this home has no"):
                assert room_of(d.receptacle) not in rooms
        for name, cl in law.clusters.items():
            assert cl and all(room_of(c.receptacle) in rooms for c in cl), (seed, name)
        placed = place_objects(list(DEFAULT_HOME_HABIT.clusters), recs, np.random.default_rng(seed), habit=DEFAULT_HOME_HABIT)
        assert all(p.receptacle in {r.id for r in recs} for p in placed)
    # a home's habit places keys at the entry, the wallet in the hallway's drawer, the phone on the nightstand
    keys = {c.receptacle for c in DEFAULT_HOME_HABIT.clusters["keys"]}
    assert {"entry_console_0", "hallway_console_drawer_0", "bedroom_nightstand_top_0"} <= keys


def test_a_receptacle_no_room_explains_is_still_refused():
    recs = home_receptacles(generate_home(0))
    with pytest.raises(ValueError, match="bedroom_sofa_0"):  # a room it has, a piece it has not
        effective_law(Habit({"keys": [Cluster("bedroom_sofa_0", 1.0)]}), recs)
    with pytest.raises(ValueError, match="drawer_1"):  # the kitchen's habit names kitchen ids: refused in a home
        effective_law(DEFAULT_HABIT, recs)
    with pytest.raises(ValueError, match="entry_console_0"):  # and a home's habit in a kitchen
        effective_law(DEFAULT_HOME_HABIT, layout_receptacles(generate_layout(0)))


def test_every_receptacle_of_a_home_has_a_kind_the_language_prior_describes(homes):
    from perception.text import RECEPTACLE_DESCRIPTIONS, receptacle_kind

    for seed, h in homes.items():
        kinds = {r.id: receptacle_kind(r.box) for r in home_receptacles(h)}  # a ValueError names one without
        assert set(kinds.values()) <= set(RECEPTACLE_DESCRIPTIONS)
        for r in layout_receptacles(generate_layout(seed)):  # the kitchen's as the kitchen scene describes them
            assert kinds["kitchen_" + r.id] == receptacle_kind(r.box), (seed, r.id)
