"""TensorFlow `AttrValue`s, as model.json writes them (protobuf's JSON: strings base64, ints as
strings, zero values left out), turned into plain JSON values: str, int, float, bool, lists of them.

The plain form is what the converted file stores and what the ops read, so that neither depends on
protobuf's encoding. A tensor-valued attr (a Const's `value`) is not converted: the value is a weight.
"""
from __future__ import annotations

import base64
import math
from typing import Any

_LIST_KINDS = ("s", "i", "f", "b", "type", "shape")


def _float(v: Any) -> float:
    """Protobuf JSON writes non-finite floats as strings."""
    return float({"Infinity": math.inf, "-Infinity": -math.inf, "NaN": math.nan}.get(v, v))


def _shape(v: dict) -> list[int] | None:
    """A TensorShapeProto: dims as ints (an omitted size is 0, protobuf's default; -1 is unknown),
    None for an unknown rank."""
    if v.get("unknownRank"):
        return None
    return [int(d.get("size", 0)) for d in v.get("dim", [])]


def _scalar(kind: str, v: Any) -> Any:
    if kind == "s":
        return base64.b64decode(v).decode("utf-8")
    if kind == "i":
        return int(v)
    if kind == "f":
        return _float(v)
    if kind == "b":
        return bool(v)
    if kind == "type":
        return str(v)
    if kind == "shape":
        return _shape(v)
    raise ValueError(f"attr kind {kind!r} has no plain form")


def plain_attr(value: dict) -> Any:
    """One AttrValue as a plain JSON value; an empty list is []."""
    if "list" in value:
        items = value["list"]
        kinds = [k for k in _LIST_KINDS if k in items]
        if len(kinds) > 1:
            raise ValueError(f"attr list with several kinds {kinds}")
        return [_scalar(kinds[0], v) for v in items[kinds[0]]] if kinds else []
    for kind in _LIST_KINDS:
        if kind in value:
            return _scalar(kind, value[kind])
    raise ValueError(f"attr {sorted(value)} has no plain form")


def plain_attrs(attrs: dict, skip: tuple[str, ...] = ()) -> dict[str, Any]:
    """A node's attrs in plain form, sorted by name, without those in `skip`."""
    return {k: plain_attr(attrs[k]) for k in sorted(attrs) if k not in skip}
