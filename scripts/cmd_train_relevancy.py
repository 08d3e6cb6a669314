"""`hideseek train relevancy`: train the learned (LSeg-style) relevancy model on a views dataset;
`hideseek train crops`: train the second look's crop classifier on views datasets;
`hideseek train average`: average fine-tuned weights files into one (a model soup);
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
