"""Layouts, receptacles, floor plans and objects: geometry only, no simulator (habits: test_habits.py)."""
import numpy as np
import pytest

from tasks.floorplan import FloorPlan
from tasks.habits import DEFAULT_HABIT
from tasks.layout import generate_layout
from tasks.objects import CATALOGUE, OBJECT_NAMES, get_spec
from tasks.receptacles import layout_receptacles, locate

SEEDS = range(12)


@pytest.mark.parametrize("seed", SEEDS)
def test_layout_has_every_kind_of_receptacle(seed):
    recs = layout_receptacles(generate_layout(seed))
    ids = [r.id for r in recs]
    assert len(recs) >= 8 and len(set(ids)) == len(ids)
    kinds = [r.kind for r in recs]
    assert kinds.count("drawer") >= 4 and kinds.count("fridge") >= 2 and kinds.count("cabinet") >= 2
    assert {"left", "right"} <= {r.hinge for r in recs if r.kind == "cabinet"}
    assert {"countertop_0", "shelf_0", "table_0"} <= set(ids)
    # every id the default habit names exists in every layout
    DEFAULT_HABIT.check(set(ids))
    for r in recs:
        if r.articulated:
            lo, hi = r.joint_range
            assert 0 == lo < hi and (hi <= 0.6 if r.joint_type == "prismatic" else hi <= 2.0)


@pytest.mark.parametrize("seed", SEEDS)
def test_layout_is_sensible(seed):
    layout = generate_layout(seed)
    lx, ly = layout.room
    prints = layout.footprints()
    for corners, uid in prints:
        assert np.all(np.abs(corners[:, 0]) <= lx / 2 + 1e-6) and np.all(np.abs(corners[:, 1]) <= ly / 2 + 1e-6), uid
    # footprints do not overlap (axis-aligned here since yaws are multiples of 90 degrees)
    for i, (a, ua) in enumerate(prints):
        for b, ub in prints[i + 1:]:
            overlap = np.minimum(a.max(0), b.max(0)) - np.maximum(a.min(0), b.min(0))
            assert np.any(overlap <= 1e-6), (ua, ub)
    # the robot can stand in front of every articulated receptacle
    plan = FloorPlan.from_layout(layout)
    for r in layout_receptacles(layout):
        if r.articulated:
            x, y, _ = r.standoff()
            assert plan.is_free((x, y)), (seed, r.id)


def test_layouts_differ_and_repeat():
    a, b, a2 = generate_layout(1), generate_layout(2), generate_layout(1)
    assert a.units == a2.units and a.surfaces == a2.surfaces
    assert a.units != b.units


def test_receptacle_boxes_contain_their_centres_and_drawers_move():
    recs = layout_receptacles(generate_layout(0))
    centres = np.stack([r.box.center for r in recs])
    assert locate(recs, centres) == [r.id for r in recs]
    drawer = next(r for r in recs if r.kind == "drawer")
    moved = drawer.box_at(0.3)
    assert np.linalg.norm(moved.center - drawer.box.center) == pytest.approx(0.3)
    assert np.linalg.norm(drawer.handle_world(0.3) - drawer.handle_world(0.0)) == pytest.approx(0.3)
    door = next(r for r in recs if r.kind == "cabinet")
    # a door's handle swings out of the front, away from the unit
    out_dir = door.front_normal()
    assert (door.handle_world(1.2) - door.handle_world(0.0)) @ out_dir > 0.2


def test_objects_are_recognisable_sizes():
    assert len(OBJECT_NAMES) >= 12
    for name, spec in CATALOGUE.items():
        e = spec.extents()
        assert 0.003 < e.min() and e.max() < 0.3, name
        assert 0.01 <= spec.mass <= 1.0, name
        assert spec.phrases and spec.phrases[0] == name
    assert get_spec("bottle").transparent
    assert get_spec("apple").extents()[0] == pytest.approx(0.076, abs=0.005)
    with pytest.raises(KeyError, match="unknown object"):
        get_spec("unicorn")


def test_floorplan_reachable_region_stops_at_a_wall():
    from tasks.floorplan import FloorPlan

    free = np.ones((20, 30), bool)
    free[:, 15] = False  # a wall across the room
    plan = FloorPlan(np.zeros(2), 0.1, free)
    reach = plan.reachable_from((0.5, 0.5))
    assert reach[plan.to_cell((1.0, 1.0))] and not reach[plan.to_cell((2.5, 1.0))]
    assert reach.sum() == 20 * 15
