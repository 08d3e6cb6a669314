"""Plug-ins: users' own search policies and relevancy backends, named by a spec on the command line
or in a suite, so that trying an idea needs no edit of the package.

A spec is one of:

- a name the package registers itself (`bayes`, `learned`): the registry that calls `load` looks
  those up first;
- a name an installed package registers through an entry point of `group` (`hideseek.policies`,
  `hideseek.relevancy`), in its pyproject.toml:
  `[project.entry-points."hideseek.policies"] nearest = "mypkg.search:NearestLikely"`;
- `module:Attr`, a module importable from the current directory or `sys.path` (the current
  directory is put on the path first, as uvicorn and gunicorn do for applications);
- `path/to/file.py:Attr`, a Python file, relative to the current directory.

Specs stay strings so that they travel to Ray workers as they are and each worker resolves them
again. A local cluster's workers start in the driver's directory, so all four forms work there; on
a remote cluster the module must be installed on the nodes (or named by an entry point).
"""
from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import sys
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any


class PluginError(ValueError):
    """A spec that names nothing loadable; the message is one line that says why."""


def entry_point_names(group: str) -> list[str]:
    """Names installed packages register in `group`, sorted."""
    return sorted({ep.name for ep in entry_points(group=group)})


def load(spec: str, group: str, what: str) -> Any | None:
    """The object `spec` names through an entry point of `group` or as `module:Attr` /
    `file.py:Attr`; None for a plain name no entry point has (the caller says which names exist).
    `what` ("search policy") starts the error messages."""
    spec = str(spec).strip()
    for ep in entry_points(group=group):
        if ep.name == spec:
            try:
                return ep.load()
            except Exception as exc:  # a broken plug-in: say which and why, in one line
                raise PluginError(f"{what} {spec!r} (entry point {ep.value}) failed to load: "
                                  f"{type(exc).__name__}: {exc}") from None
    if ":" not in spec:
        return None
    source, _, attr = spec.rpartition(":")
    if not source or not attr:
        raise PluginError(f"{what} {spec!r}: a plug-in is written module:Class or path/to/file.py:Class")
    module = _from_file(source, spec, what) if source.endswith(".py") else _import(source, spec, what)
    obj: Any = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise PluginError(f"{what} {spec!r}: {source} has no {attr!r}")
        obj = getattr(obj, part)
    return obj


def _import(name: str, spec: str, what: str):
    cwd = os.getcwd()
    if cwd not in sys.path and "" not in sys.path:
        sys.path.insert(0, cwd)
    try:
        return importlib.import_module(name)
    except Exception as exc:
        raise PluginError(f"{what} {spec!r}: importing {name} failed: {type(exc).__name__}: {exc}") from None


def _from_file(path: str, spec: str, what: str):
    p = Path(path).expanduser().resolve()
    if not p.is_file():
        raise PluginError(f"{what} {spec!r}: no file {path}")
    # one module per file, so that resolving the spec twice gives the same class
    name = f"hideseek_plugin_{p.stem}_{hashlib.sha1(str(p).encode()).hexdigest()[:8]}"
    if name in sys.modules:
        return sys.modules[name]
    loader = importlib.util.spec_from_file_location(name, p)
    module = importlib.util.module_from_spec(loader)
    sys.modules[name] = module
    try:
        loader.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[name]
        raise PluginError(f"{what} {spec!r}: running {path} failed: {type(exc).__name__}: {exc}") from None
    return module


__all__ = ["PluginError", "entry_point_names", "load"]
