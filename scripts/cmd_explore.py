"""`hideseek explore`: days of habits build the memory (a SQLite file that persists across runs)."""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add(None, "explore", "simulate days of habits: each day the objects are placed by the habit, the robot "
                             "sweeps the kitchen with its skills, perceives and appends what it saw to the memory")
    p.add_argument("--memory", required=True, help="memory file (SQLite); created if missing, appended to if not")
    p.add_argument("--days", type=int, default=3, help="days to simulate (default 3)")
    p.add_argument("--seed", type=int, default=1000, help="episode seed of day 1 (day d uses seed + d - 1)")
    p.add_argument("--receptacles", default=None,
                   help="partial sweep: comma-separated receptacle ids (default: every receptacle)")
    p.add_argument("--json", default=None, help="write the per-day summary here (default: print it on stdout)")
    from scripts.options import add_kitchen_args, add_scene_arg, deprecated

    add_kitchen_args(p)
    add_scene_arg(p)
    deprecated(p, "--first-seed", "--seed", type=int)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from scripts.common import progress, say, stage, write_json, write_partial
    from scripts.options import (backend_from_args, check_at_least, check_memory, habit_from_args,
                                 receptacles_from_args, world_from_args)

    check_at_least(args.days, "--days")
    scene = args.scene
    recs = receptacles_from_args(args.receptacles, args.layout_seed, scene=scene)
    habit = habit_from_args(args.habit, args.layout_seed, scene)
    check_memory(args.memory, args.layout_seed, must_exist=False, scene=scene)
    backend = backend_from_args(args)
    world = world_from_args(args)

    from policies.evaluation.closed_loop import explore, forget_if_empty, make_kitchen, open_memory

    t0 = time.perf_counter()
    created = not Path(args.memory).exists()
    with stage(f"building {scene} layout {args.layout_seed}"):
        env = make_kitchen(args.layout_seed, args.width, args.height, world, scene=scene)
    days: list = []
    out = {"memory": args.memory, "layout_seed": args.layout_seed, **({"scene": scene} if scene != "kitchen" else {})}
    try:
        store = open_memory(args.memory, args.layout_seed, scene=scene)
        try:
            out["sightings_before"] = store.count()
            with progress(None, "days", total=args.days, unit="day") as b:  # the days as they finish, with an ETA
                explore(env, store, habit, args.days, args.layout_seed, backend, first_seed=args.seed,
                        receptacles=recs, log=say, on_day=lambda d: (days.append(d), b.update(1)))
            out["sightings_after"] = store.count()
        except BaseException:
            out["sightings_after"] = store.count()
            raise
        finally:
            store.close()
    except KeyboardInterrupt:
        forget_if_empty(args.memory, created)
        write_partial({**out, "days": [d.to_json() for d in days], "wall_s": round(time.perf_counter() - t0, 1)},
                      args.json)
        raise
    except BaseException:
        forget_if_empty(args.memory, created)  # a failed explore leaves no empty memory behind
        raise
    finally:
        env.close()
    write_json({**out, "days": [d.to_json() for d in days], "wall_s": round(time.perf_counter() - t0, 1)}, args.json)
    return 0
