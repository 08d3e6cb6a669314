"""Simulator-free perception timings, printed as JSON: `python -m perception.bench fusion|clip`.

fusion: lifting + fusion of 640x480 synthetic views (ray-cast box scene) into a 2 cm grid, and
localisation of the planted object with exact and noisy `groundtruth` relevancy.
clip: the `clip` backend's multi-scale pass at 640x480 with the tiny test model, or ViT-B-32
with random weights (--vit-b32, extrapolated from --batches crop batches unless --full).
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np

from memory.boxes import Box
from perception.camera import intrinsics_from_fov, look_at
from perception.fusion import VoxelGrid
from perception.localize import localize
from perception.relevancy import get_backend
from perception.synthetic import cabinet_scene, render_boxes


def bench_fusion(views: int = 12, width: int = 640, height: int = 480, seed: int = 0) -> dict:
    """Median ms per view of lift + integrate, and localisation error on the synthetic cabinet."""
    rng = np.random.default_rng(seed)
    apple = np.array([1.45, -0.1, 0.45])
    boxes, rec = cabinet_scene(apple_center=tuple(apple), decoy_color=(205, 35, 30))
    receptacles = [Box(k, c, h) for k, (c, h) in rec.items()]
    K = intrinsics_from_fov(width, height, np.deg2rad(55))
    out: dict = {"image": [height, width], "views": views, "voxel_size_m": 0.02}
    for noise in ("none", "default"):
        gt = get_backend("groundtruth", noise=noise, seed=seed)
        grid = VoxelGrid(["apple"], voxel_size=0.02, bounds=[[-1, -2, -0.1], [3, 2, 2.5]])
        times, cpu = [], []
        for i in range(views):
            eye = [rng.uniform(0.1, 0.6), rng.uniform(-0.8, 0.8), rng.uniform(0.8, 1.3)]
            view = render_boxes(boxes, K, look_at(eye, apple + rng.normal(0, 0.05, 3)), width, height)
            rel = gt.relevancy(view.rgb, ["apple"], view=view)
            t, c = time.perf_counter(), time.process_time()
            grid.integrate_view(view, rel)
            times.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
        det = localize(grid, "apple", receptacles=receptacles)
        out[noise] = {
            "fusion_ms_per_view": 1000 * float(np.median(times)),
            "fusion_ms_max": 1000 * float(np.max(times)),
            # CPU time of this process: what the wall time is on an otherwise idle machine
            "fusion_cpu_ms_per_view": 1000 * float(np.median(cpu)),
            "voxels": len(grid),
            "error_m": None if det.position is None else float(np.linalg.norm(det.position - apple)),
            "receptacle": det.receptacle,
            "receptacle_ok": det.receptacle == "cabinet_0_upper",
        }
    out["fusion_ms_per_view"] = out["none"]["fusion_ms_per_view"]
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m perception.bench", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="what", required=True)
    f = sub.add_parser("fusion", help="lifting + fusion timing and synthetic localisation")
    f.add_argument("--views", type=int, default=12)
    f.add_argument("--seed", type=int, default=0)
    c = sub.add_parser("clip", help="clip multi-scale pass timing (needs the clip extra)")
    c.add_argument("--vit-b32", action="store_true", help="ViT-B-32 with random weights")
    c.add_argument("--batches", type=int, default=2, help="ViT-B-32: crop batches timed")
    c.add_argument("--full", action="store_true", help="time the whole pass, not an extrapolation")
    c.add_argument("--phrases", type=int, default=1)
    c.add_argument("--threads", type=int, default=None)
    args = p.parse_args(argv)
    if args.what == "fusion":
        res = bench_fusion(views=args.views, seed=args.seed)
    else:
        from perception.relevancy.clip import bench_clip

        phrases = ["apple", "mug", "fork", "bread", "keys"][: max(args.phrases, 1)]
        res = bench_clip(phrases=phrases, tiny=not args.vit_b32, threads=args.threads,
                         max_batches=None if (args.full or not args.vit_b32) else args.batches)
    print(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
