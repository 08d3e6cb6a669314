"""`hideseek bench findable`: every (object, receptacle) pair a habit can produce, placed there and
searched for by `oracle`, under each backend; found / right / why per pair, rates per receptacle kind."""
from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path


def register(add) -> None:
    from scripts.options import add_executor_args, add_layouts_arg, add_scene_arg, add_world_args

    p = add("bench", "findable", "place each object in every receptacle its habit can put it in and search with "
                                 "oracle; JSON: found and right per pair, per receptacle kind, and why a pair failed")
    add_layouts_arg(p, "0-4", help="kitchens (reported figures: 100-104)")
    p.add_argument("--habit", action="append", default=None, metavar="HABIT_JSON",
                   help="habit JSON, repeatable: the pairs of every habit given (default: in a kitchen the default "
                        "habit and the four-drawer keys habit of find and demo; in a home the home's habit)")
    p.add_argument("--relevancy", default="groundtruth,learned", metavar="BACKENDS",
                   help="comma-separated relevancy backends, each run on the same placements "
                        "(default %(default)s)")
    p.add_argument("--objects", default=None, help="comma-separated objects (default: every one the habits place)")
    p.add_argument("--samples", type=int, default=1, help="placements per pair, each a spot drawn from the "
                                                         "pair's cluster (default %(default)s)")
    p.add_argument("--stops", type=int, default=1, help="stops the oracle may search; the first is the right "
                                                       "receptacle (default %(default)s)")
    add_world_args(p)
    add_scene_arg(p)
    add_executor_args(p)
    p.add_argument("--json", default=None, help="write the summary here (pairs go to the same name .jsonl, and a "
                                                "run resumes from it; default: print it on stdout)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from memory.jsonfiles import load_json, read_jsonl
    from policies.evaluation.closed_loop import DRAWER_HABIT
    from policies.evaluation.findable_bench import bench_findable, habit_pairs, pair_line
    from scripts.common import say, write_json
    from scripts.options import (InputError, check_at_least, check_relevancy, checking, executor_from_args,
                                 habit_from_args, layouts_from_args, world_from_args)
    from policies.evaluation.closed_loop import load_habit
    from policies.evaluation.findable_bench import check_rows
    from tasks.habits import DEFAULT_HABIT, Habit
    from tasks.objects import OBJECT_NAMES
    from tasks.scenes import scene_receptacles
    from tasks.world import kitchen_things

    layouts = layouts_from_args(args)
    check_at_least(args.samples, "--samples")
    check_at_least(args.stops, "--stops")
    backends = [b.strip() for b in args.relevancy.split(",") if b.strip()]
    if not backends:
        raise InputError("--relevancy names no backend")
    for b in backends:
        check_relevancy(b)
    scene = args.scene
    world = world_from_args(args)
    world_json = None if world.classic else world.to_dict()  # None: the classic world's rows, as before
    habits = ([habit_from_args(h, layouts, scene) for h in args.habit] if args.habit
              else [DEFAULT_HABIT, Habit.from_dict(DRAWER_HABIT)] if scene == "kitchen" else [load_habit(None, scene)])
    names = list(OBJECT_NAMES)
    if args.objects:
        names = [n.strip() for n in args.objects.split(",") if n.strip()]
        unknown = [n for n in names if n not in OBJECT_NAMES]
        if unknown:
            raise InputError(f"--objects: unknown {', '.join(unknown)}; known: {', '.join(OBJECT_NAMES)}")
    workers, address = executor_from_args(args)

    pairs = []
    for layout in layouts:
        recs = scene_receptacles(scene, layout)
        shapes = kitchen_things(layout, OBJECT_NAMES, recs, world).shapes  # the world's instances, as the env draws them
        seen: set[tuple] = set()
        for h in habits:
            mine = [n for n in names if n in h.clusters]
            for p in habit_pairs(h, recs, layout, mine, shapes):
                key = (p.object, p.receptacle, p.mean, p.std)
                if key not in seen:
                    seen.add(key)
                    pairs.append(replace(p, index=len(seen) - 1))
    if not pairs:
        raise InputError("the habits place none of the objects asked for")
    # the objects a pair does not move follow the first habit given (default: the default habit)
    habit = None if not args.habit else load_json(args.habit[0], "habit file")
    jsonl = Path(args.json).with_suffix(".jsonl") if args.json else None
    if jsonl is not None:
        if jsonl.exists():
            with checking("--json"):
                check_rows(read_jsonl(jsonl), jsonl, world_json, scene)  # before any kitchen is built
        jsonl.parent.mkdir(parents=True, exist_ok=True)
    say(f"{len(pairs)} pairs on {len(layouts)} {scene}s x {args.samples} samples, backends {', '.join(backends)}")
    res = bench_findable(pairs, backends, jsonl, samples=args.samples, habit=habit, stops=args.stops,
                         workers=workers, address=address, progress=lambda r: say(pair_line(r)), world=world_json,
                         scene=scene)
    flags = [("layouts", args.layouts), ("relevancy", args.relevancy), ("samples", args.samples), ("stops", args.stops)]
    flags += [(k, getattr(args, k)) for k in ("scene", "world", "instances", "styles", "clutter")
              if getattr(args, k) is not None and not (k == "scene" and scene == "kitchen")]
    res["command"] = "hideseek bench findable " + " ".join(f"--{k.replace('_', '-')} {v}" for k, v in flags)
    for b, s in res["backends"].items():
        say(f"{b}: {s['right']['mean']:.3f} right [{s['right']['ci95'][0]:.3f}, {s['right']['ci95'][1]:.3f}] of {s['pairs']} pairs; "
            + ", ".join(f"{k} {v['right']['mean']:.2f}" for k, v in s["by_kind"].items()))
    write_json(res, args.json)
    return 0
