"""Habits: where each object is usually kept, and placements sampled from them.

A habit gives, per object, a list of clusters: a receptacle id, a weight, a mean position inside the
receptacle (metres, in the interior box's frame, relative to its centre; the height is ignored since
objects rest on the receptacle's floor) and a noise std in metres. The JSON form is

    {"objects": {"apple": [{"receptacle": "fridge_shelf_1", "weight": 0.7, "mean": [0, 0.1, 0], "std": 0.05},
                           {"receptacle": "table_0", "weight": 0.3, "mean": [0, 0, 0], "std": 0.1}], ...}}

Placements never interpenetrate (discs in the receptacle's floor plane) and never leave the
receptacle (the object's footprint stays inside the interior box; objects too tall for a
receptacle are refused).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tasks.objects import get_spec
from tasks.receptacles import Receptacle


@dataclass(frozen=True)
class Cluster:
    receptacle: str
    weight: float
    mean: tuple[float, float, float] = (0.0, 0.0, 0.0)
    std: float = 0.05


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
            if not clusters:
                raise ValueError(f"habit for {name!r} has no clusters")
            cl = []
            for c in clusters:
                try:
                    cl.append(Cluster(str(c["receptacle"]), float(c.get("weight", 1.0)),
                                      tuple(float(v) for v in c.get("mean", (0, 0, 0))), float(c.get("std", 0.05))))
                except (KeyError, TypeError) as e:
                    raise ValueError(f"bad cluster for {name!r}: {c!r} ({e})") from None
                if cl[-1].weight < 0 or cl[-1].std < 0 or len(cl[-1].mean) != 3:
                    raise ValueError(f"bad cluster for {name!r}: weight and std must be >= 0, mean has 3 numbers")
            if sum(c.weight for c in cl) <= 0:
                raise ValueError(f"habit for {name!r}: weights sum to zero")
            out[name] = cl
        return cls(out)

    @classmethod
    def load(cls, path: str | Path) -> "Habit":
        p = Path(path)
        if not p.exists():
            raise FileNotFoundError(f"habit file not found: {p}")
        try:
            data = json.loads(p.read_text())
        except json.JSONDecodeError as e:
            raise ValueError(f"habit file {p} is not valid JSON: {e}") from None
        return cls.from_dict(data)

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
        """The habit's probability of each receptacle for `name`."""
        cl = self.clusters[name]
        tot = sum(c.weight for c in cl)
        out: dict[str, float] = {}
        for c in cl:
            out[c.receptacle] = out.get(c.receptacle, 0.0) + c.weight / tot
        return out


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
    "keys": [_c("drawer_1", 0.6, (0.05, 0.1)), _c("table_0", 0.25, (-0.1, -0.3)), _c("shelf_0", 0.15, (0.0, 0.3))],
    "wallet": [_c("drawer_1", 0.5, (0.0, -0.1)), _c("table_0", 0.5, (0.0, 0.3))],
    "phone": [_c("table_0", 0.6, (0.1, 0.0)), _c("countertop_0", 0.3), _c("drawer_2", 0.1)],
    "sponge": [_c("countertop_0", 0.7, (0.05, 0.6)), _c("cabinet_0", 0.3, (0.1, 0.0))],
})


@dataclass(frozen=True)
class Placement:
    """Where one object starts: its receptacle and world pose (position, yaw about z)."""

    name: str
    receptacle: str
    position: np.ndarray
    yaw: float


class PlacementError(ValueError):
    pass


def _fits(spec_name: str, rec: Receptacle) -> bool:
    e = get_spec(spec_name).extents()
    return e[2] + 0.01 <= 2 * rec.local_half[2] and get_spec(spec_name).footprint_radius() * 2 <= 2 * min(rec.local_half[:2])


def _resting_position(name: str, rec: Receptacle, local_xy: np.ndarray) -> np.ndarray:
    box = rec.box
    lo, _ = get_spec(name).bounds()
    local = np.array([local_xy[0], local_xy[1], -box.half_extents[2] - lo[2] + 0.003])
    return box.center + box.rotation @ local


def place_objects(names: list[str], receptacles: list[Receptacle], rng: np.random.Generator,
                  habit: Habit | None = None, explicit: dict | None = None, max_tries: int = 200) -> list[Placement]:
    """Sample a placement for every object in `names`.

    `explicit` maps object -> receptacle id, or -> {"receptacle": id, "local": [x, y]} (in the
    interior frame, relative to its centre); other objects follow `habit` (default DEFAULT_HABIT;
    objects the habit does not mention go to a random receptacle they fit in).
    """
    habit = habit or DEFAULT_HABIT
    recs = {r.id: r for r in receptacles}
    habit.check(set(recs))
    explicit = dict(explicit or {})
    for n in explicit:
        if n not in names:
            raise PlacementError(f"explicit placement names {n!r}, which is not in this kitchen's objects: {', '.join(names)}")
    taken: dict[str, list[tuple[np.ndarray, float]]] = {}
    out: list[Placement] = []

    def free(rid: str, xy: np.ndarray, r: float) -> bool:
        rec = recs[rid]
        h = rec.local_half[:2] - r - 0.005
        if np.any(np.abs(xy) > h):
            return False
        return all(np.hypot(*(xy - q)) >= r + rq + 0.01 for q, rq in taken.get(rid, []))

    order = [n for n in names if n in explicit] + [n for n in names if n not in explicit]
    for name in order:
        spec = get_spec(name)
        radius = spec.footprint_radius()
        placed = None
        if name in explicit:
            e = explicit[name]
            rid, local = (e, None) if isinstance(e, str) else (e.get("receptacle"), e.get("local"))
            if rid not in recs:
                raise PlacementError(f"explicit placement of {name!r} names unknown receptacle {rid!r}")
            if not _fits(name, recs[rid]):
                raise PlacementError(f"{name!r} does not fit in {rid!r}")
            for t in range(max_tries):
                xy = np.asarray(local, float)[:2] if (local is not None and t == 0) else (
                    rng.uniform(-1, 1, 2) * (recs[rid].local_half[:2] - radius - 0.005))
                if free(rid, xy, radius):
                    placed = (rid, xy)
                    break
            if placed is None:
                raise PlacementError(f"no free spot for {name!r} in {rid!r}")
        else:
            clusters = habit.clusters.get(name) or [Cluster(r.id, 1.0, std=1.0) for r in receptacles if _fits(name, r)]
            clusters = [c for c in clusters if _fits(name, recs[c.receptacle])]
            if not clusters:
                raise PlacementError(f"{name!r} fits in none of its habit's receptacles")
            w = np.array([c.weight for c in clusters], float)
            for _ in range(max_tries):
                c = clusters[rng.choice(len(clusters), p=w / w.sum())]
                xy = np.asarray(c.mean[:2]) + rng.normal(0, c.std, 2)
                if free(c.receptacle, xy, radius):
                    placed = (c.receptacle, xy)
                    break
            if placed is None:
                raise PlacementError(f"no free spot for {name!r} after {max_tries} tries")
        rid, xy = placed
        taken.setdefault(rid, []).append((xy, radius))
        out.append(Placement(name, rid, _resting_position(name, recs[rid], xy), float(rng.uniform(-np.pi, np.pi))))
    by_name = {p.name: p for p in out}
    return [by_name[n] for n in names]
