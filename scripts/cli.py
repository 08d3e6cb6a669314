"""The `hideseek` command line: parses arguments and hands them to the packages.

Each command lives in its own module under `scripts/` with a `register(add)` function; `add(group,
name, help)` returns an argparse parser for `hideseek [group] name`. Modules import heavy packages
(ManiSkill, torch) inside their run functions so that `hideseek --help` stays fast.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys
import traceback
from typing import Callable

# One entry per command module; each adds its own sub-commands.
COMMAND_MODULES = [
    "scripts.cmd_eval_search",
    "scripts.cmd_scene",
    "scripts.cmd_bench_sim",
    "scripts.cmd_bench_loop",
    "scripts.cmd_bench_open",
    "scripts.cmd_sweep",
    "scripts.cmd_perceive",
    "scripts.cmd_bench_localize",
    "scripts.cmd_bench_verify",
    "scripts.cmd_bench_crops",
    "scripts.cmd_bench_fit",
    "scripts.cmd_bench_findable",
    "scripts.cmd_dataset_views",
    "scripts.cmd_train_relevancy",
    "scripts.cmd_bench_relevancy",
    "scripts.cmd_explore",
    "scripts.cmd_find",
    "scripts.cmd_enroll",
    "scripts.cmd_demo",
    "scripts.cmd_eval_closed_loop",
    "scripts.cmd_eval_table",
    "scripts.cmd_eval_prior",
    "scripts.cmd_dataset_episodes",
    "scripts.cmd_habit",
    "scripts.cmd_assets",
]

GROUP_HELP = {
    "bench": "measure speed and accuracy, as JSON",
    "eval": "evaluate search policies",
    "dataset": "generate datasets of views",
    "train": "train models",
    "habit": "check habits against the placements they produce",
    "assets": "build, list and show the object catalogue's assets; rebuild the NanoDet backbone",
}


class Parser(argparse.ArgumentParser):
    """argparse with a one-line error (`hideseek: error: <command>: ...`, exit 2), like every other
    bad-input error of the command line, instead of usage plus message."""

    def error(self, message: str):
        where = self.prog.removeprefix("hideseek").strip()
        self.exit(2, f"hideseek: error: {where + ': ' if where else ''}{message} (see {self.prog} --help)\n")


def _show_defaults(parser: argparse.ArgumentParser) -> None:
    """Give every option without help text a line with its default (HelpFormatter shows the others')."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _show_defaults(sub)
        elif action.help is None and action.option_strings and action.default not in (None, [], argparse.SUPPRESS) \
                and action.default is not False:
            action.help = "(default: %(default)s)"


def build_parser() -> argparse.ArgumentParser:
    from importlib.metadata import PackageNotFoundError, version

    try:
        ver = version("hideseek")
    except PackageNotFoundError:  # run from a source tree that is not installed
        ver = "unknown (not installed)"
    from scripts.common import HelpFormatter

    parser = Parser(prog="hideseek", description=__doc__.splitlines()[0], formatter_class=HelpFormatter,
                    epilog="exit status: 0 found/ok, 1 not found or crashed (with a traceback), 2 bad input, "
                           "130 interrupted (Ctrl-C)")
    parser.add_argument("--version", action="version", version=f"hideseek {ver}")
    top = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    groups: dict[str, argparse._SubParsersAction] = {}

    def add(group: str | None, name: str, help: str) -> argparse.ArgumentParser:
        if group is None:
            return top.add_parser(name, help=help, description=help, formatter_class=HelpFormatter)
        if group not in groups:
            g = top.add_parser(group, help=GROUP_HELP.get(group, group), formatter_class=HelpFormatter)
            groups[group] = g.add_subparsers(dest="subcommand", required=True, metavar="SUBCOMMAND")
        return groups[group].add_parser(name, help=help, description=help, formatter_class=HelpFormatter)

    for module in COMMAND_MODULES:
        importlib.import_module(module).register(add)
    _show_defaults(parser)
    return parser


# Flags that name what a command writes, in the order a crash report names them.
OUTPUT_FLAGS = ("run_dir", "out", "json", "video", "memory")


def main(argv: list[str] | None = None) -> int:
    """Run one command. Exit 2 with one line only for input the command refused (`InputError`,
    raised by its checks before anything ran); any other exception is a crash: its traceback, a
    line saying where the partial results are, exit 1 (HIDESEEK_DEBUG=1 re-raises a refusal with its traceback)."""
    from scripts.options import InputError

    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) or a bad flag (2, one line already printed)
        return int(exc.code or 0) if not isinstance(exc.code, str) else 2
    run: Callable[[argparse.Namespace], int | None] = args.func
    debug = os.environ.get("HIDESEEK_DEBUG", "0") not in ("", "0")
    try:
        return int(run(args) or 0)
    except InputError as exc:
        if debug:
            raise
        print(f"hideseek: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # the long commands wrote what was done first (JSON with "interrupted": true)
        print("\nhideseek: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - a bug or a failed run, never "bad input"
        traceback.print_exc()
        where = [f"--{k.replace('_', '-')} {v}" for k in OUTPUT_FLAGS if (v := getattr(args, k, None))]
        print(f"hideseek: crashed ({type(exc).__name__}); partial results, if any: "
              f"{', '.join(where) if where else 'none (this command writes only stdout)'}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
