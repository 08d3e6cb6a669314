"""`hideseek enroll`: show the robot a household's own objects once, as exemplars kept beside its memory."""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add(None, "enroll", "teach the robot the household's own objects: photographs of each on a neutral table "
                            "(or your own images with masks), kept beside the memory for `find --enroll` and the "
                            "pretrained backend")
    p.add_argument("--memory", required=True, help="the memory file the exemplars belong to: they go in "
                                                   "<memory stem>.enroll/ beside it")
    p.add_argument("--layout-seed", type=int, default=0, help="the kitchen (or home: the same objects) whose objects are "
                                                             "photographed (default 0)")
    p.add_argument("--views", type=int, default=8, help="photographs of each object (default %(default)s)")
    p.add_argument("--objects", default=None, help="comma-separated objects to photograph (default: all of them)")
    p.add_argument("--object", default=None, help="with --image/--mask: the name of the object your own images show")
    p.add_argument("--image", action="append", default=[], help="your own photograph of --object (repeatable)")
    p.add_argument("--mask", action="append", default=[],
                   help="its mask, one per --image in the same order (non-zero pixels are the object)")
    p.add_argument("--sheet", default=None, help="a contact sheet PNG of every exemplar (default: sheet.png in the folder)")
    p.add_argument("--json", default=None, help="write the summary here (default: print it on stdout)")
    from scripts.options import add_world_args

    add_world_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from perception.exemplars import ExemplarSet, beside
    from scripts.common import stage, write_json
    from scripts.options import InputError, check_at_least, checking, world_from_args

    folder = beside(args.memory)
    if Path(args.memory).is_dir():
        raise InputError(f"--memory {args.memory} is a folder; give the memory file (e.g. runs/mem/kitchen0.sqlite)")
    own = bool(args.image or args.mask or args.object)
    if own:
        if not args.object:
            raise InputError("--image and --mask need --object NAME: what your images show")
        if len(args.image) != len(args.mask) or not args.image:
            raise InputError(f"give one --mask per --image ({len(args.image)} images, {len(args.mask)} masks)")
        with checking("--image"):
            mine = ExemplarSet.from_images(args.object, zip(args.image, args.mask))
    else:
        check_at_least(args.views, "--views")
        world = world_from_args(args)
        if world.classic:
            raise InputError("enroll photographs the kitchen's catalogue instances: add --world new")
        objects = [o.strip() for o in args.objects.split(",") if o.strip()] if args.objects else None
        from policies.robot.enrollment import enrolled_instances

        with checking("--objects"):
            enrolled_instances(args.layout_seed, world, objects)
    with checking("--memory"):
        have = ExemplarSet.load(folder) if (folder / "manifest.json").exists() else ExemplarSet()
    if own:
        have.views.pop(mine.labels[0], None)
        have.add(mine.labels[0], mine.views[mine.labels[0]])
    else:
        from policies.robot.enrollment import photograph_kitchen

        with stage(f"photographing the objects of kitchen {args.layout_seed} ({args.views} views each)"):
            made = photograph_kitchen(args.layout_seed, world, args.views, objects)
        for lab, exs in made.views.items():
            have.views[lab] = exs
    have.save(folder)
    sheet = Path(args.sheet) if args.sheet else folder / "sheet.png"
    contact_sheet(have, sheet)
    write_json({"folder": str(folder), "sheet": str(sheet), "objects": have.summary()}, args.json)
    return 0


def contact_sheet(exemplars, path, cell: int = 96) -> None:
    """One row per object: its exemplars cut around the mask, the object's name on the left."""
    import cv2
    import numpy as np

    rows = []
    width = max(len(v) for v in exemplars.views.values()) if exemplars.views else 1
    for lab in exemplars.labels:
        tiles = []
        for e in exemplars.views[lab]:
            ys, xs = np.nonzero(e.mask)
            half = int(max(np.ptp(ys), np.ptp(xs), 16)) // 2 + 8
            cy, cx = (ys.min() + ys.max()) // 2, (xs.min() + xs.max()) // 2
            pad = np.pad(e.rgb, ((half, half), (half, half), (0, 0)), mode="edge")
            tiles.append(cv2.resize(pad[cy:cy + 2 * half, cx:cx + 2 * half], (cell, cell), interpolation=cv2.INTER_AREA))
        tiles += [np.full((cell, cell, 3), 255, np.uint8)] * (width - len(tiles))
        name = np.full((cell, 2 * cell, 3), 255, np.uint8)
        cv2.putText(name, lab, (6, cell // 2 + 6), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1, cv2.LINE_AA)
        rows.append(np.concatenate([name, *tiles], axis=1))
    if rows:
        path.parent.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(path), cv2.cvtColor(np.concatenate(rows, axis=0), cv2.COLOR_RGB2BGR))
