"""The views dataset's file: its schema name and the one check that a views.h5 is of it.

The writer (`policies/datasets/schema.py`) and perception's training (`relevancy/train.py`,
`relevancy/train_crops.py`) both go through here: perception never imports `policies`, so the
schema's name and its reader's check live on this side of the border.
"""
from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, Sequence

SCHEMA = "hideseek-views-v2"


def views_path(path: str | Path) -> Path:
    """A views dataset's file: `path` itself, or `path/views.h5` for a folder."""
    p = Path(path)
    return p / "views.h5" if p.is_dir() else p


def check_schema(f, path: str | Path) -> None:
    """A one-line ValueError unless the open HDF5 file `f` is of SCHEMA."""
    found = f.attrs.get("schema", "none")
    if found != SCHEMA:
        raise ValueError(f"{path}: views schema {found!r}, expected {SCHEMA!r}; regenerate it with "
                         "`hideseek dataset views` (or `hideseek dataset episodes`)")


@contextmanager
def open_views(path: str | Path) -> Iterator:
    """The views dataset at `path` (a file or its folder), open read-only as an h5py File and
    checked for SCHEMA; a missing one is a FileNotFoundError."""
    import h5py

    p = views_path(path)
    if not p.is_file():
        raise FileNotFoundError(f"views dataset not found: {p} (make one with `hideseek dataset views`)")
    with h5py.File(p, "r") as f:
        check_schema(f, p)
        yield f


def check_views(paths: Sequence[str | Path], batch: int | None = None) -> int:
    """Every views dataset exists and is of SCHEMA, and together they hold at least `batch` views
    (what training checks before it starts); returns how many views they hold."""
    if not paths:
        raise ValueError("no views dataset given")
    n = 0
    for p in paths:
        with open_views(p) as f:
            n += len(f["rgb"])
    if batch is not None and n < batch:
        raise ValueError(f"a batch of {batch} views needs at least that many; the datasets hold {n} (lower --batch)")
    return n
