"""`hideseek bench loop`: where the wall time of training days and search episodes goes, by part, beside the floor."""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add("bench", "loop", "profile a training day and a search of each policy on one kitchen: wall time by part "
                             "(physics, env, render, relevancy, fusion, second look, memory, planning, control, rest) "
                             "against the simulator's floor")
    from scripts.options import add_relevancy_args, add_scene_arg, add_world_args

    p.add_argument("--layout-seed", type=int, default=777, help="the kitchen (default 777, a training-side layout)")
    p.add_argument("--days", type=int, default=1, help="training days (full sweeps) before the searches (default 1)")
    p.add_argument("--policies", default="bayes,random", help="one search each, on copies of the trained memory")
    p.add_argument("--query", default="keys", help="what the searches look for (default keys)")
    p.add_argument("--seed", type=int, default=0, help="the searches' placement seed (the days use 1000 + seed + d)")
    p.add_argument("--habit", default=None, help="habit JSON (default: the suites' DEFAULT_HABIT)")
    p.add_argument("--width", type=int, default=320, help="head camera width (default 320)")
    p.add_argument("--height", type=int, default=240, help="head camera height (default 240)")
    add_relevancy_args(p, "groundtruth")
    add_world_args(p)
    add_scene_arg(p)
    p.add_argument("--against-kitchen", action="store_true",
                   help="with --scene home: profile the kitchen of the same layout seed first, in the same process, "
                        "and report the home's wall time over the kitchen's per training day and per search")
    p.add_argument("--solver-iterations", type=int, default=None, metavar="N",
                   help="what-if: PhysX's position iterations per physics step (the task's: ManiSkill's 15); "
                        "fewer make a step of the moving robot cheaper and change what the skills do")
    p.add_argument("--json", default=None, help="write the JSON here (default: print it on stdout)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from policies.robot.search import check_policy_names
    from scripts.common import say, stage, write_json
    from scripts.options import (InputError, backend_from_args, check_at_least, check_query, checking,
                                 habit_from_args, world_from_args)

    check_at_least(args.days, "--days", 0)
    check_at_least(args.width, "--width", 16)
    check_at_least(args.height, "--height", 16)
    check_at_least(args.solver_iterations, "--solver-iterations", 1)
    with checking("--policies"):
        policies = check_policy_names([s.strip() for s in args.policies.split(",") if s.strip()])
    check_query(args.query, args.layout_seed, args.scene)
    if args.against_kitchen and args.scene != "home":
        raise InputError("--against-kitchen compares a home with its kitchen: add --scene home")
    if args.against_kitchen and args.habit:
        raise InputError("--against-kitchen runs each scene with its own default habit: leave out --habit")
    habit = habit_from_args(args.habit, args.layout_seed, args.scene) if args.habit else None
    world = world_from_args(args)
    backend = backend_from_args(args)

    from policies.evaluation.loop_profile import home_over_kitchen, profile_loop

    def profile(scene: str) -> dict:
        with stage(f"bench loop: {args.days} training days and {', '.join(policies)} on {scene} layout {args.layout_seed}"):
            return profile_loop(args.layout_seed, policies, args.query, days=args.days, seed=args.seed, habit=habit,
                                backend=backend, width=args.width, height=args.height, world=world,
                                solver_iterations=args.solver_iterations, log=say, scene=scene)

    kitchen = profile("kitchen") if args.against_kitchen else None
    res = profile(args.scene)
    if kitchen is not None:
        res = {**res, "home_over_kitchen": home_over_kitchen(res, kitchen), "kitchen": kitchen}
        r = res["home_over_kitchen"]
        say(f"home over kitchen: {r['day_wall']}x the wall time per training day ({r['day_receptacles'][0]:.0f} "
            f"receptacles against {r['day_receptacles'][1]:.0f}); per search "
            + ", ".join(f"{p} {v}x" for p, v in r["search_wall"].items()))
    write_json(res, args.json)
    return 0
