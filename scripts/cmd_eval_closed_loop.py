"""`hideseek eval closed-loop`: a suite of closed-loop search episodes (layouts x objects x seeds,
every policy on the same placements), with the robot's skills, in process or on Ray; statistics with
95% intervals clustered by layout, paired differences, a plot. Resumable: run the same command again.
"""
from __future__ import annotations

import argparse
import sys

DEFAULTS = {"layouts": "0", "objects": "keys", "episodes": 1, "policies": "random,gmm-sample,bayes,oracle", "train_days": 10, "relevancy": "learned",
            "first_seed": 0}


def register(add) -> None:
    p = add("eval", "closed-loop", "closed-loop search episodes of a suite (layouts x objects x seeds) for each "
                                   "policy on the same placements; resumable; in process or on Ray")
    p.add_argument("--suite", default=None, metavar="FILE|NAME",
                   help="a suite JSON, or a shipped one: hideseek-smoke, hideseek-v1 (flags below override its fields)")
    p.add_argument("--layouts", default=None, help='kitchens: seeds and ranges such as "100-119" or "100,105" '
                                                   f'(default {DEFAULTS["layouts"]})')
    p.add_argument("--layout-seed", type=int, default=None, help="one kitchen (the same as --layouts S)")
    p.add_argument("--objects", default=None, help='comma-separated objects (or queries such as "keys in drawer"), '
                                                   f'or "all" (default {DEFAULTS["objects"]})')
    p.add_argument("--episodes", type=int, default=None, help=f"seeds per (layout, object) (default {DEFAULTS['episodes']})")
    from policies.robot.search import POLICY_NAMES

    p.add_argument("--policies", default=None,
                   help=f"comma-separated: {', '.join(POLICY_NAMES)}, or your own as module:Class (docs/plugins.md) "
                        f"(default {DEFAULTS['policies']})")
    p.add_argument("--train-days", type=int, default=None,
                   help=f"days of habits (full sweeps) that build each layout's memory (default {DEFAULTS['train_days']})")
    p.add_argument("--seed", type=int, default=None, help="episode seeds are seed .. seed + episodes - 1 (default 0)")
    p.add_argument("--max-searches", type=int, default=None, help="give up after this many searches, at least 1 "
                                                                  "(default: every receptacle)")
    p.add_argument("--habit", default=None, help="habit JSON (default: the default habit, tasks/habits.py)")
    from scripts.options import relevancy_help

    p.add_argument("--relevancy", default=None, metavar="BACKEND", help=relevancy_help(DEFAULTS["relevancy"]))
    p.add_argument("--noise", default=None, choices=["none", "default"],
                   help="groundtruth noise preset (default: none)")
    p.add_argument("--scenario", default=None, choices=("static", "moved", "drift"),
                   help="how the habit changes after training (default: the suite's, else static; "
                        "docs/closed_loop.md, Moved objects)")
    p.add_argument("--width", type=int, default=None, help="head camera width (default 320)")
    p.add_argument("--height", type=int, default=None, help="head camera height (default 240)")
    from scripts.options import (add_enroll_arg, add_executor_args, add_prior_arg, add_scene_arg, add_world_args,
                                 deprecated)

    deprecated(p, "--query", "--objects", dest="_old_query")
    deprecated(p, "--first-seed", "--seed", type=int)

    add_prior_arg(p, default=None)
    add_world_args(p, instances="heldout", styles="heldout")
    add_enroll_arg(p)
    add_scene_arg(p)
    p.set_defaults(enroll=None, scene=None)  # a suite's own unless given
    add_executor_args(p)
    p.add_argument("--run-dir", default=None, help="where memories and episodes.jsonl live (default: beside --json)")
    p.add_argument("--json", default=None, help="summary JSON (default <run-dir>/summary.json)")
    p.set_defaults(func=run)


def suite_from_args(args: argparse.Namespace):
    """The suite: a file (or shipped name) with the flags given on top; without one, the flags."""
    from policies.evaluation.suite import Suite
    from scripts.options import InputError, checking, world_from_args

    old_query = getattr(args, "_old_query", None)
    if old_query is not None:
        if args.objects is not None:
            raise InputError("give --objects or the old --query, not both")
        args.objects = old_query
    if args.max_searches is not None and args.max_searches < 1:
        raise InputError(f"--max-searches must be at least 1 (omit it to search every receptacle), got {args.max_searches}")
    if args.layout_seed is not None:
        if args.layouts is not None:
            raise InputError("give --layouts or --layout-seed, not both")
        args.layouts = str(args.layout_seed)
    fields = {"layouts": args.layouts, "objects": args.objects, "episodes": args.episodes, "policies": args.policies,
              "train_days": args.train_days, "first_seed": args.seed, "max_searches": args.max_searches,
              "habit": args.habit, "relevancy": args.relevancy, "noise": args.noise, "prior": args.prior,
              "enroll": args.enroll, "scene": args.scene}
    given = {k: v for k, v in fields.items() if v is not None}
    if args.width is not None or args.height is not None:
        given["camera"] = (args.width or 320, args.height or 240)
    with checking():
        base = Suite.load(args.suite).to_json() if args.suite else DEFAULTS  # a suite keeps its name
        if args.scenario is not None:  # the kind only: the suite's other scenario fields stay
            given["scenario"] = {**base.get("scenario", {}), "kind": args.scenario}
    given["world"] = world_from_args(args, base.get("world")).to_dict()
    if "policies" in given and base.get("pairs"):  # --policies on a suite: its pairs of policies left out go
        run = {p.strip() for p in given["policies"].split(",")}
        kept = [pair for pair in base["pairs"] if set(pair) <= run]
        if len(kept) < len(base["pairs"]):
            dropped = ", ".join(" vs ".join(pair) for pair in base["pairs"] if pair not in kept)
            print(f"hideseek: --policies leaves out the suite's pairs {dropped}", file=sys.stderr)
        given["pairs"] = kept
    with checking():
        return Suite(**{**base, **given})  # the summary records every field


def run(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from perception.relevancy import backend_from_options
    from policies.evaluation.runner import add_wall_time, check_run_dir, partial_summary, run_suite, summary
    from scripts.common import say, write_json, write_partial
    from scripts.options import InputError, check_relevancy, checking, executor_from_args, habit_from_args

    suite = suite_from_args(args)
    check_relevancy(suite.relevancy)
    with checking():  # a bad backend fails before anything starts
        backend = backend_from_options(suite.relevancy, suite.noise)
    from scripts.options import check_enroll
    from tasks.world import World

    check_enroll(suite.enroll, World.of(suite.world), suite.relevancy, backend)
    if suite.habit is not None:
        habit_from_args(suite.habit, list(suite.layouts), suite.scene)  # every kitchen of the suite has its receptacles
    workers, address = executor_from_args(args)
    if args.run_dir:
        run_dir = Path(args.run_dir)
    elif args.json:
        stem = Path(args.json).with_suffix("")
        run_dir = stem.parent / (stem.name + "_run")
        args.run_dir = str(run_dir)  # where a crash's partial results are
    else:
        raise InputError("give --json OUT or --run-dir DIR (where finished episodes are kept)")
    with checking("--run-dir"):
        check_run_dir(run_dir, suite)
    t0 = time.perf_counter()
    path = Path(args.json) if args.json else run_dir / "summary.json"
    used = {"workers": workers or 0}  # on a cluster (--address), the workers it gave: known once they start
    try:
        records = run_suite(suite, run_dir, workers=workers, address=address, log=say,
                            on_executor=lambda ex: used.update(workers=ex.workers))
    except KeyboardInterrupt:  # the finished episodes (kept in episodes.jsonl: the same command resumes)
        write_partial(partial_summary(suite, run_dir, add_wall_time(run_dir, time.perf_counter() - t0), used["workers"]), path)
        raise
    # the run's wall time over every invocation of it (a resumed run: the earlier ones too)
    out = summary(suite, records, run_dir, add_wall_time(run_dir, time.perf_counter() - t0), used["workers"])
    write_json(out, path)
    from policies.evaluation.plots import suite_plot

    suite_plot(path.with_suffix(".png"), out)
    print(f"wrote {path} and {path.with_suffix('.png')}", file=sys.stderr)
    from policies.evaluation.report import report_beside

    # named after the JSON, like the plot: two runs into one folder (learned, groundtruth) keep both
    report_beside(path, out, name=path.with_suffix(".html").name, plot=path.with_suffix(".png"))
    return 0
