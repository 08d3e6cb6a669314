"""The graph a TF.js model holds, as plain records: nodes (name, op, inputs, plain attrs), the
constants' values, the inputs and the outputs; and the graph walks the converter needs (producers
in order, pruning to what some outputs need).

A tensor is named as TensorFlow names it: `node` for a node's first output, `node:k` for its k-th.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Iterable

import numpy as np


@dataclass(frozen=True)
class Node:
    """One operation: its op type, its input tensors in order, its attrs in plain JSON form."""
    name: str
    op: str
    inputs: tuple[str, ...] = ()
    attrs: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict:
        return {"name": self.name, "op": self.op, "inputs": list(self.inputs), "attrs": self.attrs}

    @classmethod
    def from_json(cls, d: dict) -> "Node":
        return cls(d["name"], d["op"], tuple(d["inputs"]), d["attrs"])


@dataclass(frozen=True)
class TensorSpec:
    """A graph input: its Placeholder's name, dtype (TensorFlow's name, e.g. DT_FLOAT) and declared
    shape (-1 where unknown)."""
    name: str
    dtype: str
    shape: tuple[int, ...]

    def to_json(self) -> dict:
        return {"name": self.name, "dtype": self.dtype, "shape": list(self.shape)}

    @classmethod
    def from_json(cls, d: dict) -> "TensorSpec":
        return cls(d["name"], d["dtype"], tuple(d["shape"]))


@dataclass
class Graph:
    """Nodes in producer-before-consumer order, each Const's value by node name, the inputs, and the
    outputs a module computes unless told otherwise."""
    nodes: list[Node]
    constants: dict[str, np.ndarray]
    inputs: list[TensorSpec]
    outputs: list[str]

    def node(self, name: str) -> Node:
        for n in self.nodes:
            if n.name == name:
                return n
        raise KeyError(f"no node {name!r} in the graph")

    def to_json(self) -> dict:
        return {"nodes": [n.to_json() for n in self.nodes], "inputs": [i.to_json() for i in self.inputs],
                "outputs": list(self.outputs)}

    @classmethod
    def from_json(cls, d: dict, constants: dict[str, np.ndarray]) -> "Graph":
        return cls([Node.from_json(n) for n in d["nodes"]], constants,
                   [TensorSpec.from_json(i) for i in d["inputs"]], list(d["outputs"]))


def split_ref(ref: str) -> tuple[str, int]:
    """'node:k' -> ('node', k); 'node' -> ('node', 0)."""
    name, sep, idx = ref.rpartition(":")
    if sep and idx.isdigit():
        return name, int(idx)
    return ref, 0


def canonical_ref(ref: str) -> str:
    """A tensor's one spelling: 'node:0' is 'node'."""
    name, k = split_ref(ref)
    return name if k == 0 else f"{name}:{k}"


def in_order(nodes: Iterable[Node]) -> list[Node]:
    """The nodes with every producer before its consumers (stable: a graph already in order stays so)."""
    nodes = list(nodes)
    by_name = {n.name: n for n in nodes}
    done: set[str] = set()
    out: list[Node] = []
    for root in nodes:
        stack = [(root, False)]
        while stack:
            n, expanded = stack.pop()
            if n.name in done:
                continue
            if expanded:
                done.add(n.name)
                out.append(n)
                continue
            stack.append((n, True))
            for ref in reversed(n.inputs):
                p = by_name.get(split_ref(ref)[0])
                if p is None:
                    raise ValueError(f"node {n.name!r} ({n.op}) reads {ref!r}, which no node produces")
                if p.name not in done:
                    stack.append((p, False))
    return out


def prune(graph: Graph, outputs: Iterable[str]) -> Graph:
    """The part of the graph the given output tensors need, with the constants it uses; its outputs
    are those tensors. Inputs it does not need stay (a module keeps its input signature)."""
    outputs = [canonical_ref(o) for o in outputs]
    by_name = {n.name: n for n in graph.nodes}
    need: set[str] = set()
    stack = []
    for ref in outputs:
        name = split_ref(ref)[0]
        if name not in by_name:
            raise KeyError(f"no node {name!r} in the graph (asked for output {ref!r})")
        stack.append(name)
    while stack:
        name = stack.pop()
        if name in need:
            continue
        need.add(name)
        stack.extend(split_ref(r)[0] for r in by_name[name].inputs)
    nodes = [n for n in graph.nodes if n.name in need or n.op == "Placeholder"]
    return replace(graph, nodes=nodes, constants={k: v for k, v in graph.constants.items() if k in need},
                   outputs=outputs)
