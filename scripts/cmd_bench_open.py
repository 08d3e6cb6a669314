"""`hideseek bench open`: the skills benchmark over layout seeds, as JSON."""
from __future__ import annotations

import argparse
from pathlib import Path


def register(add) -> None:
    from scripts.options import add_layouts_arg, add_scene_arg, add_world_args

    p = add("bench", "open", "open and close every drawer and door of some kitchens (or homes) with the robot's skills")
    add_layouts_arg(p, "0-9", old_count="--seeds", old_first="--first-seed")
    add_world_args(p)
    add_scene_arg(p)
    p.add_argument("--json", default=None, help="write the summary here (trials go to the same name .jsonl; "
                                                "default: print it on stdout)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from memory.jsonfiles import read_jsonl
    from policies.evaluation.bench_open import bench_open, finished_trials, summarise
    from scripts.common import progress, say, write_json, write_partial
    from scripts.options import checking, layouts_from_args, world_from_args

    seeds = layouts_from_args(args)
    world = world_from_args(args)
    jsonl = Path(args.json).with_suffix(".jsonl") if args.json else None
    with checking("--json"):
        finished_trials(jsonl, world, args.scene)
    if jsonl is not None:
        jsonl.parent.mkdir(parents=True, exist_ok=True)
    trials: list[str] = []
    try:
        res = bench_open(progress(seeds, f"{args.scene}s", unit=args.scene), jsonl,
                         progress=lambda line: (trials.append(line), say(line)), world=world, scene=args.scene)
    except KeyboardInterrupt:  # the finished trials, from the .jsonl they were appended to
        done = read_jsonl(jsonl) if jsonl else []
        write_partial(summarise(done) if done else {"trials": len(trials)}, args.json)
        raise
    write_json(res, args.json)
    return 0
