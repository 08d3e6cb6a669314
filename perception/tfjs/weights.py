"""A TF.js model's weights: the shards of its `weightsManifest`, dequantised as TF.js does.

Each manifest group lists its weights in byte order and the shard files that hold them; a group's
shards are one buffer cut into files (a weight may straddle two). A weight is stored as its dtype
(float32, int32, bool) or quantised: `uint8`/`uint16` affine (value = q * scale + min, computed in
double precision and rounded to float32, or rounded half up for int32, as TF.js does) or `float16`
(float32 weights only). Strings and unknown dtypes are refused, naming the weight.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

PLAIN = {"float32": np.float32, "int32": np.int32, "bool": np.bool_}
QUANTISED = {"uint8": np.uint8, "uint16": np.uint16, "float16": np.float16}


@dataclass(frozen=True)
class FileDigest:
    """A file the conversion read, by name (relative to model.json's folder), with its sha256."""
    name: str
    sha256: str


def _size(spec: dict) -> int:
    return int(np.prod(spec["shape"], dtype=np.int64))


def _storage(spec: dict) -> np.dtype:
    """The dtype the weight's bytes are stored as; refuses what TF.js cannot read or we do not."""
    name, dtype, quant = spec["name"], spec["dtype"], spec.get("quantization")
    if quant is None:
        if dtype not in PLAIN:
            raise ValueError(f"weight {name!r}: dtype {dtype!r} is not supported "
                             f"(supported: {', '.join(PLAIN)}, or quantised float32/int32)")
        return np.dtype(PLAIN[dtype])
    qtype = quant.get("dtype")
    if qtype not in QUANTISED:
        raise ValueError(f"weight {name!r}: quantisation {qtype!r} is not supported (supported: {', '.join(QUANTISED)})")
    if qtype == "float16" and dtype != "float32":
        raise ValueError(f"weight {name!r}: float16 quantisation of a {dtype} weight (TF.js allows float32 only)")
    if qtype != "float16" and dtype not in ("float32", "int32"):
        raise ValueError(f"weight {name!r}: {qtype} quantisation of a {dtype} weight (float32 or int32 only)")
    if qtype != "float16" and not ("scale" in quant and "min" in quant):
        raise ValueError(f"weight {name!r}: {qtype} quantisation without its scale and min")
    return np.dtype(QUANTISED[qtype]).newbyteorder("<")


def nbytes(spec: dict) -> int:
    """Bytes the weight takes in its shard."""
    return _size(spec) * _storage(spec).itemsize


def dequantise(spec: dict, raw: bytes) -> np.ndarray:
    """The weight's value from its bytes, shaped as the manifest says, in its own dtype."""
    stored = np.frombuffer(raw, dtype=_storage(spec), count=_size(spec)).reshape(spec["shape"])
    quant = spec.get("quantization")
    if quant is None:
        return stored.copy()
    if quant["dtype"] == "float16":
        return stored.astype(np.float32)
    value = stored.astype(np.float64) * float(quant["scale"]) + float(quant["min"])
    if spec["dtype"] == "int32":
        return np.floor(value + 0.5).astype(np.int32)  # JavaScript's Math.round
    return value.astype(np.float32)


def read_weights(manifest: list[dict], folder: Path) -> tuple[dict[str, np.ndarray], list[FileDigest]]:
    """Every weight of the manifest by name, and the shards read (in manifest order) with their sha256."""
    weights: dict[str, np.ndarray] = {}
    digests: list[FileDigest] = []
    for group in manifest:
        parts = []
        for rel in group["paths"]:
            path = folder / rel
            if not path.is_file():
                raise FileNotFoundError(f"weight shard not found: {path}")
            data = path.read_bytes()
            parts.append(data)
            digests.append(FileDigest(rel, hashlib.sha256(data).hexdigest()))
        buf = b"".join(parts)
        offset = 0
        for spec in group["weights"]:
            size = nbytes(spec)
            if offset + size > len(buf):
                raise ValueError(f"weight {spec['name']!r} runs past the end of its shards "
                                 f"({offset + size} > {len(buf)} bytes of {', '.join(group['paths'])})")
            weights[spec["name"]] = dequantise(spec, buf[offset:offset + size])
            offset += size
    return weights, digests
