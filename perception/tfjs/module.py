"""A `Graph` as a torch module: the nodes a set of outputs needs, run in order with `ops.OPS`.

Float constants read as tensors are `nn.Parameter`s, so the network can be fine-tuned; integer and
boolean ones are buffers (not in the state dict: the graph's file holds them). Constants an op reads
as Python values (shapes, axes, paddings) are plain values. Parameters and buffers live in
`module.consts`, each under its node's name with every character other than a letter, digit or
underscore made an underscore (a clash gets a numeric suffix, in name order), so the keys of a
state dict depend only on the graph's constants' names.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, replace
from typing import Any, Callable, Sequence

import numpy as np
import torch
import torch.nn as nn

from perception.tfjs.fuse import fuse_for_torch
from perception.tfjs.graph import Graph, canonical_ref, prune
from perception.tfjs.ops import OPS, torch_dtype

# An input slot: ("env", ref) a tensor computed in this run (or an input), ("const", key) a
# parameter or buffer of `consts`, ("value", v) a Python value, ("env_value", ref) a computed
# tensor read as a Python value.
Slot = tuple[str, Any]


@dataclass(frozen=True)
class _Step:
    name: str
    op: str
    fn: Callable[..., Any]
    attrs: dict
    slots: tuple[Slot, ...]
    outputs: tuple[str, ...]
    release: tuple[str, ...] = ()  # tensors no later step reads


def const_keys(names: Sequence[str]) -> dict[str, str]:
    """Node name -> a valid, unique attribute name (not one of nn.Module's), the same for the same names."""
    keys: dict[str, str] = {}
    taken: set[str] = set(dir(nn.Module()))
    for name in sorted(names):
        base = re.sub(r"\W", "_", name)
        base = base if base and not base[0].isdigit() else f"_{base}"
        key, k = base, 1
        while key in taken:
            k += 1
            key = f"{base}_{k}"
        taken.add(key)
        keys[name] = key
    return keys


class GraphModule(nn.Module):
    """The graph's computation of `outputs` (default: the graph's own outputs).

    forward(*inputs, **by_name) takes the graph inputs (`input_names`) positionally or by name and
    returns {output name: tensor}. `select(outputs)` makes a module for other tensors of the same
    graph, intermediate ones included, sharing this one's parameters; `shapes(...)` gives the shape
    of every tensor computed for given inputs (to find which to tap). With `fuse` (the default)
    explicit pads and bias adds are folded into the convolutions (`fuse.py`): the tensors between
    them, never an output, are then not computed (and not in `shapes`)."""

    def __init__(self, graph: Graph, outputs: Sequence[str] | None = None, fuse: bool = True):
        super().__init__()
        self.graph, self.fuse = graph, fuse
        sub = prune(graph, outputs if outputs is not None else graph.outputs)
        if fuse:
            sub = fuse_for_torch(sub, set(sub.outputs))
        self.input_names = [s.name for s in graph.inputs]
        self.output_names = list(sub.outputs)
        keys = const_keys(graph.constants)
        self.consts = nn.Module()
        const_slots: dict[str, Slot] = {}
        steps: list[_Step] = []
        for node in sub.nodes:
            if node.op in ("Const", "Placeholder"):
                continue
            opdef = OPS.get(node.op)
            if opdef is None:
                raise ValueError(f"op {node.op!r} (node {node.name!r}) is not supported; supported ops: "
                                 f"{', '.join(sorted(OPS))}")
            static = {p % len(node.inputs) for p in opdef.static} if node.inputs else set()
            slots: list[Slot] = []
            for pos, ref in enumerate(node.inputs):
                if ref in graph.constants:
                    if pos in static:
                        slots.append(("value", graph.constants[ref].tolist()))
                    else:
                        slots.append(const_slots.setdefault(ref, self._hold(keys[ref], graph.constants[ref])))
                else:
                    slots.append(("env_value" if pos in static else "env", ref))
            n_out = opdef.n_outputs(node.attrs)
            outs = tuple(node.name if k == 0 else f"{node.name}:{k}" for k in range(n_out))
            steps.append(_Step(node.name, node.op, opdef.fn, node.attrs, tuple(slots), outs))
        for ref in self.output_names:
            if ref in graph.constants:
                const_slots.setdefault(ref, self._hold(keys[ref], graph.constants[ref]))
        self._out_slots = {ref: const_slots.get(ref, ("env", ref)) for ref in self.output_names}
        self._steps = self._with_release(steps)

    def _hold(self, key: str, value: np.ndarray) -> Slot:
        t = torch.from_numpy(np.array(value))
        if t.is_floating_point():
            self.consts.register_parameter(key, nn.Parameter(t.float()))
        else:
            self.consts.register_buffer(key, t, persistent=False)
        return ("const", key)

    def _with_release(self, steps: list[_Step]) -> list[_Step]:
        """The steps, each releasing the tensors it is the last to read (outputs are kept)."""
        last = {ref: i for i, step in enumerate(steps) for kind, ref in step.slots if kind in ("env", "env_value")}
        keep = set(self.output_names)
        return [replace(step, release=tuple(sorted({ref for ref, j in last.items() if j == i and ref not in keep})))
                for i, step in enumerate(steps)]

    def _bind(self, inputs: tuple, by_name: dict) -> dict[str, torch.Tensor]:
        if len(inputs) > len(self.input_names):
            raise TypeError(f"{len(inputs)} inputs given, the graph takes {len(self.input_names)}: {self.input_names}")
        env = dict(zip(self.input_names, inputs))
        for name, t in by_name.items():
            name = canonical_ref(name)
            if name not in self.input_names:
                raise TypeError(f"unknown input {name!r}; the graph's inputs are {self.input_names}")
            env[name] = t
        missing = [n for n in self.input_names if n not in env]
        needed = {ref for s in self._steps for kind, ref in s.slots if kind in ("env", "env_value")}
        if any(n in needed for n in missing):
            raise TypeError(f"missing inputs {missing}; the graph's inputs are {self.input_names}")
        return env

    def _value(self, slot: Slot, env: dict[str, torch.Tensor]) -> Any:
        kind, ref = slot
        if kind == "env":
            return env[ref]
        if kind == "const":
            return getattr(self.consts, ref)
        if kind == "env_value":
            return env[ref].tolist()
        return ref

    def _run(self, env: dict[str, torch.Tensor], record: dict[str, tuple[int, ...]] | None = None) -> None:
        for step in self._steps:
            try:
                out = step.fn(step.attrs, *(self._value(s, env) for s in step.slots))
            except Exception as e:  # noqa: BLE001 - re-raised naming the node
                kind = ValueError if isinstance(e, ValueError) else RuntimeError
                raise kind(f"node {step.name!r} ({step.op}): {e}") from e
            if len(step.outputs) == 1:
                out = (out,)
            for ref, t in zip(step.outputs, out):
                env[ref] = t
                if record is not None:
                    record[ref] = tuple(t.shape)
            for ref in step.release:
                del env[ref]

    def forward(self, *inputs: torch.Tensor, **by_name: torch.Tensor) -> dict[str, torch.Tensor]:
        env = self._bind(inputs, by_name)
        self._run(env)
        return {ref: self._value(slot, env) for ref, slot in self._out_slots.items()}

    @torch.no_grad()
    def shapes(self, *inputs: torch.Tensor, **by_name: torch.Tensor) -> dict[str, tuple[int, ...]]:
        """The shape of every tensor this module computes (inputs included) for these inputs."""
        env = self._bind(inputs, by_name)
        record = {name: tuple(t.shape) for name, t in env.items()}
        self._run(env, record)
        return record

    def select(self, outputs: Sequence[str]) -> "GraphModule":
        """A module computing `outputs` (any tensors of the graph) that shares this module's
        parameters and buffers where it needs the same constants."""
        sub = GraphModule(self.graph, outputs, self.fuse)
        for key, p in self.consts.named_parameters(recurse=False):
            if key in sub.consts._parameters:
                sub.consts._parameters[key] = p
        for key, b in self.consts.named_buffers(recurse=False):
            if key in sub.consts._buffers:
                sub.consts._buffers[key] = b
        return sub

    def example_inputs(self) -> list[torch.Tensor]:
        """Zeros of each input's declared shape (1 where the declared size is unknown)."""
        return [torch.zeros([d if d > 0 else 1 for d in s.shape], dtype=torch_dtype(s.dtype))
                for s in self.graph.inputs]

