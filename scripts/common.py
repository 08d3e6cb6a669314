"""Small helpers the command modules share: JSON output, run directories, flags (deprecated
spellings, layouts, relevancy), progress and interruption."""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np


def _default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def dumps(obj: Any) -> str:
    return json.dumps(obj, indent=2, default=_default)


def write_json(obj: Any, path: str | Path | None) -> None:
    """`obj` as JSON into `path`, or onto stdout when no path is given (so that `| jq` works; logs
    and progress go to stderr)."""
    import sys

    text = dumps(obj)
    if not path:
        print(text)
        return
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text + "\n")
    print(f"wrote {p}", file=sys.stderr)


def new_run_dir(kind: str, root: str | Path = "runs") -> Path:
    """A fresh `runs/<kind>-<timestamp>/` directory for what a run writes."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    d = Path(root) / f"{kind}-{stamp}"
    n = 1
    while d.exists():
        n += 1
        d = Path(root) / f"{kind}-{stamp}-{n}"
    d.mkdir(parents=True)
    return d


def add_executor_args(p) -> None:
    """--workers and --address: where the work of a long command runs (policies/evaluation/runner.py)."""
    p.add_argument("--workers", type=int, default=None,
                   help="Ray workers (default: every core; 1 runs in this process, without Ray)")
    p.add_argument("--address", default=None, help="join a running Ray cluster (default: $RAY_ADDRESS, else a local one)")


def executor_from_args(args) -> tuple[int | None, str | None]:
    """(workers, address) from the flags, checked before anything starts: workers >= 1, and a cluster
    address that answers. Workers default to every core locally, to the cluster's CPUs on one."""
    import os

    from policies.evaluation.runner import check_address

    address = args.address or os.environ.get("RAY_ADDRESS")
    if address:
        check_address(address)
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be at least 1, got {args.workers}")
    workers = args.workers if args.workers is not None else (None if address else os.cpu_count() or 1)
    return workers, address


# ------------------------------------------------------------------ flags: one meaning per flag
def warn(message: str) -> None:
    """One line on stderr: `hideseek: warning: <message>`."""
    import sys

    print(f"hideseek: warning: {message}", file=sys.stderr, flush=True)


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """--help with every default shown: appended as "(default: X)" unless the help already says it."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        d = action.default
        if ("default" in text.lower() or d is None or d is False or d is argparse.SUPPRESS or d == []
                or not action.option_strings):
            return text
        return f"{text} (default: %(default)s)".lstrip()


class _Deprecated(argparse.Action):
    """An old spelling: stores its value where the new flag would (or in a private dest), warns once."""

    def __init__(self, option_strings, dest, new: str, note: str | None = None, **kw):
        self.new, self.note = new, note
        super().__init__(option_strings, dest, **kw)

    def __call__(self, parser, namespace, values, option_string=None):
        note = f" ({self.note})" if self.note else ""
        warn(f"{option_string} is deprecated; use {self.new}{note}")
        setattr(namespace, self.dest, values)


def deprecated(p: argparse.ArgumentParser, old: str, new: str, *, dest: str | None = None, type=None,
               note: str | None = None, choices=None) -> None:
    """Accept `old`, the former spelling of `new`, hidden from --help, with a one-line deprecation
    warning on stderr. Its value goes to `dest` (default: the new flag's, so the command sees the
    new flag; a private dest where the command must combine or compare it). The one helper for
    every command's old spellings."""
    dest = dest or new.lstrip("-").replace("-", "_")
    p.add_argument(old, dest=dest, action=_Deprecated, new=new, note=note, help=argparse.SUPPRESS,
                   default=argparse.SUPPRESS, type=type, choices=choices)


def add_layouts_arg(p: argparse.ArgumentParser, default: str, help: str = "kitchens",
                    old_count: str | None = None, old_first: str | None = None) -> None:
    """--layouts: many kitchens as layout seeds and ranges ("0-9", "100,105-107"). `old_count` and
    `old_first` are the former count + first-seed spellings (e.g. --seeds 10 --first-seed 100),
    still accepted with a warning; `layouts_from_args` turns either into the seed list."""
    p.add_argument("--layouts", default=default, metavar="SEEDS",
                   help=f'{help}: layout seeds and ranges such as "100-119" or "100,105"')
    p.set_defaults(_layouts_default=default)
    if old_count:
        deprecated(p, old_count, "--layouts", dest="_old_layout_count", type=int, note="a count; --layouts takes a range")
    if old_first:
        deprecated(p, old_first, "--layouts", dest="_old_layout_first", type=int, note="a first seed; --layouts takes a range")


def layouts_from_args(args: argparse.Namespace) -> list[int]:
    """The layout seeds --layouts names, or the range the old count/first-seed flags gave."""
    from policies.evaluation.suite import parse_layouts

    count, first = getattr(args, "_old_layout_count", None), getattr(args, "_old_layout_first", None)
    if count is None and first is None:
        return parse_layouts(args.layouts)
    if args.layouts != args._layouts_default:
        raise ValueError("give --layouts, or the old count and first-seed flags, not both")
    base = parse_layouts(args._layouts_default)
    first = base[0] if first is None else first
    count = len(base) if count is None else count
    if count < 1 or first < 0:
        raise ValueError(f"the old count must be at least 1 and the first seed at least 0, got {count} and {first}")
    return list(range(first, first + count))


def contiguous(layouts: list[int], what: str = "--layouts") -> tuple[int, int]:
    """(first, count) of a run of consecutive layout seeds; this command takes no gaps."""
    if layouts != list(range(layouts[0], layouts[0] + len(layouts))):
        raise ValueError(f"{what} must be one range such as \"0-9\" for this command, got {layouts}")
    return layouts[0], len(layouts)


def add_relevancy_args(p: argparse.ArgumentParser, default: str, noise: bool = True) -> None:
    """--relevancy (the backend, one of perception.relevancy.available()) and --noise (groundtruth's preset)."""
    from perception.relevancy import available

    p.add_argument("--relevancy", default=default, choices=available(), help="relevancy backend")
    if noise:
        p.add_argument("--noise", default=None, choices=["none", "default"],
                       help="groundtruth noise preset (default: none)")


def check_relevancy(name: str) -> None:
    """A backend that needs a package not installed is refused up front, in one line (exit 2)."""
    import importlib.util
    import sys

    if name == "clip":
        try:
            missing = sys.modules.get("open_clip", ...) is None or importlib.util.find_spec("open_clip") is None
        except (ImportError, ValueError):
            missing = True
        if missing:
            raise ValueError("--relevancy clip needs the open_clip package, which is not installed "
                             "(pip install open_clip_torch), or use --relevancy learned or groundtruth")


def check_at_least(value: int | None, flag: str, low: int = 1) -> None:
    if value is not None and value < low:
        raise ValueError(f"{flag} must be at least {low}, got {value}")


# ------------------------------------------------------------------ progress and interruption
def say(line: str) -> None:
    """A log line on stderr that does not break a progress bar."""
    import sys

    from tqdm import tqdm

    tqdm.write(str(line), file=sys.stderr)
    sys.stderr.flush()


class _Progress(list):
    """A list (indexable, len) whose iteration draws the progress bar."""

    def __init__(self, items, desc: str, unit: str):
        super().__init__(items)
        self.desc, self.unit = desc, unit

    def __iter__(self):
        return iter(_bar(super().__iter__(), self.desc, len(self), self.unit))


def _bar(iterable, desc: str, total: int | None, unit: str, **kw):
    import sys

    from tqdm import tqdm

    return tqdm(iterable, desc=desc, total=total, unit=unit, file=sys.stderr, dynamic_ncols=True,
                mininterval=0.5, smoothing=0.1, **kw)


def progress(items, desc: str, total: int | None = None, unit: str = "it"):
    """The one progress style of every command: a tqdm bar on stderr with rate and ETA when the
    total is known. A list or range stays indexable (what a library loop may need); any other
    iterable is wrapped as it is; `items=None` gives a bar of `total` to `update(n)` by hand
    (from a library's callback), to use as a context manager."""
    if items is None:
        return _bar(None, desc, total, unit)
    if isinstance(items, (list, tuple, range)):
        return _Progress(items, desc, unit)
    return _bar(items, desc, total, unit)


def write_partial(obj: dict, path: str | Path | None) -> None:
    """On Ctrl-C: what is done so far, with "interrupted": true, where the whole JSON would go.
    The caller re-raises KeyboardInterrupt, and the command line exits 130."""
    write_json({**obj, "interrupted": True}, path)


def add_kitchen_episode_args(p: argparse.ArgumentParser) -> None:
    """--layout-seed (the kitchen) and --seed (the episode) for the commands where --seed once was
    the kitchen (scene, sweep, perceive); the old --episode-seed is --seed now."""
    p.add_argument("--layout-seed", type=int, default=None, help="the kitchen: one layout seed (default 0)")
    p.add_argument("--seed", type=int, default=None,
                   help="episode seed: the objects' placement and the robot's start (default 0)")
    deprecated(p, "--episode-seed", "--seed", dest="_old_episode_seed", type=int)


def kitchen_and_episode(args: argparse.Namespace) -> tuple[int, int]:
    """(layout seed, episode seed). --seed alone meant the kitchen in these commands before; it
    means the episode now (one meaning everywhere), and a one-line note says so."""
    seed, old = args.seed, getattr(args, "_old_episode_seed", None)
    if old is not None:
        if seed is not None:
            raise ValueError("give --seed or the old --episode-seed, not both")
        return args.layout_seed or 0, old
    if seed is not None and args.layout_seed is None:
        warn(f"--seed {seed} is the episode seed; the kitchen is --layout-seed (here 0); before, --seed set both")
    return args.layout_seed or 0, seed or 0


class stage:
    """`with stage("building kitchen layout 3"):` a one-step bar on stderr whose clock runs while the
    block does (a kitchen build, a first render: steps with no count of their own)."""

    def __init__(self, desc: str):
        self.desc = desc

    def __enter__(self):
        import threading

        self.bar = _bar(None, self.desc, 1, "step", bar_format="{desc}: {elapsed}{postfix}")
        self._stop = threading.Event()
        self._tick = threading.Thread(target=self._run, daemon=True)
        self._tick.start()
        return self.bar

    def _run(self) -> None:
        while not self._stop.wait(1.0):
            self.bar.refresh()

    def __exit__(self, kind, *exc) -> None:
        self._stop.set()
        self._tick.join()
        if kind is None:
            self.bar.update(1)
        self.bar.close()
