"""`hideseek eval prior`: cold start, no memory: expected receptacles opened until found with a
uniform belief, the language prior and the true law, computed exactly without the simulator."""
from __future__ import annotations

import argparse


def register(add) -> None:
    from policies.evaluation.prior_eval import DEFAULT_LAYOUTS

    p = add("eval", "prior", "the language prior at cold start: expected receptacles opened until found "
                             "(uniform, semantic, oracle) per object, exact, no simulator; JSON")
    p.add_argument("--layouts", default=DEFAULT_LAYOUTS, help=f'kitchens: seeds and ranges such as "100-104" '
                                                            f"(default {DEFAULT_LAYOUTS}, held out)")
    p.add_argument("--habit", default=None, help="habit JSON (default: the default habit, tasks/habits.py)")
    p.add_argument("--json", default=None, help="write the JSON here (default: print it on stdout)")
    p.add_argument("--table", default=None, metavar="OUT.md", help="write the markdown tables (docs/prior.md) here")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from policies.evaluation.prior_eval import evaluate_prior, prior_table
    from policies.evaluation.suite import parse_layouts
    from scripts.common import write_json
    from scripts.options import checking
    from tasks.habits import Habit

    with checking("--layouts"):
        layouts = parse_layouts(args.layouts)
    with checking():
        habit = Habit.load(args.habit) if args.habit else None
    summary = evaluate_prior(layouts, habit)
    if args.habit:
        summary["habit"] = args.habit
    write_json(summary, args.json)
    if args.table:
        Path(args.table).parent.mkdir(parents=True, exist_ok=True)
        Path(args.table).write_text(prior_table(summary))
    return 0
