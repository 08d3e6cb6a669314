"""Procedural homes: a floor plan of 2 to 5 rooms joined by doorways, each room furnished. Pure geometry
from a seed, no simulator.

The kitchen is the kitchen of the same seed (`tasks.layout.generate_layout`), where it always is:
centred on the origin, its runs along the east (+x) wall. The other rooms, 1 to 4 of a living room, a
bedroom, an entry or a hallway, a bathroom and a study, are attached one at a time to a wall of a room
already placed: a rectangle beside it that touches no other room, with a doorway in the wall they
share (an opening DOOR_WIDTH wide that the robot drives through; no door leaf). Then each room gets the
furniture of its kind (`FURNITURE`): every piece at a free place along a wall (a coffee table stands
free), with clear floor in front of it to stand on and open it, and nothing in front of a doorway. A
draw that leaves some piece no place, or some front out of the robot's reach, is drawn again.

The interiors of two rooms are WALL apart: each room owns the half of a wall on its side (its colour
or style). Every id is named by its room: the kitchen's receptacles are `kitchen_` + the kitchen's
own ids (`kitchen_drawer_0`, `kitchen_fridge_shelf_1`, joints `kitchen_drawer_0`,
`kitchen_fridge_door`), the others `<room>_<piece>...`: drawers `bedroom_nightstand_drawer_0`, a
door's compartments `bedroom_wardrobe_0` and `_1` (joint `bedroom_wardrobe_door`), surfaces
`bedroom_bed_0`, `bedroom_nightstand_top_0`. The floor plan (`tasks.floorplan.FloorPlan.from_home`),
the receptacles (`home_receptacles`) and the simulator's bodies (`tasks/home_env.py`) are all made
from this one record.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field, replace

import numpy as np

from tasks.layout import COUNTER_THICKNESS, KitchenLayout, Surface, Unit, _color, generate_layout
from tasks.receptacles import Receptacle, _base_unit_receptacles, layout_receptacles

ROOM_KINDS = ("kitchen", "living_room", "bedroom", "entry", "hallway", "bathroom", "study")
WALL = 0.1  # m between two rooms' interiors
DOOR_WIDTH = (1.1, 1.25)  # m: a doorway's opening (the robot, inflated by its radius, needs 0.8)
DOOR_MARGIN = 0.8  # m from a doorway's edge to the corners of both rooms it joins
DOOR_ZONE = 1.3  # m of floor in front of a doorway, each side, where no furniture stands
FRONT_CLEAR = 1.2  # m of free floor in front of a drawer or door: to stand, open it and look in
VIEW_CLEAR = 1.05  # m in front of a surface: to look at it
SIDE_CLEAR = 0.3  # m beside a front's clear floor, both sides
FREE_CLEAR = 0.85  # m of floor all round a piece that stands free (the coffee table)
HOME_SEED = 4501  # the other rooms draw from numpy's generator seeded [seed, HOME_SEED]


@dataclass(frozen=True)
class Rect:
    """An axis-aligned rectangle of the floor, x0 < x1, y0 < y1 (metres)."""

    x0: float
    y0: float
    x1: float
    y1: float

    def overlaps(self, other: "Rect", gap: float = 0.0) -> bool:
        """Whether the two overlap with more than touching; `gap`: grown by it first."""
        return (self.x0 < other.x1 + gap - 1e-9 and other.x0 < self.x1 + gap - 1e-9
                and self.y0 < other.y1 + gap - 1e-9 and other.y0 < self.y1 + gap - 1e-9)

    def inside(self, other: "Rect") -> bool:
        return (self.x0 >= other.x0 - 1e-9 and self.x1 <= other.x1 + 1e-9
                and self.y0 >= other.y0 - 1e-9 and self.y1 <= other.y1 + 1e-9)

    def contains(self, xy, margin: float = 0.0) -> bool:
        x, y = float(xy[0]), float(xy[1])
        return self.x0 - margin <= x <= self.x1 + margin and self.y0 - margin <= y <= self.y1 + margin

    @property
    def size(self) -> tuple[float, float]:
        return self.x1 - self.x0, self.y1 - self.y0

    @property
    def center(self) -> tuple[float, float]:
        return (self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2


@dataclass(frozen=True)
class Doorway:
    """An opening in the wall two rooms share: its centre on the wall's midline, the axis the wall
    runs along ("x": a north or south wall; "y": an east or west one) and its width."""

    rooms: tuple[str, str]
    center: tuple[float, float]
    along: str
    width: float

    def span(self) -> tuple[float, float]:
        """(lo, hi) of the opening along its wall."""
        c = self.center[0] if self.along == "x" else self.center[1]
        return c - self.width / 2, c + self.width / 2

    def gap(self) -> Rect:
        """The opening itself: the wall's thickness by its width."""
        lo, hi = self.span()
        x, y = self.center
        return Rect(lo, y - WALL / 2, hi, y + WALL / 2) if self.along == "x" else Rect(x - WALL / 2, lo, x + WALL / 2, hi)

    def to_json(self) -> dict:
        return {"rooms": list(self.rooms), "center": [round(v, 3) for v in self.center], "along": self.along,
                "width": round(self.width, 3)}


@dataclass(frozen=True)
class Room:
    """One room: a name (unique in the home; here its kind), its kind, its interior (wall faces) and
    the classic world's colours of its walls and floor."""

    name: str
    kind: str
    rect: Rect
    wall_color: tuple[float, float, float] = (0.9, 0.9, 0.85)
    floor_color: tuple[float, float, float] = (0.6, 0.5, 0.4)

    def to_json(self, doorways: list[Doorway] = ()) -> dict:
        r = self.rect
        return {"name": self.name, "kind": self.kind,
                "footprint": [[round(r.x0, 3), round(r.y0, 3)], [round(r.x1, 3), round(r.y1, 3)]],
                "area_m2": round(r.size[0] * r.size[1], 2),
                "doorways": [d.to_json() for d in doorways if self.name in d.rooms]}


@dataclass
class HomeLayout(KitchenLayout):
    """A home: every room's units and surfaces in the home's frame (ids named by room), the rooms and
    the doorways joining them; `kitchen` is the kitchen's own layout (its receptacles are derived
    from it, renamed). `room` (KitchenLayout's) is the home's extent (x, y) over its walls."""

    rooms: list[Room] = field(default_factory=list)
    doorways: list[Doorway] = field(default_factory=list)
    kitchen: KitchenLayout | None = None

    def extent(self) -> Rect:
        """The home's floor over its outer walls."""
        rs = [r.rect for r in self.rooms]
        return Rect(min(r.x0 for r in rs) - WALL / 2, min(r.y0 for r in rs) - WALL / 2,
                    max(r.x1 for r in rs) + WALL / 2, max(r.y1 for r in rs) + WALL / 2)

    def bounds(self, height: float = 2.5) -> np.ndarray:
        e = self.extent()
        return np.array([[e.x0, e.y0, -0.05], [e.x1, e.y1, height]])

    def kitchen_door_side(self) -> tuple[float, float]:
        """A point of the kitchen's floor just inside its first doorway: where the plan is entered."""
        d = next(d for d in self.doorways if "kitchen" in d.rooms)
        k = self.rooms[0].rect
        x, y = d.center
        if d.along == "y":
            return (k.x0 + 0.5 if x < k.x0 else k.x1 - 0.5), y
        return x, (k.y0 + 0.5 if y < k.y0 else k.y1 - 0.5)

    def room_named(self, name: str) -> Room:
        for r in self.rooms:
            if r.name == name:
                return r
        raise KeyError(f"home {self.seed} has no room {name!r}; it has {', '.join(r.name for r in self.rooms)}")

    def room_at(self, xy) -> Room | None:
        """The room whose interior holds the point (x, y), else None (a wall, a doorway, outside)."""
        return next((r for r in self.rooms if r.rect.contains(xy)), None)

    def plan_json(self) -> dict:
        """The floor plan as `hideseek scene` records it: rooms (name, kind, footprint, doorways) and doorways."""
        return {"rooms": [r.to_json(self.doorways) for r in self.rooms],
                "doorways": [d.to_json() for d in self.doorways]}


# ------------------------------------------------------------------------------------ furniture
@dataclass(frozen=True)
class Piece:
    """A piece of furniture a room kind has. `unit`: the articulated body it is ("drawers", "cabinet"),
    or "" for a surface alone; `surface`: the body of a surface piece (table, sofa, bed, shelf);
    `top`: a countertop-like slab on a unit, itself a surface (`<room>_<piece>_top_0`); `count`: units
    side by side (a TV cabinet's two doors, hinged outwards); `place`: against a wall, or free;
    `beside`: a piece it is put next to when there is room (a nightstand by the bed)."""

    name: str
    width: tuple[float, float]  # m along the wall (a bed: across it)
    depth: tuple[float, float]  # m out from the wall
    height: tuple[float, float]  # m: a unit's top, a surface's supporting plane
    unit: str = ""
    surface: str = ""
    n_drawers: int = 0
    shelves: int = 1
    handle_z: float = 0.0
    top: bool = False
    count: int = 1
    place: str = "wall"
    beside: str = ""
    like: str = "table"  # the kitchen kind it is described as (Receptacle.like): a surface's; units keep their own


# The furniture of each room kind, largest first (placed in this order). Heights keep every handle
# between 0.45 and 1.05 m, where the kitchen's already are (the arm reaches 0.6-0.8 m best).
FURNITURE: dict[str, tuple[Piece, ...]] = {
    "living_room": (
        Piece("sofa", (1.6, 2.0), (0.55, 0.6), (0.42, 0.46), surface="sofa"),
        Piece("tv_cabinet", (0.5, 0.58), (0.42, 0.48), (0.64, 0.7), unit="cabinet", top=True, count=2),
        Piece("coffee_table", (0.9, 1.1), (0.5, 0.6), (0.42, 0.46), surface="table", place="free"),
        Piece("shelf", (0.8, 1.1), (0.26, 0.28), (1.1, 1.25), surface="shelf", like="shelf"),
    ),
    "bedroom": (
        Piece("bed", (1.4, 1.6), (1.95, 2.05), (0.5, 0.56), surface="bed"),
        Piece("wardrobe", (0.55, 0.62), (0.55, 0.6), (1.85, 1.95), unit="cabinet", shelves=2, handle_z=1.0),
        Piece("dresser", (0.7, 0.9), (0.45, 0.5), (0.8, 0.86), unit="drawers", n_drawers=2, top=True),
        Piece("nightstand", (0.45, 0.5), (0.4, 0.45), (0.6, 0.64), unit="drawers", n_drawers=1, top=True, beside="bed"),
    ),
    "entry": (
        Piece("console", (0.9, 1.1), (0.36, 0.4), (0.78, 0.84), surface="table"),
        Piece("shoe_cabinet", (0.55, 0.62), (0.38, 0.42), (0.9, 1.0), unit="cabinet", top=True),
    ),
    "hallway": (
        Piece("console", (0.7, 0.85), (0.38, 0.42), (0.8, 0.86), unit="drawers", n_drawers=2, top=True),
        Piece("shelf", (0.7, 0.9), (0.26, 0.28), (1.1, 1.25), surface="shelf", like="shelf"),
    ),
    "bathroom": (
        Piece("vanity", (0.6, 0.75), (0.48, 0.52), (0.82, 0.86), unit="cabinet", top=True),
        Piece("shelf", (0.6, 0.8), (0.24, 0.26), (1.1, 1.25), surface="shelf", like="shelf"),
    ),
    "study": (
        Piece("desk", (1.2, 1.4), (0.6, 0.7), (0.73, 0.75), surface="table"),
        Piece("desk", (0.42, 0.48), (0.48, 0.52), (0.78, 0.8), unit="drawers", n_drawers=2, beside="desk"),
        Piece("shelf", (0.8, 1.1), (0.26, 0.28), (1.1, 1.25), surface="shelf", like="shelf"),
    ),
}
TOP_LIKE = {"vanity": "countertop"}  # what a unit's top is described as (default a table's)
# interior sizes (x, y) of each kind, before a random quarter turn; a hallway is long and narrow
ROOM_SIZES: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "living_room": ((4.4, 5.4), (3.9, 4.6)),
    "bedroom": ((3.9, 4.6), (3.7, 4.3)),
    "entry": ((2.7, 3.3), (2.5, 3.0)),
    "hallway": ((2.0, 2.3), (4.2, 5.2)),
    "bathroom": ((2.6, 3.1), (2.5, 3.0)),
    "study": ((3.3, 3.9), (3.1, 3.6)),
}
HUB_WEIGHT = {"hallway": 4.0, "entry": 2.5, "living_room": 2.5, "kitchen": 1.0}  # a new room's parent: others 0.7
SIDES = ("n", "s", "e", "w")
_SIDE_YAW = {"n": -np.pi / 2, "s": np.pi / 2, "e": np.pi, "w": 0.0}  # a front facing into the room


def _wall_rect(room: Rect, side: str, t: float, width: float, depth: float) -> Rect:
    """The footprint of a piece `width` wide, `depth` deep, against `side` of `room`, centred at `t` along it."""
    if side in ("n", "s"):
        y0 = room.y1 - depth if side == "n" else room.y0
        return Rect(t - width / 2, y0, t + width / 2, y0 + depth)
    x0 = room.x1 - depth if side == "e" else room.x0
    return Rect(x0, t - width / 2, x0 + depth, t + width / 2)


def _front_rect(room: Rect, side: str, foot: Rect, clear: float, side_clear: float) -> Rect:
    """The floor in front of a wall piece's footprint: `clear` deep, `side_clear` wider each side."""
    if side == "n":
        return Rect(foot.x0 - side_clear, foot.y0 - clear, foot.x1 + side_clear, foot.y0)
    if side == "s":
        return Rect(foot.x0 - side_clear, foot.y1, foot.x1 + side_clear, foot.y1 + clear)
    if side == "e":
        return Rect(foot.x0 - clear, foot.y0 - side_clear, foot.x0, foot.y1 + side_clear)
    return Rect(foot.x1, foot.y0 - side_clear, foot.x1 + clear, foot.y1 + side_clear)


def _side_span(room: Rect, side: str) -> tuple[float, float]:
    return (room.x0, room.x1) if side in ("n", "s") else (room.y0, room.y1)


def _door_zone(room: Rect, d: Doorway) -> Rect:
    """The floor in front of a doorway on `room`'s side, kept free of furniture."""
    lo, hi = d.span()
    lo, hi = lo - 0.25, hi + 0.25
    x, y = d.center
    if d.along == "x":
        return Rect(lo, room.y1 - DOOR_ZONE, hi, room.y1) if y > room.y1 else Rect(lo, room.y0, hi, room.y0 + DOOR_ZONE)
    return Rect(room.x1 - DOOR_ZONE, lo, room.x1, hi) if x > room.x1 else Rect(room.x0, lo, room.x0 + DOOR_ZONE, hi)


@dataclass
class _Placed:
    piece: Piece
    side: str  # "n", "s", "e", "w"; "free": faces +x
    foot: Rect
    width: float
    depth: float
    height: float


def _furnish(room: Room, doorways: list[Doorway], rng: np.random.Generator, tries: int = 60) -> list[_Placed] | None:
    """A place for each piece of the room's kind: against a wall, its footprint clear of the others'
    and of the floor kept in front of fronts and doorways; None when some piece finds none."""
    r = room.rect
    taken: list[Rect] = []
    keep: list[Rect] = [_door_zone(r, d) for d in doorways if room.name in d.rooms]
    out: list[_Placed] = []
    for piece in FURNITURE[room.kind]:
        w = float(rng.uniform(*piece.width)) * piece.count
        dp, h = float(rng.uniform(*piece.depth)), float(rng.uniform(*piece.height))
        clear = FRONT_CLEAR if piece.unit else VIEW_CLEAR
        footprint_depth = dp + (0.2 if piece.surface == "sofa" else 0.06 if piece.surface == "bed" else 0.0)
        foot_w = w + (0.32 if piece.surface == "sofa" else 0.0)
        found = None
        if piece.place == "free":
            for _ in range(tries):
                cx = float(rng.uniform(r.x0 + FREE_CLEAR + dp / 2, max(r.x0 + FREE_CLEAR + dp / 2, r.x1 - FREE_CLEAR - dp / 2)))
                cy = float(rng.uniform(r.y0 + FREE_CLEAR + w / 2, max(r.y0 + FREE_CLEAR + w / 2, r.y1 - FREE_CLEAR - w / 2)))
                foot = Rect(cx - dp / 2, cy - w / 2, cx + dp / 2, cy + w / 2)
                ring = Rect(foot.x0 - FREE_CLEAR, foot.y0 - FREE_CLEAR, foot.x1 + VIEW_CLEAR + 0.2, foot.y1 + FREE_CLEAR)
                if ring.inside(r) and not any(foot.overlaps(t) or ring.overlaps(t) for t in taken) \
                        and not any(foot.overlaps(k) for k in keep):
                    found = _Placed(piece, "free", foot, w, dp, h)
                    keep.append(ring)
                    break
        else:
            cands: list[tuple[str, float]] = []
            mate = next((p for p in out if p.piece.name == piece.beside and p.side != "free"), None) if piece.beside else None
            if mate is not None:  # beside its mate on the same wall, a hand's width apart, either side
                lo, hi = (mate.foot.x0, mate.foot.x1) if mate.side in ("n", "s") else (mate.foot.y0, mate.foot.y1)
                gap = float(rng.uniform(0.35, 0.5))
                cands += [(mate.side, hi + gap + w / 2), (mate.side, lo - gap - w / 2)]
            for _ in range(tries):
                side = SIDES[int(rng.integers(4))]
                a, b = _side_span(r, side)
                if b - a > foot_w:
                    cands.append((side, float(rng.uniform(a + foot_w / 2, b - foot_w / 2))))
            for side, t in cands:
                foot = _wall_rect(r, side, t, foot_w, footprint_depth)
                front = _front_rect(r, side, foot, clear, SIDE_CLEAR if piece.unit else 0.0)
                if not (foot.inside(r) and front.inside(r)):
                    continue
                if any(foot.overlaps(x) for x in taken + keep) or any(front.overlaps(x) for x in taken):
                    continue
                found = _Placed(piece, side, foot, w, dp, h)
                keep.append(front)
                break
        if found is None:
            return None
        taken.append(found.foot)
        out.append(found)
    return out


def _pieces_to_bodies(room: Room, placed: list[_Placed], rng: np.random.Generator) -> tuple[list[Unit], list[Surface]]:
    """Units and surfaces of the placed pieces, in the home's frame, ids named by the room. A unit's
    local +x is its front's outward normal, +y along the wall; a free piece faces +x."""
    units: list[Unit] = []
    surfaces: list[Surface] = []
    wood = _color(rng, [(0.55, 0.38, 0.25), (0.85, 0.82, 0.75), (0.35, 0.3, 0.28), (0.7, 0.6, 0.45)][int(rng.integers(4))], 0.05)
    count: dict[str, int] = {}
    for p in placed:
        pc = p.piece
        yaw = _SIDE_YAW.get(p.side, 0.0)
        normal = np.array([np.cos(yaw), np.sin(yaw)])  # the front's outward normal
        lateral = np.array([-np.sin(yaw), np.cos(yaw)])  # local +y
        centre = np.array(p.foot.center)
        fx, fy = p.foot.size
        along, out = (fx, fy) if p.side in ("n", "s") else (fy, fx)  # the footprint in the unit's frame
        k = count.get(pc.name, 0)
        count[pc.name] = k + 1
        base = f"{room.name}_{pc.name}"
        if pc.unit:
            color = _color(rng, wood, 0.04)
            uw = p.width / pc.count
            hinges = ["left", "right"] if pc.count == 2 else [str(rng.choice(["left", "right"]))]
            for j in range(pc.count):
                c = centre + lateral * (j - (pc.count - 1) / 2) * uw  # the first on the viewer's left (local -y)
                units.append(Unit(base if pc.count == 1 else f"{base}_{j}", pc.unit, float(c[0]), float(c[1]), yaw,
                                  uw, p.depth, p.height, color, n_drawers=pc.n_drawers,
                                  hinge=hinges[j] if pc.unit == "cabinet" else "", room=room.name,
                                  shelves=pc.shelves, handle_z=pc.handle_z, piece=base))
            if pc.top:
                c = centre + normal * 0.01  # a 1 cm overhang at the front, as a countertop's
                surfaces.append(Surface(f"{base}_top_0", float(c[0]), float(c[1]), yaw, p.width + 0.02, p.depth + 0.02,
                                        p.height + COUNTER_THICKNESS, 0.3, _color(rng, wood, 0.08), kind="countertop",
                                        room=room.name))
            continue
        # a surface piece: its receptacle is the seat, the mattress, the board or the top; its unit is
        # its footprint on the floor (a sofa's back and arms, a bed's headboard: behind, against the wall)
        c = centre + normal * (out - p.depth) / 2
        color = {"sofa": _color(rng, (0.4, 0.42, 0.48), 0.15), "bed": _color(rng, (0.9, 0.9, 0.88), 0.05),
                 "shelf": _color(rng, wood, 0.05)}.get(pc.surface, _color(rng, wood, 0.08))
        surfaces.append(Surface(f"{base}_{k}", float(c[0]), float(c[1]), yaw, p.width, p.depth, p.height,
                                0.3 if pc.surface == "shelf" else 0.35, color, kind=pc.surface, room=room.name))
        kind = {"shelf": "filler", "sofa": "sofa", "bed": "bed"}.get(pc.surface, "table")
        units.append(Unit(f"{base}_{k}_footprint", kind, float(centre[0]), float(centre[1]), yaw, along, out, p.height,
                          color, room=room.name))
    return units, surfaces


# ------------------------------------------------------------------------------------ the plan
def _kitchen_room(kitchen: KitchenLayout) -> Room:
    lx, ly = kitchen.room
    return Room("kitchen", "kitchen", Rect(-lx / 2, -ly / 2, lx / 2, ly / 2), kitchen.wall_color, kitchen.floor_color)


def _kitchen_blocks(kitchen: KitchenLayout) -> list[Rect]:
    """The kitchen's footprints as rectangles (its units stand square to the walls)."""
    out = []
    for corners, _ in kitchen.footprints():
        out.append(Rect(*corners.min(0), *corners.max(0)))
    return out


def _attach(parent: Room, side: str, size: tuple[float, float], rng: np.random.Generator) -> tuple[Rect, Doorway] | None:
    """A room of `size` beside `side` of `parent`, with a doorway in the wall they share; None when
    the wall is too short."""
    p = parent.rect
    sx, sy = size
    w = float(rng.uniform(*DOOR_WIDTH))
    need = w + 2 * DOOR_MARGIN
    if side in ("w", "e"):
        if min(sy, p.y1 - p.y0) < need:
            return None
        y0 = float(rng.uniform(p.y0 - sy + need, p.y1 - need))
        x0 = p.x0 - WALL - sx if side == "w" else p.x1 + WALL
        rect = Rect(x0, y0, x0 + sx, y0 + sy)
        lo, hi = max(p.y0, rect.y0), min(p.y1, rect.y1)
        c = float(rng.uniform(lo + DOOR_MARGIN + w / 2, hi - DOOR_MARGIN - w / 2))
        x = p.x0 - WALL / 2 if side == "w" else p.x1 + WALL / 2
        return rect, Doorway((parent.name, ""), (x, c), "y", w)
    if min(sx, p.x1 - p.x0) < need:
        return None
    x0 = float(rng.uniform(p.x0 - sx + need, p.x1 - need))
    y0 = p.y0 - WALL - sy if side == "s" else p.y1 + WALL
    rect = Rect(x0, y0, x0 + sx, y0 + sy)
    lo, hi = max(p.x0, rect.x0), min(p.x1, rect.x1)
    c = float(rng.uniform(lo + DOOR_MARGIN + w / 2, hi - DOOR_MARGIN - w / 2))
    y = p.y0 - WALL / 2 if side == "s" else p.y1 + WALL / 2
    return rect, Doorway((parent.name, ""), (c, y), "x", w)


def _other_kinds(rng: np.random.Generator) -> list[str]:
    """1 to 4 room kinds besides the kitchen: an entry or a hallway counts as one choice."""
    n = int(rng.choice([1, 2, 3, 4], p=[0.2, 0.3, 0.3, 0.2]))
    pool = ["living_room", "bedroom", "passage", "bathroom", "study"]
    weights = np.array([1.4, 1.4, 1.2, 0.9, 0.8])
    picks = list(rng.choice(pool, size=n, replace=False, p=weights / weights.sum()))
    return [("entry" if rng.random() < 0.5 else "hallway") if k == "passage" else str(k) for k in picks]


def generate_home(seed: int, max_tries: int = 40) -> HomeLayout:
    """The home of `seed` (same seed, same home): the kitchen of `seed` and 1-4 more rooms, furnished.

    Guarantees (tests/test_home.py checks them over many seeds): 2-5 rooms, each of its own kind,
    every room reached from the kitchen through doorways, every piece of `FURNITURE` of every room
    placed, every receptacle's front on floor the robot can reach from every other.
    """
    from tasks.floorplan import FloorPlan

    kitchen = generate_layout(seed)
    rng = np.random.default_rng([int(seed), HOME_SEED])
    kinds = _other_kinds(rng)
    for _ in range(max_tries):
        home = _try_home(seed, kitchen, kinds, rng)
        if home is None:
            continue
        plan = FloorPlan.from_home(home)
        reach = plan.reachable_from(home.kitchen_door_side())
        if all(_reachable_front(plan, reach, r) for r in home_receptacles(home)):
            return home
    raise RuntimeError(f"home {seed}: no plan with every front reachable in {max_tries} draws")


VIEW_POSES = [(d, lat) for d in (1.0, 1.2, 0.85, 1.4) for lat in (0.0, 0.2, -0.2, 0.4, -0.4)]  # policies.robot.sweep's


def _reachable_front(plan, reach: np.ndarray, rec: Receptacle) -> bool:
    """Whether the robot can stand at a door's or drawer's standoff, or at one of the poses a surface is
    looked at from, on floor connected to `reach`."""
    poses = [rec.standoff()] if rec.articulated else [rec.standoff(d, lat) for d, lat in VIEW_POSES]
    return any(plan.is_free(p[:2]) and reach[plan.to_cell(p[:2])] for p in poses)


def _try_home(seed: int, kitchen: KitchenLayout, kinds: list[str], rng: np.random.Generator) -> HomeLayout | None:
    """One draw of the plan and the furniture, or None when something did not fit."""
    rooms = [_kitchen_room(kitchen)]
    doorways: list[Doorway] = []
    blocks = _kitchen_blocks(kitchen)
    for kind in kinds:
        (ax, bx), (ay, by) = ROOM_SIZES[kind]
        size = (float(rng.uniform(ax, bx)), float(rng.uniform(ay, by)))
        if rng.random() < 0.5:
            size = size[::-1]
        placed = None
        for _ in range(60):
            weights = np.array([HUB_WEIGHT.get(r.kind, 0.7) for r in rooms])
            parent = rooms[int(rng.choice(len(rooms), p=weights / weights.sum()))]
            side = SIDES[int(rng.integers(4))]
            if parent.kind == "kitchen" and side == "e":  # the kitchen's runs stand on its east wall
                continue
            got = _attach(parent, side, size, rng)
            if got is None:
                continue
            rect, door = got
            if any(rect.overlaps(r.rect, WALL) for r in rooms):
                continue
            if parent.kind == "kitchen" and any(_door_zone(parent.rect, door).overlaps(b, 0.05) for b in blocks):
                continue
            placed = (rect, Doorway((parent.name, kind), door.center, door.along, door.width))
            break
        if placed is None:
            return None
        look = np.random.default_rng([int(seed), HOME_SEED, len(rooms)])
        rooms.append(Room(kind, kind, placed[0], _color(look, (0.88, 0.87, 0.82), 0.06), _color(look, (0.55, 0.47, 0.38), 0.1)))
        doorways.append(placed[1])
    units = [replace(u, id=f"kitchen_{u.id}", room="kitchen") for u in kitchen.units]
    surfaces = [replace(s, id=f"kitchen_{s.id}", room="kitchen", kind=s.body) for s in kitchen.surfaces]
    for room in rooms[1:]:
        placed = _furnish(room, doorways, rng)
        if placed is None:
            return None
        u, s = _pieces_to_bodies(room, placed, rng)
        units += u
        surfaces += s
    e = Rect(min(r.rect.x0 for r in rooms), min(r.rect.y0 for r in rooms), max(r.rect.x1 for r in rooms),
             max(r.rect.y1 for r in rooms))
    return HomeLayout(seed=seed, room=(e.x1 - e.x0 + WALL, e.y1 - e.y0 + WALL), units=units, surfaces=surfaces,
                      wall_color=kitchen.wall_color, floor_color=kitchen.floor_color, rooms=rooms, doorways=doorways,
                      kitchen=kitchen)


def wall_strips(home: HomeLayout) -> list[tuple[str, Rect]]:
    """Every room's walls as (room name, strip): the half of each wall on its side, WALL / 2 thick
    outside its interior (corners closed), cut where a doorway opens."""
    out = []
    h = WALL / 2
    for room in home.rooms:
        r = room.rect
        sides = {"w": Rect(r.x0 - h, r.y0 - h, r.x0, r.y1 + h), "e": Rect(r.x1, r.y0 - h, r.x1 + h, r.y1 + h),
                 "s": Rect(r.x0 - h, r.y0 - h, r.x1 + h, r.y0), "n": Rect(r.x0 - h, r.y1, r.x1 + h, r.y1 + h)}
        for side, strip in sides.items():
            along = "x" if side in ("n", "s") else "y"
            cuts = sorted(d.span() for d in home.doorways if room.name in d.rooms and d.along == along
                          and d.gap().overlaps(strip))
            lo = strip.x0 if along == "x" else strip.y0
            end = strip.x1 if along == "x" else strip.y1
            for a, b in cuts + [(end, end)]:
                if a - lo > 1e-6:
                    out.append((room.name, Rect(lo, strip.y0, a, strip.y1) if along == "x" else Rect(strip.x0, lo, strip.x1, a)))
                lo = b
    return out


# ------------------------------------------------------------------------------------ receptacles
def _kitchen_name(rec: Receptacle) -> Receptacle:
    """A kitchen receptacle as the home names it: `kitchen_` before its id, its joint and its unit. A
    surface keeps the kind its kitchen id names ("countertop_0": like a "countertop"), which the
    language prior describes it by (perception.text.receptacle_kind reads a kitchen surface's kind
    from its id, and the home's id no longer ends in it)."""
    like = rec.like or ("" if rec.articulated else re.sub(r"_\d+$", "", rec.id))
    return replace(rec, id=f"kitchen_{rec.id}", unit_id=f"kitchen_{rec.unit_id}",
                   joint=f"kitchen_{rec.joint}" if rec.joint else None, room="kitchen", like=like)


def home_receptacles(home: HomeLayout) -> list[Receptacle]:
    """Every receptacle of the home, room by room in the plan's order, ids named by room: the kitchen's
    as the kitchen of the seed has them (`kitchen_` + id), then each room's units' drawers and
    compartments and its surfaces."""
    out = [_kitchen_name(r) for r in layout_receptacles(home.kitchen)]
    for room in home.rooms[1:]:
        counters: dict[str, list[int]] = {}  # per piece: its units' drawers or compartments, numbered on
        for u in home.units:
            if u.room == room.name and u.kind in ("cabinet", "drawers"):
                out.extend(_base_unit_receptacles(u, counters.setdefault(u.piece, [0])))
        for s in home.surfaces:
            if s.room != room.name:
                continue
            piece = s.id[len(room.name) + 1:].rsplit("_", 1)[0]
            like = "shelf" if s.body == "shelf" else TOP_LIKE.get(piece.removesuffix("_top"), "table")
            out.append(Receptacle(
                id=s.id, kind="surface", unit_id=s.id,
                local_center=np.array([0.0, 0.0, s.top + s.clearance / 2]),
                local_half=np.array([s.depth / 2 - 0.02, s.width / 2 - 0.02, s.clearance / 2]),
                unit_pose=(s.x, s.y, s.yaw), front_x=s.depth / 2, room=room.name, like=like))
    return out


def room_of(receptacle_id: str) -> str | None:
    """The room a home's receptacle id names ("bedroom_nightstand_drawer_0" -> "bedroom"), else None
    (a kitchen scene's ids name no room)."""
    for kind in sorted(ROOM_KINDS, key=len, reverse=True):
        if receptacle_id.startswith(kind + "_"):
            return kind
    return None


__all__ = ["ROOM_KINDS", "WALL", "Rect", "Doorway", "Room", "HomeLayout", "Piece", "FURNITURE", "generate_home",
           "home_receptacles", "room_of", "wall_strips"]
