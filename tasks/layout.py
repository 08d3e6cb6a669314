"""Procedural kitchen layouts: pure geometry, drawn from a layout seed, no simulator.

A layout is a room with one or two runs of base cabinets against the walls (drawer stacks and
door cabinets under a countertop), a fridge at the end of the first run, a wall shelf above the
cabinets and a table. Every furniture unit has a pose (x, y, yaw) on the floor: in its own frame the
footprint is centred at the origin, +x points out of the front towards the room and z is up.
The simulator builds bodies from this description (`tasks/furniture.py`); planners and memory use
the same numbers, so nothing has to be read back from the physics.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

WALL_HEIGHT = 2.4
BASE_HEIGHT = 0.88  # carcass height of base cabinets; the countertop slab sits on top
COUNTER_THICKNESS = 0.03
PANEL = 0.018  # carcass panel thickness
DRAWER_FRONT_H = 0.19
HANDLE_OFFSET = 0.06  # bar handle: distance of the bar's axis from the front face (room for the fingertips)
HANDLE_RADIUS = 0.011
ROBOT_CLEARANCE = 0.95  # free floor needed in front of the cabinet runs (Fetch plus a swinging door)


@dataclass(frozen=True)
class Unit:
    """One piece of furniture standing on the floor."""

    id: str
    kind: str  # "drawers", "cabinet", "fridge", "table", "filler"
    x: float
    y: float
    yaw: float
    width: float  # along local y
    depth: float  # along local x
    height: float
    color: tuple[float, float, float]
    n_drawers: int = 0
    hinge: str = ""  # "left" or "right" (seen from the front) for cabinet and fridge doors
    fridge_shelves: int = 0
    # a home's furniture (tasks/home.py); the kitchen's units leave these at their defaults
    room: str = ""  # the room the unit stands in ("": a kitchen scene, ids as they always were)
    shelves: int = 1  # a cabinet's compartments behind its one door, one above the other (a wardrobe: 2)
    handle_z: float = 0.0  # a cabinet's handle height (0: 0.16 m below its top, as the kitchen's)
    piece: str = ""  # the piece of furniture it is part of, which names its receptacles (a TV cabinet: two units)

    def to_world(self, local: np.ndarray) -> np.ndarray:
        """Local points (..., 3) of this unit to world coordinates."""
        return (np.asarray(local, dtype=float) @ self.rotation().T) + np.array([self.x, self.y, 0.0])

    def rotation(self) -> np.ndarray:
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Surface:
    """An open surface (countertop, wall shelf, table top): a receptacle with nothing to open."""

    id: str
    x: float
    y: float
    yaw: float
    width: float
    depth: float
    top: float  # height of the supporting plane
    clearance: float  # usable height above it
    color: tuple[float, float, float]
    # a home's surfaces (tasks/home.py): what body to build ("": from the id, countertop/shelf/table, as the
    # kitchen's) and the room it is in
    kind: str = ""
    room: str = ""

    @property
    def body(self) -> str:
        """The body built for it (tasks.furniture): countertop, shelf, table, sofa or bed."""
        if self.kind:
            return self.kind
        return "countertop" if self.id.startswith("countertop") else "shelf" if self.id.startswith("shelf") else "table"


@dataclass
class KitchenLayout:
    seed: int
    room: tuple[float, float]  # (length along x, width along y), room centred on the origin
    units: list[Unit] = field(default_factory=list)
    surfaces: list[Surface] = field(default_factory=list)
    wall_color: tuple[float, float, float] = (0.9, 0.9, 0.85)
    floor_color: tuple[float, float, float] = (0.6, 0.5, 0.4)

    def footprints(self) -> list[tuple[np.ndarray, str]]:
        """Floor obstacles as (4x2 corner array, id): every unit and the table."""
        out = []
        for u in self.units:
            hx, hy = u.depth / 2, u.width / 2
            corners = np.array([[hx, hy, 0], [-hx, hy, 0], [-hx, -hy, 0], [hx, -hy, 0]])
            out.append((u.to_world(corners)[:, :2], u.id))
        return out

    def bounds(self, height: float = 2.5) -> np.ndarray:
        """(2, 3) world bounds of the kitchen: the room's floor rectangle up to `height` (a voxel
        grid's extent)."""
        lx, ly = self.room
        return np.array([[-lx / 2, -ly / 2, -0.05], [lx / 2, ly / 2, height]])

    def unit(self, uid: str) -> Unit:
        for u in self.units:
            if u.id == uid:
                return u
        raise KeyError(f"no unit {uid!r} in layout {self.seed}")


def _color(rng: np.random.Generator, base: tuple[float, float, float], spread: float = 0.08):
    return tuple(float(np.clip(c + rng.uniform(-spread, spread), 0.05, 0.95)) for c in base)


CABINET_PALETTE = [(0.85, 0.82, 0.75), (0.55, 0.38, 0.25), (0.35, 0.45, 0.55), (0.92, 0.92, 0.92), (0.42, 0.5, 0.38)]


def generate_layout(seed: int) -> KitchenLayout:
    """A sensible random kitchen for `seed` (same seed, same kitchen).

    Guarantees (the habits and tests rely on them): at least two drawers, at least one cabinet
    door hinged on each side, a fridge with two or three shelves, a countertop, a wall shelf and a
    table, and a clear floor corridor in front of every front.
    """
    rng = np.random.default_rng(seed)
    lx, ly = float(rng.uniform(4.6, 5.4)), float(rng.uniform(4.2, 5.0))
    layout = KitchenLayout(seed=seed, room=(lx, ly))
    layout.wall_color = _color(rng, (0.88, 0.87, 0.82), 0.06)
    layout.floor_color = _color(rng, (0.55, 0.47, 0.38), 0.1)
    carcass = _color(rng, CABINET_PALETTE[int(rng.integers(len(CABINET_PALETTE)))], 0.05)

    # Base units of the first run: two drawer stacks and two or three door cabinets, shuffled,
    # with both hinge sides present among the cabinets.
    n_cab = int(rng.integers(2, 4))
    hinges = ["left", "right"] + [str(rng.choice(["left", "right"])) for _ in range(n_cab - 2)]
    rng.shuffle(hinges)
    kinds = ["drawers"] * int(rng.integers(2, 4)) + ["cabinet"] * n_cab
    rng.shuffle(kinds)
    depth = float(rng.uniform(0.55, 0.6))
    widths = [float(rng.uniform(0.5, 0.62)) for _ in kinds]
    fridge_w, fridge_d, fridge_h = float(rng.uniform(0.66, 0.74)), float(rng.uniform(0.66, 0.72)), float(rng.uniform(1.75, 1.85))
    # An L-shaped kitchen moves the last units to a second run along a side wall; a run that would
    # not fit along the back wall forces it.
    n_second = 2 if rng.random() < 0.5 else 0
    while fridge_w + 0.02 + sum(widths[: len(kinds) - n_second]) > ly - 0.2 - (depth + 0.05 if n_second else 0):
        n_second += 1
    second, second_w = kinds[len(kinds) - n_second:], widths[len(kinds) - n_second:]
    kinds, widths = kinds[: len(kinds) - n_second], widths[: len(kinds) - n_second]
    fridge_left = bool(rng.random() < 0.5)

    back_x = lx / 2
    side_margin = 0.15  # the fridge stands off the side wall; its door hinges on the room side, so
    # the robot can stand beyond the hinge (in front of the counters) to swing it fully open
    # The run along the back wall spans y; its fronts face -x (yaw = pi).
    y_start = -ly / 2 + side_margin if fridge_left else ly / 2 - side_margin
    direction = 1.0 if fridge_left else -1.0
    # Facing the back wall from the room, a unit at yaw=pi has its local +y pointing to world -y.
    counter_units: list[Unit] = []
    cursor = y_start
    cab_i = drawer_i = 0
    hinge_iter = iter(hinges)

    def place(kind: str, w: float, d: float, cx: float, cy: float, yaw: float) -> Unit:
        nonlocal cab_i, drawer_i
        if kind == "fridge":
            return Unit("fridge", "fridge", cx, cy, yaw, w, d, fridge_h, _color(rng, (0.93, 0.93, 0.95), 0.03),
                        hinge=fridge_hinge, fridge_shelves=int(rng.integers(2, 4)))
        if kind == "drawers":
            u = Unit(f"drawers_{drawer_i}", "drawers", cx, cy, yaw, w, d, BASE_HEIGHT, carcass, n_drawers=2)
            drawer_i += 1
            return u
        u = Unit(f"cabinet_{cab_i}", "cabinet", cx, cy, yaw, w, d, BASE_HEIGHT, carcass, hinge=next(hinge_iter))
        cab_i += 1
        return u

    # The cabinet beside the fridge hinges away from it: the robot swings a door fully open from
    # beyond its hinge, and beside the fridge there is no floor to stand on.
    fridge_hinge = "left" if fridge_left else "right"
    if kinds[0] == "cabinet" and hinges[0] != fridge_hinge:
        k = hinges.index(fridge_hinge)
        hinges[0], hinges[k] = hinges[k], hinges[0]
        hinge_iter = iter(hinges)
    fridge = place("fridge", fridge_w, fridge_d, back_x - fridge_d / 2, cursor + direction * fridge_w / 2, np.pi)
    layout.units.append(fridge)
    cursor += direction * (fridge_w + 0.02)
    for kind, w in zip(kinds, widths):
        u = place(kind, w, depth, back_x - depth / 2, cursor + direction * w / 2, np.pi)
        layout.units.append(u)
        counter_units.append(u)
        cursor += direction * w
    run_far = cursor

    # Second run along the side wall at the far end from the fridge, fronts facing into the room.
    side_units: list[Unit] = []
    if second:
        side_y = ly / 2 if fridge_left else -ly / 2
        yaw = -np.pi / 2 if fridge_left else np.pi / 2
        x_cursor = back_x - depth - 0.25  # leave the corner free: the robot must stand in front of the first unit
        for kind, w in zip(second, second_w):
            u = place(kind, w, depth, x_cursor - w / 2, side_y - np.sign(side_y) * depth / 2, yaw)
            layout.units.append(u)
            side_units.append(u)
            x_cursor -= w

    # Countertops over each run.
    for i, run in enumerate([counter_units, side_units]):
        if not run:
            continue
        pts = np.concatenate([u.to_world(np.array([[u.depth / 2, u.width / 2, 0], [-u.depth / 2, -u.width / 2, 0]])) for u in run])
        lo, hi = pts.min(0), pts.max(0)
        yaw = run[0].yaw
        along_y = abs(np.cos(yaw)) > 0.5
        width = (hi[1] - lo[1]) if along_y else (hi[0] - lo[0])
        cx, cy = (lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2
        # overhang 2 cm at the front
        fx, fy = np.cos(yaw) * 0.01, np.sin(yaw) * 0.01
        layout.surfaces.append(Surface(f"countertop_{i}", cx + fx, cy + fy, yaw, width, depth + 0.02,
                                       BASE_HEIGHT + COUNTER_THICKNESS, 0.35, _color(rng, (0.3, 0.3, 0.32), 0.1)))

    # Wall shelf above the first run's cabinets.
    shelf_w = min(1.2, abs(run_far - (y_start + direction * fridge_w)) - 0.1)
    shelf_cy = (y_start + direction * (fridge_w + 0.02) + run_far) / 2
    layout.surfaces.append(Surface("shelf_0", back_x - 0.15, shelf_cy, np.pi, shelf_w, 0.28,
                                   float(rng.uniform(1.42, 1.52)), 0.3, _color(rng, carcass, 0.05)))

    # Table in the free part of the room, leaving a corridor in front of every run.
    tw, td = float(rng.uniform(0.9, 1.2)), float(rng.uniform(0.65, 0.8))
    x_hi = back_x - depth - ROBOT_CLEARANCE - 0.35 - td / 2
    x_lo = -lx / 2 + 0.9 + td / 2
    tx = float(rng.uniform(x_lo, max(x_lo, x_hi)))
    y_free_lo, y_free_hi = -ly / 2 + 0.9 + tw / 2, ly / 2 - 0.9 - tw / 2
    if second:  # keep the corridor in front of the side run too
        if fridge_left:
            y_free_hi = ly / 2 - depth - ROBOT_CLEARANCE - 0.35 - tw / 2
        else:
            y_free_lo = -ly / 2 + depth + ROBOT_CLEARANCE + 0.35 + tw / 2
    ty = float(rng.uniform(y_free_lo, max(y_free_lo, y_free_hi)))
    table_h = float(rng.uniform(0.72, 0.76))
    table_color = _color(rng, (0.6, 0.45, 0.3), 0.12)
    layout.units.append(Unit("table", "table", tx, ty, 0.0, tw, td, table_h, table_color))
    layout.surfaces.append(Surface("table_0", tx, ty, 0.0, tw, td, table_h, 0.35, table_color))
    return layout
