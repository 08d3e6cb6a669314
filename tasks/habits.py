"""Habits: where each object is usually kept, and placements sampled from them.

A habit gives, per object, a list of clusters: a receptacle id, a weight, a mean position inside the
receptacle (metres, in the interior box's frame, relative to its centre; the height is ignored since
objects rest on the receptacle's floor) and a noise std in metres. The JSON form is

    {"objects": {"apple": [{"receptacle": "fridge_shelf_1", "weight": 0.7, "mean": [0, 0.1, 0], "std": 0.05},
                           {"receptacle": "table_0", "weight": 0.3, "mean": [0, 0, 0], "std": 0.1}], ...}}

Placements follow the habit's law: a cluster is drawn by weight and keeps its receptacle; a spot
that collides or leaves the interior is redrawn in that cluster, then uniformly in the same
receptacle, and a receptacle too crowded for its objects is packed again with uniform spots. So
an object lands in a receptacle with the probability `effective_law` gives (what the oracle is
told): the habit's weights after dropping the clusters whose receptacle cannot hold the object at
all (too tall, too wide), renormalised. Placements never interpenetrate (discs in the receptacle's
floor plane) and never leave the receptacle (the footprint stays inside the interior box).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from tasks.objects import get_spec
from tasks.receptacles import Box, Receptacle

WALL_GAP = 0.005  # metres between an object's footprint and the interior's walls
OBJECT_GAP = 0.01  # metres between two objects' footprints
HEAD_ROOM = 0.01  # metres above an object, below the receptacle's ceiling
FIELDS = ("receptacle", "weight", "mean", "std")


@dataclass(frozen=True)
class Cluster:
    receptacle: str
    weight: float
    mean: tuple[float, float, float] = (0.0, 0.0, 0.0)
    std: float = 0.05  # inf: anywhere in the receptacle, uniformly (objects a habit does not mention)


def _distribution(clusters: Iterable[Cluster]) -> dict[str, float]:
    """Receptacle -> probability: the clusters' weights summed per receptacle, divided by their total."""
    cl = list(clusters)
    tot = sum(c.weight for c in cl)
    out: dict[str, float] = {}
    for c in cl:
        out[c.receptacle] = out.get(c.receptacle, 0.0) + c.weight / tot
    return out


def _number(name: str, i: int, key: str, v: Any, non_negative: bool = True) -> float:
    """A habit field as a float; anything else is a one-line ValueError naming object and field."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or (non_negative and v < 0):
        need = "a finite number >= 0" if non_negative else "finite numbers"
        raise ValueError(f"bad cluster for {name!r} (cluster {i}): {key!r} must be {need}, got {v!r}")
    return float(v)


def _cluster(name: str, i: int, c: Any) -> Cluster:
    """One cluster of a habit file, every field checked."""
    where = f"bad cluster for {name!r} (cluster {i})"
    if not isinstance(c, dict):
        raise ValueError(f"{where}: must be an object with {', '.join(FIELDS)}, got {c!r}")
    unknown = sorted(set(c) - set(FIELDS))
    if unknown:
        raise ValueError(f"{where}: unknown field {unknown[0]!r}; the fields are {', '.join(FIELDS)}")
    rid = c.get("receptacle")
    if not isinstance(rid, str) or not rid:
        raise ValueError(f"{where}: 'receptacle' must be a receptacle id such as \"drawer_0\", got {rid!r}")
    mean = c.get("mean", (0.0, 0.0, 0.0))
    if not isinstance(mean, (list, tuple)) or len(mean) != 3:
        raise ValueError(f"{where}: 'mean' must be 3 numbers [x, y, z], got {mean!r}")
    return Cluster(rid, _number(name, i, "weight", c.get("weight", 1.0)),
                   tuple(_number(name, i, "mean", v, non_negative=False) for v in mean),
                   _number(name, i, "std", c.get("std", 0.05)))


@dataclass
class Habit:
    clusters: dict[str, list[Cluster]] = field(default_factory=dict)

    @classmethod
    def from_dict(cls, data: dict) -> "Habit":
        if not isinstance(data, dict) or not isinstance(data.get("objects"), dict):
            raise ValueError('a habit must be a JSON object {"objects": {"<object>": [clusters...]}}')
        out: dict[str, list[Cluster]] = {}
        for name, clusters in data["objects"].items():
            get_spec(name)
            if not isinstance(clusters, list) or not clusters:
                raise ValueError(f"habit for {name!r} must be a non-empty list of clusters, got {clusters!r}")
            cl = [_cluster(name, i, c) for i, c in enumerate(clusters)]
            if sum(c.weight for c in cl) <= 0:
                raise ValueError(f"habit for {name!r}: weights sum to zero")
            out[name] = cl
        return cls(out)

    @classmethod
    def load(cls, path: str | Path) -> "Habit":
        from memory.jsonfiles import load_json

        p = Path(path)
        data = load_json(p, "habit file")
        try:
            return cls.from_dict(data)
        except (ValueError, KeyError) as e:  # one line naming the file, then the object and the field
            raise ValueError(f"habit file {p}: {e.args[0] if e.args else e}") from None

    def to_dict(self) -> dict:
        return {"objects": {n: [{"receptacle": c.receptacle, "weight": c.weight, "mean": list(c.mean), "std": c.std}
                                for c in cl] for n, cl in self.clusters.items()}}

    def check(self, receptacle_ids: set[str]) -> None:
        """Raise if a cluster names a receptacle the kitchen does not have."""
        for name, cl in self.clusters.items():
            for c in cl:
                if c.receptacle not in receptacle_ids:
                    raise ValueError(f"habit for {name!r} names receptacle {c.receptacle!r}, which this kitchen "
                                     f"does not have; it has: {', '.join(sorted(receptacle_ids))}")

    def distribution(self, name: str) -> dict[str, float]:
        """The habit's probability of each receptacle for `name`, before any layout drops a cluster
        (placements follow `effective_law`)."""
        return _distribution(self.clusters[name])


def _c(r, w, m=(0.0, 0.0), s=0.05):
    return Cluster(r, w, (m[0], m[1], 0.0), s)


# Receptacles every layout has (see tasks.layout.generate_layout): drawer_0..drawer_3, cabinet_0,
# cabinet_1, fridge_shelf_0, fridge_shelf_1, countertop_0, shelf_0, table_0.
DEFAULT_HABIT = Habit({
    "apple": [_c("fridge_shelf_1", 0.6, (0.0, 0.08)), _c("table_0", 0.3), _c("countertop_0", 0.1)],
    "tomato": [_c("fridge_shelf_0", 0.7, (0.05, -0.1)), _c("countertop_0", 0.3, (0.0, 0.3))],
    "lettuce": [_c("fridge_shelf_0", 0.8, (0.0, 0.1)), _c("countertop_0", 0.2)],
    "potato": [_c("cabinet_0", 0.6, (0.05, 0.0)), _c("drawer_3", 0.4)],
    "bowl": [_c("cabinet_1", 0.6), _c("shelf_0", 0.3), _c("table_0", 0.1)],
    "mug": [_c("shelf_0", 0.5, (0.0, -0.2)), _c("countertop_0", 0.3, (0.0, -0.3)), _c("table_0", 0.2)],
    "fork": [_c("drawer_0", 0.8, (0.0, -0.1), 0.04), _c("table_0", 0.2, (0.1, 0.2))],
    "bottle": [_c("fridge_shelf_1", 0.5, (-0.05, -0.12)), _c("countertop_0", 0.5, (0.0, 0.5))],
    "bread": [_c("countertop_0", 0.5, (0.0, -0.5)), _c("cabinet_1", 0.3), _c("drawer_2", 0.2)],
    # not the wall shelf: 8 mm of keys above the robot's eyes show a few pixel rows at best (tasks.visibility)
    "keys": [_c("drawer_1", 0.6, (0.05, 0.1)), _c("table_0", 0.25, (-0.1, -0.3)), _c("countertop_0", 0.15, (0.0, 0.3))],
    "wallet": [_c("drawer_1", 0.5, (0.0, -0.1)), _c("table_0", 0.5, (0.0, 0.3))],
    "phone": [_c("table_0", 0.6, (0.1, 0.0)), _c("countertop_0", 0.3), _c("drawer_2", 0.1)],
    "sponge": [_c("countertop_0", 0.7, (0.05, 0.6)), _c("cabinet_0", 0.3, (0.1, 0.0))],
})


def _k(r, w, m=(0.0, 0.0), s=0.05):
    """A cluster in a home's kitchen: the kitchen's receptacle id, as the home names it."""
    return _c(f"kitchen_{r}", w, m, s)


# The habit of every home (HomeSearch-v1): each object's kitchen places, with the default habit's
# spots, and places in the other rooms (entry, hallway, bedroom, living room, study, bathroom). A home
# lacks some rooms: their clusters are dropped there and the rest renormalised (`absent_rooms`); the
# kitchen's, which every home has, keep every object placeable. Only places the robot can see
# (tasks.visibility; `habit check` names any it cannot).
DEFAULT_HOME_HABIT = Habit({
    "keys": [_c("entry_console_0", 0.35, (0.0, 0.15)), _c("hallway_console_drawer_0", 0.3, (0.0, 0.05), 0.04),
             _c("bedroom_nightstand_top_0", 0.2), _c("living_room_coffee_table_0", 0.1, (0.05, -0.2)),
             _k("drawer_1", 0.15, (0.05, 0.1)), _k("table_0", 0.1, (-0.1, -0.3))],
    "wallet": [_c("hallway_console_drawer_0", 0.35, (0.0, -0.1), 0.04), _c("entry_console_0", 0.2, (0.0, -0.2)),
               _c("bedroom_nightstand_drawer_0", 0.2, (0.0, 0.0), 0.04), _c("study_desk_drawer_0", 0.15, (0.0, 0.0), 0.04),
               _k("drawer_1", 0.15, (0.0, -0.1)), _k("table_0", 0.1, (0.0, 0.3))],
    "phone": [_c("bedroom_nightstand_top_0", 0.35), _c("living_room_sofa_0", 0.2, (0.0, 0.3), 0.1),
              _c("living_room_coffee_table_0", 0.15), _c("study_desk_0", 0.15, (0.0, 0.3)),
              _k("table_0", 0.15, (0.1, 0.0)), _k("countertop_0", 0.1)],
    "mug": [_c("living_room_coffee_table_0", 0.3, (0.0, 0.2)), _c("study_desk_0", 0.2, (0.05, -0.3)),
            _c("bedroom_nightstand_top_0", 0.1), _k("shelf_0", 0.2, (0.0, -0.2)), _k("countertop_0", 0.15, (0.0, -0.3))],
    "bottle": [_k("fridge_shelf_1", 0.4, (-0.05, -0.12)), _k("countertop_0", 0.2, (0.0, 0.5)),
               _c("bedroom_nightstand_top_0", 0.15), _c("living_room_tv_cabinet_0", 0.15), _c("study_desk_0", 0.1)],
    "apple": [_k("fridge_shelf_1", 0.45, (0.0, 0.08)), _k("table_0", 0.2), _k("countertop_0", 0.1),
              _c("living_room_coffee_table_0", 0.2, (0.0, -0.2)), _c("study_desk_0", 0.05)],
    "tomato": list(DEFAULT_HABIT.clusters["tomato"]),
    "lettuce": list(DEFAULT_HABIT.clusters["lettuce"]),
    "potato": list(DEFAULT_HABIT.clusters["potato"]),
    "bowl": [_k("cabinet_1", 0.5), _k("shelf_0", 0.2), _k("table_0", 0.15), _c("living_room_coffee_table_0", 0.15)],
    "fork": list(DEFAULT_HABIT.clusters["fork"]),
    "bread": list(DEFAULT_HABIT.clusters["bread"]),
    "sponge": [_k("countertop_0", 0.5, (0.05, 0.6)), _k("cabinet_0", 0.1, (0.1, 0.0)), _c("bathroom_vanity_0", 0.25),
               _c("bathroom_vanity_top_0", 0.15, (0.0, 0.15))],
})
for _name in ("tomato", "lettuce", "potato", "fork", "bread"):  # the kitchen's own, named as the home names them
    DEFAULT_HOME_HABIT.clusters[_name] = [Cluster(f"kitchen_{c.receptacle}", c.weight, c.mean, c.std)
                                          for c in DEFAULT_HABIT.clusters[_name]]
del _name


@dataclass(frozen=True)
class Placement:
    """Where one object starts: its receptacle and world pose (position, yaw about z)."""

    name: str
    receptacle: str
    position: np.ndarray
    yaw: float


class PlacementError(ValueError):
    """A placement that cannot be made (an object no receptacle of its habit holds, a receptacle too
    crowded): a ValueError the user can fix with the habit, and one a long run skips."""


# ------------------------------------------------------------------------------------ fit and law
Shape = tuple[float, float, float]  # (height, footprint radius, lowest z) in metres


@lru_cache(maxsize=None)
def object_shape(name: str) -> Shape:
    """(height, footprint radius, lowest z) of an object: read from its meshes once, placing needs them often."""
    spec = get_spec(name)
    lo, hi = spec.bounds()
    return float(hi[2] - lo[2]), spec.footprint_radius(), float(lo[2])


def shape_of(name: str, shapes: Mapping[str, Shape] | None = None) -> Shape:
    """`name`'s shape: from `shapes` (a world's instances) when it names it, else the classic object's."""
    return shapes[name] if shapes and name in shapes else object_shape(name)


def _misfit(name: str | Shape, rec: Receptacle) -> str:
    """Why `rec` can never hold `name` (an object, or a Shape) ("" when it can)."""
    height, radius, _ = object_shape(name) if isinstance(name, str) else name
    if height + HEAD_ROOM > 2 * rec.local_half[2]:
        return f"too tall ({height:.3f} m) for {rec.id} ({2 * rec.local_half[2]:.3f} m high)"
    if radius + WALL_GAP > min(rec.local_half[:2]):
        return (f"too wide (footprint {2 * radius:.3f} m, {2 * (radius + WALL_GAP):.3f} m with the wall gaps) "
                f"for {rec.id} ({2 * min(rec.local_half[:2]):.3f} m)")
    return ""


def fits(name: str | Shape, rec: Receptacle) -> bool:
    """Whether receptacle `rec` can hold object `name` (or an object of that Shape): head room above it, and a free spot for its
    footprint disc away from the walls (the rule placement uses)."""
    return not _misfit(name, rec)


@dataclass(frozen=True)
class DroppedCluster:
    """A habit cluster a layout cannot honour: its receptacle cannot hold the object."""

    object: str
    receptacle: str
    weight: float
    reason: str

    def to_json(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Law:
    """The law placements follow in one layout: per object, the habit's clusters its receptacles can
    hold (weights as the habit gives them), and the clusters dropped because they cannot."""

    clusters: dict[str, tuple[Cluster, ...]]
    dropped: tuple[DroppedCluster, ...] = ()

    def distribution(self, name: str) -> dict[str, float]:
        """Receptacle -> probability for `name`: the kept weights divided by their own sum."""
        return _distribution(self.clusters[name])


def absent_rooms(habit: Habit, receptacles: Sequence[Receptacle]) -> dict[str, str]:
    """In a home (receptacles named by room), the receptacles `habit` names in rooms this home lacks,
    each with the reason: one habit serves every home, and a cluster in a bedroom a home has not got
    is dropped there, as a cluster in a receptacle too small is. Empty in a kitchen scene."""
    rooms = {r.room for r in receptacles if r.room}
    if not rooms:
        return {}
    from tasks.home import room_of

    have = {r.id for r in receptacles}
    out = {}
    for cl in habit.clusters.values():
        for c in cl:
            room = room_of(c.receptacle)
            if c.receptacle not in have and room is not None and room not in rooms:
                out[c.receptacle] = f"this home has no {room.replace('_', ' ')}"
    return out


def effective_law(habit: Habit, receptacles: Sequence[Receptacle], names: Iterable[str] | None = None,
                  shapes: Mapping[str, Shape] | None = None) -> Law:
    """The law placements of `names` (default: the habit's objects) follow among `receptacles`.

    Clusters whose receptacle cannot hold the object are dropped (and reported) before any
    sampling; objects the habit does not mention go uniformly to any receptacle they fit. `shapes`:
    the objects' shapes where they are not the classic objects' (a world's instances). In a home,
    clusters in rooms it lacks are dropped too (`absent_rooms`). An object left with no cluster of
    positive weight is a PlacementError, so it fails before the simulator.
    """
    recs = {r.id: r for r in receptacles}
    absent = absent_rooms(habit, receptacles)
    habit.check(set(recs) | set(absent))
    kept: dict[str, tuple[Cluster, ...]] = {}
    dropped: list[DroppedCluster] = []
    for name in (habit.clusters if names is None else names):
        cl: list[Cluster] = []
        for c in habit.clusters.get(name) or [Cluster(r.id, 1.0, std=math.inf) for r in receptacles]:
            why = absent.get(c.receptacle) or _misfit(shape_of(name, shapes), recs[c.receptacle])
            if not why:
                cl.append(c)
            elif name in habit.clusters:
                dropped.append(DroppedCluster(name, c.receptacle, c.weight, why))
        if sum(c.weight for c in cl) <= 0:
            reasons = "".join(f"; {d.reason}" for d in dropped if d.object == name)
            raise PlacementError(f"{name!r} fits in none of its habit's receptacles{reasons}")
        kept[name] = tuple(cl)
    return Law(kept, tuple(dropped))


# ------------------------------------------------------------------------------------ placing
def resting_position(shape: Shape, box: Box, local_xy: np.ndarray) -> np.ndarray:
    """World position of an object of `shape` resting on the floor of interior `box` at `local_xy`
    (interior frame)."""
    local = np.array([local_xy[0], local_xy[1], -box.half_extents[2] - shape[2] + 0.003])
    return box.center + box.rotation @ local


@dataclass(frozen=True)
class _Want:
    """One object bound for a receptacle: where its spot is drawn from first."""

    name: str
    radius: float
    mean: tuple[float, float] | None = None  # the cluster's mean spot, or an explicit one; None: uniform
    std: float = math.inf
    pinned: bool = False  # `mean` is an explicit spot: tried first on every packing


def _first_free(candidates: np.ndarray, half: np.ndarray, taken: list[tuple[np.ndarray, float]],
                radius: float) -> np.ndarray | None:
    """The first candidate spot (N, 2) inside `half` and clear of every taken disc, else None."""
    ok = np.all(np.abs(candidates) <= half, axis=1)
    for q, rq in taken:
        ok &= np.hypot(*(candidates - q).T) >= radius + rq + OBJECT_GAP
    i = int(np.argmax(ok))
    return candidates[i] if ok[i] else None


def _pack(rec: Receptacle, wants: list[_Want], rng: np.random.Generator, tries: int,
          repacks: int) -> dict[str, np.ndarray]:
    """Spots (interior frame) for every object bound for `rec`, inside it and apart. The first packing
    draws each spot from its cluster (`tries` draws), then uniformly (`tries` more); when an object
    finds no spot, the receptacle is packed again from scratch with uniform spots, largest first
    (pinned spots first), so a crowded receptacle still gets the objects its clusters drew."""
    for attempt in range(repacks + 1):
        order = wants if attempt == 0 else sorted(wants, key=lambda w: (not w.pinned, -w.radius))
        taken: list[tuple[np.ndarray, float]] = []
        spots: dict[str, np.ndarray] = {}
        for w in order:
            half = rec.local_half[:2] - w.radius - WALL_GAP
            cands = [rng.uniform(-1, 1, (tries, 2)) * half]
            if w.pinned:
                cands.insert(0, np.asarray(w.mean, float)[None])
            elif w.mean is not None and attempt == 0:
                cands.insert(0, np.asarray(w.mean, float) + rng.normal(0, w.std, (tries, 2)))
            xy = _first_free(np.concatenate(cands), half, taken, w.radius)
            if xy is None:
                break
            taken.append((xy, w.radius))
            spots[w.name] = xy
        else:
            return spots
    others = ", ".join(x.name for x in wants if x.name != w.name) or "nothing"
    raise PlacementError(f"no free spot for {w.name!r} in {rec.id!r} beside {others} (packed {repacks + 1} times)")


def pack_more(rec: Receptacle, placed: Sequence[tuple[str, float, np.ndarray]],
              more: Sequence[tuple[str, float]], rng: np.random.Generator, tries: int) -> dict[str, np.ndarray]:
    """Spots (interior frame) for `more` objects (name, footprint radius) in `rec` beside those
    already `placed` there (name, radius, world position), uniform draws; an object with no free spot
    after `tries` draws is left out of the answer (clutter: placed where there is room)."""
    box = rec.box
    taken = [((box.rotation.T @ (np.asarray(p, float) - box.center))[:2], r) for _, r, p in placed]
    spots = {}
    for name, radius in more:
        half = rec.local_half[:2] - radius - WALL_GAP
        if np.any(half < 0):
            continue
        xy = _first_free(rng.uniform(-1, 1, (tries, 2)) * half, half, taken, radius)
        if xy is not None:
            taken.append((xy, radius))
            spots[name] = xy
    return spots


def place_objects(names: list[str], receptacles: list[Receptacle], rng: np.random.Generator,
                  habit: Habit | None = None, explicit: dict | None = None, max_tries: int = 200,
                  max_repacks: int = 50, shapes: Mapping[str, Shape] | None = None) -> list[Placement]:
    """Sample a placement for every object in `names`.

    `explicit` maps object -> receptacle id, or -> {"receptacle": id, "local": [x, y]} (in the
    interior frame, relative to its centre); other objects follow `effective_law(habit)` (default
    DEFAULT_HABIT): each draws a cluster and keeps its receptacle whatever the spots do (see
    `_pack`); a receptacle that cannot take its objects after `max_repacks` packings is a
    PlacementError naming object and receptacle. `shapes`: as for `effective_law`.
    """
    habit = habit or DEFAULT_HABIT
    recs = {r.id: r for r in receptacles}
    explicit = dict(explicit or {})
    for n in explicit:
        if n not in names:
            raise PlacementError(f"explicit placement names {n!r}, which is not in this kitchen's objects: {', '.join(names)}")
    law = effective_law(habit, receptacles, [n for n in names if n not in explicit], shapes)
    bound: dict[str, list[_Want]] = {}  # receptacle -> its objects, explicit ones first
    for name in [n for n in names if n in explicit]:
        e = explicit[name]
        rid, local = (e, None) if isinstance(e, str) else (e.get("receptacle"), e.get("local"))
        if rid not in recs:
            raise PlacementError(f"explicit placement of {name!r} names unknown receptacle {rid!r}")
        if not fits(shape_of(name, shapes), recs[rid]):
            raise PlacementError(f"{name!r} does not fit in {rid!r}: {_misfit(shape_of(name, shapes), recs[rid])}")
        mean = None if local is None else tuple(np.asarray(local, float)[:2])
        bound.setdefault(rid, []).append(_Want(name, shape_of(name, shapes)[1], mean, pinned=local is not None))
    for name in [n for n in names if n not in explicit]:
        cl = law.clusters[name]
        w = np.array([c.weight for c in cl], float)
        c = cl[rng.choice(len(cl), p=w / w.sum())]
        mean = tuple(c.mean[:2]) if math.isfinite(c.std) else None
        bound.setdefault(c.receptacle, []).append(_Want(name, shape_of(name, shapes)[1], mean, c.std))
    where: dict[str, tuple[str, np.ndarray]] = {}
    for rid, wants in bound.items():
        where.update({n: (rid, xy) for n, xy in _pack(recs[rid], wants, rng, max_tries, max_repacks).items()})
    boxes = {rid: recs[rid].box for rid in bound}  # a Box is built per call of `.box`: once each here
    return [Placement(n, where[n][0], resting_position(shape_of(n, shapes), boxes[where[n][0]], where[n][1]),
                      float(rng.uniform(-np.pi, np.pi))) for n in names]
