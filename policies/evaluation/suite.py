"""Closed-loop benchmark suites: which kitchens, objects, episodes and policies a run covers.

A suite is a JSON file (or the same fields as `eval closed-loop` flags):

    {"name": "hideseek-v1", "layouts": "100-119", "objects": "all", "episodes": 1,
     "policies": ["random", "gmm-sample", "bayes", "oracle"], "train_days": 10,
     "habit": null, "relevancy": "groundtruth", "first_seed": 0, "prior": "uniform"}

`layouts` is a list of ints or a string of ranges and ints ("100-104,110"); `objects` a list of
object names or queries ("keys in drawer"), or "all" (the 13 objects); `habit` a habit file path
or null (the default habit); `prior` what the agent starts from before its memory has evidence
("uniform", or "semantic": the language prior; policies.robot.agent.AgentConfig). Every (layout,
object, seed) is searched once by every policy, on the same placement; each layout's memory is
trained once, by `train_days` full sweeps, and shared by its objects and policies. Suites shipped
with the package live in `policies/evaluation/suites/`.
"""
from __future__ import annotations

import json
import re
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

SUITES_DIR = Path(__file__).parent / "suites"
PAIRS = (("bayes", "random"), ("bayes", "oracle"), ("bayes", "gmm-sample"))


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
    relevancy: str = "groundtruth"
    noise: str | None = None
    first_seed: int = 0
    max_searches: int | None = None
    camera: tuple[int, int] = (320, 240)
    prior: str = "uniform"
    name: str = "custom"

    def __post_init__(self) -> None:
        from perception.text import PRIORS
        from policies.robot.search import check_policy_names

        self.layouts = parse_layouts(self.layouts)
        self.objects = parse_objects(self.objects)
        self.policies = check_policy_names([p.strip() for p in (self.policies.split(",") if isinstance(
            self.policies, str) else self.policies) if p.strip()])
        if self.episodes < 1:
            raise ValueError(f"episodes must be at least 1, got {self.episodes}")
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
        try:
            data = json.loads(p.read_text())
        except json.JSONDecodeError as e:
            raise ValueError(f"suite file {p} is not valid JSON: {e}") from None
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

    def episode_keys(self) -> list[tuple[int, str, int]]:
        """(layout, object query, seed) of every episode, in a stable order."""
        return [(lay, obj, s) for lay in self.layouts for obj in self.objects
                for s in range(self.first_seed, self.first_seed + self.episodes)]
