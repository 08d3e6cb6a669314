"""From a TF.js model to the graph a converted file holds: constants folded, pruned to the outputs,
and sizes folded for the declared input made to follow the actual input.

An ONNX-converted graph computes some shapes from constants (NanoDet's SparseToDense and AddV2
feeding its Reshapes); those nodes are evaluated once here. A ResizeBilinear's size, or a Reshape's
shape, that conversion folded for the declared input (NanoDet's 416x416) would break at any other
size: the graph is run once at the declared shape and such a constant is recorded relative to its
input's spatial size: a resize gets `size_ratio` (size / input size), a reshape's dim equal to its
input's flattened spatial size (H*W of a 4-D tensor, NHWC or NCHW) gets `infer_dim` (computed at
run time, as -1). Inputs whose sides are multiples of the network's largest stride then work.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Sequence

import numpy as np
import torch

from perception.tfjs.graph import Graph, Node, prune
from perception.tfjs.module import GraphModule
from perception.tfjs.ops import OPS
from perception.tfjs.reader import Source, read_tfjs


def fold_constants(graph: Graph) -> Graph:
    """Every single-output node whose inputs are all constants, evaluated and made a Const."""
    constants = dict(graph.constants)
    nodes: list[Node] = []
    for n in graph.nodes:
        opdef = OPS.get(n.op)
        if (opdef is not None and n.inputs and opdef.n_outputs(n.attrs) == 1
                and all(ref in constants for ref in n.inputs)):
            producers = [Node(ref, "Const") for ref in dict.fromkeys(n.inputs)]
            one = Graph(producers + [n], {ref: constants[ref] for ref in n.inputs}, [], [n.name])
            with torch.no_grad():
                constants[n.name] = GraphModule(one, fuse=False)()[n.name].numpy().copy()
            nodes.append(Node(n.name, "Const"))
        else:
            nodes.append(n)
    return replace(graph, nodes=nodes, constants=constants)


def follow_input_size(graph: Graph) -> Graph:
    """The graph with its folded resize sizes and reshape shapes relative to their inputs' spatial
    size (see the module's docstring), found by running it once at the declared input shape."""
    module = GraphModule(graph, fuse=False)
    shapes = module.shapes(*module.example_inputs())
    nodes = []
    for n in graph.nodes:
        attrs = n.attrs
        arg = n.inputs[1] if len(n.inputs) > 1 else None
        if n.op == "ResizeBilinear" and arg in graph.constants:
            h, w = shapes[n.inputs[0]][1:3]
            size = graph.constants[arg].tolist()
            attrs = {**attrs, "size_ratio": [size[0] / h, size[1] / w]}
        elif n.op == "Reshape" and arg in graph.constants and len(shapes[n.inputs[0]]) == 4:
            s = shapes[n.inputs[0]]
            target = np.atleast_1d(graph.constants[arg]).tolist()
            hits = [k for k, d in enumerate(target) if d in (s[1] * s[2], s[2] * s[3])]
            if -1 not in target and len(hits) == 1:
                attrs = {**attrs, "infer_dim": hits[0]}
        nodes.append(replace(n, attrs=attrs) if attrs is not n.attrs else n)
    return replace(graph, nodes=nodes)


def convert(model_json: str | Path, outputs: Sequence[str] | None = None) -> tuple[Graph, Source]:
    """The converted graph of the TF.js model at `model_json` (computing `outputs`, default the
    model's signature outputs), and the source as read (for its digests and provenance)."""
    source = read_tfjs(model_json)
    graph = fold_constants(source.graph)
    graph = prune(graph, outputs if outputs is not None else graph.outputs)
    return follow_input_size(graph), source
