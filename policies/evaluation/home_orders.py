"""Is the search order still right in a home? Expected seconds to find an object under its true law,
for the oracle's order (most probable first), the p/c order the cost model gives (`bayes` told the
truth: the largest p / c from where the robot stands, c = travel over the floor plan + opening), and
the best order over the places the law can put it (every permutation of them: a home's law gives an
object a handful). No simulator: the home's layout, receptacles and floor plan alone.

A place is searched from its search pose (policies.robot.travel), and the next trip starts there.
The first look finds the object if it is there (q = 1); places the law never uses come after the
object is found and cost nothing in expectation.

    python -m policies.evaluation.home_orders --layouts 100-115 --json docs/runs/home/orders_100-115.json
"""
from __future__ import annotations

import itertools
from typing import Sequence

import numpy as np

from policies.robot.travel import FloorTravel

MAX_PLACES = 8  # permutations of at most 8! = 40320 orders per start


class OrderCosts:
    """Seconds of travel between a home's search poses (and from a start), plus opening times."""

    def __init__(self, travel: FloorTravel, ids: Sequence[str], opening: Sequence[float]) -> None:
        self.travel, self.ids, self.opening = travel, list(ids), np.asarray(opening, float)
        plan = travel.plan
        # seconds from each place's search pose to every other's
        self.between = np.array([travel(plan.to_world(travel._cells[a]), self.ids) for a in self.ids])

    def from_start(self, start) -> np.ndarray:
        return self.travel(start, self.ids)

    def expected(self, order: Sequence[int], p: np.ndarray, start_cost: np.ndarray) -> float:
        """Expected seconds until the look that finds the object, searching `order` (indices)."""
        t, here, out = 0.0, None, 0.0
        for i in order:
            t += (start_cost[i] if here is None else self.between[here, i]) + self.opening[i]
            out += p[i] * t
            here = i
        return out


def orders_for(costs: OrderCosts, p: np.ndarray, start) -> dict:
    """The oracle's, the p/c order's and the best order's expected seconds from `start`."""
    start_cost = costs.from_start(start)
    support = [i for i in range(len(p)) if p[i] > 0]
    oracle = sorted(support, key=lambda i: (-p[i], start_cost[i]))
    greedy, left, here = [], list(support), None
    while left:
        c = np.array([(start_cost[i] if here is None else costs.between[here, i]) + costs.opening[i] for i in left])
        k = int(np.argmax(p[left] / np.maximum(c, 1e-9)))
        here = left.pop(k)
        greedy.append(here)
    best = None
    if len(support) <= MAX_PLACES:
        best = min(costs.expected(o, p, start_cost) for o in itertools.permutations(support))
    return {"places": len(support), "oracle_s": costs.expected(oracle, p, start_cost),
            "p_over_c_s": costs.expected(greedy, p, start_cost), "best_s": best}


def check_orders(layouts: Sequence[int], objects: Sequence[str], starts: int = 8, seed: int = 0,
                 open_time: float = 40.0, look_time: float = 2.0) -> dict:
    """Per home and object, `starts` robot starts drawn on the free floor: expected seconds of each
    order, and over all of them how far the oracle's and the p/c order are above the best (the
    agent's opening times: AgentConfig.open_time_s, look_time_s)."""
    from policies.evaluation.closed_loop import habit_truth, load_habit
    from tasks.scenes import scene_floorplan, scene_layout, scene_receptacles

    habit = load_habit(None, "home")
    rows = []
    for lay in layouts:
        layout, recs, plan = scene_layout("home", lay), scene_receptacles("home", lay), scene_floorplan("home", lay)
        travel = FloorTravel(plan, recs, layout)
        ids = [r.id for r in recs]
        costs = OrderCosts(travel, ids, [open_time if r.articulated else look_time for r in recs])
        truth = habit_truth(habit, recs, list(objects))
        rng = np.random.default_rng([seed, lay])
        for k in range(starts):
            start = plan.sample_free(rng)
            for name in objects:
                p = np.array([truth[name][i] for i in ids])
                if p.sum() <= 0:
                    continue
                rows.append({"layout": lay, "object": name, "start": k, **orders_for(costs, p / p.sum(), start)})
    full = [r for r in rows if r["best_s"] is not None]

    def over(key):
        gaps = np.array([r[key] / r["best_s"] - 1.0 for r in full]) if full else np.zeros(0)
        return {"mean": float(gaps.mean()) if len(gaps) else None, "max": float(gaps.max()) if len(gaps) else None,
                "optimal_share": float(np.mean(gaps < 1e-9)) if len(gaps) else None}

    return {"layouts": list(layouts), "objects": list(objects), "starts": starts, "open_time_s": open_time,
            "look_time_s": look_time, "searches": len(rows), "with_best": len(full),
            "oracle_over_best": over("oracle_s"), "p_over_c_over_best": over("p_over_c_s"),
            "mean_s": {k: float(np.mean([r[k] for r in full])) if full else None
                       for k in ("oracle_s", "p_over_c_s", "best_s")},
            "rows": [{k: (round(v, 2) if isinstance(v, float) else v) for k, v in r.items()} for r in rows]}


def main(argv: Sequence[str] | None = None) -> int:
    import argparse
    import json

    from policies.evaluation.suite import parse_layouts, parse_objects

    ap = argparse.ArgumentParser(prog="python -m policies.evaluation.home_orders", description=__doc__.split("\n")[0])
    ap.add_argument("--layouts", default="100-115")
    ap.add_argument("--objects", default="keys,phone,wallet,mug")
    ap.add_argument("--starts", type=int, default=8)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    res = check_orders(parse_layouts(a.layouts), parse_objects(a.objects), a.starts)
    text = json.dumps(res, indent=1)
    if a.json:
        from pathlib import Path

        Path(a.json).write_text(text + "\n")
    print(json.dumps({k: v for k, v in res.items() if k != "rows"}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


__all__ = ["OrderCosts", "orders_for", "check_orders"]
