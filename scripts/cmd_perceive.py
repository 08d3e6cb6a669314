"""`hideseek perceive`: answer one object query in one kitchen and write what perception saw."""
from __future__ import annotations

import argparse

from pathlib import Path

from perception.relevancy import DEFAULT_BACKEND


def register(add) -> None:
    p = add(None, "perceive", "look into the receptacles a query names, fuse relevancy, locate the object; "
                              "write heatmap overlays, the fused cloud (PLY), a top-down plot and a JSON detection")
    from scripts.options import add_kitchen_episode_args, add_relevancy_args, add_scene_arg

    add_kitchen_episode_args(p)
    add_scene_arg(p)
    p.add_argument("--query", required=True, help='e.g. "apple", "apple in fridge", "fork in the open cabinet" '
                                                 '(a home: also a room or a piece, "keys in the nightstand")')
    add_relevancy_args(p, DEFAULT_BACKEND)
    p.add_argument("--backend-arg", action="append", default=[], metavar="KEY=VALUE",
                   help="constructor argument for the backend (value parsed as JSON if it can be); repeatable")
    p.add_argument("--place", action="append", default=[], metavar="OBJECT=RECEPTACLE",
                   help="put an object in a receptacle before looking (others follow the habit); repeatable")
    p.add_argument("--open-minus-closed", action="store_true",
                   help="fuse |open - closed| relevancy of each viewpoint (the seed paper's difference)")
    p.add_argument("--threshold", type=float, default=0.5, help="relevancy below which the object is not found")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--out", default=None, help="output folder (default: runs/perceive-<time>)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import imageio.v2 as imageio

    from perception.export import overlay_heatmap, topdown_plot, write_grid_ply
    from perception.relevancy import backend_from_options
    from policies.evaluation.localize_bench import perceive
    from scripts.common import new_run_dir, say, stage, write_json
    from scripts.options import (check_placement, check_query, check_relevancy, checking, kitchen_and_episode,
                                 parse_pairs)

    # everything that can be wrong with the request fails before the simulator starts
    layout, seed = kitchen_and_episode(args)
    scene = args.scene
    check_query(args.query, layout, scene)
    place = parse_pairs(args.place, "--place")
    check_placement(place, layout, scene=scene)
    check_relevancy(args.relevancy)
    options = parse_pairs(args.backend_arg, "--backend-arg", as_json=True)
    with checking("--backend-arg"):
        backend = backend_from_options(args.relevancy, args.noise, seed, options)

    from tasks.make import make_env

    out = Path(args.out) if args.out else new_run_dir("perceive")
    args.out = str(out)  # where a crash's partial results are
    with stage(f"building {scene} layout {layout}"):
        env = make_env(layout, scene, camera_width=args.width, camera_height=args.height,
                       obs_mode="rgb+depth+segmentation")
    try:
        env.reset(seed=seed, options={"placement": place} if place else None)
        out.mkdir(parents=True, exist_ok=True)
        query, observed, loc, record = perceive(env, args.query, backend,
                                                open_minus_closed=args.open_minus_closed,
                                                threshold=args.threshold)
        images = []
        for i, (view, rel) in enumerate(zip(loc.views, loc.relevancy)):
            name = f"view_{i:02d}_{view.metadata.get('receptacle', 'view')}.png"
            imageio.imwrite(out / name, overlay_heatmap(view.rgb, rel[0]))
            images.append(name)
        write_grid_ply(out / "cloud.ply", loc.grid, query.target)
        truth = record["ground_truth"]
        topdown_plot(out / "topdown.png", loc.grid, query.target, detection=loc.detections[query.target],
                     truth=truth["position"], boxes=loc.boxes,
                     title=f"{query.text!r}: relevancy of {query.target!r} "
                           f"({'layout' if scene == 'kitchen' else scene} {layout})")
        if scene != "kitchen":
            record["scene"] = scene
        record["files"] = {"overlays": images, "cloud": "cloud.ply", "topdown": "topdown.png",
                           "detection": "detection.json"}
        write_json(record, out / "detection.json")
    finally:
        env.close()
    say(f"wrote {out}/detection.json, cloud.ply, topdown.png and {len(images)} overlays")
    return 0

