"""Enrollment in the simulator: the studio's photographs of a kitchen's own instances, kept beside
its memory and read back rather than taken again."""
from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.sim


def test_photographs_show_the_kitchens_own_instance_from_several_sides(tmp_path):
    from perception.exemplars import beside
    from policies.robot.enrollment import enrolled_instances, exemplars_for
    from tasks.world import World

    world = World("new", instances="heldout", styles="heldout", clutter=2)
    inst = enrolled_instances(100, world, ["keys", "mug"])
    mem = tmp_path / "kitchen100.sqlite"
    ex = exemplars_for(100, world, 2, memory=mem, objects=["keys", "mug"])
    assert ex.labels == ["keys", "mug"]
    assert ex.summary()["keys"]["sources"] == [inst["keys"].id]  # held out of training, not of enrollment
    for lab, views in ex.views.items():
        assert len(views) == 2
        for e in views:
            H, W = e.mask.shape
            ys, xs = np.nonzero(e.mask)
            assert 12 <= len(ys) < 0.5 * H * W  # the object, not the table
            assert abs(xs.mean() - W / 2) < W / 4 and abs(ys.mean() - H / 2) < H / 3  # centred by the head
        assert not np.array_equal(views[0].rgb, views[1].rgb)  # another side
    assert (beside(mem) / "manifest.json").exists()
    again = exemplars_for(100, world, 1, memory=mem, objects=["keys", "mug"])  # read back, the first view each
    assert np.array_equal(again.views["keys"][0].rgb, ex.views["keys"][0].rgb)


def test_the_classic_world_has_no_instances_to_enroll():
    from policies.robot.enrollment import enrolled_instances

    with pytest.raises(ValueError, match="new world"):
        enrolled_instances(0, None)
