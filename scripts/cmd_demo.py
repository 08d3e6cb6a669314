"""`hideseek demo` (what `make demo` runs): a kitchen, a few days of habits, then the keys found with
`bayes` and, for contrast, with `random`; videos, JSON, belief and GMM plots under runs/demo-<time>/."""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add(None, "demo", "end to end on embedded defaults: days of habits build a memory, then find an object "
                          "with bayes and with random; writes videos, JSON summaries and plots under runs/")
    p.add_argument("--days", type=int, default=3, help="days of habits (default 3)")
    p.add_argument("--query", default="keys in a drawer", help="what to find (default: \"keys in a drawer\"; \"keys\" searches the whole kitchen, doors too, slower)")
    p.add_argument("--seed", type=int, default=0, help="episode seed: the placement to find (default 0)")
    p.add_argument("--policies", default="bayes,random", help="policies to compare (default bayes,random)")
    p.add_argument("--receptacles", default="drawer_0,drawer_1,drawer_2,drawer_3",
                   help="what the daily sweep visits (default: the four drawers of the keys' habit); 'all' for all")
    p.add_argument("--no-video", action="store_true", help="skip the videos (faster)")
    p.add_argument("--video-every", type=int, default=5, help="a video frame every N control steps (default 5)")
    p.add_argument("--out", default=None, help="output folder (default runs/demo-<time>)")
    from scripts.cmd_find import add_kitchen_args, add_prior_arg

    add_prior_arg(p)
    add_kitchen_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from scripts.cmd_explore import parse_receptacles
    from policies.robot.search import check_policy_names
    from scripts.cmd_find import backend_from_args, check_query, habit_from_args
    from scripts.common import check_at_least, dumps, new_run_dir, progress, say as log, stage

    t0 = time.perf_counter()
    say = lambda s: log(f"[{time.perf_counter() - t0:6.1f} s] {s}")  # noqa: E731  (stderr)
    check_at_least(args.days, "--days")
    check_at_least(args.video_every, "--video-every")
    target = check_query(args.query, args.layout_seed)
    policies = check_policy_names([s.strip() for s in args.policies.split(",") if s.strip()])
    recs = None if args.receptacles == "all" else parse_receptacles(args.receptacles)
    if recs:
        from tasks.layout import generate_layout
        from tasks.receptacles import check_ids, layout_receptacles

        check_ids(recs, layout_receptacles(generate_layout(args.layout_seed)), "--receptacles")
    habit = habit_from_args(args.habit, args.layout_seed)
    backend = backend_from_args(args)
    out = Path(args.out) if args.out else new_run_dir("demo")
    out.mkdir(parents=True, exist_ok=True)
    memory = out / "memory.sqlite"

    from policies.evaluation.closed_loop import copy_memory, explore, make_kitchen, open_memory, run_episode
    from policies.evaluation.plots import belief_plot, gmm_topdown_plot
    from policies.robot.agent import AgentConfig

    with stage(f"building kitchen layout {args.layout_seed}"):
        env = make_kitchen(args.layout_seed, args.width, args.height)
    summary: dict = {"out": str(out), "query": args.query, "seed": args.seed, "layout_seed": args.layout_seed,
                     "habit": {target: habit.distribution(target)} if target in habit.clusters else None,
                     "relevancy": args.relevancy, "prior": args.prior, "episodes": {}}
    try:
        say(f"{args.days} days of habits: the robot sweeps {', '.join(recs) if recs else 'every receptacle'} each day")
        store = open_memory(memory, args.layout_seed)
        try:
            with progress(None, "days", total=args.days, unit="day") as bar:
                days = explore(env, store, habit, args.days, args.layout_seed, backend, receptacles=recs, log=say,
                               on_day=lambda d: bar.update(1))
            u = env.unwrapped
            gmm_png = gmm_topdown_plot(out / "gmm_topdown.png", store, [target] + [x for x in store.labels() if x != target],
                                       [r.box for r in u.receptacles], u.layout.room,
                                       title=f"location GMMs from memory after {args.days} days (top-down)")
            summary["memory"] = {"file": str(memory), "sightings": store.count(),
                                 f"sightings_of_{target}": len(store.positions(target)[0])}
        finally:
            store.close()
        summary["days"] = [d.to_json() for d in days]
        summary["plots"] = {"gmm_topdown": str(gmm_png)}
        (out / "explore.json").write_text(dumps(summary["days"]) + "\n")
        for pol in policies:
            say(f"find {args.query!r} with {pol} (episode seed {args.seed}; a private copy of the memory)")
            mem = copy_memory(memory, out / f"memory_{pol}.sqlite")
            res = run_episode(env, mem, pol, args.query, args.seed, args.layout_seed, habit, backend,
                              video=None if args.no_video else out / f"find_{pol}.mp4", video_every=args.video_every,
                              log=say, config=AgentConfig(prior=args.prior))
            res["belief_plot"] = str(belief_plot(out / f"belief_{pol}.png", res,
                                                 title=f"{pol}: belief before each search for the {target}"))
            (out / f"find_{pol}.json").write_text(dumps(res) + "\n")
            summary["episodes"][pol] = {k: res.get(k) for k in ("found", "reason", "receptacle", "truth", "opened",
                                                                 "searched", "skill_failures", "sim_seconds",
                                                                 "wall_seconds", "video", "belief_plot")}
            summary["episodes"][pol]["order"] = [s["chosen"] for s in res["steps"]]
    except KeyboardInterrupt:  # what is done so far: the days, the finished episodes
        summary.update(interrupted=True, wall_s=round(time.perf_counter() - t0, 1))
        (out / "summary.json").write_text(dumps(summary) + "\n")
        say(f"interrupted: what was done is in {out / 'summary.json'}")
        raise
    finally:
        env.close()
    summary["wall_s"] = round(time.perf_counter() - t0, 1)
    (out / "summary.json").write_text(dumps(summary) + "\n")
    import json

    from policies.evaluation.report import report_beside

    report_beside(out / "summary.json", summary,
                  episodes={pol: json.loads((out / f"find_{pol}.json").read_text()) for pol in summary["episodes"]})
    say("done")
    lines = [""]
    for pol, e in summary["episodes"].items():
        lines.append(f"  {pol:>10}: {'found' if e['found'] else 'NOT found'} after opening {e['opened']} "
                     f"({' -> '.join(e['order'])}); {e['sim_seconds']:.0f} s simulated, {e['wall_seconds']:.0f} s wall")
    lines.append(f"\nwritten to {out}/:")
    lines += [f"  {p}" for p in sorted(out.iterdir()) if p.suffix in (".json", ".png", ".mp4", ".sqlite", ".html")]
    log("\n".join(lines))
    return 0
