"""`hideseek eval search`: the seed paper's abstract search experiment (no physics)."""
from __future__ import annotations

import argparse
from pathlib import Path


MAX_TEST_SIZE = 10_000_000  # test placements per trial: about 200 bytes each (points, distances, hits)


def check_test_size(n: int, places: int) -> None:
    """--test-size within 1 .. MAX_TEST_SIZE and within half the memory this machine has free, refused
    up front (a MemoryError deep in numpy is no answer)."""
    import os

    from scripts.options import InputError

    if n < 1:
        raise InputError(f"--test-size must be at least 1, got {n}")
    per = 64 + 48 * max(places, 1)  # bytes per test placement at the peak of a trial
    try:
        free = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        free = None
    limit = MAX_TEST_SIZE if free is None else min(MAX_TEST_SIZE, free // 2 // per)
    if n > limit:
        raise InputError(f"--test-size {n:,} is too large: at most {limit:,} (about {per} bytes per test placement; "
                         f"{'the fixed bound' if limit == MAX_TEST_SIZE else 'half the free memory'})")


def _floats(text: str, n: int | None = None, what: str = "value") -> tuple[float, ...]:
    from scripts.options import InputError

    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{what} must be comma-separated numbers, got {text!r}") from None
    if n is not None and len(vals) != n:
        raise InputError(f"{what} needs {n} numbers, got {text!r}")
    return vals


def _ints(text: str, what: str) -> tuple[int, ...]:
    from scripts.options import InputError

    try:
        vals = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{what} must be comma-separated integers, got {text!r}") from None
    return vals


def register(add) -> None:
    from scripts.options import deprecated

    p = add("eval", "search", "the seed paper's abstract search experiment: policies x training sizes")
    p.add_argument("--point-habit", metavar="FILE", help='custom distribution of one object over points in space, '
                   'JSON {"clusters": [{"center": [x,y,z], "weight": w, "std": s}, ...]} (default: distributions one '
                   'and two); not the kitchen habit file other commands take as --habit')
    deprecated(p, "--habit", "--point-habit", note="this command's distribution is over points, not receptacles")
    p.add_argument("--centers", default=None, metavar="X,Y,Z;X,Y,Z;X,Y,Z",
                   help="the three cluster centres of distributions one and two (default: the seed code's)")
    p.add_argument("--std", type=float, default=0.05, help="placement noise per axis, m (default 0.05)")
    p.add_argument("--sizes", default="1,2,5,10,20,50,100,200,500", help="training sizes (default %(default)s)")
    p.add_argument("--policies", default="random,gmm-sample,gmm-map,bayes,ideal,oracle",
                   help="rows to report (default %(default)s); ideal: the ideal learner, which knows the "
                        "places and counts which one each training placement came from (this experiment only)")
    p.add_argument("--test-size", type=int, default=100_000, help=f"test placements per point, 1 .. {MAX_TEST_SIZE:,} "
                                                                  "(default %(default)s)")
    p.add_argument("--repeats", type=int, default=None,
                   help="fixed seeded repeats per point (default: adaptive, see --target-half-width)")
    p.add_argument("--target-half-width", type=float, default=0.02,
                   help="adaptive repeats: run more until every 95%% interval of first-try success, and of "
                        "each gap to the ideal learner, is within +- this (default %(default)s)")
    p.add_argument("--min-repeats", type=int, default=20, help="adaptive repeats: at least (default %(default)s)")
    p.add_argument("--max-repeats", type=int, default=1000, help="adaptive repeats: at most (default %(default)s)")
    p.add_argument("--radius", type=float, default=0.3, help="success radius, m (default 0.3)")
    p.add_argument("--start", default="0,0,0", metavar="X,Y,Z", help="robot start point (default %(default)s)")
    p.add_argument("--speed", type=float, default=0.5, help="travel speed for bayes' cost, m/s (default %(default)s)")
    p.add_argument("--open-time", type=float, default=2.0, help="opening time per place for bayes' cost, s (default %(default)s)")
    p.add_argument("--model", default="receptacles", choices=["receptacles", "bic", "dirichlet"],
                   help="location model: receptacles (the robot memory's fit: EM+BIC plus candidates started at the "
                        "places), bic (the paper's: EM+BIC over full covariances only), dirichlet "
                        "(default %(default)s)")
    p.add_argument("--max-components", type=int, default=6, help="K: BIC compares k = 1..K (default %(default)s)")
    p.add_argument("--prior-weight", type=float, default=0.05,
                   help="belief mass spread uniformly over all places (never-seen receptacles; default %(default)s)")
    p.add_argument("--projection-size", type=int, default=100,
                   help="training size whose first repeat the projection plot shows (default %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="seeds every trial (default %(default)s)")
    p.add_argument("--json", metavar="OUT", help="write the JSON summary here (default: print it on stdout)")
    p.add_argument("--table", metavar="OUT.md", help="write the markdown tables (first-try success with the gaps "
                   "to the ideal learner, expected checks) rendered from the JSON summary here")
    p.add_argument("--plots", metavar="DIR", help="write PNG plots into this folder")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from threadpoolctl import threadpool_limits

    from policies.evaluation.search_experiment import DEFAULT_CENTERS, SearchConfig, bound_table, default_point_habits, \
        load_point_habit, plot_projection, plot_success
    from policies.evaluation.search_run import merge_parts, run_by_size
    from scripts.common import progress as bar, say, write_json, write_partial
    from scripts.options import InputError, checking

    if args.std < 0:
        raise InputError("--std must be >= 0")
    if args.point_habit:
        if args.centers:
            raise InputError("--centers applies to the default distributions, not with --point-habit")
        with checking():
            habits = [load_point_habit(args.point_habit, args.std)]
    else:
        centers = None
        if args.centers:
            centers = [_floats(c, 3, "each --centers entry") for c in args.centers.split(";")]
        with checking("--centers"):
            habits = default_point_habits(centers or DEFAULT_CENTERS, args.std)
    check_test_size(args.test_size, max(len(h.clusters) for h in habits))
    with checking():
        cfg = SearchConfig(
            sizes=_ints(args.sizes, "--sizes"), policies=tuple(p.strip() for p in args.policies.split(",")),
            test_size=args.test_size, repeats=args.repeats, target_half_width=args.target_half_width,
            min_repeats=args.min_repeats, max_repeats=args.max_repeats, radius=args.radius,
            start=_floats(args.start, 3, "--start"), speed=args.speed, open_time=args.open_time,
            model=args.model, max_components=args.max_components, prior_weight=args.prior_weight,
            seed=args.seed)
    parts: list[dict] = []
    # Tiny matrices: BLAS threads only add overhead (and fight other jobs on a 2-core machine).
    with threadpool_limits(1):
        try:
            summary = run_by_size(habits, cfg, parts, keep_size=args.projection_size,
                                  progress=None if args.quiet else say,
                                  sizes=(lambda s: s) if args.quiet else (lambda s: bar(s, "training sizes", unit="size")))
        except KeyboardInterrupt:
            part = merge_parts(parts, cfg, habits) if parts else {"results": [], "points": [], "_kept": {}}
            part.pop("_kept")
            write_partial(part, args.json)
            raise
    plots = []
    if args.plots:
        d = Path(args.plots)
        plots.append(plot_success(summary, d / "search_success.png"))
        plots.append(plot_success(summary, d / "search_checks.png", metric="expected_checks"))
        if summary["_kept"]:
            plots.append(plot_projection(summary, d / "search_projection.png", cfg.radius))
    summary.pop("_kept")
    summary["plots"] = [str(p) for p in plots]
    if args.table:
        Path(args.table).parent.mkdir(parents=True, exist_ok=True)
        Path(args.table).write_text(bound_table(summary) + "\n"
                                    + bound_table(summary, metric="expected_checks"))
    write_json(summary, args.json)
    from policies.evaluation.report import report_beside

    report_beside(args.json or args.plots, summary)
    return 0
