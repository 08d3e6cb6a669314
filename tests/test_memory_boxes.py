"""The one Box (memory.boxes): rotated containment with a margin, corners, volume, JSON, validation,
and the receptacles of a layout handing out that same Box."""
import json

import numpy as np
import pytest

from memory.boxes import Box, containing
from tasks.layout import generate_layout
from tasks.receptacles import layout_receptacles

C, S = np.cos(np.pi / 4), np.sin(np.pi / 4)
R45 = np.array([[C, -S, 0.0], [S, C, 0.0], [0.0, 0.0, 1.0]])  # 45 degrees about +z


def test_rotated_box_contains_and_margin():
    b = Box("drawer_0", (1, 0, 0), (0.5, 0.1, 0.1), R45, kind="drawer")
    pts = np.array([[1 + 0.3 * C, 0.3 * S, 0], [1.3, 0, 0], [1, 0, 0.15], [1 + 0.5 * C, 0.5 * S, 0.1]])
    assert b.contains(pts).tolist() == [True, False, False, True]  # the last one on a corner edge
    assert b.contains(pts, margin=0.06).tolist() == [True, False, True, True]
    assert b.contains(pts[0]).tolist() == [True]  # a single point is (1, 3)
    assert not b.contains(pts[:1], margin=-0.2)[0]  # a negative margin shrinks the box
    assert containing([b, Box("all", (0, 0, 0), (5, 5, 5))], pts).tolist() == \
        [[True, True], [False, True], [False, True], [True, True]]
    assert containing([], pts).shape == (4, 0)


def test_corners_and_volume():
    b = Box("b", (1, 2, 3), (0.5, 0.1, 0.2), R45)
    k = b.corners()
    assert k.shape == (8, 3)
    assert np.allclose(k.mean(axis=0), b.center)
    assert b.contains(k, margin=1e-9).all() and not b.contains(b.center + 1.01 * (k - b.center)).any()
    # corner 4*i + 2*j + k has signs (-1, +1)[i, j, k] along the box axes
    assert np.allclose(k[6], b.center + R45 @ [0.5, 0.1, -0.2])
    assert np.isclose(b.volume, 1.0 * 0.2 * 0.4)


def test_to_json_round_trip():
    b = Box("fridge_shelf_1", (0.5, -1.0, 1.2), (0.3, 0.25, 0.2), R45, kind="fridge")
    d = json.loads(json.dumps(b.to_json()))
    b2 = Box(**d)
    assert (b2.id, b2.kind) == (b.id, b.kind)
    for f in ("center", "half_extents", "rotation"):
        assert np.array_equal(getattr(b2, f), getattr(b, f))


@pytest.mark.parametrize("args, match", [
    (((0, 0), (1, 1, 1)), "3 values"),
    (((0, 0, 0), (1, 1, 1), np.eye(2)), "rotation 3x3"),
    (((0, 0, np.nan), (1, 1, 1)), "non-finite"),
    (((0, 0, 0), (1, -1, 1)), "negative half extents"),
    (((0, 0, 0), (1, 1, 1), 2 * np.eye(3)), "not orthonormal"),
])
def test_validation_errors(args, match):
    with pytest.raises(ValueError, match=match):
        Box("x", *args)


def test_receptacles_hand_out_the_one_box():
    recs = layout_receptacles(generate_layout(0))
    for r in recs:
        b = r.box
        assert isinstance(b, Box) and (b.id, b.kind) == (r.id, r.kind)
        assert np.allclose(b.rotation, r.rotation) and b.contains(b.center)[0]
        assert r.to_json()["interior"] == b.to_json()
    door = next(r for r in recs if r.joint_type == "revolute")
    assert np.allclose(door.hinge_world, door.to_world(door.hinge_local))
    assert door.door_width == pytest.approx(door.handle_radius + 0.06)
    assert np.allclose(door.front_normal(), door.rotation[:, 0])
    # a door's normal turns with it: by the same signed angle as the handle about the hinge
    turn = lambda a, b: np.arctan2(a[0] * b[1] - a[1] * b[0], a[:2] @ b[:2])  # noqa: E731
    arm = lambda q: door.handle_world(q) - door.hinge_world  # noqa: E731
    for q in (0.5, 1.2):
        assert turn(door.front_normal(), door.front_normal(q)) == pytest.approx(turn(arm(0.0), arm(q)))
        assert abs(turn(door.front_normal(), door.front_normal(q))) == pytest.approx(q)
