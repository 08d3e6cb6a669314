"""The command line's flags and their checks, shared by the command modules: the one place a
refusal is made (`InputError`), flags with old spellings, layouts, relevancy, the kitchen, the habit,
the memory, the query.

A check here runs before any simulator starts and writes nothing. Each check raises `InputError`,
the one exception `scripts.cli` prints as a single line with exit status 2; any other exception
from a command is a bug or a failure of the run and is shown with its traceback (exit 1).
"""
from __future__ import annotations

import argparse
from contextlib import contextmanager
from typing import Iterator

from scripts.common import warn


class InputError(ValueError):
    """Input a command refuses (a bad flag value, a missing or malformed file): one line, exit 2.
    A ValueError, so that code calling a command's checks directly may catch it as one."""


@contextmanager
def checking(what: str | None = None) -> Iterator[None]:
    """A command's validation: the packages' own checks (`parse_layouts`, `Habit.load`,
    `check_ids`, ...) raise ValueError, KeyError or FileNotFoundError for input they refuse; inside
    this block, and only here, that is the user's input, re-raised as one-line `InputError`
    (prefixed with `what`, the flag, when given). Nothing inside may start a simulator or write."""
    try:
        yield
    except InputError:
        raise
    except (ValueError, KeyError, FileNotFoundError) as e:
        msg = str(e.args[0] if isinstance(e, KeyError) and e.args else e)
        raise InputError(f"{what}: {msg}" if what else msg) from e


def add_executor_args(p) -> None:
    """--workers and --address: where the work of a long command runs (policies/evaluation/runner.py)."""
    p.add_argument("--workers", type=int, default=None,
                   help="Ray workers (default: every core; 1 runs in this process, without Ray)")
    p.add_argument("--address", default=None, help="join a running Ray cluster (default: $RAY_ADDRESS, else a local one)")


def executor_from_args(args) -> tuple[int | None, str | None]:
    """(workers, address) from the flags, checked before anything starts: workers >= 1, and a cluster
    address that answers. Workers default to every core locally, to the cluster's CPUs on one."""
    import os

    from policies.evaluation.runner import check_address

    address = args.address or os.environ.get("RAY_ADDRESS")
    if address:
        with checking():
            check_address(address)
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be at least 1, got {args.workers}")
    workers = args.workers if args.workers is not None else (None if address else os.cpu_count() or 1)
    return workers, address



class _Deprecated(argparse.Action):
    """An old spelling: stores its value where the new flag would (or in a private dest), warns once."""

    def __init__(self, option_strings, dest, new: str, note: str | None = None, **kw):
        self.new, self.note = new, note
        super().__init__(option_strings, dest, **kw)

    def __call__(self, parser, namespace, values, option_string=None):
        note = f" ({self.note})" if self.note else ""
        warn(f"{option_string} is deprecated; use {self.new}{note}")
        setattr(namespace, self.dest, values)


def deprecated(p: argparse.ArgumentParser, old: str, new: str, *, dest: str | None = None, type=None,
               note: str | None = None, choices=None) -> None:
    """Accept `old`, the former spelling of `new`, hidden from --help, with a one-line deprecation
    warning on stderr. Its value goes to `dest` (default: the new flag's, so the command sees the
    new flag; a private dest where the command must combine or compare it). The one helper for
    every command's old spellings."""
    dest = dest or new.lstrip("-").replace("-", "_")
    p.add_argument(old, dest=dest, action=_Deprecated, new=new, note=note, help=argparse.SUPPRESS,
                   default=argparse.SUPPRESS, type=type, choices=choices)


def add_layouts_arg(p: argparse.ArgumentParser, default: str, help: str = "kitchens",
                    old_count: str | None = None, old_first: str | None = None) -> None:
    """--layouts: many kitchens as layout seeds and ranges ("0-9", "100,105-107"). `old_count` and
    `old_first` are the former count + first-seed spellings (e.g. --seeds 10 --first-seed 100),
    still accepted with a warning; `layouts_from_args` turns either into the seed list."""
    p.add_argument("--layouts", default=default, metavar="SEEDS",
                   help=f'{help}: layout seeds and ranges such as "100-119" or "100,105"')
    p.set_defaults(_layouts_default=default)
    if old_count:
        deprecated(p, old_count, "--layouts", dest="_old_layout_count", type=int, note="a count; --layouts takes a range")
    if old_first:
        deprecated(p, old_first, "--layouts", dest="_old_layout_first", type=int, note="a first seed; --layouts takes a range")


def layouts_from_args(args: argparse.Namespace) -> list[int]:
    """The layout seeds --layouts names, or the range the old count/first-seed flags gave."""
    from policies.evaluation.suite import parse_layouts

    count, first = getattr(args, "_old_layout_count", None), getattr(args, "_old_layout_first", None)
    if count is None and first is None:
        with checking("--layouts"):
            return parse_layouts(args.layouts)
    if args.layouts != args._layouts_default:
        raise InputError("give --layouts, or the old count and first-seed flags, not both")
    with checking("--layouts"):
        base = parse_layouts(args._layouts_default)
    first = base[0] if first is None else first
    count = len(base) if count is None else count
    if count < 1 or first < 0:
        raise InputError(f"the old count must be at least 1 and the first seed at least 0, got {count} and {first}")
    return list(range(first, first + count))


def contiguous(layouts: list[int], what: str = "--layouts") -> tuple[int, int]:
    """(first, count) of a run of consecutive layout seeds; this command takes no gaps."""
    if layouts != list(range(layouts[0], layouts[0] + len(layouts))):
        raise InputError(f"{what} must be one range such as \"0-9\" for this command, got {layouts}")
    return layouts[0], len(layouts)


def add_relevancy_args(p: argparse.ArgumentParser, default: str, noise: bool = True) -> None:
    """--relevancy (the backend: one of perception.relevancy.available(), or a plug-in) and --noise
    (groundtruth's preset)."""
    p.add_argument("--relevancy", default=default, metavar="BACKEND", help=relevancy_help())
    if noise:
        p.add_argument("--noise", default=None, choices=["none", "default"],
                       help="groundtruth noise preset (default: none)")


def relevancy_help(default: str | None = None) -> str:
    """--relevancy's help: the names there are, and the plug-in forms (perception/plugins.py)."""
    from perception.relevancy import available

    return (f"relevancy backend: {', '.join(available())}, or your own as module:Class or file.py:Class "
            "(docs/plugins.md)" + (f" (default {default})" if default else ""))


def check_relevancy(name: str) -> None:
    """A backend spec that names nothing, or one that needs a package not installed, is refused up
    front, in one line (exit 2)."""
    import importlib.util
    import sys

    from perception.relevancy import factory

    if name == "clip":  # its module imports open_clip: asked about before it is imported
        try:
            missing = sys.modules.get("open_clip", ...) is None or importlib.util.find_spec("open_clip") is None
        except (ImportError, ValueError):
            missing = True
        if missing:
            raise InputError("--relevancy clip needs the open_clip package, which is not installed "
                             "(pip install open_clip_torch), or use --relevancy learned or groundtruth")
        return
    with checking("--relevancy"):
        factory(name)


def check_files(paths, flag: str, what: str) -> None:
    """Every path given to `flag` (a list; None entries skipped) is a file, else one-line InputError."""
    from pathlib import Path

    for path in paths:
        if path is not None and not Path(path).is_file():
            raise InputError(f"{flag}: no {what} at {path}")


def check_at_least(value: int | None, flag: str, low: int = 1) -> None:
    if value is not None and value < low:
        raise InputError(f"{flag} must be at least {low}, got {value}")



def add_kitchen_episode_args(p: argparse.ArgumentParser) -> None:
    """--layout-seed (the kitchen) and --seed (the episode) for the commands where --seed once was
    the kitchen (scene, sweep, perceive); the old --episode-seed is --seed now."""
    p.add_argument("--layout-seed", type=int, default=None, help="the kitchen: one layout seed (default 0)")
    p.add_argument("--seed", type=int, default=None,
                   help="episode seed: the objects' placement and the robot's start (default 0)")
    deprecated(p, "--episode-seed", "--seed", dest="_old_episode_seed", type=int)


def kitchen_and_episode(args: argparse.Namespace) -> tuple[int, int]:
    """(layout seed, episode seed). --seed alone meant the kitchen in these commands before; it
    means the episode now (one meaning everywhere), and a one-line note says so."""
    seed, old = args.seed, getattr(args, "_old_episode_seed", None)
    if old is not None:
        if seed is not None:
            raise InputError("give --seed or the old --episode-seed, not both")
        return args.layout_seed or 0, old
    if seed is not None and args.layout_seed is None:
        warn(f"--seed {seed} is the episode seed; the kitchen is --layout-seed (here 0); before, --seed set both")
    return args.layout_seed or 0, seed or 0


def parse_pairs(items: list[str], what: str, as_json: bool = False) -> dict:
    """["a=b", ...] -> {"a": "b"}; a malformed item is refused, naming the flag."""
    import json

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise InputError(f"{what} wants KEY=VALUE, got {item!r}")
        if as_json:
            try:
                value = json.loads(value)
            except json.JSONDecodeError:
                pass
        out[key.strip()] = value.strip() if isinstance(value, str) else value
    return out


def receptacles_from_args(text: str | None, layout_seed: int, flag: str = "--receptacles",
                          scene: str = "kitchen") -> list[str] | None:
    """Comma-separated receptacle ids, each one of this kitchen's or home's (from the layout); None: all."""
    if text is None:
        return None
    ids = [t.strip() for t in text.split(",") if t.strip()]
    if not ids:
        raise InputError(f"{flag} is empty; give ids such as drawer_0,drawer_1")
    from tasks.receptacles import check_ids
    from tasks.scenes import scene_receptacles

    with checking():
        check_ids(ids, scene_receptacles(scene, layout_seed), flag, scene)
    return ids


def add_scene_arg(p: argparse.ArgumentParser) -> None:
    """--scene: the kitchen (the default: every result in docs/ was made there) or a home of rooms (tasks/scenes.py)."""
    from tasks.scenes import DEFAULT_SCENE, SCENES

    p.add_argument("--scene", default=DEFAULT_SCENE, choices=SCENES,
                   help="kitchen (the default: one kitchen, as docs/ was made) or home (2-5 rooms joined by doorways, "
                        "the kitchen of the same layout seed among them; docs/home.md)")


def add_kitchen_args(p: argparse.ArgumentParser) -> None:
    """Flags every closed-loop command shares: the kitchen, the habit, perception."""
    from perception.relevancy import DEFAULT_BACKEND

    p.add_argument("--layout-seed", type=int, default=0, help="the kitchen: one layout seed (default 0)")
    p.add_argument("--habit", default=None, help="habit JSON (tasks/habits.py); default: the four-drawer "
                                                 "habit for keys plus the default habit for the rest")
    add_relevancy_args(p, DEFAULT_BACKEND)  # learned; groundtruth is the oracle reference
    p.add_argument("--width", type=int, default=320, help="head camera width (default 320)")
    p.add_argument("--height", type=int, default=240, help="head camera height (default 240)")
    add_world_args(p)


def add_world_args(p: argparse.ArgumentParser, instances: str = "train", styles: str = "train") -> None:
    """--world and the new world's --instances, --styles, --clutter (tasks/world.py)."""
    from tasks.catalogue import SPLIT_CHOICES
    from tasks.world import MAX_CLUTTER, WORLDS

    g = p.add_argument_group("world")
    g.add_argument("--world", default=None, choices=WORLDS,
                   help="classic (the default, unless a suite names another world: the 13 procedural objects, the "
                        "layout's colours, as docs/ was made) or new (catalogue instances, kitchen styles, clutter)")
    g.add_argument("--instances", default=None, choices=SPLIT_CHOICES,
                   help=f"new world: the instance split objects are drawn from (default {instances})")
    g.add_argument("--styles", default=None, choices=SPLIT_CHOICES,
                   help=f"new world: the style split kitchens are drawn from (default {styles})")
    g.add_argument("--clutter", type=int, default=None,
                   help=f"new world: N distractors in each receptacle that some distractor category is kept in, 0..{MAX_CLUTTER} "
                        "(default 0)")
    p.set_defaults(_world_defaults=(instances, styles))


def world_from_args(args: argparse.Namespace, default=None):
    """The World the flags describe. Without --world: `default` (a suite's world; else classic), with
    the new world's flags on top of it when it is a new world; those flags on a classic world are
    refused."""
    from tasks.world import CLASSIC, World

    base = World.of(default) if default is not None else CLASSIC
    if args.world == "new" and base.classic:
        instances, styles = args._world_defaults
        base = World("new", instances, styles)
    elif args.world == "classic":
        base = CLASSIC
    given = {k: v for k, v in (("instances", args.instances), ("styles", args.styles), ("clutter", args.clutter))
             if v is not None}
    if base.classic and given:
        raise InputError(f"--{next(iter(given))} needs --world new (the classic world has one instance per object, "
                         "the layout's colours and no clutter)")
    with checking():
        return World(**{**base.to_dict(), **given})


def add_prior_arg(p: argparse.ArgumentParser, default: str | None = "uniform") -> None:
    """--prior: what the search starts from before the memory has evidence of the object."""
    from perception.text import PRIORS

    p.add_argument("--prior", default=default, choices=PRIORS,
                   help="uniform (default) or semantic: a belief from the object's name alone (MiniLM against "
                        "a description of each receptacle kind), mixed with the memory by its evidence")


def habit_from_args(path: str | None, layout_seeds: int | list[int] | None = None, scene: str = "kitchen"):
    """The habit a command runs with: a file, or the default habit with keys in four drawers (a home:
    the home habit, tasks.habits.DEFAULT_HOME_HABIT). With `layout_seeds`, a habit file is checked
    against those kitchens (homes) before any simulator starts: every receptacle it names exists there
    (in a home, or lies in a room the home lacks) and can hold its object."""
    from policies.evaluation.closed_loop import default_find_habit
    from tasks.habits import Habit, effective_law
    from tasks.scenes import scene_receptacles

    if path is None:
        return default_find_habit(scene)
    with checking():
        h = Habit.load(path)
    seeds = [] if layout_seeds is None else [layout_seeds] if isinstance(layout_seeds, int) else layout_seeds
    for seed in seeds:
        with checking(f"habit file {path}, {scene} layout {seed}"):
            effective_law(h, scene_receptacles(scene, seed))
    return h


def add_enroll_arg(p: argparse.ArgumentParser) -> None:
    """--enroll N: teach the robot the kitchen's own objects first, N photographs of each."""
    p.add_argument("--enroll", type=int, default=0, metavar="N",
                   help="show the robot each object of the kitchen first: N photographs of its very instance on a "
                        "neutral table (kept beside --memory, `hideseek enroll`), matched by the pretrained backend "
                        "(0: off, the default; needs --world new)")


def check_enroll(views: int, world, relevancy: str, backend=None) -> None:
    """--enroll N is refused up front where it cannot work: a negative N, the classic world, a backend
    that matches no exemplars, or (when `backend` is built) weights without the fusion of exemplar
    and category scores."""
    if views < 0:
        raise InputError(f"--enroll: a number of views per object, at least 0, got {views}")
    if not views:
        return
    if world.classic:
        raise InputError("--enroll photographs the kitchen's catalogue instances: add --world new")
    from perception.relevancy import factory

    with checking("--relevancy"):
        if not hasattr(factory(relevancy), "enroll"):
            raise InputError(f"--enroll: the {relevancy} backend matches no exemplars; use --relevancy pretrained")
    if backend is not None and getattr(backend, "fusion", True) is None:
        raise InputError(f"--enroll: {getattr(backend, 'weights', relevancy)} carries no fusion of exemplar and "
                         "category scores; fit one with `hideseek train fusion`")


def backend_from_args(args: argparse.Namespace):
    """The relevancy backend --relevancy and --noise name, refused up front if it cannot be made."""
    from perception.relevancy import backend_from_options

    check_relevancy(args.relevancy)
    with checking():
        return backend_from_options(args.relevancy, args.noise, seed=getattr(args, "seed", 0) or 0)


def check_query(text: str, layout_seed: int | None = None, scene: str = "kitchen") -> str:
    """The query's target must be a kitchen object and its reference a receptacle (in a home, also a
    room) of the layout; returns the target."""
    from perception import parse_query
    from policies.robot.agent import check_target, referenced_receptacles

    with checking():
        q = parse_query(text)
        check_target(q)
        if q.reference and layout_seed is not None:
            from tasks.scenes import scene_receptacles

            referenced_receptacles(q.reference, scene_receptacles(scene, layout_seed))
    return q.target


def check_placement(placement: dict, layout_seed: int, flag: str = "--place", scene: str = "kitchen") -> None:
    """--place OBJECT=RECEPTACLE: a known object, and a receptacle of this kitchen or home (from the layout)."""
    if not placement:
        return
    from tasks.objects import OBJECT_NAMES
    from tasks.receptacles import check_ids
    from tasks.scenes import scene_receptacles

    bad = [o for o in placement if o not in OBJECT_NAMES]
    if bad:
        raise InputError(f"{flag}: unknown object {bad[0]!r}; the objects are {', '.join(OBJECT_NAMES)}")
    with checking():
        check_ids(placement.values(), scene_receptacles(scene, layout_seed), flag, scene)


def check_memory(path: str | None, layout_seed: int, must_exist: bool = True, scene: str = "kitchen") -> None:
    """Refuse a missing, corrupt or foreign memory (another layout, or a kitchen's for a home) before
    the simulator starts (minutes saved)."""
    from pathlib import Path

    if path is None or (not must_exist and not Path(path).exists()):
        return  # nothing to check, and nothing is created before the command can run
    from memory.store import check_file
    from policies.evaluation.closed_loop import open_memory

    with checking("--memory"):
        if Path(path).is_file():
            check_file(path)  # PRAGMA quick_check: a damaged page fails here, not mid-episode
    with checking():
        open_memory(path, layout_seed, create=False, scene=scene).close()
