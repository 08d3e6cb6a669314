"""`hideseek dataset episodes`: interaction views of sweeps with the robot's skills (HDF5, schema in
policies/datasets/schema.py) plus ManiSkill's RecordEpisode trajectory of the same steps."""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add("dataset", "episodes", "sweeps with the robot's skills: views (rgb, depth, segmentation, intrinsics, "
                                   "extrinsics, receptacle states, object ground truth) to HDF5 + ManiSkill trajectory")
    p.add_argument("--episodes", type=int, default=1, help="episodes (one sweep each; default 1)")
    p.add_argument("--out", required=True, help="output folder (views.h5, trajectory.h5, trajectory.json)")
    p.add_argument("--seed", type=int, default=0, help="episode seed of the first episode (episode e uses seed + e)")
    p.add_argument("--json", default=None, help="write the summary here (default: print it on stdout)")
    p.add_argument("--receptacles", default=None, help="partial sweep: comma-separated ids (default: all)")
    p.add_argument("--no-trajectory", action="store_true", help="skip ManiSkill's RecordEpisode trajectory")
    from scripts.options import add_executor_args, add_kitchen_args, add_scene_arg, deprecated

    add_kitchen_args(p)
    add_scene_arg(p)
    add_executor_args(p)
    deprecated(p, "--first-seed", "--seed", type=int)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from scripts.common import progress, say, write_json, write_partial
    from scripts.options import InputError, checking, executor_from_args, habit_from_args, receptacles_from_args, world_from_args

    if args.episodes < 1:
        raise InputError(f"--episodes must be at least 1, got {args.episodes}")
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise InputError(f"--out {args.out} is a file; give a folder")
    recs = receptacles_from_args(args.receptacles, args.layout_seed, scene=args.scene)
    habit = habit_from_args(args.habit, args.layout_seed, scene=args.scene)
    workers, address = executor_from_args(args)
    world = world_from_args(args)
    from policies.datasets.episodes import generate, run_config
    from policies.datasets.schema import check_parts

    with checking("--out"):
        check_parts(Path(args.out) / "parts", run_config(args.episodes, args.layout_seed, habit, args.seed, recs,
                                                         args.width, args.height, not args.no_trajectory, world,
                                                         args.scene))

    with progress(None, "episodes", total=args.episodes, unit="ep") as bar:
        def tick(done: int, total: int) -> None:
            bar.n = done
            bar.refresh()

        try:
            res = generate(args.out, args.episodes, args.layout_seed, habit, first_seed=args.seed,
                           receptacles=recs, width=args.width, height=args.height, trajectory=not args.no_trajectory,
                           log=say, workers=workers, address=address, on_episode=tick, world=world,
                           scene=args.scene)
        except KeyboardInterrupt:  # finished episodes stay in <out>/parts: the same command resumes
            parts = Path(args.out) / "parts"
            done = len(list(parts.glob("ep_*/done.json"))) if parts.exists() else 0
            write_partial({"out": args.out, "episodes": args.episodes, "done": done, "parts": str(parts),
                           "resume": "run the same command again"}, args.json)
            raise
    write_json(res, args.json)
    return 0
