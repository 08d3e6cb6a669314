"""`hideseek bench relevancy`: the learned relevancy model on held-out kitchens (AP, IoU, localisation, probes)."""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add("bench", "relevancy", "pixel AP/IoU per object, held-out phrasings, localisation vs groundtruth, "
                                  "speed and the seed paper's robustness probes, on held-out kitchens")
    p.add_argument("--scenes", type=int, default=10, help="held-out kitchens (layout seeds)")
    p.add_argument("--first-seed", type=int, default=0, help="first held-out layout seed (training used 1000+)")
    p.add_argument("--views", type=int, default=12, help="views per kitchen for the pixel metrics")
    p.add_argument("--objects", type=int, default=4, help="objects localised per kitchen")
    p.add_argument("--backend", default="learned", help="relevancy backend under test")
    p.add_argument("--weights", default=None, help="learned weights file (default: the shipped one)")
    p.add_argument("--threshold", type=float, default=0.5, help="relevancy threshold for IoU and detections")
    p.add_argument("--probe-dir", default=None, help="write the probes' images here (e.g. docs/relevancy_probes)")
    p.add_argument("--json", default=None, help="write the JSON here (default: print it on stdout)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from policies.evaluation.relevancy_bench import bench_relevancy
    from scripts.cli import CommandError
    from scripts.common import write_json

    if args.first_seed < 1000 <= args.first_seed + args.scenes - 1 or args.first_seed >= 1000:
        raise CommandError("held-out seeds must stay below 1000 (training kitchens are 1000+)")
    res = bench_relevancy(scenes=args.scenes, first_seed=args.first_seed, views=args.views, objects=args.objects,
                          backend=args.backend, weights=args.weights, threshold=args.threshold,
                          probe_dir=args.probe_dir)
    write_json(res, args.json)
    return 0
