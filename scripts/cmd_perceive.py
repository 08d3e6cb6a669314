"""`hideseek perceive`: answer one object query in one kitchen and write what perception saw."""
from __future__ import annotations

import argparse

from perception.relevancy import DEFAULT_BACKEND
import json
from pathlib import Path


def register(add) -> None:
    p = add(None, "perceive", "look into the receptacles a query names, fuse relevancy, locate the object; "
                              "write heatmap overlays, the fused cloud (PLY), a top-down plot and a JSON detection")
    from scripts.common import add_kitchen_episode_args, add_relevancy_args

    add_kitchen_episode_args(p)
    p.add_argument("--query", required=True, help='e.g. "apple", "apple in fridge", "fork in the open cabinet"')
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


def parse_pairs(items: list[str], what: str, as_json: bool = False) -> dict:
    """["a=b", ...] -> {"a": "b"}; a malformed item is a ValueError naming the flag."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise ValueError(f"{what} wants KEY=VALUE, got {item!r}")
        if as_json:
            try:
                value = json.loads(value)
            except json.JSONDecodeError:
                pass
        out[key.strip()] = value.strip() if isinstance(value, str) else value
    return out


def run(args: argparse.Namespace) -> int:
    import imageio.v2 as imageio

    from perception import parse_query
    from perception.export import overlay_heatmap, topdown_plot, write_grid_ply
    from perception.query import receptacles_for
    from perception.relevancy import backend_from_options
    from policies.evaluation.localize_bench import perceive
    from policies.robot.agent import check_target
    from scripts.cmd_find import check_placement
    from scripts.common import check_relevancy, kitchen_and_episode, new_run_dir, say, stage, write_json
    from tasks.layout import generate_layout
    from tasks.receptacles import layout_receptacles

    # everything that can be wrong with the request fails before the simulator starts
    layout, seed = kitchen_and_episode(args)
    query = parse_query(args.query)
    check_target(query)
    receptacles = layout_receptacles(generate_layout(layout))
    receptacles_for(query.reference, [r.id for r in receptacles])
    place = parse_pairs(args.place, "--place")
    check_placement(place, layout)
    check_relevancy(args.relevancy)
    backend = backend_from_options(args.relevancy, args.noise, seed,
                                   parse_pairs(args.backend_arg, "--backend-arg", as_json=True))

    from tasks.make import make_env

    out = Path(args.out) if args.out else new_run_dir("perceive")
    with stage(f"building kitchen layout {layout}"):
        env = make_env(layout, camera_width=args.width, camera_height=args.height,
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
                     title=f"{query.text!r}: relevancy of {query.target!r} (layout {layout})")
        record["files"] = {"overlays": images, "cloud": "cloud.ply", "topdown": "topdown.png",
                           "detection": "detection.json"}
        write_json(record, out / "detection.json")
    finally:
        env.close()
    say(f"wrote {out}/detection.json, cloud.ply, topdown.png and {len(images)} overlays")
    return 0

