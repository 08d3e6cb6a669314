"""Relevancy backends: per-pixel maps of how relevant each pixel is to each phrase.

Every backend has one method, `relevancy(rgb, phrases, view=None) -> float32 (Q, H, W)`, one map
per phrase, larger meaning more relevant. `view` carries what some backends need beyond the image
(the `groundtruth` oracle reads its segmentation); image-only backends ignore it.

Backends register by name with `@register("name")` and are built with `get_backend(name, **kw)`.
Modules listed in `_BUILTIN` are imported on first use, so registering `clip` costs nothing until
someone asks for it (and a missing `open_clip` only fails then, with a message). A user's own
backend needs no registration: `get_backend` also takes an entry point's name (group
`hideseek.relevancy`), `module:Class` and `file.py:Class` (perception/plugins.py), and whatever
`--relevancy` or a suite's `relevancy` names goes through it.

Detection and verification thresholds (perception/verify.py, given a backend) are looked up by `calibration(backend)`:
the backend's `calibrated_as` if it has one (a wrapper around `learned` may say "learned"), else its
`name`; a name the tables do not hold gets the defaults.
"""
from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any, Callable, Protocol, Sequence, runtime_checkable

import numpy as np

from perception.plugins import PluginError, entry_point_names, load

if TYPE_CHECKING:
    from perception.camera import View

# name -> module that registers it when imported
_BUILTIN: dict[str, str] = {
    "groundtruth": "perception.relevancy.groundtruth",
    "clip": "perception.relevancy.clip",
    "learned": "perception.relevancy.learned",
    "pretrained": "perception.relevancy.pretrained",
}
# What `--relevancy` flags default to: the learned model trained on the kitchen's own views
# (perception/relevancy/learned.py, shipped weights). `groundtruth` remains the oracle.
DEFAULT_BACKEND = "learned"
# The backends that read a trained weights file (LearnedRelevancy and its subclasses): what --weights,
# --input-size and --calibrate apply to.
WEIGHTED_BACKENDS = ("learned", "pretrained")
GROUP = "hideseek.relevancy"  # the entry-point group installed packages register backends in
_REGISTRY: dict[str, Callable[..., "RelevancyBackend"]] = {}


@runtime_checkable
class RelevancyBackend(Protocol):
    """What a relevancy backend provides."""

    name: str

    def relevancy(
        self, rgb: np.ndarray, phrases: Sequence[str], view: "View | None" = None
    ) -> np.ndarray:
        """float32 (Q, H, W) relevancy of each pixel of `rgb` (HxWx3 uint8) to each phrase."""
        ...


def register(name: str) -> Callable[[Callable[..., RelevancyBackend]], Callable[..., RelevancyBackend]]:
    """Class (or factory) decorator: make `get_backend(name, **kw)` build it."""

    def deco(factory: Callable[..., RelevancyBackend]) -> Callable[..., RelevancyBackend]:
        if name in _REGISTRY and _REGISTRY[name] is not factory:
            raise ValueError(f"relevancy backend {name!r} is already registered")
        _REGISTRY[name] = factory
        return factory

    return deco


def available() -> list[str]:
    """Names that `get_backend` accepts (built-in, registered and entry points), sorted; `module:Class`
    specs come on top."""
    return sorted(set(_BUILTIN) | set(_REGISTRY) | set(entry_point_names(GROUP)))


def factory(name: str) -> Callable[..., RelevancyBackend]:
    """What builds backend `name` (a registered or built-in name, an entry point's, `module:Class` or
    `file.py:Class`), without building it; a PluginError (a ValueError) if it names nothing."""
    if name not in _REGISTRY and name in _BUILTIN:
        importlib.import_module(_BUILTIN[name])
    if name in _REGISTRY:
        return _REGISTRY[name]
    obj = load(name, GROUP, "relevancy backend")
    if obj is None:
        raise PluginError(f"unknown relevancy backend {name!r}; available: {', '.join(available())}, "
                          "or a plug-in as module:Class")
    if not callable(obj):
        raise PluginError(f"relevancy backend {name!r} is {type(obj).__name__}, not a class or factory")
    return obj


def get_backend(name: str, **kwargs) -> RelevancyBackend:
    """Build the backend `name` names (`factory`); kwargs go to its constructor."""
    backend = factory(name)(**kwargs)
    if not isinstance(backend, RelevancyBackend):
        raise PluginError(f"relevancy backend {name!r} built a {type(backend).__name__}, which lacks a `name` "
                          "or a `relevancy(rgb, phrases, view=None)` method")
    return backend


def calibration(backend: Any) -> str:
    """The name whose thresholds a backend (or a spec of one) uses: `calibrated_as`, else `name`."""
    if isinstance(backend, str):
        if backend in _BUILTIN or backend in _REGISTRY:
            return backend
        backend = factory(backend)
    return str(getattr(backend, "calibrated_as", None) or getattr(backend, "name", "") or "")


def backend_from_options(name: str, noise: str | None = None, seed: int = 0,
                         options: dict | None = None) -> RelevancyBackend:
    """The backend a command line asks for: `noise` (a NoiseModel preset) and `seed` go to
    `groundtruth` only; `options` go to any backend's constructor. Unknown names are a ValueError."""
    factory(name)
    kwargs = dict(options or {})
    if name == "groundtruth":
        kwargs.setdefault("noise", noise or "none")
        kwargs.setdefault("seed", seed)
    elif noise is not None:
        raise ValueError(f"--noise applies to the groundtruth backend only, not {name!r}")
    return get_backend(name, **kwargs)


def file_sha256(path) -> str:
    """The hex SHA-256 of a file: which weights a run or a calibration used."""
    import hashlib
    from pathlib import Path

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def weights_used(backend: Any) -> dict:
    """The weights files a backend loaded (relevancy, crop classifier) with their hashes: which
    model a run measured ($HIDESEEK_LEARNED_WEIGHTS and $HIDESEEK_CROP_WEIGHTS change them)."""
    files = {"relevancy": getattr(backend, "weights", None), "crops": getattr(getattr(backend, "crops", None), "weights", None)}
    out = {k: {"path": str(p), "sha256": file_sha256(p)} for k, p in files.items() if p is not None}
    if "relevancy" in out and getattr(backend, "network_sha256", None):  # a calibrated copy: another file, one network
        out["relevancy"]["network_sha256"] = backend.network_sha256
    return out


def check_output(maps: np.ndarray, rgb: np.ndarray, phrases: Sequence[str]) -> np.ndarray:
    """Validate a backend's output shape and return it as contiguous float32."""
    maps = np.ascontiguousarray(maps, dtype=np.float32)
    expected = (len(phrases),) + tuple(np.asarray(rgb).shape[:2])
    if maps.shape != expected:
        raise ValueError(f"relevancy output has shape {maps.shape}, expected {expected}")
    return maps


__all__ = ["DEFAULT_BACKEND", "GROUP", "RelevancyBackend", "register", "factory", "get_backend", "available",
           "calibration", "check_output", "file_sha256", "weights_used"]
