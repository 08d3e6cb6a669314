"""Where the hand acts on a part (policies.robot.skills.articulate.Hold): the grasped handle and the
points of a door's faces that the robot pushes. Pure geometry, no simulator."""
import numpy as np
import pytest

from policies.robot.skills.articulate import (EDGE_INSET, PUSH_DEPTH, PUSH_LEAD, PUSH_STANDOFF, _push_lead,
                                              door_thickness, edge_hold, handle_hold, push_holds)
from tasks.layout import generate_layout
from tasks.receptacles import layout_receptacles


def _doors(seed: int):
    recs = {r.joint: r for r in layout_receptacles(generate_layout(seed)) if r.joint_type == "revolute"}
    return list(recs.values())


@pytest.mark.parametrize("seed", [0, 3])
def test_handle_hold_is_the_handle(seed):
    for rec in _doors(seed):
        h = handle_hold(rec)
        for q in (0.0, 0.7, 1.5):
            assert np.allclose(h.point(q), rec.handle_world(q))
            assert np.allclose(h.pose(q)[:3, 0], -rec.front_normal(q))  # the gripper approaches the face


@pytest.mark.parametrize("seed", [0, 3])
def test_push_points_sit_off_the_right_face(seed):
    doors = _doors(seed)
    assert any(r.kind == "fridge" for r in doors) and any(r.kind == "cabinet" for r in doors)
    for rec in doors:
        hinge = rec.hinge_world
        width = rec.door_width
        for side in (1.0, -1.0):
            holds = push_holds(rec, side)
            assert holds and not any(h.grip for h in holds)
            for h in holds:
                for q in (0.0, 0.6, 1.4):
                    n = rec.front_normal(q)
                    assert np.allclose(h.normal(q), side * n)
                    off = float((h.point(q) - hinge)[:2] @ n[:2])  # the outer face passes through the hinge axis
                    want = PUSH_STANDOFF if side > 0 else -(door_thickness(rec) + PUSH_STANDOFF)
                    assert off == pytest.approx(want, abs=1e-9)
                    along = np.linalg.norm((h.point(q) - hinge)[:2] - off * n[:2])
                    assert 0.12 < along < width  # on the door, between hinge and free edge
                    assert np.allclose(h.pose(q, back=0.1)[:3, 3], h.point(q) + 0.1 * h.normal(q))


@pytest.mark.parametrize("seed", [0, 3])
def test_the_edge_hold_wraps_the_free_edge(seed):
    """The edge grasp: the gripper origin in the panel's middle, EDGE_INSET in from the free edge at
    the handle's height; the hand comes in along the door from beyond its edge and the fingers
    close across the panel (along the face's normal), whatever the angle."""
    for rec in _doors(seed):
        h = edge_hold(rec)
        assert h.grip and h.edge
        hinge = rec.hinge_world
        for q in (0.0, 0.6, 1.5):
            n = rec.front_normal(q)
            p = h.point(q) - hinge
            assert float(p[:2] @ n[:2]) == pytest.approx(-door_thickness(rec) / 2, abs=1e-9)
            along = h.normal(q)
            assert abs(float(along @ n)) < 1e-9 and np.linalg.norm(along) == pytest.approx(1.0)
            assert float(p[:2] @ along[:2]) == pytest.approx(rec.door_width - EDGE_INSET, abs=1e-9)
            assert p[2] == pytest.approx(rec.handle_world(q)[2] - hinge[2])
            rot = h.pose(q)[:3, :3]
            assert np.allclose(rot[:, 0], -along) and abs(float(rot[:, 1] @ n)) == pytest.approx(1.0)


@pytest.mark.parametrize("seed", [0, 3, 22])
def test_a_push_aims_at_least_its_depth_past_the_face(seed):
    """Wherever on the door it pushes, the hand's aim (the lead ahead of the measured angle) moves
    the pushed point about PUSH_DEPTH along the face's normal (the arc's chord, a little less):
    close to the hinge an angle alone aims too shallow."""
    shallow = 0
    for rec in _doors(seed):
        for side in (1.0, -1.0):
            for h in push_holds(rec, side):
                lead = _push_lead(h)
                for q in (0.4, 0.9, 1.4):
                    step = -side * lead  # outer face: towards closed; inner face: wider
                    past = float((h.point(q) - h.point(q + step)) @ h.normal(q))
                    assert past >= PUSH_DEPTH * np.cos(lead / 2) - 1e-9, (rec.id, h.name, q, past)
                shallow += int(lead > PUSH_LEAD)
    assert shallow > 0  # some push point sits close enough to the hinge for the depth to decide


class _Base:
    """A stand-in for Robot with only what `_drive_to` uses: a base that moves as commanded unless blocked."""

    dt = 0.05

    def __init__(self, wall_x: float = np.inf):
        self.pose = np.zeros(3)
        self.wall_x = wall_x
        self.steps = 0

    def base_pose(self):
        return tuple(self.pose)

    def step(self, base=(0.0, 0.0), n=1):
        for _ in range(n):
            v, w = base
            self.pose[2] += w * self.dt
            self.pose[0] = min(self.pose[0] + v * np.cos(self.pose[2]) * self.dt, self.wall_x)
            self.pose[1] += v * np.sin(self.pose[2]) * self.dt
            self.steps += 1


def test_drive_stops_when_blocked():
    from policies.robot.skills.navigate import STALL_STEPS, _drive_to

    free = _Base()
    assert _drive_to(free, np.array([1.0, 0.0]), final=True) and free.steps < 200
    blocked = _Base(wall_x=0.5)
    assert not _drive_to(blocked, np.array([1.0, 0.0]), final=True)
    assert blocked.pose[0] == pytest.approx(0.5) and blocked.steps < 0.5 / (0.6 * 0.05) + STALL_STEPS + 5


def test_a_door_stuck_past_half_its_range_is_looked_into():
    from policies.robot.skills.articulate import can_look_in
    from policies.robot.skills.robot import SkillResult

    door = next(r for r in layout_receptacles(generate_layout(1)) if r.id == "cabinet_1")
    lo, hi = door.joint_range
    stuck = lambda q: SkillResult("open", door.id, False, reason="joint stuck", info={"joint": q})  # noqa: E731
    assert can_look_in(door, stuck(lo + 0.59 * (hi - lo)))  # layout 1's cabinet_1 stuck at 1.04 rad of 1.75
    assert not can_look_in(door, stuck(lo + 0.3 * (hi - lo)))
    assert not can_look_in(door, SkillResult("open", door.id, False, reason="budget"))  # no joint known
    assert can_look_in(door, SkillResult("open", door.id, True))


def test_a_holds_kind_is_its_face_whatever_the_point():
    """Holds that failed twice (or knocked the part back) are set aside by kind: every push of one
    face reaches in the same way, so a push at another radius is no fresh try."""
    from policies.robot.skills.articulate import _kind

    rec = _doors(0)[0]
    assert _kind(handle_hold(rec)) == "handle" and _kind(edge_hold(rec)) == "door edge"
    assert {_kind(h) for h in push_holds(rec, 1.0)} == {"push outer face"}
    assert {_kind(h) for h in push_holds(rec, -1.0)} == {"push inner face"}
