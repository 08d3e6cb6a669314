"""`hideseek bench sim`: simulator make/reset/step times, as JSON."""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add("bench", "sim", "gym.make, reset and step times with and without the head camera")
    from scripts.options import add_layouts_arg, add_scene_arg, add_world_args, deprecated

    p.add_argument("--layout-seed", type=int, default=0, help="the kitchen (or home): one layout seed")
    add_scene_arg(p)
    deprecated(p, "--seed", "--layout-seed", type=int, note="it was the kitchen here; bench sim has no episode seed")
    p.add_argument("--steps", type=int, default=30, help="timed steps per configuration")
    p.add_argument("--json", default=None, help="write the JSON here (default: print it on stdout)")
    p.add_argument("--worlds", action="store_true",
                   help="instead: the classic world against the new one (--instances, --styles, --clutter as given), "
                        "kitchen build and view times as ratios over --layouts, and memory per process")
    add_layouts_arg(p, "100-104", "the kitchens of --worlds")
    add_world_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from scripts.common import stage, write_json
    from scripts.options import InputError, layouts_from_args, world_from_args
    from tasks.bench import bench_sim, bench_worlds
    from tasks.world import World

    if args.steps < 1:
        raise InputError("--steps must be at least 1")
    if not args.worlds and (any(v is not None for v in (args.world, args.instances, args.styles, args.clutter))
                            or args.layouts != args._layouts_default):
        raise InputError("--layouts and the world flags go with --worlds here (bench sim alone times one "
                         "classic kitchen or home, --layout-seed)")
    if args.worlds and args.scene != "kitchen":
        raise InputError("--worlds compares the worlds' kitchens: leave out --scene home")
    if args.worlds:
        layouts = layouts_from_args(args)
        if args.world == "classic":
            raise InputError("--worlds compares the classic world with a new one: leave out --world classic")
        new = world_from_args(args, default=World("new", *args._world_defaults))
        with stage(f"bench sim --worlds: classic against {new.label()} on {len(layouts)} kitchens"):
            res = bench_worlds(layouts, {"classic": {"name": "classic"}, "new": new.to_dict()})
        write_json(res, args.json)
        return 0
    with stage(f"bench sim: make, reset and {args.steps} steps per camera configuration, {args.scene} "
               f"layout {args.layout_seed}"):
        res = bench_sim(args.layout_seed, args.steps, scene=args.scene)
    write_json(res, args.json)
    return 0
