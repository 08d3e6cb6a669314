"""`hideseek dataset views`: rendered head-camera views of many kitchens for the learned relevancy model."""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add("dataset", "views", "render labelled RGB-D views of random kitchens (HDF5; schema in policies/datasets/schema.py)")
    p.add_argument("--scenes", type=int, default=70, help="number of kitchens (layout seeds)")
    p.add_argument("--views", type=int, default=20, help="views per kitchen")
    p.add_argument("--first-seed", type=int, default=1000,
                   help="first layout seed (training uses 1000+, evaluation 0..: keep them disjoint)")
    p.add_argument("--width", type=int, default=320)
    p.add_argument("--height", type=int, default=240)
    p.add_argument("--seed", type=int, default=0, help="seed of habits, open states and camera poses")
    from scripts.common import add_executor_args

    add_executor_args(p)
    p.add_argument("--out", required=True, help="output folder (writes views.h5) or .h5 path")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from scripts.cli import CommandError
    from policies.datasets.views import generate

    if args.scenes < 1 or args.views < 1:
        raise CommandError("--scenes and --views must be at least 1")
    from scripts.common import executor_from_args

    workers, address = executor_from_args(args)
    path = generate(args.out, args.scenes, args.views, first_seed=args.first_seed, width=args.width,
                    height=args.height, seed=args.seed, workers=workers, address=address)
    import json

    import h5py

    with h5py.File(path, "r") as f:
        n, skipped = len(f["rgb"]), json.loads(f.attrs["skipped_layout_seeds"])
    print(f"wrote {n} views of layout seeds {args.first_seed}..{args.first_seed + args.scenes - 1} to {path}"
          + (f" (skipped layouts {skipped}: no random habit could be placed)" if skipped else ""))
    return 0
