"""`hideseek demo` (what `make demo` runs): a kitchen (or a home), a few days of habits, then the keys
found with `bayes` and, for contrast, with `random`; videos, JSON, belief and GMM plots under
runs/demo-<time>/."""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add(None, "demo", "end to end on embedded defaults: days of habits build a memory, then find an object "
                          "with bayes and with random; writes videos, JSON summaries and plots under runs/")
    p.add_argument("--days", type=int, default=3, help="days of habits (default 3)")
    p.add_argument("--query", default="keys in a drawer", help="what to find (default: \"keys in a drawer\"; \"keys\" searches the whole kitchen, doors too, slower)")
    p.add_argument("--seed", type=int, default=0, help="episode seed: the placement to find (default 0)")
    p.add_argument("--policies", default="bayes,random", help="policies to compare (default bayes,random)")
    p.add_argument("--receptacles", default=None,
                   help="what the daily sweep visits (default: the places the habit keeps the query's object, in a "
                        "kitchen the four drawers of the keys' habit); 'all' for all")
    p.add_argument("--no-video", action="store_true", help="skip the videos (faster)")
    p.add_argument("--video-every", type=int, default=5, help="a video frame every N control steps (default 5)")
    p.add_argument("--out", default=None, help="output folder (default runs/demo-<time>)")
    from scripts.options import add_kitchen_args, add_prior_arg, add_scene_arg

    add_prior_arg(p)
    add_kitchen_args(p)
    add_scene_arg(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from policies.evaluation.demo import demo_lines, run_demo
    from policies.robot.search import check_policy_names
    from scripts.common import new_run_dir, progress, say, stage
    from scripts.options import (backend_from_args, check_at_least, check_query, checking, habit_from_args,
                                 receptacles_from_args, world_from_args)

    check_at_least(args.days, "--days")
    check_at_least(args.video_every, "--video-every")
    scene = args.scene
    check_query(args.query, args.layout_seed, scene)
    with checking("--policies"):
        policies = check_policy_names([s.strip() for s in args.policies.split(",") if s.strip()])
    habit = habit_from_args(args.habit, args.layout_seed, scene)
    if args.receptacles is None:
        recs = habit_places(habit, args.query, args.layout_seed, scene)
    else:
        recs = None if args.receptacles == "all" else receptacles_from_args(args.receptacles, args.layout_seed,
                                                                             scene=scene)
    backend = backend_from_args(args)
    world = world_from_args(args)
    out = Path(args.out) if args.out else new_run_dir("demo")
    args.out = str(out)  # where a crash's partial results are
    summary = run_demo(out, args.query, policies, args.days, args.layout_seed, args.seed, habit, backend,
                       receptacles=recs, prior=args.prior, width=args.width, height=args.height, world=world, scene=scene,
                       video_every=None if args.no_video else args.video_every, log=say, stage=stage,
                       days_bar=lambda n: progress(None, "days", total=n, unit="day"))
    say("done")
    say(demo_lines(summary, out))
    return 0


def habit_places(habit, query: str, layout_seed: int, scene: str) -> list[str] | None:
    """The receptacles the habit keeps the query's object in on this layout, in the layout's order
    (the demo's default sweep: in a kitchen, the keys' four drawers, drawer_0 to drawer_3); None
    (all) for an object the habit does not place."""
    from perception import parse_query
    from tasks.habits import effective_law
    from tasks.scenes import scene_receptacles

    target = parse_query(query).target
    if target not in habit.clusters:
        return None
    recs = scene_receptacles(scene, layout_seed)
    places = effective_law(habit, recs, [target]).distribution(target)
    return [r.id for r in recs if places.get(r.id, 0.0) > 0]
