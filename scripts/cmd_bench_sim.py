"""`hideseek bench sim`: simulator make/reset/step times, as JSON."""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add("bench", "sim", "gym.make, reset and step times with and without the head camera")
    from scripts.options import deprecated

    p.add_argument("--layout-seed", type=int, default=0, help="the kitchen: one layout seed")
    deprecated(p, "--seed", "--layout-seed", type=int, note="it was the kitchen here; bench sim has no episode seed")
    p.add_argument("--steps", type=int, default=30, help="timed steps per configuration")
    p.add_argument("--json", default=None, help="write the JSON here (default: print it on stdout)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from scripts.common import stage, write_json
    from scripts.options import InputError
    from tasks.bench import bench_sim

    if args.steps < 1:
        raise InputError("--steps must be at least 1")
    with stage(f"bench sim: make, reset and {args.steps} steps per camera configuration, layout {args.layout_seed}"):
        res = bench_sim(args.layout_seed, args.steps)
    write_json(res, args.json)
    return 0
