"""`hideseek train relevancy`: train the learned (LSeg-style) relevancy model on a views dataset."""
from __future__ import annotations

import argparse


def register(add) -> None:
    from perception.relevancy.train_config import add_arguments

    p = add("train", "relevancy", "train (or fine-tune, --init) the learned relevancy model on `hideseek dataset views` output")
    add_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from perception.relevancy.train import train
    from perception.relevancy.train_config import config_from_args
    from scripts.cli import CommandError
    from scripts.common import write_json

    try:
        cfg = config_from_args(args)
        summary = train(args.data, args.out, cfg, plot=args.plot or str(Path(args.out).with_suffix(".loss.png")))
    except (ValueError, FileNotFoundError) as e:
        raise CommandError(str(e)) from e
    write_json(summary, None)
    return 0
