"""Small helpers the command modules share: JSON output, run directories, flags (deprecated
spellings, layouts, relevancy), progress and interruption."""
from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from memory.jsonfiles import dumps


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
