"""Receptacles of a layout: stable ids, interior boxes, handles, joints and standoff poses.

All of it is derived from the layout's numbers (no simulator), so planners, perception and memory
can share one description. A receptacle's interior is an oriented `memory.boxes.Box`; for a drawer
it rides on the drawer, so its world box depends on the joint position (`Receptacle.box_at`). The
geometry the skills need (hinge, door width, front normal) is public here so none recompute it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from memory.boxes import Box
from tasks.layout import (
    DRAWER_FRONT_H,
    HANDLE_OFFSET,
    PANEL,
    KitchenLayout,
    Unit,
)

TOE_KICK = 0.1
FRIDGE_WALL = 0.04
FRIDGE_DOOR = 0.05
DRAWER_GAP = 0.004
STANDOFF = 0.75  # default distance of the robot's base centre from a front
SUCCESS_OPEN_FRACTION = 0.5  # a door or drawer counts as open (task success, a look inside) past this fraction of its range


def _rz(a: float) -> np.ndarray:
    """Rotation by `a` radians about +z."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Receptacle:
    """A place objects can be in. `joint` names the articulated part that must be opened first."""

    id: str
    kind: str  # "drawer", "cabinet", "fridge", "surface"
    unit_id: str
    # interior in the unit frame, at the joint's zero (closed) position
    local_center: np.ndarray
    local_half: np.ndarray
    unit_pose: tuple[float, float, float]  # x, y, yaw of the unit (surfaces: of the surface)
    joint: str | None = None  # articulation joint name, e.g. "drawer_0", "cabinet_0_door", "fridge_door"
    joint_type: str | None = None  # "prismatic" or "revolute"
    joint_range: tuple[float, float] | None = None
    hinge: str = ""  # revolute: "left" / "right" seen from the front
    hinge_local: np.ndarray | None = None  # revolute: hinge axis point in the unit frame
    handle_local: np.ndarray | None = None  # handle bar centre in the unit frame, closed
    handle_axis: str = ""  # "horizontal" or "vertical" bar
    front_x: float = 0.0  # local x of the closed front face
    room: str = ""  # the room it is in, in a home (tasks/home.py); "" in a kitchen scene
    # the kitchen kind a home's place is described as, for the language prior (perception.text knows
    # the kitchen's kinds only: a nightstand's top is like a "table"); "": its own kind, as in a kitchen
    like: str = ""

    @property
    def articulated(self) -> bool:
        return self.joint is not None

    @property
    def rotation(self) -> np.ndarray:
        """World-from-unit rotation (3x3): the unit's yaw about +z."""
        return _rz(self.unit_pose[2])

    def to_world(self, p: np.ndarray) -> np.ndarray:
        """World position of `p`, given in the unit frame."""
        return self.rotation @ p + np.array([self.unit_pose[0], self.unit_pose[1], 0.0])

    @property
    def hinge_world(self) -> np.ndarray:
        """World position of the hinge axis point `hinge_local` (revolute joints only)."""
        assert self.hinge_local is not None
        return self.to_world(self.hinge_local)

    @property
    def handle_radius(self) -> float:
        """Distance of the handle from the hinge axis (revolute joints only)."""
        assert self.handle_local is not None and self.hinge_local is not None
        return float(abs(self.handle_local[1] - self.hinge_local[1]))

    @property
    def door_width(self) -> float:
        """Hinge to free edge of a door (its handle sits 6 cm in from the edge)."""
        return self.handle_radius + 0.06

    def front_normal(self, q: float = 0.0) -> np.ndarray:
        """World outward normal of the moving front at joint position `q` (a door's turns as it opens)."""
        return self.rotation @ _rz(self._door_angle(q))[:, 0]

    def _door_angle(self, q: float) -> float:
        """Rotation about +z of a door opened to `q` (positive q swings the free edge out of the front)."""
        return (1.0 if self.hinge == "right" else -1.0) * q if self.joint_type == "revolute" else 0.0

    def counts_open(self, q: float | None) -> bool:
        """Whether the joint at `q` counts as open: past SUCCESS_OPEN_FRACTION of its range (a surface
        always; None: not known, closed). The task's success and the agent's looks use this."""
        if not self.articulated:
            return True
        lo, hi = self.joint_range
        return q is not None and q >= lo + SUCCESS_OPEN_FRACTION * (hi - lo)

    def joint_in(self, joints: Mapping[str, float]) -> float:
        """This receptacle's joint position in `joints` (joint name -> position; absent or no joint: closed)."""
        return float(joints.get(self.joint, 0.0)) if self.joint else 0.0

    def box_at(self, q: float = 0.0) -> Box:
        """World interior box with the joint at `q` (a drawer's interior moves with it)."""
        c = self.local_center.copy()
        if self.joint_type == "prismatic":
            c[0] += q
        return Box(self.id, self.to_world(c), self.local_half.copy(), self.rotation, self.like or self.kind)

    @property
    def box(self) -> Box:
        """The closed-state interior box."""
        return self.box_at(0.0)

    def handle_world(self, q: float = 0.0) -> np.ndarray:
        """World position of the handle bar's centre with the joint at `q`."""
        assert self.handle_local is not None
        return self.moving_point_world(self.handle_local, q)

    def moving_point_world(self, local: np.ndarray, q: float = 0.0) -> np.ndarray:
        """World position of a point fixed to the moving part (`local`: unit frame, joint closed) at `q`."""
        h = np.array(local, dtype=float)
        if self.joint_type == "prismatic":
            h[0] += q
        elif self.joint_type == "revolute":
            assert self.hinge_local is not None
            h = self.hinge_local + _rz(self._door_angle(q)) @ (h - self.hinge_local)
        return self.to_world(h)

    def standoff(self, distance: float = STANDOFF, lateral: float = 0.0) -> tuple[float, float, float]:
        """A base pose (x, y, yaw) facing the front, `distance` from it, shifted `lateral` along it."""
        x, y, yaw = self.unit_pose
        # in front of a drawer's handle; in front of the middle of a door's opening
        anchor = self.handle_local if self.joint_type == "prismatic" else self.local_center
        p = self.to_world(np.array([self.front_x + distance, anchor[1] + lateral, 0.0]))
        return float(p[0]), float(p[1]), float(np.arctan2(np.sin(yaw + np.pi), np.cos(yaw + np.pi)))

    def to_json(self) -> dict:
        out = {"id": self.id, "kind": self.kind, "unit": self.unit_id, "joint": self.joint,
               "joint_type": self.joint_type, "joint_range": self.joint_range, "hinge": self.hinge or None,
               "interior": self.box.to_json(), "standoff": self.standoff()}
        return {**out, "room": self.room} if self.room else out


def _base_unit_receptacles(u: Unit, drawer_counter: list[int]) -> list[Receptacle]:
    """A cabinet's compartments behind its door, or a drawer stack's drawers. Kitchen ids: `drawer_i`
    counted over the layout, a cabinet by its unit; a home's unit (`u.room`) is named by its piece,
    `<piece>_drawer_i` and `<piece>_i`, `counter` counting over the piece's units (a TV cabinet's
    two doors: `_0`, `_1`; a wardrobe's compartments bottom up: `_0`, `_1`)."""
    d, w, h = u.depth, u.width, u.height
    pose = (u.x, u.y, u.yaw)
    front = d / 2 + PANEL
    out = []
    if u.kind == "cabinet":
        inner_d = d - 2 * PANEL
        hinge_y = -w / 2 if u.hinge == "left" else w / 2
        free_sign = 1.0 if u.hinge == "left" else -1.0
        handle = np.array([front + HANDLE_OFFSET, hinge_y + free_sign * (w - 0.06), u.handle_z or h - 0.16])
        for lo, hi in cabinet_compartments(u):
            rid = u.id
            if u.room:
                rid = f"{u.piece}_{drawer_counter[0]}"
                drawer_counter[0] += 1
            out.append(Receptacle(
                id=rid, kind="cabinet", unit_id=u.id,
                local_center=np.array([0.0, 0.0, (lo + hi) / 2]),
                local_half=np.array([inner_d / 2, w / 2 - PANEL, (hi - lo) / 2]),
                unit_pose=pose, joint=f"{u.id}_door", joint_type="revolute", joint_range=(0.0, 1.75),
                hinge=u.hinge, hinge_local=np.array([front, hinge_y, 0.0]),
                handle_local=handle.copy(), handle_axis="vertical", front_x=front, room=u.room))
    elif u.kind == "drawers":
        for j in range(u.n_drawers):
            i = drawer_counter[0]
            drawer_counter[0] += 1
            top = h - j * DRAWER_FRONT_H
            bottom = top - DRAWER_FRONT_H
            tray_bottom = bottom + PANEL + 0.01
            inner_h = DRAWER_FRONT_H - 0.06
            inner_d = d - 0.08
            rid = f"{u.piece}_drawer_{i}" if u.room else f"drawer_{i}"
            out.append(Receptacle(
                id=rid, kind="drawer", unit_id=u.id,
                local_center=np.array([d / 2 - 0.012 - inner_d / 2, 0.0, tray_bottom + 0.008 + inner_h / 2]),
                local_half=np.array([inner_d / 2, w / 2 - PANEL - 0.02, inner_h / 2]),
                unit_pose=pose, joint=rid, joint_type="prismatic", joint_range=(0.0, round(d - 0.14, 3)),
                handle_local=np.array([front + HANDLE_OFFSET, 0.0, (top + bottom) / 2]),
                handle_axis="horizontal", front_x=front, room=u.room))
    return out


def cabinet_compartments(u: Unit) -> list[tuple[float, float]]:
    """(floor, ceiling) heights of a cabinet's compartments in its frame, bottom up: the space between
    its bottom and top panels, split by `u.shelves - 1` boards (PANEL thick) into equal parts."""
    z0, z1 = TOE_KICK + PANEL, u.height - PANEL
    n = max(1, u.shelves)
    if n == 1:
        return [(z0, z1)]
    c = (z1 - z0 - (n - 1) * PANEL) / n  # each compartment's height
    return [(z0 + k * (c + PANEL), z0 + k * (c + PANEL) + c) for k in range(n)]


def fridge_geometry(u: Unit) -> dict:
    """Shelf heights and interior extents of a fridge unit, in its frame."""
    d, w, h = u.depth, u.width, u.height
    z0, z1 = TOE_KICK + FRIDGE_WALL, h - FRIDGE_WALL
    n = u.fridge_shelves
    boards = [z0 + (z1 - z0) * k / n for k in range(n + 1)]  # boards[0] is the floor, boards[n] the ceiling
    return {"x0": -d / 2 + FRIDGE_WALL, "x1": d / 2, "y": w / 2 - FRIDGE_WALL, "boards": boards}


def _fridge_receptacles(u: Unit) -> list[Receptacle]:
    g = fridge_geometry(u)
    front = u.depth / 2 + FRIDGE_DOOR
    hinge_y = -u.width / 2 if u.hinge == "left" else u.width / 2
    free_sign = 1.0 if u.hinge == "left" else -1.0
    handle = np.array([front + HANDLE_OFFSET, hinge_y + free_sign * (u.width - 0.07), 1.05])
    out = []
    for k in range(u.fridge_shelves):
        lo = g["boards"][k] + (PANEL if k > 0 else 0.0)
        hi = g["boards"][k + 1]
        out.append(Receptacle(
            id=f"fridge_shelf_{k}", kind="fridge", unit_id=u.id,
            local_center=np.array([(g["x0"] + g["x1"]) / 2, 0.0, (lo + hi) / 2]),
            local_half=np.array([(g["x1"] - g["x0"]) / 2, g["y"], (hi - lo) / 2]),
            unit_pose=(u.x, u.y, u.yaw), joint="fridge_door", joint_type="revolute", joint_range=(0.0, 1.6),
            hinge=u.hinge, hinge_local=np.array([front, hinge_y, 0.0]), handle_local=handle,
            handle_axis="vertical", front_x=front))
    return out


def layout_receptacles(layout: KitchenLayout) -> list[Receptacle]:
    """Every receptacle of the layout, in a stable order with stable ids."""
    out: list[Receptacle] = []
    counter = [0]
    for u in layout.units:
        if u.kind in ("cabinet", "drawers"):
            out.extend(_base_unit_receptacles(u, counter))
        elif u.kind == "fridge":
            out.extend(_fridge_receptacles(u))
    for s in layout.surfaces:
        out.append(Receptacle(
            id=s.id, kind="surface", unit_id=s.id,
            local_center=np.array([0.0, 0.0, s.top + s.clearance / 2]),
            local_half=np.array([s.depth / 2 - 0.02, s.width / 2 - 0.02, s.clearance / 2]),
            unit_pose=(s.x, s.y, s.yaw), front_x=s.depth / 2))
    return out


def boxes_at(receptacles: list[Receptacle], joints: dict[str, float]) -> list:
    """Every receptacle's interior box with its joint at `joints[joint name]` (absent: closed)."""
    return [r.box_at(r.joint_in(joints)) for r in receptacles]


def check_ids(ids, receptacles: list[Receptacle], what: str = "receptacle", scene: str = "kitchen") -> list[str]:
    """`ids` (a list) if each names one of `receptacles`, else a ValueError naming the unknown ones
    (`what` says where they came from, e.g. a flag) and listing the kitchen's (or home's): checked
    from the layout alone, before any simulator starts."""
    ids = list(ids)
    known = [r.id for r in receptacles]
    bad = [i for i in ids if i not in known]
    if bad:
        raise ValueError(f"{what}: this {scene} has no {', '.join(bad)}; it has {', '.join(known)}")
    return ids


def locate(receptacles: list[Receptacle], points: np.ndarray, q: dict[str, float] | None = None,
           margin: float = 0.01) -> list[str | None]:
    """For each point (N, 3), the id of the receptacle whose interior (joints at `q`) contains it, else None."""
    q = q or {}
    points = np.atleast_2d(np.asarray(points, float))
    out: list[str | None] = [None] * len(points)
    for r in receptacles:
        inside = r.box_at(r.joint_in(q)).contains(points, margin=margin)
        for i in np.flatnonzero(inside):
            if out[i] is None:
                out[i] = r.id
    return out
