"""The world record, the new world's choices (instances, clutter, styles) and its habit check; no simulator."""
from __future__ import annotations

import numpy as np
import pytest

from tasks.catalogue import QUERY_CATEGORIES, load_catalogue
from tasks.habit_check import check_habit
from tasks.habits import DEFAULT_HABIT, place_objects
from tasks.layout import generate_layout
from tasks.objects import OBJECT_NAMES
from tasks.receptacles import layout_receptacles
from tasks.styles import STYLE_COUNT, kelvin_rgb, style, style_for_layout, styles, texture_image
from tasks.world import CLUTTER_HABIT, World, choose_clutter, choose_instances, instance_shape, place_clutter


def test_world_refuses_what_it_cannot_build():
    with pytest.raises(ValueError, match="unknown world"):
        World("modern")
    with pytest.raises(ValueError, match="instance split"):
        World("new", instances="test")
    with pytest.raises(ValueError, match="clutter must be"):
        World("new", clutter=-1)
    with pytest.raises(ValueError, match="needs the new world"):
        World("classic", clutter=1)
    assert World.of(None).classic and World.of({"name": "new", "clutter": 2}) == World("new", clutter=2)
    with pytest.raises(ValueError, match="unknown world field"):
        World.of({"name": "new", "clutter": 2, "colour": "red"})


def test_instances_are_fixed_by_the_layout_and_follow_the_split():
    cat = load_catalogue()
    a = choose_instances(7, OBJECT_NAMES, "train", cat)
    assert a == choose_instances(7, OBJECT_NAMES, "train", cat)
    assert set(a) == set(OBJECT_NAMES) and all(i.category == n and i.split == "train" for n, i in a.items())
    held = choose_instances(7, OBJECT_NAMES, "heldout", cat)
    assert all(i.split == "heldout" for i in held.values())
    # over kitchens, every train instance of a query category comes up
    seen = {choose_instances(s, ("apple",), "train", cat)["apple"].id for s in range(40)}
    assert seen == {i.id for i in cat.category("apple").split("train")}


def test_clutter_is_other_categories_in_receptacles_they_are_kept_in():
    recs = layout_receptacles(generate_layout(100))
    world = World("new", instances="train", clutter=2)
    d = choose_clutter(100, recs, world)
    assert d == choose_clutter(100, recs, world)
    assert d and not any(x.instance.category in QUERY_CATEGORIES for x in d)
    assert {x.instance.split for x in d} == {"train"}
    assert {x.instance.split for x in choose_clutter(100, recs, World("new", "all", clutter=4))} == {"train", "heldout"}
    kept = {r for c in CLUTTER_HABIT.values() for r in c}
    assert all(x.receptacle in kept for x in d)
    per = {r: sum(x.receptacle == r for x in d) for r in {x.receptacle for x in d}}
    assert max(per.values()) <= 2
    assert choose_clutter(100, recs, World("new")) == []
    # the split holds for the distractors too: perception is scored on their categories
    held = choose_clutter(100, recs, World("new", "heldout", clutter=2))
    assert held and {x.instance.split for x in held} == {"heldout"}
    assert len({x.instance.category for s in range(100, 120)
                for x in choose_clutter(s, recs, World("new", "heldout", clutter=2))}) == 13  # each has a held-out one


def test_clutter_is_placed_inside_its_receptacle_apart_from_everything():
    recs = layout_receptacles(generate_layout(100))
    world = World("new", clutter=3)
    inst = choose_instances(100, OBJECT_NAMES, world.instances)
    d = choose_clutter(100, recs, world)
    shapes = {n: instance_shape(i) for n, i in inst.items()} | {x.name: instance_shape(x.instance) for x in d}
    rng = np.random.default_rng(3)
    placed = place_objects(list(OBJECT_NAMES), recs, rng, habit=DEFAULT_HABIT, shapes=shapes)
    clutter = place_clutter(d, recs, placed, shapes, rng)
    assert len(clutter) >= len(d) // 2
    by_id = {r.id: r for r in recs}
    everything = placed + clutter
    for p in clutter:
        box = by_id[p.receptacle].box
        local = box.rotation.T @ (p.position - box.center)
        assert np.all(np.abs(local[:2]) <= box.half_extents[:2] - shapes[p.name][1] + 1e-6)
    for i, p in enumerate(everything):
        for q in everything[i + 1:]:
            if p.receptacle == q.receptacle:
                gap = np.linalg.norm(p.position[:2] - q.position[:2]) - shapes[p.name][1] - shapes[q.name][1]
                assert gap > 0, (p.name, q.name)


def test_habit_check_holds_in_the_new_world_with_clutter():
    res = check_habit(DEFAULT_HABIT, 101, 2000, world=World("new", clutter=2))
    assert res.failed == 0 and res.max_abs_deviation <= 0.03
    assert res.clutter["distractors"] > 0 and res.clutter["placed_mean"] > 0.8 * res.clutter["distractors"]


def test_styles_are_fixed_data_with_a_held_out_split():
    assert style(5) == style(5) and style(5).name == style(5).name
    train, held = styles("train"), styles("heldout")
    assert len(train) + len(held) == STYLE_COUNT and len(held) >= 4
    assert {s.index for s in train}.isdisjoint({s.index for s in held})
    assert len({s.name for s in styles()}) >= STYLE_COUNT - 2  # looks differ, not just their numbers
    for seed in range(30):
        assert style_for_layout(seed, "heldout").split == "heldout"
        assert style_for_layout(seed, "train") == style_for_layout(seed, "train")
    assert len({style_for_layout(s, "train").index for s in range(60)}) > len(train) // 2
    with pytest.raises(ValueError, match="no style"):
        style(STYLE_COUNT)
    # shapes too: both front profiles and several handle lengths among the train styles
    assert {s.front_profile for s in train} == {"slab", "shaker"}
    assert len({s.handle_length for s in train}) >= 3


@pytest.mark.parametrize("kind", ["wood", "stone", "tiles", "plaster", "speckle"])
def test_textures_carry_the_colour_and_a_pattern(kind):
    img = texture_image(kind, (0.6, 0.4, 0.2), seed=1, repeats=3)
    assert img.shape == (256, 256, 3) and img.dtype == np.uint8
    mean = img.reshape(-1, 3).mean(0)
    assert mean[0] > mean[1] > mean[2]  # the finish's colour, shaded
    assert img[..., 0].std() > 1.0  # a pattern, not a flat colour


def test_colour_temperature_is_warm_to_cool():
    warm, cool = kelvin_rgb(2700), kelvin_rgb(6500)
    assert warm[0] == 1.0 and warm[2] < 0.6
    assert min(cool) > 0.9


@pytest.mark.parametrize("split", ["train", "heldout", "all"])
def test_the_default_habit_places_every_split_with_clutter(split):
    """Every split's instances fit where the default habit keeps them, beside each other and the
    clutter (a 0.4 m baguette once crowded the bowl out of cabinet_1 in one sample of six)."""
    for lay in (0, 7, 101):
        res = check_habit(DEFAULT_HABIT, lay, 150, world=World("new", split, clutter=2))
        assert res.failed == 0, (lay, res.failures)
