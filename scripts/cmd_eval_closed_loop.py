"""`hideseek eval closed-loop`: the same search episodes (seeds, placements) for each policy, with the
robot's skills; per policy success rate, receptacles opened, sim and wall seconds, skill failures.

Resumable: finished episodes are appended, one JSON line each, to `<run-dir>/episodes.jsonl`; run the
same command again and it continues where it stopped (the trained memory is reused too).
"""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add("eval", "closed-loop", "closed-loop search episodes per policy on the same placements; "
                                   "resumable (JSONL of finished episodes)")
    p.add_argument("--episodes", type=int, default=10, help="episodes per policy (default 10)")
    p.add_argument("--policies", default="random,gmm-sample,bayes,oracle", help="comma-separated policies")
    p.add_argument("--query", default="keys", help='what to find (default "keys")')
    p.add_argument("--train-days", type=int, default=10, help="days of habits that build the memory (default 10)")
    p.add_argument("--train-receptacles", default=None,
                   help="partial training sweep: comma-separated ids (default: every receptacle the query's "
                        "habit names)")
    p.add_argument("--first-seed", type=int, default=0, help="episode seeds are first-seed .. first-seed + N - 1")
    p.add_argument("--max-searches", type=int, default=None, help="give up after this many searches (default: all)")
    p.add_argument("--run-dir", default=None, help="where the memory and episodes.jsonl live (default: beside --json)")
    p.add_argument("--json", default=None, help="summary JSON (default <run-dir>/summary.json)")
    from scripts.cmd_find import add_kitchen_args

    add_kitchen_args(p)
    p.set_defaults(func=run)


def summarise(rows: list[dict], policies: list[str]) -> dict:
    """Per policy: success rate, mean/median opened and searched until found, mean sim/wall seconds,
    skill failures (totals over the episodes); episodes whose placement could not be made are only
    counted (`skipped`)."""
    import numpy as np

    out = {}
    for pol in policies:
        rs = [r for r in rows if r["policy"] == pol and not r.get("skipped")]
        ok = [r for r in rs if r["found"]]
        f = lambda key, rows_=ok: float(np.mean([r[key] for r in rows_])) if rows_ else None  # noqa: E731
        out[pol] = {
            "episodes": len(rs),
            "skipped": sum(1 for r in rows if r["policy"] == pol and r.get("skipped")),
            "success_rate": len(ok) / len(rs) if rs else None,
            "correct_rate": float(np.mean([bool(r.get("correct")) for r in rs])) if rs else None,
            "mean_opened": f("opened"),
            "median_opened": float(np.median([r["opened"] for r in ok])) if ok else None,
            "mean_searched": f("searched"),
            "mean_sim_s": f("sim_seconds"),
            "mean_wall_s": float(np.mean([r["wall_seconds"] for r in rs])) if rs else None,
            "skill_failures": int(sum(r["skill_failures"] for r in rs)),
        }
    return out


def run(args: argparse.Namespace) -> int:
    import json
    import os
    import time
    from pathlib import Path

    from scripts.cmd_explore import parse_receptacles
    from scripts.cmd_find import backend_from_args, check_policies, check_query, habit_from_args
    from scripts.common import write_json

    if args.episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {args.episodes}")
    if args.train_days < 0:
        raise ValueError(f"--train-days must be >= 0, got {args.train_days}")
    target = check_query(args.query, args.layout_seed)
    policies = check_policies([s.strip() for s in args.policies.split(",") if s.strip()])
    habit = habit_from_args(args.habit)
    recs = parse_receptacles(args.train_receptacles)
    if recs is None and target in habit.clusters:
        recs = sorted(habit.distribution(target))
    if args.run_dir:
        run_dir = Path(args.run_dir)
    elif args.json:
        run_dir = Path(args.json).with_suffix("")
        run_dir = run_dir.parent / (run_dir.name + "_run")
    else:
        raise ValueError("give --json OUT or --run-dir DIR (where finished episodes are kept)")
    summary_path = Path(args.json) if args.json else run_dir / "summary.json"
    config = {"query": args.query, "policies": policies, "episodes": args.episodes, "first_seed": args.first_seed,
              "train_days": args.train_days, "train_receptacles": recs, "layout_seed": args.layout_seed,
              "habit": habit.to_dict(), "relevancy": args.relevancy, "noise": args.noise,
              "camera": [args.width, args.height], "max_searches": args.max_searches}
    run_dir.mkdir(parents=True, exist_ok=True)
    cfg_path = run_dir / "config.json"
    if cfg_path.exists():
        old = json.loads(cfg_path.read_text())
        same = {k: old.get(k) for k in config if k not in ("episodes", "policies")} == \
               {k: v for k, v in config.items() if k not in ("episodes", "policies")}
        if not same:
            raise ValueError(f"{run_dir} holds episodes of another configuration; use another --run-dir "
                             "(or the same flags to resume)")
    cfg_path.write_text(json.dumps(config, indent=2) + "\n")
    backend = backend_from_args(args)

    from tasks.habits import PlacementError, effective_law
    from tasks.layout import generate_layout
    from tasks.receptacles import layout_receptacles

    for d in effective_law(habit, layout_receptacles(generate_layout(args.layout_seed))).dropped:
        print(f"habit: {d.object} in {d.receptacle} (weight {d.weight:g}) dropped: {d.reason}", flush=True)

    from policies.robot.agent import AgentConfig
    from policies.evaluation.closed_loop import copy_memory, explore, make_kitchen, open_memory, run_episode

    jsonl = run_dir / "episodes.jsonl"
    rows = []
    if jsonl.exists():
        for line in jsonl.read_text().splitlines():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                pass  # a line cut by a kill: that episode runs again
    done = {(r["policy"], r["seed"]) for r in rows}
    todo = [(pol, s) for s in range(args.first_seed, args.first_seed + args.episodes) for pol in policies
            if (pol, s) not in done]
    t0 = time.perf_counter()
    print(f"{len(done)} episodes already in {jsonl}; {len(todo)} to run", flush=True)
    memory = run_dir / "memory.sqlite"
    trained = run_dir / "trained.json"
    # nothing left to run: summarise the finished episodes without building the kitchen
    env = make_kitchen(args.layout_seed, args.width, args.height) if (todo or not trained.exists()) else None
    try:
        if not trained.exists():
            if memory.exists():  # a training run cut short: start it over in a fresh file
                os.replace(memory, run_dir / f"memory.partial-{int(time.time())}.sqlite")
            store = open_memory(memory, args.layout_seed)
            try:
                days = explore(env, store, habit, args.train_days, args.layout_seed, backend,
                               first_seed=100000 + args.first_seed, receptacles=recs,
                               log=lambda s: print(f"train: {s}", flush=True))
            finally:
                store.close()
            trained.write_text(json.dumps([d.to_json() for d in days], indent=1) + "\n")
        cfg = AgentConfig(max_searches=args.max_searches)
        with jsonl.open("a") as fh:
            for k, (pol, seed) in enumerate(todo):
                mem = copy_memory(memory, run_dir / "scratch" / "memory.sqlite")
                try:
                    res = run_episode(env, mem, pol, args.query, seed, args.layout_seed, habit, backend, config=cfg)
                except PlacementError as e:  # this seed's placement cannot be made: skip it, the run goes on
                    row = {"policy": pol, "seed": seed, "skipped": True, "reason": str(e)}
                else:
                    row = {k2: res[k2] for k2 in ("policy", "seed", "found", "correct", "receptacle", "opened",
                                                  "searched", "skill_failures", "sim_seconds", "wall_seconds", "reason")}
                    row["truth"] = (res.get("truth") or {}).get("receptacle")
                    row["order"] = [s["chosen"] for s in res["steps"]]
                fh.write(json.dumps(row) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
                rows.append(row)
                el = time.perf_counter() - t0
                eta = el / (k + 1) * (len(todo) - k - 1)
                bar = "#" * int(20 * (k + 1) / len(todo))
                what = (f"skipped ({row['reason']})" if row.get("skipped") else
                        f"{'found' if row['found'] else 'NOT found'} in {row['receptacle']} after {row['opened']} "
                        f"opened ({row['wall_seconds']:.0f} s)")
                print(f"[{bar:<20}] {k + 1}/{len(todo)} {pol} seed {seed}: {what}; ETA {eta / 60:.1f} min", flush=True)
    finally:
        if env is not None:
            env.close()
    rows = [r for r in rows if r["policy"] in policies and args.first_seed <= r["seed"] < args.first_seed + args.episodes]
    out = {"policies": summarise(rows, policies), "episodes": args.episodes, "config": config,
           "run_dir": str(run_dir), "episodes_file": str(jsonl), "wall_s": round(time.perf_counter() - t0, 1)}
    write_json(out, summary_path)
    return 0
