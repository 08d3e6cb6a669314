"""`hideseek bench crops`: the second look's crop classifier on views it never trained on (per-class
accuracy and what it confuses)."""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add("bench", "crops", "the crop classifier on the windows of views files (e.g. held-out instances and "
                              "styles); JSON: accuracy, per class, and the confusion table")
    p.add_argument("--data", required=True, nargs="+", help="views files (`hideseek dataset views`)")
    p.add_argument("--weights", default=None, help="crop classifier weights (default: the shipped ones)")
    p.add_argument("--seed", type=int, default=0, help="seed of the windows' centres (default %(default)s)")
    p.add_argument("--json", default=None, help="write the JSON here (default: print it on stdout)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from scripts.common import progress, write_json
    from scripts.options import check_files, checking

    check_files(args.data, "--data", "views file")
    check_files([args.weights], "--weights", "weights file")
    from perception.relevancy.crops import WEIGHTS_PATH, load_weights
    from perception.relevancy.train_crops import CropTrainConfig, evaluate

    model, meta = load_weights(args.weights)
    with checking("--data"):
        res = evaluate(model, args.data, CropTrainConfig(seed=args.seed, val_every=0),
                       progress=lambda it, desc: progress(it, desc, unit="chunk"))
    write_json({"weights": str(args.weights or WEIGHTS_PATH), "trained_on": meta.get("data"), "data": args.data, **res},
               args.json)
    return 0
