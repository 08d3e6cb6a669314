"""`hideseek bench localize`: localisation accuracy and fusion time over many kitchens."""
from __future__ import annotations

import argparse

from perception.relevancy import DEFAULT_BACKEND


def register(add) -> None:
    p = add("bench", "localize", "locate objects hidden in random receptacles over layout seeds S..S+N-1 "
                                 "(views with the receptacle open); JSON: median error, receptacle accuracy, timings")
    p.add_argument("--seeds", type=int, default=20, help="number of layout seeds N")
    p.add_argument("--first-seed", type=int, default=0, help="first layout seed S")
    p.add_argument("--objects-per-seed", type=int, default=3)
    p.add_argument("--relevancy", default=DEFAULT_BACKEND,
                   help=f"relevancy backend, one of perception.available() (default: {DEFAULT_BACKEND})")
    p.add_argument("--noise", default=None, help="groundtruth noise preset: none (default) or default")
    p.add_argument("--backend-arg", action="append", default=[], metavar="KEY=VALUE",
                   help="constructor argument for the backend (value parsed as JSON if it can be); repeatable")
    p.add_argument("--open-minus-closed", action="store_true", help="also take closed views; fuse |open - closed|")
    p.add_argument("--threshold", type=float, default=0.5)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--json", default=None, help="write the JSON here (default: print it on stdout)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import sys

    from perception.relevancy import backend_from_options
    from policies.evaluation.localize_bench import bench_localize
    from scripts.cmd_perceive import parse_pairs
    from scripts.common import write_json

    if args.seeds < 1 or args.objects_per_seed < 1:
        raise ValueError("--seeds and --objects-per-seed must be at least 1")
    options = parse_pairs(args.backend_arg, "--backend-arg", as_json=True)
    backend_from_options(args.relevancy, args.noise, 0, options)  # fail on a bad backend before the simulator

    from tasks.make import make_env

    env = make_env(args.first_seed, camera_width=args.width, camera_height=args.height,
                   obs_mode="rgb+depth+segmentation")

    def log(case: dict) -> None:
        err = "-" if case["error_m"] is None else f"{100 * case['error_m']:.1f} cm"
        print(f"seed {case['seed']:3d} {case['object']:8s} in {case['receptacle']:15s} -> "
              f"{case['detected_receptacle'] or 'not found':15s} {err}", file=sys.stderr, flush=True)

    try:
        seeds = range(args.first_seed, args.first_seed + args.seeds)
        res = bench_localize(env, seeds, lambda s: backend_from_options(args.relevancy, args.noise, s, options),
                             objects_per_seed=args.objects_per_seed, open_minus_closed=args.open_minus_closed,
                             threshold=args.threshold, log=log)
    finally:
        env.close()
    res = {"relevancy": args.relevancy, "noise": args.noise if args.relevancy != "groundtruth" else (args.noise or "none"),
           "image": [args.height, args.width], **res}
    write_json(res, args.json)
    return 0
