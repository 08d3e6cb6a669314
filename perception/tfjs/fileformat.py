"""The converted file: one `.safetensors` holding a graph's constants and, in its metadata, the graph.

Tensors are the Const nodes' values by node name: floats as float16 where float16 holds every value
exactly (so a float16-quantised source costs no more than it did), else float32; integers and
booleans as they are. The metadata has one key, `METADATA_KEY`, whose value is JSON with sorted
keys: the format name, the graph (nodes with their plain attrs, inputs, outputs) and the source's
provenance (file names and sha256, licences, what the caller adds). Nothing in it depends on the
time or the machine, so the same inputs give the same bytes.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from safetensors import safe_open
from safetensors.numpy import save as safetensors_bytes

from perception.tfjs.graph import Graph
from perception.tfjs.module import GraphModule
from perception.tfjs.reader import Source

FORMAT = "hideseek-tfjs-graph-v1"
METADATA_KEY = "hideseek.tfjs"


def _stored(value: np.ndarray) -> np.ndarray:
    """The array as the file holds it (C order, scalars kept 0-d)."""
    if value.dtype.kind == "f":
        half = value.astype(np.float16)
        value = half if np.array_equal(half.astype(value.dtype), value, equal_nan=True) else value.astype(np.float32)
    return np.array(value, order="C")


def provenance(source: Source, **extra: Any) -> dict[str, Any]:
    """What the file records of where its graph came from: model.json's and the shards' names and
    sha256, model.json's own fields (format, generatedBy, convertedBy), and `extra` (e.g. the
    package, its version, licences)."""
    return {"model_json": vars(source.model_json), "shards": [vars(s) for s in source.shards],
            **source.info, **extra}


def to_bytes(graph: Graph, source: dict[str, Any]) -> bytes:
    """The file's bytes for `graph`, with `source` (see `provenance`) in its metadata."""
    meta = {"format": FORMAT, "graph": graph.to_json(), "source": source}
    text = json.dumps(meta, sort_keys=True, separators=(",", ":"), allow_nan=False)
    tensors = {name: _stored(v) for name, v in sorted(graph.constants.items())}
    return safetensors_bytes(tensors, metadata={METADATA_KEY: text})


def save(path: str | Path, graph: Graph, source: dict[str, Any]) -> Path:
    """Write the converted file (see `to_bytes`) to `path`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(to_bytes(graph, source))
    return path


def read(path: str | Path) -> tuple[Graph, dict[str, Any]]:
    """The graph (float constants as float32) and the source's provenance of a converted file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"converted graph file not found: {path}")
    with safe_open(str(path), framework="np") as f:
        text = (f.metadata() or {}).get(METADATA_KEY)
        if text is None:
            raise ValueError(f"{path} is a safetensors file without a graph ({METADATA_KEY} metadata)")
        constants = {k: f.get_tensor(k) for k in f.keys()}
    meta = json.loads(text)
    if meta.get("format") != FORMAT:
        raise ValueError(f"{path}: format {meta.get('format')!r}, expected {FORMAT!r}")
    constants = {k: v.astype(np.float32) if v.dtype == np.float16 else v for k, v in constants.items()}
    return Graph.from_json(meta["graph"], constants), meta["source"]


def load(path: str | Path, outputs: Sequence[str] | None = None) -> GraphModule:
    """The converted file as a module computing `outputs` (default: the graph's outputs)."""
    return GraphModule(read(path)[0], outputs)
