"""Which world a kitchen is built in: `classic` (the procedural objects of tasks/objects.py in the colours
their layout draws, as every result in docs/ was made) or `new` (catalogue instances, a kitchen style,
clutter).

A `World` is a small record the environment takes (`world=` kwarg, a World or its dict) and every
command builds from `--world`, `--instances`, `--styles` and `--clutter`. In the new world, what a
kitchen holds is fixed by its layout seed, so a kitchen keeps its things and its look from one
episode to the next (as a household does), and the robot's memory of it means something:
- each query object is one instance of its category, drawn from the instance split;
- the style, drawn from the style split (tasks/styles.py);
- the clutter: `clutter` distractors in each receptacle, of the catalogue's other categories
  (never a query category: a second apple would be the apple), each chosen by its category's affinity
  for that receptacle (`CLUTTER_HABIT`; a category it does not name goes anywhere it fits).
Where the episode puts them is drawn per episode: query objects by their habit first, then the
distractors where there is room (`place_clutter`), so clutter never changes the habit's law.
No simulator import: habit checks and the command line use it cheaply.
"""
from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass
from typing import Mapping, Sequence

import numpy as np

from tasks.catalogue import QUERY_CATEGORIES, Catalogue, Instance, check_split, load_catalogue
from tasks.habits import Placement, Shape, fits, pack_more, resting_position
from tasks.receptacles import Receptacle

WORLDS = ("classic", "new")
MAX_CLUTTER = 6

# Where distractor categories are usually kept: receptacle -> weight (receptacles every layout has).
CLUTTER_HABIT: dict[str, dict[str, float]] = {
    "lemon": {"fridge_shelf_0": 0.4, "fridge_shelf_1": 0.3, "table_0": 0.2, "countertop_0": 0.1},
    "can": {"cabinet_0": 0.35, "cabinet_1": 0.35, "shelf_0": 0.2, "countertop_0": 0.1, "drawer_2": 0.2,
            "drawer_3": 0.3},
    "milk": {"fridge_shelf_1": 0.5, "fridge_shelf_0": 0.5},
    "cereal": {"cabinet_1": 0.4, "cabinet_0": 0.3, "shelf_0": 0.2, "countertop_0": 0.1},
    "cup": {"cabinet_1": 0.4, "shelf_0": 0.3, "countertop_0": 0.2, "table_0": 0.1},
    "plate": {"cabinet_0": 0.4, "cabinet_1": 0.3, "table_0": 0.2, "shelf_0": 0.1},
    "knife": {"drawer_0": 0.6, "drawer_1": 0.2, "countertop_0": 0.2},
    "spoon": {"drawer_0": 0.6, "drawer_1": 0.2, "table_0": 0.2},
    "banana": {"countertop_0": 0.5, "table_0": 0.5},
    "orange": {"fridge_shelf_0": 0.3, "countertop_0": 0.4, "table_0": 0.3},
    "box": {"cabinet_0": 0.4, "cabinet_1": 0.4, "shelf_0": 0.2},
    "kettle": {"countertop_0": 0.6, "shelf_0": 0.2, "cabinet_1": 0.2},
    "thermos": {"cabinet_0": 0.4, "shelf_0": 0.3, "countertop_0": 0.2, "table_0": 0.1},
    "laptop": {"table_0": 0.7, "countertop_0": 0.3},
    "ball": {"table_0": 0.5, "countertop_0": 0.2, "shelf_0": 0.2, "cabinet_0": 0.1},
    "cutting_board": {"countertop_0": 0.5, "cabinet_0": 0.2, "drawer_2": 0.2, "shelf_0": 0.1},
    "duck": {"table_0": 0.4, "shelf_0": 0.3, "drawer_1": 0.3},
    "camera": {"table_0": 0.4, "drawer_1": 0.3, "shelf_0": 0.3},
    "hammer": {"drawer_3": 0.5, "drawer_2": 0.3, "cabinet_0": 0.2},
}


@dataclass(frozen=True)
class World:
    name: str = "classic"
    instances: str = "train"  # train, heldout or all: the split the query objects are drawn from
    styles: str = "train"
    clutter: int = 0  # distractors in each receptacle (where there is room and a category kept there)

    def __post_init__(self):
        if self.name not in WORLDS:
            raise ValueError(f"unknown world {self.name!r}: choose one of {', '.join(WORLDS)}")
        check_split(self.instances)
        check_split(self.styles)
        if isinstance(self.clutter, bool) or not isinstance(self.clutter, int) or not 0 <= self.clutter <= MAX_CLUTTER:
            raise ValueError(f"clutter must be an integer 0..{MAX_CLUTTER} (distractors per receptacle), "
                             f"got {self.clutter!r}")
        if self.name == "classic" and self.clutter:
            raise ValueError("clutter needs the new world (--world new): the classic world has no distractors")

    @property
    def classic(self) -> bool:
        return self.name == "classic"

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def of(cls, world: "World | Mapping | str | None") -> "World":
        """A World from itself, its dict, a name, or None (classic)."""
        if world is None:
            return cls()
        if isinstance(world, World):
            return world
        if isinstance(world, str):
            return cls(name=world)
        unknown = set(world) - {"name", "instances", "styles", "clutter"}
        if unknown:
            raise ValueError(f"unknown world field {sorted(unknown)[0]!r}: the fields are name, instances, styles, clutter")
        return cls(**dict(world))

    def label(self) -> str:
        if self.classic:
            return "classic"
        return f"new (instances {self.instances}, styles {self.styles}, clutter {self.clutter})"


CLASSIC = World()


@dataclass(frozen=True)
class Distractor:
    """One clutter object of a kitchen: its actor name, instance and receptacle."""

    name: str
    instance: Instance
    receptacle: str


def instance_shape(inst: Instance) -> Shape:
    """(height, footprint radius, lowest z) of a catalogue instance (assets are centred at the origin)."""
    ex, ey, ez = inst.extents
    return float(ez), float(math.hypot(ex, ey) / 2), float(-ez / 2)


def choose_instances(layout_seed: int, names: Sequence[str], which: str,
                     catalogue: Catalogue | None = None) -> dict[str, Instance]:
    """The instance each query object is in the kitchen of `layout_seed`: one of its category's
    instances of split `which`, a fixed draw from the layout seed."""
    cat = catalogue or load_catalogue()
    rng = np.random.default_rng([layout_seed, 2801])
    out = {}
    for name in names:
        pool = cat.category(name).split(which)
        if not pool:
            raise ValueError(f"category {name!r} has no {which} instance in the catalogue")
        out[name] = pool[int(rng.integers(len(pool)))]
    return out


def clutter_categories(catalogue: Catalogue | None = None) -> list[str]:
    """The catalogue's categories that no query names, in its order: what distractors are drawn from."""
    cat = catalogue or load_catalogue()
    return [c for c in cat.categories if c not in QUERY_CATEGORIES]


_DISTRACTOR = re.compile(r"clutter_\d+_(.+)")


def distractor_name(k: int, category: str) -> str:
    """The actor name of the k-th distractor of a kitchen: it names its category."""
    return f"clutter_{k}_{category}"


def distractor_category(name: str) -> str | None:
    """The category an actor name of `distractor_name` names, or None for any other name."""
    m = _DISTRACTOR.fullmatch(name)
    return m.group(1) if m else None


def choose_clutter(layout_seed: int, receptacles: Sequence[Receptacle], world: World,
                   catalogue: Catalogue | None = None) -> list[Distractor]:
    """The distractors of the kitchen of `layout_seed`: `world.clutter` of them in each receptacle some
    distractor category has an affinity for, each a category drawn by its affinity for that receptacle
    (CLUTTER_HABIT; categories it does not name: a small equal affinity wherever they fit), then an
    instance of it of the world's instance split that fits there. The split holds for the distractors
    too, since perception is trained and scored on their categories: held out, only the categories
    with a held-out instance appear (9 of the shipped 13: lemon, box, milk and cereal have one
    instance each, a train one)."""
    if world.clutter == 0:
        return []
    cat = catalogue or load_catalogue()
    pools = {c: cat.category(c).split(world.instances) for c in clutter_categories(cat)}
    pools = {c: p for c, p in pools.items() if p}
    rng = np.random.default_rng([layout_seed, 2802])
    out: list[Distractor] = []
    names = sorted(pools)
    for rec in receptacles:
        w = np.array([CLUTTER_HABIT.get(c, {}).get(rec.id, 0.0 if c in CLUTTER_HABIT else 0.05) for c in names])
        for _ in range(world.clutter):
            if w.sum() <= 0:
                break
            c = names[int(rng.choice(len(names), p=w / w.sum()))]
            fitting = [i for i in pools[c] if fits(instance_shape(i), rec)]
            if fitting:
                inst = fitting[int(rng.integers(len(fitting)))]
                out.append(Distractor(distractor_name(len(out), c), inst, rec.id))
    return out


@dataclass(frozen=True)
class KitchenThings:
    """What the kitchen of a layout holds in a world: the query objects' instances (none in the
    classic world), its distractors, and the shapes of both by actor name (for placing them)."""

    instances: dict[str, Instance]
    distractors: list[Distractor]
    shapes: dict[str, Shape]


def kitchen_things(layout_seed: int, names: Sequence[str], receptacles: Sequence[Receptacle],
                   world: World) -> KitchenThings:
    """The instances, distractors and shapes of the kitchen of `layout_seed` in `world`."""
    if world.classic:
        return KitchenThings({}, [], {})
    cat = load_catalogue()
    instances = choose_instances(layout_seed, names, world.instances, cat)
    distractors = choose_clutter(layout_seed, receptacles, world, cat)
    shapes = {n: instance_shape(i) for n, i in instances.items()}
    shapes.update({d.name: instance_shape(d.instance) for d in distractors})
    return KitchenThings(instances, distractors, shapes)


def place_clutter(distractors: Sequence[Distractor], receptacles: Sequence[Receptacle],
                  placed: Sequence[Placement], shapes: Mapping[str, Shape], rng: np.random.Generator,
                  tries: int = 60) -> list[Placement]:
    """Spots for the distractors where there is room beside what is already placed (`placed`, with
    their `shapes`, the distractors' included); a distractor with no free spot is left out (the
    environment leaves it waiting outside the room)."""
    recs = {r.id: r for r in receptacles}
    out = []
    for rid in sorted({d.receptacle for d in distractors}):
        rec = recs[rid]
        mine = [d for d in distractors if d.receptacle == rid]
        there = [p for p in placed if p.receptacle == rid]
        spots = pack_more(rec, [(p.name, shapes[p.name][1], p.position) for p in there],
                          [(d.name, shapes[d.name][1]) for d in mine], rng, tries)
        box = rec.box
        for d in mine:
            if d.name in spots:
                out.append(Placement(d.name, rid, resting_position(shapes[d.name], box, spots[d.name]),
                                     float(rng.uniform(-np.pi, np.pi))))
    return out

