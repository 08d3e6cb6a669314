"""TensorFlow ops in torch, with TensorFlow's (and TF.js's) semantics: the ops NanoDet's and
CenterNet's TF.js graphs use.

Each op is a function `fn(attrs, *inputs)` in `OPS`, with the input positions it reads as Python
values (`static`: shapes, axes, sizes, paddings, which torch takes as ints) and its output count.
Images are NHWC unless an op's `data_format` says NCHW; a convolution permutes its input to NCHW
and its output back, both views, so the NCHW<->NHWC Transposes of an ONNX-converted graph around
it cost no copy. Integer tensors are int32, as in TF.js (which has no int64).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import torch
import torch.nn.functional as F

DTYPES = {"DT_FLOAT": torch.float32, "DT_INT32": torch.int32, "DT_INT64": torch.int32, "DT_BOOL": torch.bool}


@dataclass(frozen=True)
class OpDef:
    """An op: its function, the input positions read as Python values (negative: from the end), and
    its output count (an int, or a function of the attrs)."""
    fn: Callable[..., Any]
    static: tuple[int, ...] = ()
    outputs: int | Callable[[dict], int] = 1

    def n_outputs(self, attrs: dict) -> int:
        return self.outputs(attrs) if callable(self.outputs) else self.outputs


OPS: dict[str, OpDef] = {}


def _op(*names: str, static: tuple[int, ...] = (), outputs: int | Callable[[dict], int] = 1):
    def register(fn):
        for name in names:
            OPS[name] = OpDef(fn, static, outputs)
        return fn
    return register


def torch_dtype(tf_dtype: str) -> torch.dtype:
    if tf_dtype not in DTYPES:
        raise ValueError(f"dtype {tf_dtype} is not supported (supported: {', '.join(DTYPES)})")
    return DTYPES[tf_dtype]


# ---- element-wise -------------------------------------------------------------------------------

_op("Identity")(lambda a, x: x)
_op("Add", "AddV2")(lambda a, x, y: x + y)
_op("Sub")(lambda a, x, y: x - y)
_op("Mul")(lambda a, x, y: x * y)
_op("Equal")(lambda a, x, y: x == y)
_op("Sigmoid")(lambda a, x: torch.sigmoid(x))
_op("Relu")(lambda a, x: torch.relu(x))
_op("Relu6")(lambda a, x: x.clamp(0.0, 6.0))
_op("LeakyRelu")(lambda a, x: F.leaky_relu(x, a.get("alpha", 0.2)))


_op("FloorDiv")(lambda a, x, y: torch.div(x, y, rounding_mode="floor"))
_op("FloorMod")(lambda a, x, y: torch.remainder(x, y))  # the divisor's sign, as floor division implies


@_op("Cast")
def cast(a: dict, x: torch.Tensor) -> torch.Tensor:
    """To DstT; float to int truncates towards zero."""
    return x.to(torch_dtype(a["DstT"]))


# ---- shapes, joins and slices -------------------------------------------------------------------

_op("Transpose", static=(1,))(lambda a, x, perm: x.permute(*perm))
_op("ConcatV2", static=(-1,))(lambda a, *xs: torch.cat(xs[:-1], dim=xs[-1]))


@_op("Reshape", static=(1,))
def reshape(a: dict, x: torch.Tensor, shape) -> torch.Tensor:
    """To `shape`; the dim `infer_dim` (set by the converter where the shape held the input's
    spatial size) is inferred, so that the reshape follows the input's size."""
    shape = [int(s) for s in ([shape] if isinstance(shape, int) else shape)]
    if "infer_dim" in a:
        shape[a["infer_dim"]] = -1
    return x.reshape(shape)


@_op("ExpandDims", static=(1,))
def expand_dims(a: dict, x: torch.Tensor, dim) -> torch.Tensor:
    dim = int(dim[0] if isinstance(dim, list) else dim)
    return x.unsqueeze(dim + x.dim() + 1 if dim < 0 else dim)


@_op("Mean", static=(1,))
def mean(a: dict, x: torch.Tensor, axes) -> torch.Tensor:
    axes = [axes] if isinstance(axes, int) else list(axes)
    return torch.mean(x, dim=axes, keepdim=bool(a.get("keep_dims", False))) if axes else x


def _pad_list(paddings) -> list[int]:
    """TF's [[before, after]] per dim to F.pad's flat list, last dim first."""
    return [int(v) for pair in reversed(paddings) for v in pair]


_op("Pad", static=(1,))(lambda a, x, paddings: F.pad(x, _pad_list(paddings)))
_op("PadV2", static=(1, 2))(lambda a, x, paddings, value: F.pad(x, _pad_list(paddings), value=float(value)))


@_op("SplitV", static=(1, 2), outputs=lambda a: a["num_split"])
def split_v(a: dict, x: torch.Tensor, sizes, axis) -> tuple[torch.Tensor, ...]:
    """Pieces of the given sizes along `axis`; one size may be -1 (the rest)."""
    sizes = [int(s) for s in sizes]
    if -1 in sizes:
        sizes[sizes.index(-1)] = x.shape[axis] - (sum(sizes) + 1)
    return torch.split(x, sizes, dim=int(axis))


@_op("SparseToDense", static=(1,))
def sparse_to_dense(a: dict, indices: torch.Tensor, shape, values: torch.Tensor,
                    default: torch.Tensor) -> torch.Tensor:
    """A dense tensor of `shape` filled with `default`, `values` at `indices` (one index per row)."""
    shape = [int(s) for s in ([shape] if isinstance(shape, int) else shape)]
    out = torch.full(shape, default.item(), dtype=values.dtype, device=values.device)
    if indices.numel():
        idx = indices.long().reshape(indices.shape[0] if indices.dim() else 1, -1)
        out[tuple(idx.t())] = values
    return out


@_op("StridedSlice", static=(1, 2, 3))
def strided_slice(a: dict, x: torch.Tensor, begin, end, strides) -> torch.Tensor:
    """x[begin:end:strides] with TF's masks: begin/end masks take the whole range, an ellipsis
    stands for the dims no other entry names, a new axis inserts a dim of 1, a shrunk axis takes
    the one index `begin`. Unit strides are views; others gather."""
    bits = {k: int(a.get(k, 0)) for k in ("begin_mask", "end_mask", "ellipsis_mask", "new_axis_mask",
                                          "shrink_axis_mask")}
    named = sum(1 for i in range(len(begin)) if not (bits["new_axis_mask"] >> i & 1) or bits["ellipsis_mask"] >> i & 1)
    spec: list[Any] = []
    for i, (b, e, s) in enumerate(zip(begin, end, strides)):
        if bits["ellipsis_mask"] >> i & 1:
            spec += [slice(None)] * (x.dim() - named + 1)
        elif bits["new_axis_mask"] >> i & 1:
            spec.append(None)
        elif bits["shrink_axis_mask"] >> i & 1:
            spec.append(int(b))
        else:
            spec.append(slice(None if bits["begin_mask"] >> i & 1 else int(b),
                              None if bits["end_mask"] >> i & 1 else int(e), int(s)))
    d = 0
    for item in spec:
        if item is None:
            x = x.unsqueeze(d)
            d += 1
        elif isinstance(item, int):
            x = x.select(d, item)
        else:
            r = range(x.shape[d])[item]
            if r.step == 1:
                x = x.narrow(d, r.start if len(r) else 0, len(r))
            else:
                x = x.index_select(d, torch.tensor(list(r), dtype=torch.long, device=x.device))
            d += 1
    return x


@_op("GatherV2", static=(2,))
def gather_v2(a: dict, params: torch.Tensor, indices: torch.Tensor, axis) -> torch.Tensor:
    """params' slices at `indices` along `axis`; the first `batch_dims` dims of params and indices
    are batch dims, indexed together. Shape: params[:axis] + indices[batch_dims:] + params[axis+1:]."""
    axis = int(axis) + (params.dim() if int(axis) < 0 else 0)
    bd = int(a.get("batch_dims", 0))
    bd += indices.dim() if bd < 0 else 0
    idx = indices.long()
    if bd == 0:
        out = params.index_select(axis, idx.reshape(-1))
        return out.reshape(params.shape[:axis] + idx.shape + params.shape[axis + 1:])
    batch, p = params.shape[:bd], params.reshape(-1, *params.shape[bd:])
    ax = axis - bd + 1
    pre, post, ishape = p.shape[1:ax], p.shape[ax + 1:], idx.shape[bd:]
    rows = torch.arange(p.shape[0], device=p.device)[:, None]
    g = p.movedim(ax, 1)[rows, idx.reshape(p.shape[0], -1)].reshape(p.shape[0], *ishape, *pre, *post)
    ni, npre = len(ishape), len(pre)
    perm = [0, *range(1 + ni, 1 + ni + npre), *range(1, 1 + ni), *range(1 + ni + npre, g.dim())]
    return g.permute(perm).reshape(*batch, *pre, *ishape, *post)


@_op("TopKV2", static=(1,), outputs=2)
def top_k(a: dict, x: torch.Tensor, k) -> tuple[torch.Tensor, torch.Tensor]:
    """The k largest along the last dim, largest first, ties by lower index (TF's order)."""
    values, order = torch.sort(x, dim=-1, descending=True, stable=True)
    return values[..., :int(k)], order[..., :int(k)].to(torch.int32)


# ---- images -------------------------------------------------------------------------------------

def _lerp_axis(x: torch.Tensor, dim: int, out: int, align_corners: bool, half_pixel: bool) -> torch.Tensor:
    """Linear resampling of one axis to `out` samples, TF's way: source = out * scale
    (legacy), (out + 0.5) * scale - 0.5 (half-pixel centres), scale = (n-1)/(out-1) with aligned
    corners; the two neighbours clamped to the axis, the weight from the unclamped floor."""
    n = x.shape[dim]
    scale = (n - 1) / (out - 1) if align_corners and out > 1 else n / out
    pos = torch.arange(out, dtype=torch.float64)
    src = (pos + 0.5) * scale - 0.5 if half_pixel else pos * scale
    floor = torch.floor(src)
    lo, hi = floor.clamp(min=0).long().to(x.device), torch.ceil(src).clamp(max=n - 1).long().to(x.device)
    shape = [1] * x.dim()
    shape[dim] = out
    frac = (src - floor).to(device=x.device, dtype=x.dtype).reshape(shape)
    first = x.index_select(dim, lo)
    return first + (x.index_select(dim, hi) - first) * frac


@_op("ResizeBilinear", static=(1,))
def resize_bilinear(a: dict, x: torch.Tensor, size) -> torch.Tensor:
    """NHWC bilinear resize to `size` (or, where the converter set `size_ratio`, to the input's
    size times it, so that a size folded for the declared input follows the actual one)."""
    h, w = x.shape[1], x.shape[2]
    if "size_ratio" in a:
        size = [int(round(h * a["size_ratio"][0])), int(round(w * a["size_ratio"][1]))]
    ac, hp = bool(a.get("align_corners", False)), bool(a.get("half_pixel_centers", False))
    return _lerp_axis(_lerp_axis(x, 1, int(size[0]), ac, hp), 2, int(size[1]), ac, hp)


def _format(a: dict) -> str:
    fmt = a.get("data_format", "NHWC")
    if fmt not in ("NHWC", "NCHW"):
        raise ValueError(f"data_format {fmt!r} is not supported (NHWC or NCHW)")
    return fmt


def _hw(values: list[int], fmt: str) -> tuple[int, int]:
    """The spatial pair of a 4-vector given in the data format's order."""
    return (values[1], values[2]) if fmt == "NHWC" else (values[2], values[3])


def _pads(a: dict, size: tuple[int, int], kernel: tuple[int, int], stride: tuple[int, int],
          dilation: tuple[int, int], fmt: str) -> tuple[int, int, int, int]:
    """(top, bottom, left, right) padding: none for VALID, the attr's for EXPLICIT, and for SAME
    what makes the output ceil(in / stride), the odd pixel after (TF's split)."""
    mode = a.get("padding", "VALID")
    if mode == "VALID":
        return 0, 0, 0, 0
    if mode == "EXPLICIT":
        p = [int(v) for v in a["explicit_paddings"]]
        rows, cols = (p[2:4], p[4:6]) if fmt == "NHWC" else (p[4:6], p[6:8])
        return rows[0], rows[1], cols[0], cols[1]
    if mode != "SAME":
        raise ValueError(f"padding {mode!r} is not supported (VALID, SAME or EXPLICIT)")
    out = []
    for n, k, s, d in zip(size, kernel, stride, dilation):
        total = max((math.ceil(n / s) - 1) * s + (k - 1) * d + 1 - n, 0)
        out += [total // 2, total - total // 2]
    return out[0], out[1], out[2], out[3]


def _to_nchw(x: torch.Tensor, fmt: str) -> torch.Tensor:
    return x.permute(0, 3, 1, 2) if fmt == "NHWC" else x


def _from_nchw(y: torch.Tensor, fmt: str) -> torch.Tensor:
    return y.permute(0, 2, 3, 1) if fmt == "NHWC" else y


def _conv(a: dict, x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor | None, groups: int) -> torch.Tensor:
    """F.conv2d with TF's attrs; `weight` in torch's (out, in/groups, kh, kw) layout."""
    fmt = _format(a)
    xs = _to_nchw(x, fmt)
    stride, dilation = _hw(a.get("strides", [1, 1, 1, 1]), fmt), _hw(a.get("dilations", [1, 1, 1, 1]), fmt)
    top, bottom, left, right = _pads(a, (xs.shape[2], xs.shape[3]), (weight.shape[2], weight.shape[3]),
                                     stride, dilation, fmt)
    if top == bottom and left == right:
        y = F.conv2d(xs, weight, bias, stride, (top, left), dilation, groups)
    else:
        y = F.conv2d(F.pad(xs, [left, right, top, bottom]), weight, bias, stride, 0, dilation, groups)
    return _from_nchw(y, fmt)


def _conv_weight(f: torch.Tensor) -> torch.Tensor:
    """TF's (kh, kw, in, out) filter as torch's (out, in, kh, kw), a view."""
    return f.permute(3, 2, 0, 1)


def _depthwise_weight(f: torch.Tensor) -> torch.Tensor:
    """TF's (kh, kw, channels, multiplier) depthwise filter as torch's grouped (channels *
    multiplier, 1, kh, kw): output channel c * multiplier + m, as TF orders them."""
    kh, kw, c, m = f.shape
    return f.reshape(kh, kw, 1, c * m).permute(3, 2, 0, 1)


def _channels(x: torch.Tensor, a: dict) -> int:
    return x.shape[3] if _format(a) == "NHWC" else x.shape[1]


_ACTIVATIONS: dict[str, Callable[[torch.Tensor, dict, list], torch.Tensor]] = {
    "Relu": lambda y, a, extra: torch.relu(y),
    "Relu6": lambda y, a, extra: y.clamp(0.0, 6.0),
    "Elu": lambda y, a, extra: F.elu(y),
    "Sigmoid": lambda y, a, extra: torch.sigmoid(y),
    "LeakyRelu": lambda y, a, extra: F.leaky_relu(y, a.get("leakyrelu_alpha", 0.2)),
    "Prelu": lambda y, a, extra: torch.where(y > 0, y, y * extra[0]),
}


def _fused(a: dict, node_op: str, args: tuple) -> tuple[torch.Tensor | None, str | None, list]:
    """A fused conv's bias, activation and the activation's own arguments (Prelu's alpha), from
    `fused_ops` and its `num_args` extra inputs, as TF.js reads them."""
    ops = list(a.get("fused_ops", []))
    if len(args) != int(a.get("num_args", len(args))):
        raise ValueError(f"{node_op}: {len(args)} extra inputs but num_args {a.get('num_args')}")
    if ops[:1] == ["FusedBatchNorm"]:
        raise ValueError(f"{node_op} with FusedBatchNorm is not supported (nor by TF.js)")
    bias, rest = (args[0], list(args[1:])) if ops[:1] == ["BiasAdd"] else (None, list(args))
    acts = ops[1:] if ops[:1] == ["BiasAdd"] else ops
    if len(acts) > 1 or (acts and acts[0] not in _ACTIVATIONS):
        raise ValueError(f"{node_op}: fused_ops {ops} are not supported (BiasAdd, then one of "
                         f"{', '.join(_ACTIVATIONS)})")
    return bias, (acts[0] if acts else None), rest


def _activate(y: torch.Tensor, act: str | None, a: dict, extra: list) -> torch.Tensor:
    return _ACTIVATIONS[act](y, a, extra) if act else y


@_op("Conv2D")
def conv2d(a: dict, x: torch.Tensor, f: torch.Tensor) -> torch.Tensor:
    return _conv(a, x, _conv_weight(f), None, _channels(x, a) // f.shape[2])


@_op("_FusedConv2D")
def fused_conv2d(a: dict, x: torch.Tensor, f: torch.Tensor, *args: torch.Tensor) -> torch.Tensor:
    bias, act, extra = _fused(a, "_FusedConv2D", args)
    return _activate(_conv(a, x, _conv_weight(f), bias, _channels(x, a) // f.shape[2]), act, a, extra)


@_op("DepthwiseConv2dNative")
def depthwise_conv2d(a: dict, x: torch.Tensor, f: torch.Tensor) -> torch.Tensor:
    return _conv(a, x, _depthwise_weight(f), None, f.shape[2])


@_op("FusedDepthwiseConv2dNative")
def fused_depthwise_conv2d(a: dict, x: torch.Tensor, f: torch.Tensor, *args: torch.Tensor) -> torch.Tensor:
    bias, act, extra = _fused(a, "FusedDepthwiseConv2dNative", args)
    return _activate(_conv(a, x, _depthwise_weight(f), bias, f.shape[2]), act, a, extra)


@_op("MaxPool")
def max_pool(a: dict, x: torch.Tensor) -> torch.Tensor:
    """Max pooling; SAME pads with -inf, so a window's padding never wins."""
    fmt = _format(a)
    xs = _to_nchw(x, fmt)
    kernel, stride = _hw(a["ksize"], fmt), _hw(a["strides"], fmt)
    top, bottom, left, right = _pads(a, (xs.shape[2], xs.shape[3]), kernel, stride, (1, 1), fmt)
    if top or bottom or left or right:
        xs = F.pad(xs, [left, right, top, bottom], value=-math.inf)
    return _from_nchw(F.max_pool2d(xs, kernel, stride), fmt)
