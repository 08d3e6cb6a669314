"""`hideseek bench open`: the skills benchmark over layout seeds, as JSON."""
from __future__ import annotations

import argparse
from pathlib import Path


def register(add) -> None:
    p = add("bench", "open", "open and close every drawer and door of N kitchens with the robot's skills")
    p.add_argument("--seeds", type=int, default=10, help="number of layout seeds")
    p.add_argument("--first-seed", type=int, default=0, help="first layout seed")
    p.add_argument("--json", default=None, help="write the summary here (trials go to the same name .jsonl)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from policies.evaluation.bench_open import bench_open
    from scripts.common import write_json

    if args.seeds < 1:
        raise ValueError("--seeds must be at least 1")
    jsonl = Path(args.json).with_suffix(".jsonl") if args.json else None
    if jsonl is not None:
        jsonl.parent.mkdir(parents=True, exist_ok=True)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    write_json(bench_open(seeds, jsonl, progress=print), args.json)
    return 0
