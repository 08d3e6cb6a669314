"""`hideseek bench verify`: the second look's precision and recall, and the verification threshold
chosen on training kitchens (perception.verify.VERIFY_THRESHOLDS)."""
from __future__ import annotations

import argparse
from pathlib import Path

from perception.relevancy import DEFAULT_BACKEND


def register(add) -> None:
    from scripts.options import add_layouts_arg, add_relevancy_args

    p = add("bench", "verify", "candidate detections in every opened receptacle, right or wrong, with the agent's "
                               "second look; JSON: precision/recall per threshold, the threshold chosen per object "
                               "and how the shipped ones do")
    add_layouts_arg(p, "0-39", help="kitchens (tune on 0-99 or 1000+; the shipped thresholds used the default)")
    add_relevancy_args(p, DEFAULT_BACKEND)
    from scripts.options import add_enroll_arg, add_scene_arg, add_world_args

    add_world_args(p)  # thresholds are chosen on training kitchens: train instances and styles
    add_scene_arg(p)
    add_enroll_arg(p)  # thresholds for enrolled searches are chosen on the enrolled (fused) scores
    p.add_argument("--max-false", type=float, default=0.005,
                   help="each object's pair of thresholds (detection, verification) is the one accepting the most "
                        "right candidates with at most this many false accepts per absent (receptacle opened, "
                        "object not in it) pair of that object (default %(default)s)")
    p.add_argument("--loop", nargs="+", default=[], metavar="RUN_JSON",
                   help="`eval closed-loop --json` runs on training kitchens with this backend: each object's "
                        "threshold is raised until its loop candidates accept at most --max-wrong wrong stops per episode "
                        "(runs of another network or crop classifier are refused; a calibrated copy is the same network)")
    p.add_argument("--max-wrong", type=float, default=0.02,
                   help="with --loop: wrong stops accepted per loop episode of an object (default %(default)s)")
    p.add_argument("--clusters", type=int, default=3,
                   help="clusters of an object inside an opened receptacle given a second look, heaviest first, "
                        "as the agent does (default 3)")
    p.add_argument("--threshold", type=float, default=None,
                   help="the detection threshold of the fused relevancy the candidates start at; each object's is "
                        "chosen from it up (default: the lowest of the backend's, perception.verify)")
    p.add_argument("--width", type=int, default=320, help="head camera width: the loop's (default %(default)s)")
    p.add_argument("--height", type=int, default=240, help="head camera height (default %(default)s)")
    p.add_argument("--weights", default=None,
                   help="weights file of the learned or pretrained backend (default: $HIDESEEK_LEARNED_WEIGHTS or "
                        "$HIDESEEK_PRETRAINED_WEIGHTS, else the shipped one)")
    p.add_argument("--calibrate", default=None, metavar="OUT",
                   help="learned and pretrained only: write a copy of the weights with the thresholds chosen here; the loop "
                        "uses them wherever those weights are loaded (with the same crop classifier); with --enroll, "
                        "as the thresholds of enrolled objects (those chosen without enrollment are kept for the rest)")
    p.add_argument("--from-run", default=None, metavar="RUN_JSON",
                   help="choose again from the candidates a saved `bench verify --json` run recorded, without the "
                        "simulator (its kitchens, world, enrollment, detection threshold and clusters; with the "
                        "current choice rules and --max-false, --loop, --calibrate): the run must have used these weights")
    p.add_argument("--json", default=None, help="write the JSON here (default: print it on stdout)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from perception.relevancy import backend_from_options
    from memory.jsonfiles import load_json
    from policies.evaluation.tables import load_summary
    from policies.evaluation.verify_bench import bench_verify
    from scripts.common import progress, write_json
    from scripts.options import (InputError, check_enroll, check_relevancy, checking, layouts_from_args,
                                 world_from_args)

    if not 0 <= args.max_false < 1:
        raise InputError(f"--max-false must lie in [0, 1), got {args.max_false}")
    if args.width < 16 or args.height < 16:
        raise InputError(f"--width and --height must be at least 16 pixels, got {args.width}x{args.height}")
    if args.clusters < 1:
        raise InputError(f"--clusters must be at least 1, got {args.clusters}")
    if not 0 <= args.max_wrong < 1:
        raise InputError(f"--max-wrong must lie in [0, 1), got {args.max_wrong}")
    with checking("--loop"):
        loop = [load_summary(f) for f in args.loop]
    saved = None
    if args.from_run:
        with checking("--from-run"):
            saved = load_json(args.from_run, "bench verify run")
            if "per_case" not in saved:
                raise InputError(f"--from-run {args.from_run}: not a `bench verify --json` run (no per_case)")
            if saved.get("relevancy") != args.relevancy:
                raise InputError(f"--from-run: the run used relevancy {saved.get('relevancy')!r}, not {args.relevancy!r}")
        from tasks.world import World

        args.enroll, args.threshold, args.clusters = int(saved.get("enroll", 0)), saved["detection_threshold"], saved["clusters"]
        world = World.of(saved.get("world"))
        seeds = [int(s) for s in saved["seeds"]]
    else:
        seeds = layouts_from_args(args)
        world = world_from_args(args)
    check_relevancy(args.relevancy)
    check_enroll(args.enroll, world, args.relevancy)  # before the weights load: what the options alone refuse
    from perception.relevancy import WEIGHTED_BACKENDS

    if (args.weights or args.calibrate) and args.relevancy not in WEIGHTED_BACKENDS:
        raise InputError(f"--weights and --calibrate apply to the {' and '.join(WEIGHTED_BACKENDS)} backends only")
    if args.weights is not None and not Path(args.weights).is_file():
        raise InputError(f"--weights: no weights file at {args.weights}")
    if args.calibrate:  # made now: a bad path must not cost the run
        with checking("--calibrate"):
            Path(args.calibrate).parent.mkdir(parents=True, exist_ok=True)
    with checking():
        backend = backend_from_options(args.relevancy, args.noise, 0, {"weights": args.weights} if args.weights else {})
    check_enroll(args.enroll, world, args.relevancy, backend)
    from perception.verify import detection_thresholds
    from tasks.objects import OBJECT_NAMES

    threshold = min(detection_thresholds(backend, OBJECT_NAMES).values()) if args.threshold is None else args.threshold

    if saved is not None:
        res = rechoose(saved, backend, world, args, loop)
    else:
        from tasks.make import make_env

        env = make_env(seeds[0], args.scene, obs_mode="rgb+depth+segmentation", camera_width=args.width,
                       camera_height=args.height, world=world)
        try:
            res = bench_verify(env, seeds, backend, max_false=args.max_false, threshold=threshold,
                               progress=lambda s: progress(list(s), f"{args.scene}s", unit=args.scene),
                               loop=loop, max_wrong=args.max_wrong, top=args.clusters, enroll=args.enroll)
        finally:
            env.close()
    res = {**res, "camera": res.get("camera", [args.width, args.height]), "world": world.to_dict(),
           **({"scene": args.scene} if args.scene != "kitchen" else {}),
           "never_accepted": never_accepted(res["chosen_thresholds"])}
    if res["never_accepted"]:
        from scripts.common import warn

        warn(f"bench verify: the chosen threshold of {', '.join(res['never_accepted'])} is 1.0 (look-alikes pass "
             "every lower one): only evidence of exactly 1.0 passes it, so its searches practically always fail")
    if args.calibrate:
        res["calibrated"] = calibrate(backend, res, seeds, args)
    write_json(res, args.json)
    return 0


def rechoose(saved: dict, backend, world, args: argparse.Namespace, loop: list[dict]) -> dict:
    """`choose_thresholds` again on a saved run's candidates (`--from-run`): the run's record of its
    weights must be these weights' (a run that predates that record is taken with a warning)."""
    from perception.relevancy import weights_used
    from policies.evaluation.verify_bench import cases_of, choose_thresholds, loop_candidates
    from scripts.common import warn
    from scripts.options import InputError, checking

    here = weights_used(backend)
    ran = saved.get("weights")
    if ran is None:
        warn(f"--from-run {args.from_run}: the run records no weights; its candidates are taken as those of "
             f"{(here.get('relevancy') or {}).get('path')}")
    elif ran != here:
        raise InputError(f"--from-run: the run used weights {ran}, not {here}: its looks are another model's")
    with checking("--from-run"):
        cases, absent = cases_of(saved)
    from_loop = loop_candidates(loop, backend.name, world.to_dict(), here, args.enroll) if loop else None
    if args.enroll:  # the backend's own thresholds are judged as an enrolled search applies them
        backend.thresholds = backend.thresholds_enrolled(sorted({c["label"] for c in cases}))
    out = choose_thresholds(cases, absent, backend, args.threshold, args.max_false, from_loop, args.max_wrong,
                            bool(args.enroll))
    keep = ("seeds", "clusters", "enroll", "enrolled", "camera", "views_taken_by")
    return {"relevancy": backend.name, **{k: saved[k] for k in keep if k in saved}, **out, "weights": here,
            "chosen_from_run": str(args.from_run)}


def never_accepted(thresholds: dict[str, float]) -> list[str]:
    """The objects whose verification threshold is 1.0 or more: only evidence of exactly 1.0 passes it."""
    return sorted(o for o, t in thresholds.items() if t >= 1.0)


def calibrate(backend, res: dict, seeds: list[int], args: argparse.Namespace) -> str:
    """Write the weights with the thresholds this run chose (and how they were chosen) to --calibrate."""
    from perception.relevancy import file_sha256
    from perception.relevancy.learned import calibrate_weights

    crops = getattr(getattr(backend, "crops", None), "weights", None)
    chosen_by = {"command": "bench verify", "layouts": seeds, "world": res["world"], "max_false": args.max_false,
                 "enroll": args.enroll,
                 "loop": list(args.loop), "max_wrong": args.max_wrong if args.loop else None,
                 "crops": None if crops is None else {"path": str(crops), "sha256": file_sha256(crops)}}
    out = calibrate_weights(backend.weights, args.calibrate, res["chosen_thresholds"],
                            res["chosen_detection_thresholds"], chosen_by, enrolled=bool(args.enroll),
                            evidence_rule=res["evidence_rule"] if args.enroll else None)
    return str(out)
