"""TF.js graph models as torch modules: read model.json and its shards (every quantisation TF.js
writes), fold constants, prune to the outputs asked for, run the graph with TensorFlow's semantics,
and store the result in one deterministic `.safetensors` file (docs/backbone.md).

Pure numpy/torch (and safetensors): never the simulator.

    from perception.tfjs import convert, load, provenance, save
    graph, source = convert("models/nanodet.json")
    save("nanodet.safetensors", graph, provenance(source, licence="Apache-2.0"))
    net = load("nanodet.safetensors")                 # nn.Module, float32 parameters
    taps = net.select(["PartitionedCall/onnx_tf_prefix_LeakyRelu_29"])   # intermediate outputs
"""
from perception.tfjs.convert import convert, fold_constants, follow_input_size
from perception.tfjs.fileformat import load, provenance, read, save, to_bytes
from perception.tfjs.graph import Graph, Node, TensorSpec, prune
from perception.tfjs.module import GraphModule
from perception.tfjs.ops import OPS
from perception.tfjs.reader import Source, read_tfjs

__all__ = [
    "convert", "fold_constants", "follow_input_size",
    "load", "provenance", "read", "save", "to_bytes",
    "Graph", "Node", "TensorSpec", "prune",
    "GraphModule", "OPS", "Source", "read_tfjs",
]
