"""Does a layout's placements follow its habit's law? Place the objects N times without the simulator
(seeds 0..N-1, the sampler the environment uses) and compare where each object lands with the
habit's weights and with `effective_law`, the law the sampler follows and the oracle is told.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import asdict, dataclass

import numpy as np

from tasks.habits import DroppedCluster, Habit, PlacementError, effective_law, place_objects, shape_of
from tasks.objects import OBJECT_NAMES
from tasks.scenes import scene_receptacles
from tasks.visibility import Sightline, best_sightline
from tasks.world import CLASSIC, World, kitchen_things, place_clutter


@dataclass(frozen=True)
class LawRow:
    """One object in one receptacle: the habit's weight (None for an object the habit does not
    mention: it goes uniformly to any receptacle it fits), the effective weight, the realised
    frequency over the placements made, their difference and its binomial standard error."""

    object: str
    receptacle: str
    habit_weight: float | None
    effective_weight: float
    frequency: float
    deviation: float
    stderr: float

    def to_json(self) -> dict:
        return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in asdict(self).items()}


@dataclass(frozen=True)
class Unseeable:
    """A habit cluster whose object the robot cannot see from anywhere it can stand
    (`tasks.visibility`): every placement it makes is unfindable, a fault of the habit."""

    object: str
    receptacle: str
    weight: float
    sightline: Sightline

    def to_json(self) -> dict:
        return {"object": self.object, "receptacle": self.receptacle, "weight": round(self.weight, 4),
                **self.sightline.to_json()}


def unseeable_clusters(habit: Habit, receptacles, names, law=None, shapes=None) -> list[Unseeable]:
    """The clusters of `habit` (objects it names, among `names`, that the layout keeps: `law`, the
    layout's `effective_law`, computed when not given) whose object (of its shape in `shapes`, else
    the classic object's) shows fewer than `tasks.visibility.MIN_ROWS` pixel rows from every vantage."""
    law = law or effective_law(habit, receptacles, names, shapes)
    by_id = {r.id: r for r in receptacles}
    out = []
    for name in names:
        if name not in habit.clusters:
            continue
        height, radius, _ = shape_of(name, shapes)
        for c in law.clusters[name]:
            s = best_sightline(by_id[c.receptacle], height, radius, c.mean[:2])
            if not s.seeable:
                out.append(Unseeable(name, c.receptacle, c.weight, s))
    return out


@dataclass(frozen=True)
class UnseeablePlace:
    """An object an explicit placement puts where the head camera may not see it: the sightline from
    its worst spot, and the share of spots (front to back of the interior) from which it is unseeable."""

    object: str
    receptacle: str
    sightline: Sightline
    share: float  # 1.0: unseeable wherever in the receptacle it lies

    def message(self) -> str:
        where = "wherever it lies in it" if self.share >= 1.0 else f"from {self.share:.0%} of the spots it may take, the back ones"
        verb = "cannot be seen" if self.share >= 1.0 else "may not be seen"
        return f"{self.object} in {self.receptacle} {verb} {where}: {self.sightline.reason}"

    def to_json(self) -> dict:
        return {"object": self.object, "receptacle": self.receptacle, "unseeable_share": round(self.share, 3),
                **self.sightline.to_json()}


def unseeable_placement(placement: dict, receptacles, shapes=None, spots: int = 5) -> list[UnseeablePlace]:
    """The objects an explicit placement (object -> receptacle id, as `find --place` gives it) puts
    where the visibility model (tasks.visibility) says the head camera may not see them. An object
    placed in a receptacle lies anywhere its footprint fits, so `spots` spots from the front to the
    back of the interior are asked: all unseeable, it cannot be found there; some, it may not be."""
    by_id = {r.id: r for r in receptacles}
    out = []
    for name, where in placement.items():
        rid = where if isinstance(where, str) else where.get("receptacle")
        rec = by_id.get(rid)
        if rec is None:
            continue
        height, radius, _ = shape_of(name, shapes)
        room = max(0.0, float(rec.box.half_extents[0]) - radius)  # how far from the centre its centre may lie
        lines = [best_sightline(rec, height, radius, (x, 0.0)) for x in np.linspace(room, -room, spots)]
        bad = [s for s in lines if not s.seeable]
        if bad:
            out.append(UnseeablePlace(name, rid, bad[-1], len(bad) / len(lines)))
    return out


@dataclass
class HabitCheck:
    layout_seed: int
    samples: int
    failed: int  # placements that raised PlacementError (left out of the frequencies)
    failures: dict[str, int]  # their messages, counted
    dropped: list[DroppedCluster]
    rows: list[LawRow]
    unseeable: list[Unseeable]
    world: World = CLASSIC
    clutter: dict | None = None  # the new world's distractors: how many, how many placed per sample
    scene: str = "kitchen"

    @property
    def max_abs_deviation(self) -> float:
        """Largest |realised frequency - effective weight| over every object and receptacle."""
        return max((abs(r.deviation) for r in self.rows), default=0.0)

    def to_json(self) -> dict:
        return {"layout_seed": self.layout_seed, **({"scene": self.scene} if self.scene != "kitchen" else {}),
                "samples": self.samples,
                "max_abs_deviation": round(self.max_abs_deviation, 4), "failed": self.failed,
                "failures": self.failures, "dropped": [d.to_json() for d in self.dropped],
                "unseeable": [u.to_json() for u in self.unseeable], "world": self.world.to_dict(),
                "clutter": self.clutter, "rows": [r.to_json() for r in self.rows]}


def check_habit(habit: Habit, layout_seed: int, samples: int,
                names: tuple[str, ...] = OBJECT_NAMES, world: World = CLASSIC, scene: str = "kitchen") -> HabitCheck:
    """Place `names` with seeds 0..samples-1 in layout `layout_seed` of `world` (the new world: its
    instances' shapes, then its clutter, as the environment places them) and `scene` (a home: its
    receptacles; clusters in rooms it lacks are dropped, as the environment drops them); rows per
    object and receptacle."""
    if samples < 1:
        raise ValueError(f"samples must be at least 1, got {samples}")
    receptacles = scene_receptacles(scene, layout_seed)
    things = kitchen_things(layout_seed, names, receptacles, world)
    shapes, distractors = things.shapes, things.distractors
    law = effective_law(habit, receptacles, names, shapes)
    counts: dict[str, Counter] = {n: Counter() for n in names}
    failures: Counter = Counter()
    clutter_placed = []
    for seed in range(samples):
        rng = np.random.default_rng(seed)
        try:
            placed = place_objects(list(names), receptacles, rng, habit=habit, shapes=shapes)
        except PlacementError as e:
            failures[str(e)] += 1
            continue
        if distractors:
            clutter_placed.append(len(place_clutter(distractors, receptacles, placed, shapes, rng)))
        for p in placed:
            counts[p.name][p.receptacle] += 1
    made = samples - sum(failures.values())
    rows = []
    for name in names:
        eff = law.distribution(name)
        hab = habit.distribution(name) if name in habit.clusters else None
        for rid in dict.fromkeys([*(hab or {}), *eff, *counts[name]]):
            e = eff.get(rid, 0.0)
            f = counts[name][rid] / made if made else 0.0
            rows.append(LawRow(name, rid, None if hab is None else hab.get(rid, 0.0), e, f, f - e,
                               float(np.sqrt(e * (1 - e) / max(made, 1)))))
    clutter = None if world.classic else {
        "distractors": len(distractors), "placed_mean": round(float(np.mean(clutter_placed)), 3) if clutter_placed else 0.0,
        "placed_min": int(min(clutter_placed, default=0))}
    return HabitCheck(layout_seed, samples, samples - made, dict(failures), list(law.dropped), rows,
                      unseeable_clusters(habit, receptacles, names, law, shapes), world, clutter, scene)
