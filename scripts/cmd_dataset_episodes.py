"""`hideseek dataset episodes`: interaction views of sweeps with the robot's skills (HDF5, schema in
policies/datasets/schema.py) plus ManiSkill's RecordEpisode trajectory of the same steps."""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add("dataset", "episodes", "sweeps with the robot's skills: views (rgb, depth, segmentation, intrinsics, "
                                   "extrinsics, receptacle states, object ground truth) to HDF5 + ManiSkill trajectory")
    p.add_argument("--episodes", type=int, default=1, help="episodes (one sweep each; default 1)")
    p.add_argument("--out", required=True, help="output folder (views.h5, trajectory.h5, trajectory.json)")
    p.add_argument("--first-seed", type=int, default=0, help="reset seed of the first episode")
    p.add_argument("--receptacles", default=None, help="partial sweep: comma-separated ids (default: all)")
    p.add_argument("--no-trajectory", action="store_true", help="skip ManiSkill's RecordEpisode trajectory")
    from scripts.cmd_find import add_kitchen_args
    from scripts.common import add_executor_args

    add_kitchen_args(p)
    add_executor_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import sys
    from pathlib import Path

    from scripts.cmd_explore import parse_receptacles
    from scripts.cmd_find import habit_from_args
    from scripts.common import executor_from_args, write_json

    if args.episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {args.episodes}")
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise ValueError(f"--out {args.out} is a file; give a folder")
    recs = parse_receptacles(args.receptacles)
    habit = habit_from_args(args.habit)
    workers, address = executor_from_args(args)
    from policies.datasets.episodes import generate

    write_json(generate(args.out, args.episodes, args.layout_seed, habit, first_seed=args.first_seed,
                        receptacles=recs, width=args.width, height=args.height, trajectory=not args.no_trajectory,
                        log=lambda s: print(s, file=sys.stderr, flush=True), workers=workers, address=address), None)
    return 0
