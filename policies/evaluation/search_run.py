"""`eval search` as a run: the abstract search experiment one training size at a time (so that an
interruption keeps the sizes done), the parts merged into one summary, and the speed figures of the
location model and the belief that the summary reports."""
from __future__ import annotations

import time
from dataclasses import asdict, replace
from typing import Callable, Iterable, Sequence

import numpy as np

from memory.belief import Belief
from memory.gmm import LocationGMM
from policies.evaluation.search_experiment import PointHabit, SearchConfig, run_sweep


def run_by_size(habits: Sequence[PointHabit], cfg: SearchConfig, parts: list[dict], keep_size: int | None = None,
                progress: Callable[[str], None] | None = None,
                sizes: Callable[[list[int]], Iterable[int]] = lambda s: s) -> dict:
    """`run_sweep` for each training size in turn, each part appended to `parts` as it finishes
    (trials are seeded by habit, size and repeat: the same numbers as one sweep); returns the
    merged summary with its timing. `sizes` wraps the list of sizes (a progress bar)."""
    cpu0 = time.process_time()
    for size in sizes(list(cfg.sizes)):
        parts.append(run_sweep(habits, replace(cfg, sizes=(size,)), keep_size=keep_size, progress=progress))
    summary = merge_parts(parts, cfg, habits)
    summary["timing"]["sweep_cpu_s"] = time.process_time() - cpu0
    summary["timing"].update(bench_speed(habits[0], cfg.max_components))
    return summary


def merge_parts(parts: list[dict], cfg: SearchConfig, habits: Sequence[PointHabit]) -> dict:
    """run_sweep's summaries of one training size each, as one summary of the sizes done (rows in
    run_sweep's own order: distribution, then size)."""
    names = [h.name for h in habits]
    sizes = [int(s) for s in cfg.sizes]
    key = lambda r: (names.index(r["distribution"]), sizes.index(r["train_size"]))  # noqa: E731
    config = asdict(cfg)
    config["habits"] = parts[0]["config"]["habits"]
    timing: dict = {"gmm_fit_ms_by_size": {}}
    kept: dict = {}
    for p in parts:
        timing["gmm_fit_ms_by_size"].update(p["timing"]["gmm_fit_ms_by_size"])
        kept.update(p["_kept"])
    return {"results": sorted((r for p in parts for r in p["results"]), key=key),
            "points": sorted((r for p in parts for r in p["points"]), key=key),
            "config": config, "wall_s": sum(p["wall_s"] for p in parts), "timing": timing, "_kept": kept}


def bench_speed(habit: PointHabit, max_components: int) -> dict:
    """The speed figures issue 5 asks for: a BIC fit on 500 points, one belief update."""
    X, _ = habit.sample(500, np.random.default_rng(123))
    fits, cpu = [], []
    for i in range(5):
        t, c = time.perf_counter(), time.process_time()
        LocationGMM(max_components, random_state=i).fit(X)
        fits.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    b = Belief([f"r{i}" for i in range(20)], np.arange(1, 21))
    n = 20000
    t = time.perf_counter()
    for i in range(n):
        b.update_miss(b.ids[i % 20], 0.8)
    upd = (time.perf_counter() - t) / n
    # cpu_ms: this process's CPU time, which other jobs on the machine inflate far less than wall time
    return {"gmm_fit_500pts_ms": {"median": 1000 * float(np.median(fits)), "max": 1000 * float(np.max(fits)),
                                  "cpu_median": 1000 * float(np.median(cpu)), "max_components": max_components},
            "belief_update_us": 1e6 * upd}
