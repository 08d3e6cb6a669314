"""`hideseek eval table`: markdown tables from `eval closed-loop` summaries (what docs/results.md holds)."""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add("eval", "table", "markdown tables (policies, paired differences, per object) from eval closed-loop "
                             "summary JSON files")
    p.add_argument("summaries", nargs="+", metavar="SUMMARY.json", help="summaries written by eval closed-loop --json")
    p.add_argument("--out", default=None, help="write the markdown here (default: print it)")
    p.add_argument("--title", default=None, help="a heading above the tables")
    p.add_argument("--scaling", action="store_true",
                   help="one throughput table instead: the same suite run with different --workers")
    p.add_argument("--estimate", default=None, metavar="SUITE",
                   help="with --scaling: what this suite (file or shipped name) would take on 1, 2 and 64 cores")
    p.add_argument("--reuse", default=None, metavar="BENCH_SIM.json",
                   help="with --scaling: what a worker keeping its kitchen saves, from `bench sim --json` output")
    p.add_argument("--backends", action="store_true",
                   help="one comparison instead: the same suite under two relevancy backends, the reference "
                        "(groundtruth) first, on the same episodes")
    p.add_argument("--findable", action="store_true",
                   help="tables of `bench findable --json` summaries instead: right rate per backend and "
                        "receptacle kind, and every pair not found right")
    p.add_argument("--axes", action="store_true",
                   help="one table of `bench relevancy --world new --axes --json` outputs instead: AP with its "
                        "interval on each held-out axis, the recolour probe")
    p.add_argument("--loop", action="store_true",
                   help="tables of `bench loop --json` outputs instead: wall time by part, the floor, wall / floor")
    p.add_argument("--ap", default=None, metavar="BENCH_RELEVANCY.json",
                   help="with --backends: per-object pixel AP from `bench relevancy --json` output (of a "
                        "`--axes` run: its all-held-out axis)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from memory.jsonfiles import load_json
    from policies.evaluation.suite import Suite
    from policies.evaluation.tables import backends_table, load_summary, reuse_line, tables
    from scripts.options import InputError, checking

    if args.ap and not args.backends:
        raise InputError("--ap goes with --backends")
    if (args.estimate or args.reuse) and not args.scaling:
        raise InputError("--estimate and --reuse go with --scaling")
    with checking():  # every file is readable and of its kind before a table is drawn
        if args.findable or args.axes or args.loop:
            kind = "bench relevancy JSON" if args.axes else "bench loop JSON" if args.loop else "bench findable summary"
            loaded = [load_json(p, kind) for p in args.summaries]
        else:
            summaries = [(str(p), load_summary(p)) for p in args.summaries]
        ap = load_json(args.ap, "bench relevancy JSON") if args.ap else None
        if ap is not None and "axes" in ap:  # a `--axes` run: the axis with everything held out
            ap = ap["axes"]["all"]
        if args.estimate:
            Suite.load(args.estimate)
        if args.reuse:
            reuse_line(args.reuse)
    if args.loop:
        from policies.evaluation.tables import loop_table

        with checking():
            body = loop_table(list(zip(args.summaries, loaded)))
    elif args.axes:
        from policies.evaluation.tables import axes_table

        with checking():
            body = axes_table(list(zip(args.summaries, loaded)))
    elif args.findable:
        from policies.evaluation.findable_bench import markdown

        body = "\n".join(markdown(s) for s in loaded)
    elif args.backends:
        body = backends_table(summaries, ap)
    else:
        body = tables(args.summaries, scaling=args.scaling, estimate=args.estimate, reuse=args.reuse)
    text = (f"# {args.title}\n\n" if args.title else "") + body
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text)
    else:
        print(text, end="")
    return 0
