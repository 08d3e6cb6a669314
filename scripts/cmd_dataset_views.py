"""`hideseek dataset views`: rendered head-camera views of many kitchens (or homes) for the learned relevancy model."""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add("dataset", "views", "render labelled RGB-D views of random kitchens or homes (HDF5; schema in "
                                "policies/datasets/schema.py)")
    from scripts.options import add_executor_args, add_layouts_arg, add_scene_arg, add_world_args

    add_layouts_arg(p, "1000-1069", help="kitchens, one range (training uses 1000+, evaluation 0..: keep them "
                                         "disjoint)", old_count="--scenes", old_first="--first-seed")
    p.add_argument("--views", type=int, default=20, help="views per kitchen")
    p.add_argument("--width", type=int, default=320)
    p.add_argument("--height", type=int, default=240)
    p.add_argument("--seed", type=int, default=0, help="seed of habits, open states and camera poses")
    add_world_args(p)
    add_scene_arg(p)
    add_executor_args(p)
    p.add_argument("--out", required=True, help="output folder (writes views.h5) or .h5 path")
    p.add_argument("--json", default=None, help="write the summary here (default: print it on stdout)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import json

    from policies.datasets.schema import check_parts
    from policies.datasets.views import generate, output_paths, run_config
    from scripts.common import say, write_json, write_partial
    from scripts.options import check_at_least, checking, contiguous, executor_from_args, layouts_from_args, world_from_args

    first, scenes = contiguous(layouts_from_args(args))
    check_at_least(args.views, "--views")
    check_at_least(args.width, "--width")
    check_at_least(args.height, "--height")
    workers, address = executor_from_args(args)
    world = world_from_args(args)
    with checking("--out"):
        check_parts(output_paths(args.out)[1], run_config(scenes, args.views, first, args.width, args.height, args.seed,
                                                          world, args.scene))
    try:
        path = generate(args.out, scenes, args.views, first_seed=first, width=args.width, height=args.height,
                        seed=args.seed, workers=workers, address=address, world=world, scene=args.scene)
    except KeyboardInterrupt:  # finished kitchens stay in <file>.parts: the same command resumes
        parts = output_paths(args.out)[1]
        write_partial({"out": args.out, "layouts": [first, first + scenes - 1], "parts": str(parts),
                       "done": len(list(parts.glob("*.h5"))) + len(list(parts.glob("*.skipped"))) if parts.exists() else 0,
                       "resume": "run the same command again"}, args.json)
        raise
    import h5py

    with h5py.File(path, "r") as f:
        n, skipped = len(f["rgb"]), json.loads(f.attrs["skipped_layout_seeds"])
    say(f"wrote {n} views of {args.scene} layout seeds {first}..{first + scenes - 1} to {path}"
        + (f" (skipped layouts {skipped}: no random habit could be placed)" if skipped else ""))
    write_json({"out": str(path), **({"scene": args.scene} if args.scene != "kitchen" else {}), "views": n, "layouts": [first, first + scenes - 1], "skipped_layouts": skipped,
                "seed": args.seed, "image": [args.height, args.width]}, args.json)
    return 0
