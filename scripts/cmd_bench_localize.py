"""`hideseek bench localize`: localisation accuracy and fusion time over many kitchens (or homes)."""
from __future__ import annotations

import argparse

from perception.relevancy import DEFAULT_BACKEND


def register(add) -> None:
    from scripts.options import add_layouts_arg, add_relevancy_args, add_scene_arg, deprecated

    p = add("bench", "localize", "locate objects hidden in random receptacles of some kitchens (or homes) "
                                 "(views with the receptacle open); JSON: median error, receptacle accuracy, timings")
    add_layouts_arg(p, "0-19", old_count="--seeds", old_first="--first-seed")
    p.add_argument("--objects-per-layout", type=int, default=3, help="objects hidden per kitchen")
    deprecated(p, "--objects-per-seed", "--objects-per-layout", type=int)
    add_relevancy_args(p, DEFAULT_BACKEND)
    p.add_argument("--backend-arg", action="append", default=[], metavar="KEY=VALUE",
                   help="constructor argument for the backend (value parsed as JSON if it can be); repeatable")
    p.add_argument("--open-minus-closed", action="store_true", help="also take closed views; fuse |open - closed|")
    p.add_argument("--threshold", type=float, default=0.5)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    add_scene_arg(p)
    p.add_argument("--json", default=None, help="write the JSON here (default: print it on stdout)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from perception.relevancy import backend_from_options
    from policies.evaluation.localize_bench import bench_localize
    from scripts.common import progress, say, stage, write_json, write_partial
    from scripts.options import check_at_least, check_relevancy, checking, layouts_from_args, parse_pairs

    seeds = layouts_from_args(args)
    check_at_least(args.objects_per_layout, "--objects-per-layout")
    options = parse_pairs(args.backend_arg, "--backend-arg", as_json=True)
    check_relevancy(args.relevancy)
    with checking("--backend-arg"):  # a bad backend fails before the simulator
        backend_from_options(args.relevancy, args.noise, 0, options)

    from tasks.make import make_env

    with stage(f"building {args.scene} layout {seeds[0]}"):
        env = make_env(seeds[0], args.scene, camera_width=args.width, camera_height=args.height,
                       obs_mode="rgb+depth+segmentation")
    cases: list[dict] = []

    def log(case: dict) -> None:
        cases.append(case)
        err = "-" if case["error_m"] is None else f"{100 * case['error_m']:.1f} cm"
        say(f"seed {case['seed']:3d} {case['object']:8s} in {case['receptacle']:15s} -> "
            f"{case['detected_receptacle'] or 'not found':15s} {err}")

    try:
        res = bench_localize(env, progress(seeds, f"{args.scene}s", unit=args.scene),
                             lambda s: backend_from_options(args.relevancy, args.noise, s, options),
                             objects_per_seed=args.objects_per_layout, open_minus_closed=args.open_minus_closed,
                             threshold=args.threshold, log=log)
    except KeyboardInterrupt:
        write_partial({"relevancy": args.relevancy, "layouts": seeds, "cases": cases}, args.json)
        raise
    finally:
        env.close()
    res = {"relevancy": args.relevancy, "noise": args.noise if args.relevancy != "groundtruth" else (args.noise or "none"),
           "image": [args.height, args.width], **({"scene": args.scene} if args.scene != "kitchen" else {}), **res}
    write_json(res, args.json)
    return 0
