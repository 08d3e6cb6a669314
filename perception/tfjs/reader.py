"""Reading a TF.js graph model (model.json and its weight shards) into a `Graph`, with the digests of
the files it came from. Only graph models: a layers model (Keras topology) is refused."""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

from memory.jsonfiles import load_json
from perception.tfjs.attrs import plain_attrs
from perception.tfjs.graph import Graph, Node, TensorSpec, canonical_ref, in_order, split_ref
from perception.tfjs.weights import FileDigest, read_weights


@dataclass(frozen=True)
class Source:
    """A model as read: its graph, model.json's and the shards' digests, and what model.json says
    of where it came from (format, generatedBy, convertedBy, where given)."""
    graph: Graph
    model_json: FileDigest
    shards: tuple[FileDigest, ...]
    info: dict[str, str]


def _node(d: dict) -> Node:
    inputs = tuple(canonical_ref(i) for i in d.get("input", []) if not i.startswith("^"))  # control edges order nothing here
    skip = ("value", "dtype") if d["op"] == "Const" else ()  # a Const's value is its weight, which has the dtype
    return Node(d["name"], d["op"], inputs, plain_attrs(d.get("attr", {}), skip))


def _spec(node: Node) -> TensorSpec:
    shape = node.attrs.get("shape")
    return TensorSpec(node.name, node.attrs.get("dtype", "DT_FLOAT"), tuple(shape) if shape is not None else ())


def read_tfjs(model_json: str | Path) -> Source:
    """The graph model at `model_json`, its shards read from the same folder. Inputs and outputs are
    the signature's (else the Placeholders, and the nodes nothing reads), in name order."""
    path = Path(model_json)
    doc = load_json(path, "TF.js model.json")
    fmt = doc.get("format", "graph-model")
    topo = doc.get("modelTopology") or {}
    if fmt != "graph-model" or "node" not in topo:
        raise ValueError(f"{path}: a TF.js {fmt!r} with no graph nodes; only graph models are converted")
    nodes = in_order(_node(d) for d in topo["node"])
    constants, shards = read_weights(doc.get("weightsManifest", []), path.parent)
    for n in nodes:
        if n.op == "Const" and n.name not in constants:
            raise ValueError(f"{path}: Const node {n.name!r} has no weight in the manifest")
    by_name = {n.name: n for n in nodes}
    sig = doc.get("signature") or {}
    if sig.get("inputs"):
        inputs = [_spec(by_name[name]) for name in sorted(canonical_ref(v["name"]) for v in sig["inputs"].values())]
    else:
        inputs = [_spec(n) for n in nodes if n.op == "Placeholder"]
    if sig.get("outputs"):
        outputs = sorted(canonical_ref(v["name"]) for v in sig["outputs"].values())
    else:
        used = {split_ref(i)[0] for n in nodes for i in n.inputs}
        outputs = [n.name for n in nodes if n.name not in used and n.op not in ("Const", "Placeholder")]
    graph = Graph(nodes, {k: v for k, v in constants.items() if k in by_name}, inputs, outputs)
    info = {k: str(doc[k]) for k in ("format", "generatedBy", "convertedBy") if k in doc}
    digest = FileDigest(path.name, hashlib.sha256(path.read_bytes()).hexdigest())
    return Source(graph, digest, tuple(shards), info)
