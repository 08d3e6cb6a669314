"""`hideseek train relevancy`: train the learned (LSeg-style) relevancy model on a views dataset;
`hideseek train crops`: train the second look's crop classifier on views datasets;
`hideseek train average`: average fine-tuned weights files into one (a model soup);
`hideseek train fusion`: fit how the pretrained backend fuses enrolled exemplars with its category score;
`hideseek train recipe`: run the recipe that made the shipped weights, stage by stage."""
from __future__ import annotations

import argparse


def register(add) -> None:
    from perception.relevancy.train_config import add_arguments

    p = add("train", "relevancy", "train (or fine-tune, --init) the learned relevancy model on `hideseek dataset views` output")
    add_arguments(p)
    p.set_defaults(func=run)
    c = add("train", "crops", "train the crop classifier the learned backend's second look uses, on `hideseek dataset views` output")
    from perception.relevancy.train_crops import add_arguments as crop_arguments

    crop_arguments(c)
    c.set_defaults(func=run_crops)
    a = add("train", "average", "average the parameters of weights files fine-tuned from one starting point (a model soup)")
    a.add_argument("--weights", required=True, nargs="+", help="two or more learned weights files with the same network")
    a.add_argument("--out", required=True, help="weights file to write")
    a.set_defaults(func=run_average)
    f = add("train", "fusion", "fit how the pretrained backend combines an enrolled object's exemplar similarity with its "
                               "category score, on training kitchens of a views dataset (their objects photographed as "
                               "`hideseek enroll` does); writes a copy of the weights that carries it")
    f.add_argument("--weights", required=True, help="pretrained relevancy weights file (`train relevancy --arch pretrained`)")
    f.add_argument("--data", required=True, nargs="+", help="views dataset(s) of training kitchens of the new world "
                                                            "(`hideseek dataset views --world new`, kitchens 1000+)")
    f.add_argument("--out", required=True, help="the weights file to write: --weights with the fusion in its metadata")
    f.add_argument("--kitchens", type=int, default=12, help="kitchens of the data to fit on (default %(default)s)")
    f.add_argument("--views-per-kitchen", type=int, default=8, help="views of each kitchen (default %(default)s)")
    f.add_argument("--enroll", type=int, default=8, metavar="N", help="photographs of each object (default %(default)s)")
    f.add_argument("--json", default=None, help="write the fit's summary here (default: stdout)")
    f.set_defaults(func=run_fusion)
    r = add("train", "recipe", "run the training recipe (views datasets, then training stages) that made the shipped weights")
    r.add_argument("--recipe", default=None, help="recipe JSON (default: perception/relevancy/recipe.json)")
    r.add_argument("--work-dir", default=None, help="folder for the stages' outputs (default: the recipe's work_dir, runs/recipe)")
    r.add_argument("--from", dest="start", default=None, metavar="STAGE",
                   help="rerun from this stage on (default: skip stages whose outputs exist)")
    r.add_argument("--only", default=None, metavar="STAGES",
                   help="run only these stages (comma-separated names), e.g. s6 to fine-tune the previous weights")
    r.add_argument("--dry-run", action="store_true", help="print the stages' commands without running them")
    r.add_argument("--json", default=None, help="write the log here (default: stdout)")
    r.set_defaults(func=run_recipe)


def run_recipe(args: argparse.Namespace) -> int:
    import sys

    from perception.relevancy.recipe import check_stages, load_recipe
    from scripts.common import write_json
    from scripts.options import checking
    from scripts.recipe import StageFailed, run_recipe as run_stages

    only = [x for x in (args.only or "").split(",") if x]
    with checking():
        recipe = load_recipe(args.recipe)
        check_stages(recipe, [args.start] * (args.start is not None) + only)
    try:
        out = run_stages(recipe, args.work_dir, args.start, args.dry_run, log=lambda s: print(s, file=sys.stderr),
                         only=only)
    except StageFailed as e:  # the stage's own error is above; a failed run, not a bug here
        print(f"hideseek: {e}", file=sys.stderr)
        return 1
    write_json(out, args.json)
    return 0


def run_average(args: argparse.Namespace) -> int:
    from perception.relevancy.learned import average_weights, load_soup
    from scripts.common import write_json
    from scripts.options import checking

    with checking("--weights"):
        soup = load_soup(args.weights)
    out = average_weights(soup, args.out)
    write_json({"weights": str(out), "averaged": list(args.weights)}, None)
    return 0


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from perception.relevancy.train import train
    from perception.relevancy.train_config import config_from_args
    from perception.views_file import check_views
    from scripts.common import write_json
    from scripts.options import checking

    with checking():
        cfg = config_from_args(args)
        check_views(args.data, cfg.batch)
    summary = train(args.data, args.out, cfg, plot=args.plot or str(Path(args.out).with_suffix(".loss.png")))
    write_json(summary, None)
    return 0


def run_crops(args: argparse.Namespace) -> int:
    from pathlib import Path

    from tqdm import tqdm

    from perception.relevancy.train_crops import config_from_args, train
    from perception.views_file import check_views
    from scripts.common import write_json
    from scripts.options import checking

    with checking():
        cfg = config_from_args(args)
        check_views(args.data)
    summary = train(args.data, args.out, cfg, plot=args.plot or str(Path(args.out).with_suffix(".loss.png")),
                    progress=lambda it, desc: tqdm(it, desc=desc, leave=False))
    write_json(summary, None)
    return 0


def run_fusion(args: argparse.Namespace) -> int:
    """Fusion on the chosen kitchens' views: per view, every query object's category logits,
    exemplar similarities and colour evidence (its own kitchen's instances enrolled), one logistic
    regression over all."""
    import json
    import time

    import numpy as np
    from tqdm import tqdm

    from perception.relevancy.matching import Fusion, fit_fusion
    from perception.relevancy.pretrained import PretrainedRelevancy, fusion_pixels, with_fusion
    from perception.views_file import check_views, open_views
    from policies.robot.enrollment import photograph_kitchen
    from scripts.common import write_json
    from scripts.options import InputError, check_at_least, checking
    from tasks.world import World

    for v, flag in ((args.kitchens, "--kitchens"), (args.views_per_kitchen, "--views-per-kitchen"), (args.enroll, "--enroll")):
        check_at_least(v, flag)
    with checking("--data"):
        check_views(args.data)
    with checking("--weights"):
        backend = PretrainedRelevancy(weights=args.weights, crops=False)
    t0 = time.time()
    xs: list[list[np.ndarray]] = [[], [], [], []]
    used: list[int] = []
    for path in args.data:
        with open_views(path) as f:
            world = World.of(json.loads(f.attrs.get("world", "null")))
            if world.classic:
                raise InputError(f"--data {path}: views of the classic world; enrollment needs the new world's")
            seeds = f["layout_seed"][:]
            if seeds.min() < 1000:
                raise InputError(f"--data {path}: holds kitchens below 1000; fit on training kitchens (1000+) only")
            classes = json.loads(f.attrs["class_names"])
            objects = json.loads(f.attrs["object_names"])
            for seed in tqdm(sorted(set(seeds.tolist()))[:args.kitchens - len(used)], desc="kitchens", unit="kitchen"):
                backend.enroll(photograph_kitchen(seed, world, args.enroll, objects), fusion=backend.fusion or Fusion())
                for i in np.flatnonzero(seeds == seed)[:args.views_per_kitchen]:
                    for k, x in enumerate(fusion_pixels(backend, f["rgb"][i], f["label"][i], classes, objects)):
                        xs[k].append(x)
                used.append(seed)
        if len(used) >= args.kitchens:
            break
    fusion, summary = fit_fusion(*(np.concatenate(x) for x in xs))
    out = with_fusion(args.weights, args.out, fusion, {"kitchens": used, "views_per_kitchen": args.views_per_kitchen,
                                                       "enroll": args.enroll, "data": [str(p) for p in args.data],
                                                       **summary})
    write_json({"weights": str(out), "fusion": fusion.to_json(), **summary, "kitchens": used,
                "wall_s": round(time.time() - t0, 1)}, args.json)
    return 0

