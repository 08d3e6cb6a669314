"""Closed-loop benchmark suites: which kitchens, objects, episodes and policies a run covers.

A suite is a JSON file (or the same fields as `eval closed-loop` flags):

    {"name": "hideseek-v1", "layouts": "100-119", "objects": "all", "episodes": 1,
     "policies": ["random", "gmm-sample", "bayes", "oracle"], "train_days": 10,
     "habit": null, "relevancy": "learned", "first_seed": 0, "prior": "uniform"}

`layouts` is a list of ints or a string of ranges and ints ("100-104,110"); `objects` a list of
object names or queries ("keys in drawer"), or "all" (the 13 objects); `habit` a habit file path
or null (the default habit); `prior` what the agent starts from before its memory has evidence
("uniform", or "semantic": the language prior; policies.robot.agent.AgentConfig). Every (layout,
object, seed) is searched once by every policy, on the same placement; each layout's memory is
trained once, by `train_days` full sweeps, and shared by its objects and policies. Suites shipped
with the package live in `policies/evaluation/suites/`.

A policy may name the memory it searches with: "bayes@static" (every sighting counts forever,
misses not read back), "bayes@forget" (the forgetting memory, `memory.recall.DEFAULT_HALF_LIFE`)
or "bayes@2.5" (a half-life in days); a plain "bayes" takes `AgentConfig`'s default.

`scenario` says how the habit changes over the days (`Scenario`): "static" (never: every episode
is the day after training), "moved" (after the training days each of the suite's objects moves to a
new receptacle and stays) or "drift" (every day each cluster's weight changes a little); in the
last two a task is a sequence of `days` episodes, one a day after training, on one memory that
keeps learning from each day's search and sweep. `pairs`: the paired differences to report
(default `PAIRS`, those the policies allow). `world`: the world the kitchens are built in
(tasks/world.py: {"name": "new", "instances": "heldout", "styles": "heldout", "clutter": 2});
default the classic world. `scene`: "kitchen" (the default) or "home" (tasks/scenes.py: the home of
each layout seed, its habit the home's default unless `habit` names a file); a home's records keep
the robot's path per search (its report draws it on the home's plan).
"""
from __future__ import annotations

import re
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

from memory.jsonfiles import load_json
from tasks.world import World

SUITES_DIR = Path(__file__).parent / "suites"
PAIRS = (("bayes", "random"), ("bayes", "oracle"), ("bayes", "gmm-sample"))
SCENARIOS = ("static", "moved", "drift")
MEMORIES = ("static", "forget")  # the names a policy's @memory may take besides a half-life in days
MAX_DAY, MAX_SEED = 100, 100  # a dynamic scenario's days and episode seeds stay below these (day_seed)


def split_policy(spec: str) -> tuple[str, str | None]:
    """("bayes", "static") from "bayes@static"; ("bayes", None) from "bayes" (AgentConfig's memory)."""
    name, _, memory = str(spec).strip().partition("@")
    if not memory:
        return name, None
    if memory not in MEMORIES:
        try:
            if float(memory) <= 0:
                raise ValueError
        except ValueError:
            raise ValueError(f"bad memory in policy {spec!r}: use @static, @forget or a half-life in days "
                             "such as @2.5") from None
    return name, memory


def policy_half_life(spec: str) -> tuple[bool, float | None]:
    """(given, half_life) of a policy spec: given False leaves AgentConfig's default."""
    from memory.recall import DEFAULT_HALF_LIFE

    memory = split_policy(spec)[1]
    if memory is None:
        return False, None
    return True, None if memory == "static" else DEFAULT_HALF_LIFE if memory == "forget" else float(memory)


@dataclass
class Scenario:
    """How the habit changes from day to day, reproducibly from `seed` (and the layout).

    Days are the memory's: 0 .. train_days - 1 are the training sweeps, then `days` days of
    episodes (day 1 after training is memory day train_days). `moved`: from the first day after
    training on, each of the suite's objects is in one new receptacle for good (its clusters
    replaced by one: a receptacle it fits in that the old habit did not use, behind a door or in a
    drawer with `to` "closed", anywhere with "any"), drawn by `seed`, the layout and the object.
    `drift`: each cluster's weight is multiplied every day by exp(drift * z), z standard normal
    drawn by `seed`, the layout, the object and the day (a log-normal random walk from the base
    habit, training days included). With `sweeps`, each day after training ends with a full sweep
    whose sightings go into the memory (after that day's search).
    """

    kind: str = "static"
    days: int = 3
    seed: int = 0
    to: str = "closed"
    drift: float = 0.3
    sweeps: bool = True

    def __post_init__(self) -> None:
        if self.kind not in SCENARIOS:
            raise ValueError(f"unknown scenario {self.kind!r}; use {', '.join(SCENARIOS)}")
        if not 1 <= self.days < MAX_DAY:
            raise ValueError(f"scenario days must be 1 .. {MAX_DAY - 1}, got {self.days}")
        if self.to not in ("closed", "any"):
            raise ValueError(f"scenario 'to' must be closed or any, got {self.to!r}")
        if not (isinstance(self.drift, (int, float)) and 0 <= self.drift < 5):
            raise ValueError(f"scenario drift must be a number in [0, 5), got {self.drift!r}")

    @classmethod
    def of(cls, spec: Any) -> "Scenario":
        """A scenario from its name, its JSON object, or itself."""
        if isinstance(spec, cls):
            return spec
        if spec is None or isinstance(spec, str):
            return cls(kind=spec or "static")
        if isinstance(spec, dict):
            unknown = sorted(set(spec) - {f.name for f in fields(cls)})
            if unknown:
                raise ValueError(f"unknown scenario field(s) {', '.join(unknown)}; known: "
                                 f"{', '.join(f.name for f in fields(cls))}")
            return cls(**spec)
        raise ValueError(f"a scenario is a name ({', '.join(SCENARIOS)}) or an object, got {spec!r}")

    @property
    def dynamic(self) -> bool:
        return self.kind != "static"

    def habit_on(self, base, layout: int, day: int, train_days: int, objects):
        """The habit of memory day `day` in `layout` (`objects`: the suite's objects, those that move)."""
        if self.kind == "moved" and day >= train_days:
            return moved_habit(base, layout_receptacles_of(layout), objects, layout, self.seed, self.to)
        if self.kind == "drift":
            return drifted_habit(base, layout, self.seed, day, self.drift)
        return base


def layout_receptacles_of(layout: int) -> list:
    """The receptacles of kitchen `layout`, without the simulator."""
    from tasks.layout import generate_layout
    from tasks.receptacles import layout_receptacles

    return layout_receptacles(generate_layout(int(layout)))


def _object_index(name: str) -> int:
    from tasks.objects import OBJECT_NAMES

    return list(OBJECT_NAMES).index(name)


def move_target(habit, receptacles, name: str, layout: int, seed: int, to: str = "closed") -> str:
    """Where `name` moves to in `layout`: a receptacle it fits in that its habit did not use there
    (closed ones only with `to` "closed"), drawn by (seed, layout, object)."""
    import numpy as np

    from tasks.habits import effective_law, fits

    old = set(effective_law(habit, receptacles, [name]).distribution(name))
    cands = [r.id for r in receptacles if r.id not in old and fits(name, r) and (to == "any" or r.articulated)]
    if not cands:
        raise ValueError(f"{name!r} has no receptacle to move to in layout {layout} (to {to})")
    rng = np.random.default_rng([int(seed), int(layout), _object_index(name)])
    return cands[int(rng.integers(len(cands)))]


def moved_habit(habit, receptacles, objects, layout: int, seed: int, to: str = "closed"):
    """`habit` with each of `objects` (queries or names) in one new receptacle (`move_target`)."""
    import math

    from perception import parse_query
    from tasks.habits import Cluster, Habit, effective_law

    clusters = dict(habit.clusters)
    for name in dict.fromkeys(parse_query(o).target for o in objects):
        old = effective_law(habit, receptacles, [name]).clusters[name]
        std = max((c.std for c in old if math.isfinite(c.std)), default=0.05)
        clusters[name] = [Cluster(move_target(habit, receptacles, name, layout, seed, to), 1.0, (0.0, 0.0, 0.0), std)]
    return Habit(clusters)


def drifted_habit(habit, layout: int, seed: int, day: int, sigma: float):
    """`habit` on memory day `day` of the drift: every cluster's weight times exp(sigma * (z_1 + ..
    + z_day)), z_u standard normal drawn by (seed, layout, object, u); the weights keep their sum."""
    import numpy as np

    from tasks.habits import Cluster, Habit

    out = {}
    for name, cl in habit.clusters.items():
        w = np.array([c.weight for c in cl], float)
        z = np.zeros(len(cl))
        for u in range(1, int(day) + 1):
            z += np.random.default_rng([int(seed), int(layout), _object_index(name), u]).standard_normal(len(cl))
        v = w * np.exp(sigma * z)
        v = v * (w.sum() / v.sum()) if v.sum() > 0 else w
        out[name] = [Cluster(c.receptacle, float(x), c.mean, c.std) for c, x in zip(cl, v)]
    return Habit(out)


def parse_layouts(spec: Any) -> list[int]:
    """Layout seeds from a list or a string such as "100-119" or "100,102,105-107" (sorted, unique)."""
    if isinstance(spec, int):
        return [spec]
    if isinstance(spec, (list, tuple)):
        items = [str(s) for s in spec]
    elif isinstance(spec, str):
        items = [s.strip() for s in spec.split(",")]
    else:
        raise ValueError(f"layouts must be a list or a string like '100-119', got {spec!r}")
    out: set[int] = set()
    for item in items:
        m = re.fullmatch(r"(\d+)(?:-(\d+))?", item)
        if not m:
            raise ValueError(f"bad layouts {spec!r}: {item!r} is not a seed or a range a-b")
        lo, hi = int(m.group(1)), int(m.group(2) or m.group(1))
        if hi < lo:
            raise ValueError(f"bad layouts {spec!r}: range {item!r} runs backwards")
        out.update(range(lo, hi + 1))
    if not out:
        raise ValueError(f"layouts {spec!r} name no kitchen")
    return sorted(out)


def parse_objects(spec: Any) -> list[str]:
    """Object queries from a list, a comma-separated string, or "all" (every object); each query's
    target must be a known object."""
    from perception import parse_query
    from tasks.objects import OBJECT_NAMES

    if spec == "all" or spec == ["all"]:
        return list(OBJECT_NAMES)
    items = [s.strip() for s in spec.split(",")] if isinstance(spec, str) else [str(s).strip() for s in spec]
    items = [s for s in items if s]
    if not items:
        raise ValueError("objects names no object; give names such as 'keys,apple' or 'all'")
    for q in items:
        target = parse_query(q).target
        if target not in OBJECT_NAMES:
            raise ValueError(f"unknown object {target!r} in objects; known: {', '.join(OBJECT_NAMES)}")
    return items


@dataclass
class Suite:
    """What one closed-loop benchmark run covers (see the module docstring for the JSON form)."""

    layouts: list[int]
    objects: list[str]
    episodes: int = 1
    policies: list[str] = field(default_factory=lambda: ["random", "gmm-sample", "bayes", "oracle"])
    train_days: int = 10
    habit: str | None = None
    relevancy: str = "learned"  # groundtruth: the oracle reference
    noise: str | None = None
    first_seed: int = 0
    max_searches: int | None = None
    camera: tuple[int, int] = (320, 240)
    prior: str = "uniform"
    scenario: Scenario = field(default_factory=Scenario)
    pairs: list[list[str]] | None = None
    world: dict = field(default_factory=lambda: {"name": "classic"})  # tasks.world.World's fields
    enroll: int = 0  # photographs of each of the household's objects shown to the robot first (0: none)
    scene: str = "kitchen"  # or "home" (tasks/scenes.py)
    name: str = "custom"

    def __post_init__(self) -> None:
        from perception.text import PRIORS
        from policies.robot.search import check_policy_names

        self.layouts = parse_layouts(self.layouts)
        self.objects = parse_objects(self.objects)
        self.policies = [p.strip() for p in (self.policies.split(",") if isinstance(self.policies, str)
                                             else self.policies) if p.strip()]
        check_policy_names([split_policy(p)[0] for p in self.policies])
        if len(set(self.policies)) != len(self.policies):
            raise ValueError(f"a policy is named twice in {', '.join(self.policies)}")
        self.scenario = Scenario.of(self.scenario)
        from tasks.scenes import check_scene

        check_scene(self.scene)
        if self.scene != "kitchen" and self.scenario.dynamic:
            raise ValueError(f"a {self.scenario.kind} scenario moves objects between a kitchen's receptacles; "
                             f"it is not made for the {self.scene} scene yet (use the static scenario)")
        self.world = World.of(self.world).to_dict()
        if self.pairs is not None:
            self.pairs = [[str(a), str(b)] for a, b in self.pairs]
            bad = sorted({p for pair in self.pairs for p in pair} - set(self.policies))
            if bad:
                raise ValueError(f"pairs name policies the suite does not run: {', '.join(bad)}")
        if self.scenario.dynamic and (self.first_seed + self.episodes > MAX_SEED
                                      or self.train_days + self.scenario.days > MAX_DAY):
            raise ValueError(f"a {self.scenario.kind} scenario needs episode seeds below {MAX_SEED} and "
                             f"train_days + days below {MAX_DAY}")
        if self.episodes < 1:
            raise ValueError(f"episodes must be at least 1, got {self.episodes}")
        if isinstance(self.enroll, bool) or not isinstance(self.enroll, int) or self.enroll < 0:
            raise ValueError(f"enroll must be a number of views per object, at least 0, got {self.enroll!r}")
        if self.enroll and World.of(self.world).classic:
            raise ValueError("enroll photographs a kitchen's catalogue instances: it needs the new world")
        if self.train_days < 0:
            raise ValueError(f"train_days must be >= 0, got {self.train_days}")
        if self.max_searches is not None and self.max_searches < 1:
            raise ValueError(f"max_searches must be at least 1 (or absent: every receptacle), got {self.max_searches}")
        self.camera = tuple(int(v) for v in self.camera)
        if self.prior not in PRIORS:
            raise ValueError(f"unknown prior {self.prior!r}; use {' or '.join(PRIORS)}")

    @classmethod
    def load(cls, path: str | Path) -> "Suite":
        """A suite from a JSON file, or by the name of a shipped one ("hideseek-smoke")."""
        p = Path(path)
        if not p.exists() and (SUITES_DIR / f"{path}.json").exists():
            p = SUITES_DIR / f"{path}.json"
        if not p.exists():
            shipped = ", ".join(sorted(q.stem for q in SUITES_DIR.glob("*.json")))
            raise FileNotFoundError(f"suite file not found: {path} (shipped suites: {shipped})")
        data = load_json(p, "suite file")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"suite file {p}: unknown field(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")
        for req in ("layouts", "objects"):
            if req not in data:
                raise ValueError(f"suite file {p}: missing field {req!r}")
        data.setdefault("name", p.stem)
        return cls(**data)

    def to_json(self) -> dict:
        d = asdict(self)
        d["camera"] = list(self.camera)
        return d

    def pair_list(self) -> list[tuple[str, str]]:
        """The paired differences to report: `pairs`, or those of PAIRS both of whose policies run."""
        return [tuple(p) for p in self.pairs] if self.pairs is not None else list(PAIRS)

    def days_after(self) -> list[int]:
        """The days after training that have episodes: [1 .. days] in a dynamic scenario; [None]
        in the static one (its episodes are the day after training, as they always were)."""
        return list(range(1, self.scenario.days + 1)) if self.scenario.dynamic else [None]

    def episode_keys(self) -> list[tuple[int, str, int]]:
        """(layout, object query, seed) of every episode, in a stable order."""
        return [(lay, obj, s) for lay in self.layouts for obj in self.objects
                for s in range(self.first_seed, self.first_seed + self.episodes)]
