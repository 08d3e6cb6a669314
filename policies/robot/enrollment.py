"""Teaching the robot a household's own objects once: exemplar photographs, stored and enrolled.

A kitchen of the new world keeps its instances (tasks/world.py: fixed by the layout seed), so the
household's keys are one instance, and a person would show the robot those keys once. Here that is
`photograph_kitchen`: each query object's instance alone on a neutral table from several sides
(tasks/studio.py), kept as an `ExemplarSet` (perception/exemplars.py) beside the memory file; and
`enroll_backend`: the backend matches them in its feature space from then on. Held-out instances are
held out of training, never of enrollment: these are the very instances the robot will look for.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

from perception.exemplars import Exemplar, ExemplarSet, beside

ENROLL_SEED = 5150  # the photographs' sides: one draw per kitchen, whatever the episode


def enrolled_instances(layout_seed: int, world, objects: Sequence[str] | None = None) -> dict:
    """The catalogue instance of each query object (default: all of them) in `layout_seed`'s kitchen."""
    from tasks.catalogue import QUERY_CATEGORIES
    from tasks.world import World, choose_instances

    world = World.of(world)
    if world.classic:
        raise ValueError("enrollment photographs a kitchen's catalogue instances: it needs the new world "
                         "(--world new); the classic world's objects are procedural")
    names = list(objects) if objects else list(QUERY_CATEGORIES)
    unknown = sorted(set(names) - set(QUERY_CATEGORIES))
    if unknown:
        raise ValueError(f"cannot enroll {', '.join(unknown)}: the objects are {', '.join(QUERY_CATEGORIES)}")
    return choose_instances(layout_seed, names, world.instances)


def photograph_kitchen(layout_seed: int, world, views: int, objects: Sequence[str] | None = None,
                       width: int = 320, height: int = 240) -> ExemplarSet:
    """`views` photographs of each query object's instance in the kitchen of `layout_seed`."""
    from tasks.studio import photograph

    if views < 1:
        raise ValueError(f"--enroll: at least 1 view per object, got {views}")
    instances = enrolled_instances(layout_seed, world, objects)
    photos = photograph(list(instances.values()), views, width, height, seed=ENROLL_SEED + int(layout_seed))
    out = ExemplarSet()
    for label, inst in instances.items():
        out.add(label, [Exemplar(p.rgb, p.mask, inst.id) for p in photos[inst.id]])
    return out


def exemplars_for(layout_seed: int, world, views: int, memory: str | Path | None = None,
                  objects: Sequence[str] | None = None) -> ExemplarSet:
    """The exemplars a search with `--enroll views` uses: those stored beside `memory` when it has
    them (as many views as asked, or more: the first `views` of each), else photographed now (and
    stored beside `memory` when there is one)."""
    folder = beside(memory) if memory else None
    if folder is not None and folder.exists():
        have = ExemplarSet.load(folder)
        if have.views and all(len(v) >= views for v in have.views.values()):
            return ExemplarSet({k: v[:views] for k, v in have.views.items()})
    made = photograph_kitchen(layout_seed, world, views, objects)
    if folder is not None:
        made.save(folder)
    return made


def enroll_backend(backend, exemplars: ExemplarSet | None) -> dict:
    """Give the backend the exemplars (None: forget them); returns what was enrolled, for the
    records. A backend that cannot match exemplars is refused when there are some."""
    if not hasattr(backend, "enroll"):
        if exemplars:
            raise ValueError(f"the {getattr(backend, 'name', type(backend).__name__)} backend cannot match "
                             "enrolled objects: use --relevancy pretrained, or --enroll 0")
        return {}
    backend.enroll(exemplars)
    return dict(getattr(backend, "enrolled", {}) or {})


__all__ = ["enrolled_instances", "photograph_kitchen", "exemplars_for", "enroll_backend", "ENROLL_SEED"]
