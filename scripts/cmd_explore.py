"""`hideseek explore`: days of habits build the memory (a SQLite file that persists across runs)."""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add(None, "explore", "simulate days of habits: each day the objects are placed by the habit, the robot "
                             "sweeps the kitchen with its skills, perceives and appends what it saw to the memory")
    p.add_argument("--memory", required=True, help="memory file (SQLite); created if missing, appended to if not")
    p.add_argument("--days", type=int, default=3, help="days to simulate (default 3)")
    p.add_argument("--first-seed", type=int, default=1000, help="seed of day 1 (day d uses first-seed + d - 1)")
    p.add_argument("--receptacles", default=None,
                   help="partial sweep: comma-separated receptacle ids (default: every receptacle)")
    p.add_argument("--json", default=None, help="write the per-day summary here (default: print it on stdout)")
    from scripts.cmd_find import add_kitchen_args

    add_kitchen_args(p)
    p.set_defaults(func=run)


def parse_receptacles(text: str | None) -> list[str] | None:
    if text is None:
        return None
    ids = [t.strip() for t in text.split(",") if t.strip()]
    if not ids:
        raise ValueError("--receptacles is empty; give ids such as drawer_0,drawer_1")
    return ids


def run(args: argparse.Namespace) -> int:
    import time

    from scripts.cmd_find import backend_from_args, check_memory, habit_from_args
    from scripts.common import write_json

    if args.days < 1:
        raise ValueError(f"--days must be at least 1, got {args.days}")
    recs = parse_receptacles(args.receptacles)
    if recs:
        from tasks.layout import generate_layout
        from tasks.receptacles import check_ids, layout_receptacles

        check_ids(recs, layout_receptacles(generate_layout(args.layout_seed)), "--receptacles")
    habit = habit_from_args(args.habit)
    check_memory(args.memory, args.layout_seed, must_exist=False)
    backend = backend_from_args(args)

    from policies.evaluation.closed_loop import explore, make_kitchen, open_memory

    t0 = time.perf_counter()
    env = make_kitchen(args.layout_seed, args.width, args.height)
    store = open_memory(args.memory, args.layout_seed)
    try:
        before = store.count()
        days = explore(env, store, habit, args.days, args.layout_seed, backend, first_seed=args.first_seed,
                       receptacles=recs, log=lambda s: print(s, flush=True))
        after = store.count()
    finally:
        store.close()
        env.close()
    write_json({"memory": args.memory, "layout_seed": args.layout_seed, "sightings_before": before,
                "sightings_after": after, "days": [d.to_json() for d in days],
                "wall_s": round(time.perf_counter() - t0, 1)}, args.json)
    return 0
