"""`hideseek bench relevancy`: the learned relevancy model on held-out kitchens or homes (AP, IoU, localisation, probes)."""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add("bench", "relevancy", "pixel AP/IoU per object, held-out phrasings, localisation vs groundtruth, "
                                  "speed and the seed paper's robustness probes, on held-out kitchens (or homes)")
    from scripts.options import add_layouts_arg, add_relevancy_args, add_scene_arg, deprecated

    add_layouts_arg(p, "0-9", help="held-out kitchens, one range below 1000 (training used 1000+)",
                    old_count="--scenes", old_first="--first-seed")
    p.add_argument("--views", type=int, default=12, help="views per kitchen for the pixel metrics")
    p.add_argument("--objects-per-layout", type=int, default=4, help="objects localised per kitchen")
    deprecated(p, "--objects", "--objects-per-layout", type=int)
    add_relevancy_args(p, "learned", noise=False)
    deprecated(p, "--backend", "--relevancy")
    p.add_argument("--weights", default=None, help="learned weights file (default: the shipped one)")
    p.add_argument("--anchor-temperature", type=float, default=None,
                   help="learned: how phrasings it never trained on are embedded (0: the linear projection; "
                        "default: the shipped choice, perception.relevancy.learned.ANCHOR_TEMPERATURE)")
    p.add_argument("--input-size", default=None, metavar="WxH",
                   help="learned: the size the image is resized to before the network, such as 320x240 "
                        "(default: the shipped choice, perception.relevancy.learned.INPUT_SIZE)")
    from scripts.options import add_world_args

    add_world_args(p, instances="heldout", styles="heldout")
    add_scene_arg(p)
    p.add_argument("--axes", action="store_true",
                   help="new world: the pixel metrics once per generalisation axis (held-out layouts with train "
                        "instances and styles; held-out instances; held-out styles; all held out), each with a "
                        "95%% interval over layouts, and the recolour probe (the objects in other plausible colours)")
    p.add_argument("--threshold", type=float, default=0.5, help="relevancy threshold for IoU and detections")
    p.add_argument("--threads", type=int, default=1,
                   help="learned and pretrained: torch threads of the backend (default %(default)s: the loop's, "
                        "one a worker)")
    p.add_argument("--speed-only", action="store_true",
                   help="only the time per view (on a quiet machine: nothing else running), no kitchens")
    p.add_argument("--probe-dir", default=None, help="write the probes' images here (e.g. docs/relevancy_probes)")
    p.add_argument("--json", default=None, help="write the JSON here (default: print it on stdout)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from policies.evaluation.relevancy_bench import bench_relevancy
    from scripts.common import progress, write_json, write_partial
    from scripts.options import (InputError, check_at_least, check_relevancy, contiguous, layouts_from_args,
                                 world_from_args)

    layouts = layouts_from_args(args)
    first, scenes = contiguous(layouts)
    if layouts[-1] >= 1000:
        raise InputError("--layouts: held-out layouts must stay below 1000 (training kitchens are 1000+)")
    check_at_least(args.views, "--views")
    check_at_least(args.objects_per_layout, "--objects-per-layout")
    check_relevancy(args.relevancy)
    check_at_least(args.threads, "--threads")
    world = world_from_args(args)
    if args.axes and world.classic:
        raise InputError("--axes: the generalisation axes are the new world's; add --world new")
    if args.axes and (args.instances is not None or args.styles is not None):
        raise InputError("--axes chooses the instance and style splits itself (one axis each); drop --instances/--styles")
    from perception.relevancy import WEIGHTED_BACKENDS

    weighted = args.relevancy in WEIGHTED_BACKENDS
    if args.anchor_temperature is not None and (args.anchor_temperature < 0 or not weighted):
        raise InputError("--anchor-temperature: a temperature of at least 0, with --relevancy learned or pretrained")
    input_size = _size(args.input_size) if args.input_size is not None else None
    if input_size is not None and not weighted:
        raise InputError("--input-size: only with --relevancy learned or pretrained")
    if args.weights is not None:
        from pathlib import Path

        if not Path(args.weights).is_file():
            raise InputError(f"--weights: no weights file at {args.weights}")
    try:
        res = bench_relevancy(scenes=scenes, first_seed=first, views=args.views, objects=args.objects_per_layout,
                              backend=args.relevancy, weights=args.weights, threshold=args.threshold,
                              anchor_temperature=args.anchor_temperature, input_size=input_size,
                              probe_dir=args.probe_dir, world=world, axes=args.axes, scene=args.scene,
                              threads=args.threads, speed_only=args.speed_only,
                              progress=lambda s, what: progress(s, what, unit=args.scene))
    except KeyboardInterrupt:
        write_partial({"relevancy": args.relevancy, "layouts": layouts, "world": world.to_dict(), "scene": args.scene},
                      args.json)
        raise
    write_json(res, args.json)
    return 0


def _size(text: str) -> tuple[int, int]:
    """"480x360" -> (480, 360), or a one-line error."""
    from scripts.options import InputError

    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError(f"--input-size: WIDTHxHEIGHT such as 480x360, got {text!r}") from None
    if w < 32 or h < 32:
        raise InputError(f"--input-size: at least 32x32, got {text!r}")
    return w, h
