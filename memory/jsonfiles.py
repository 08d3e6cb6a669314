"""The project's one way to read and write JSON files: a loader with one-line errors, a JSONL reader
that tolerates a torn last line, and the numpy-to-JSON conversion.

It lives in `memory/` because memory imports no other package of the project, so that `tasks`,
`perception`, `policies` and `scripts` may all use it without crossing a border.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np


def load_json(path: str | Path, what: str = "JSON file") -> Any:
    """The JSON at `path`; a missing file is a FileNotFoundError and a malformed one a ValueError,
    each one line naming `what` and the file."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{what} not found: {p}")
    try:
        return json.loads(p.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{what} {p} is not valid JSON: {e}") from None


def read_jsonl(path: str | Path) -> list[dict]:
    """The records of a JSON-lines file a run appends to (none if it does not exist). A line torn
    by a kill or Ctrl-C is dropped: it is the last line, or, once a resumed run has appended after
    it, the line that fragment begins; its record is simply done again."""
    p = Path(path)
    rows = []
    for line in (p.read_text().splitlines() if p.exists() else []):
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows


def plain(x: Any) -> Any:
    """`x` with numpy scalars and arrays, tuples and paths inside dicts and lists made plain JSON
    values (dict keys as strings): the one numpy-to-JSON conversion."""
    if isinstance(x, dict):
        return {str(plain(k)) if not isinstance(k, str) else k: plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [plain(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, Path):
        return str(x)
    return x


def dumps(obj: Any, indent: int | None = 2) -> str:
    """`obj` as JSON text, numpy values and paths included."""
    return json.dumps(plain(obj), indent=indent)
