"""`hideseek habit check`: does a layout's placements follow the habit's law? N placements without the
simulator; per object and receptacle the habit's weight, the effective weight (clusters the layout
cannot hold dropped, renormalised: what the oracle is told) and the realised frequency."""
from __future__ import annotations

import argparse
import sys


def register(add) -> None:
    from scripts.options import add_scene_arg, add_world_args

    p = add("habit", "check", "place the objects N times (no simulator) and compare where they land with the "
                              "habit's law; JSON")
    p.add_argument("--habit", default=None, help="habit JSON (default: the one find, explore and demo use, "
                                                 "the default habit with keys in four drawers; eval closed-loop "
                                                 "suites use the default habit itself; a home: the home habit)")
    add_scene_arg(p)
    p.add_argument("--layout-seed", type=int, default=0, help="the kitchen (or home) layout (default 0)")
    p.add_argument("--samples", type=int, default=2000, help="placements, seeds 0 .. N-1 (default 2000)")
    p.add_argument("--json", default=None, help="write the JSON here (default: print it on stdout)")
    add_world_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import time

    from scripts.common import write_json
    from scripts.options import check_at_least, checking, habit_from_args, world_from_args
    from tasks.habit_check import check_habit

    check_at_least(args.samples, "--samples")
    world = world_from_args(args)
    habit = habit_from_args(args.habit, scene=args.scene)  # a receptacle this kitchen lacks: a one-line refusal
    t0 = time.perf_counter()
    with checking(f"habit, {args.scene} layout {args.layout_seed}"):
        law_check(habit, args.layout_seed, args.scene)
    res = check_habit(habit, args.layout_seed, args.samples, world=world, scene=args.scene)
    out = res.to_json()
    out["wall_s"] = round(time.perf_counter() - t0, 2)
    for d in res.dropped:
        print(f"dropped: {d.object} in {d.receptacle} (weight {d.weight:g}): {d.reason}", file=sys.stderr)
    for u in res.unseeable:  # placed as the habit says, but no vantage of the robot's shows it
        print(f"unseeable: {u.object} in {u.receptacle} (weight {u.weight:g}): {u.sightline.reason}", file=sys.stderr)
    print(f"{'object':<9} {'receptacle':<15} {'habit':>6} {'effect':>6} {'real':>6} {'diff':>7}", file=sys.stderr)
    for r in res.rows:
        hab = "-" if r.habit_weight is None else f"{r.habit_weight:.3f}"
        print(f"{r.object:<9} {r.receptacle:<15} {hab:>6} {r.effective_weight:6.3f} {r.frequency:6.3f} "
              f"{r.deviation:+7.3f}", file=sys.stderr)
    print(f"{args.scene} layout {res.layout_seed}: max |realised - effective| {res.max_abs_deviation:.4f} over {res.samples} "
          f"placements, {res.failed} failed, {len(res.dropped)} clusters dropped, {len(res.unseeable)} unseeable",
          file=sys.stderr)
    if res.clutter:
        print(f"clutter: {res.clutter['distractors']} distractors, {res.clutter['placed_mean']:.2f} placed a sample "
              f"on average (fewest {res.clutter['placed_min']}); {world.label()}", file=sys.stderr)
    write_json(out, args.json)
    return 0


def law_check(habit, layout_seed: int, scene: str) -> None:
    """The habit's law in the layout (tasks.habits.effective_law): a ValueError for a receptacle the
    layout lacks (outside a room a home lacks), before the placements."""
    from tasks.habits import effective_law
    from tasks.scenes import scene_receptacles

    effective_law(habit, scene_receptacles(scene, layout_seed))
