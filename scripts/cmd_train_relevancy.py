"""`hideseek train relevancy`: train the learned (LSeg-style) relevancy model on a views dataset."""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add("train", "relevancy", "train the learned relevancy model on `hideseek dataset views` output")
    p.add_argument("--data", required=True, help="views folder (views.h5) or .h5 file")
    p.add_argument("--out", required=True, help="weights file to write (the shipped one: perception/relevancy/weights/learned.pt)")
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--lr", type=float, default=2e-3)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1, help="torch threads (results depend on it slightly)")
    p.add_argument("--max-minutes", type=float, default=None, help="stop early past this wall time (breaks exact reproducibility)")
    p.add_argument("--plot", default=None, help="loss curve PNG (default: next to --out as <name>.loss.png)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from perception.relevancy.train import TrainConfig, train
    from scripts.common import write_json

    plot = args.plot or str(Path(args.out).with_suffix(".loss.png"))
    cfg = TrainConfig(steps=args.steps, batch=args.batch, lr=args.lr, seed=args.seed, threads=args.threads,
                      max_minutes=args.max_minutes)
    write_json(train(args.data, args.out, cfg, plot=plot), None)
    return 0
