"""`hideseek bench fit`: the learned relevancy model's pixel AP per class on the views of views files (on
its own training views: how well it fits them)."""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add("bench", "fit", "the learned relevancy model's pixel AP per class on the views of views files (and how often its map peaks on the class), no "
                            "simulator (on its own training views: how well it fits them); JSON")
    p.add_argument("--data", required=True, nargs="+", help="views files (`hideseek dataset views`)")
    p.add_argument("--views", type=int, default=200, help="views drawn from the files, seeded (default %(default)s)")
    p.add_argument("--weights", default=None, help="learned weights file (default: the shipped one)")
    p.add_argument("--seed", type=int, default=0, help="seed of the views drawn (default %(default)s)")
    p.add_argument("--json", default=None, help="write the JSON here (default: print it on stdout)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from scripts.common import progress, write_json
    from scripts.options import check_at_least, check_files, checking

    check_files(args.data, "--data", "views file")
    check_files([args.weights], "--weights", "weights file")
    check_at_least(args.views, "--views")
    from perception.relevancy import weights_used
    from perception.relevancy.learned import LearnedRelevancy, weights_path
    from policies.evaluation.fit_bench import views_fit

    backend = LearnedRelevancy(args.weights, crops=False)  # relevancy maps only: the second look plays no part
    with checking("--data"):
        res = views_fit(backend, args.data, args.views, args.seed,
                        progress=lambda it, desc: progress(it, desc, unit="view"))
    # the file and its hashes (its network's too): which model the numbers are of
    write_json({"weights": str(weights_path(args.weights)), "weights_used": weights_used(backend), **res}, args.json)
    return 0
