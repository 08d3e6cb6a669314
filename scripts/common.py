"""Small helpers the command modules share: JSON output and run directories."""
from __future__ import annotations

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
