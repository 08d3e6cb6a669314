"""Rewrites that make a graph cheaper to run in torch and leave the tensors asked for unchanged.

An ONNX-converted graph pads explicitly before each convolution (Pad, then a Transpose to NHWC,
then a VALID Conv2D) and adds the bias after it (Add): two full copies of every feature map that
F.conv2d does for free. Here a zero Pad seen through its Transpose becomes the convolution's own
padding, and a 1-D constant added to an NHWC convolution's output becomes its bias (the node then
is a fused convolution under the Add's name). Only intermediate tensors that nothing else reads and
nobody asked for disappear; every parameter stays the constant it was.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import replace

from perception.tfjs.graph import Graph, Node

CONVS = {"Conv2D": "_FusedConv2D", "DepthwiseConv2dNative": "FusedDepthwiseConv2dNative"}


def _uses(graph: Graph) -> Counter:
    return Counter(ref for n in graph.nodes for ref in n.inputs)


def _private(ref: str, uses: Counter, keep: set[str]) -> bool:
    """A tensor read once and not asked for: its producer may be folded into its one reader."""
    return uses[ref] == 1 and ref not in keep


def _zero_pad(node: Node, graph: Graph) -> list[list[int]] | None:
    """The [[before, after]] per dim of a Pad (or PadV2 with 0) of constant paddings, else None."""
    if node.op not in ("Pad", "PadV2") or node.inputs[1] not in graph.constants:
        return None
    if node.op == "PadV2" and not (node.inputs[2] in graph.constants and graph.constants[node.inputs[2]] == 0):
        return None
    return graph.constants[node.inputs[1]].tolist()


def pads_into_convs(graph: Graph, keep: set[str]) -> Graph:
    """Pad -> Transpose -> conv (NHWC, VALID or EXPLICIT): the pad as the conv's explicit padding."""
    by_name = {n.name: n for n in graph.nodes}
    uses = _uses(graph)
    new: dict[str, Node] = {}
    drop: set[str] = set()
    for conv in graph.nodes:
        if conv.op not in (*CONVS, *CONVS.values()) or conv.attrs.get("data_format", "NHWC") != "NHWC" \
                or conv.attrs.get("padding") not in ("VALID", "EXPLICIT"):
            continue
        t = by_name.get(conv.inputs[0])
        if t is None or t.op != "Transpose" or t.inputs[1] not in graph.constants or not _private(t.name, uses, keep):
            continue
        p = by_name.get(t.inputs[0])
        pads = _zero_pad(p, graph) if p is not None and _private(p.name, uses, keep) else None
        if pads is None:
            continue
        perm = graph.constants[t.inputs[1]].tolist()
        seen = [pads[d] for d in perm]  # the pads as the conv sees them, NHWC
        if seen[0] != [0, 0] or seen[3] != [0, 0]:
            continue
        old = conv.attrs.get("explicit_paddings") or [0] * 8
        extra = [v for pair in seen for v in pair]
        new[t.name] = replace(t, inputs=(p.inputs[0], t.inputs[1]))
        new[conv.name] = replace(conv, attrs={**conv.attrs, "padding": "EXPLICIT",
                                               "explicit_paddings": [a + b for a, b in zip(old, extra)]})
        drop.add(p.name)
    nodes = [new.get(n.name, n) for n in graph.nodes if n.name not in drop]
    return replace(graph, nodes=nodes)


def biases_into_convs(graph: Graph, keep: set[str]) -> Graph:
    """conv (NHWC) -> Add of a 1-D float constant of its output channels: one fused conv with that bias."""
    by_name = {n.name: n for n in graph.nodes}
    uses = _uses(graph)
    new: dict[str, Node] = {}
    drop: set[str] = set()
    for add in graph.nodes:
        if add.op not in ("Add", "AddV2") or len(add.inputs) != 2:
            continue
        for conv_ref, bias_ref in (add.inputs, add.inputs[::-1]):
            conv, bias = by_name.get(conv_ref), graph.constants.get(bias_ref)
            if conv is None or conv.op not in CONVS or conv.name in drop or not _private(conv.name, uses, keep) \
                    or conv.attrs.get("data_format", "NHWC") != "NHWC" or bias is None \
                    or bias.ndim != 1 or bias.dtype.kind != "f" or conv.inputs[1] not in graph.constants:
                continue
            f = graph.constants[conv.inputs[1]].shape
            channels = f[3] if conv.op == "Conv2D" else f[2] * f[3]
            if bias.shape[0] != channels:
                continue
            new[add.name] = Node(add.name, CONVS[conv.op], (*conv.inputs, bias_ref),
                                 {**conv.attrs, "fused_ops": ["BiasAdd"], "num_args": 1})
            drop.add(conv.name)
            break
    nodes = [new.get(n.name, n) for n in graph.nodes if n.name not in drop]
    return replace(graph, nodes=nodes)


def fuse_for_torch(graph: Graph, keep: set[str]) -> Graph:
    """Both rewrites, pads first (the bias rewrite keeps the padding it finds)."""
    return biases_into_convs(pads_into_convs(graph, keep), keep)
