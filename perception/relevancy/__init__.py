"""Relevancy backends: per-pixel maps of how relevant each pixel is to each phrase.

Every backend has one method, `relevancy(rgb, phrases, view=None) -> float32 (Q, H, W)`, one map
per phrase, larger meaning more relevant. `view` carries what some backends need beyond the image
(the `groundtruth` oracle reads its segmentation); image-only backends ignore it.

Backends register by name with `@register("name")` and are built with `get_backend(name, **kw)`.
Modules listed in `_BUILTIN` are imported on first use, so registering `clip` costs nothing until
someone asks for it (and a missing `open_clip` only fails then, with a message).
"""
from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Callable, Protocol, Sequence, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from perception.camera import View

# name -> module that registers it when imported
_BUILTIN: dict[str, str] = {
    "groundtruth": "perception.relevancy.groundtruth",
    "clip": "perception.relevancy.clip",
    "learned": "perception.relevancy.learned",
}
# What `--relevancy` flags default to: the learned model trained on the kitchen's own views
# (perception/relevancy/learned.py, shipped weights). `groundtruth` remains the oracle.
DEFAULT_BACKEND = "learned"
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
    """Names that `get_backend` accepts (built-in and registered), sorted."""
    return sorted(set(_BUILTIN) | set(_REGISTRY))


def get_backend(name: str, **kwargs) -> RelevancyBackend:
    """Build the backend registered as `name`; kwargs go to its constructor."""
    if name not in _REGISTRY and name in _BUILTIN:
        importlib.import_module(_BUILTIN[name])
    if name not in _REGISTRY:
        raise KeyError(f"unknown relevancy backend {name!r}; available: {', '.join(available())}")
    return _REGISTRY[name](**kwargs)


def backend_from_options(name: str, noise: str | None = None, seed: int = 0,
                         options: dict | None = None) -> RelevancyBackend:
    """The backend a command line asks for: `noise` (a NoiseModel preset) and `seed` go to
    `groundtruth` only; `options` go to any backend's constructor. Unknown names are a ValueError."""
    if name not in available():
        raise ValueError(f"unknown relevancy backend {name!r}; available: {', '.join(available())}")
    kwargs = dict(options or {})
    if name == "groundtruth":
        kwargs.setdefault("noise", noise or "none")
        kwargs.setdefault("seed", seed)
    elif noise is not None:
        raise ValueError(f"--noise applies to the groundtruth backend only, not {name!r}")
    return get_backend(name, **kwargs)


def check_output(maps: np.ndarray, rgb: np.ndarray, phrases: Sequence[str]) -> np.ndarray:
    """Validate a backend's output shape and return it as contiguous float32."""
    maps = np.ascontiguousarray(maps, dtype=np.float32)
    expected = (len(phrases),) + tuple(np.asarray(rgb).shape[:2])
    if maps.shape != expected:
        raise ValueError(f"relevancy output has shape {maps.shape}, expected {expected}")
    return maps


__all__ = ["DEFAULT_BACKEND", "RelevancyBackend", "register", "get_backend", "available", "check_output"]
