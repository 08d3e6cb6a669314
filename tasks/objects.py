"""The household objects, built procedurally with trimesh: shape, size in metres, colour, mass.

Each object is a visual mesh (one or more coloured parts) and a convex collision shape (or a few
boxes where a hull would be wrong, as for the bowl, which must hold things). Meshes are written
once to a cache folder keyed by their content, because SAPIEN's builders load meshes from files.
"""
from __future__ import annotations

import hashlib
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import trimesh


@dataclass(frozen=True)
class Part:
    mesh: trimesh.Trimesh
    color: tuple[float, float, float, float]
    roughness: float = 0.6
    metallic: float = 0.0
    transmission: float = 0.0


@dataclass(frozen=True)
class ObjectSpec:
    """A household object type. `phrases` are ways people name it (for queries and training)."""

    name: str
    mass: float  # kg
    build: Callable[[], list[Part]]
    boxes: tuple = ()  # collision as boxes ((center xyz, half xyz), ...); empty: convex hull of the parts
    friction: float = 0.9
    phrases: tuple[str, ...] = ()
    transparent: bool = False

    def parts(self) -> list[Part]:
        return _parts_cached(self.name)

    def extents(self) -> np.ndarray:
        """Axis-aligned size (x, y, z) in metres, in the object's rest orientation."""
        lo, hi = self.bounds()
        return hi - lo

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        verts = np.concatenate([p.mesh.vertices for p in self.parts()])
        return verts.min(0), verts.max(0)

    def footprint_radius(self) -> float:
        e = self.extents()
        return float(np.hypot(e[0], e[1]) / 2)


def _squash(mesh: trimesh.Trimesh, sx: float, sy: float, sz: float) -> trimesh.Trimesh:
    m = mesh.copy()
    m.apply_scale([sx, sy, sz])
    return m


def _flat_bottom(mesh: trimesh.Trimesh, frac: float) -> trimesh.Trimesh:
    """Flatten the lowest part so round things rest without rolling away."""
    m = mesh.copy()
    zmin, zmax = m.vertices[:, 2].min(), m.vertices[:, 2].max()
    cut = zmin + frac * (zmax - zmin)
    v = m.vertices.copy()
    v[:, 2] = np.maximum(v[:, 2], cut)
    m.vertices = v
    return m


def _bumpy(mesh: trimesh.Trimesh, amp: float, seed: int) -> trimesh.Trimesh:
    rng = np.random.default_rng(seed)
    m = mesh.copy()
    n = m.vertex_normals
    m.vertices = m.vertices + n * rng.uniform(-amp, amp, size=(len(m.vertices), 1))
    return m


def _box(ext, center=(0, 0, 0)) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=ext, transform=trimesh.transformations.translation_matrix(center))


def _cyl(r, h, center=(0, 0, 0), sections=32) -> trimesh.Trimesh:
    return trimesh.creation.cylinder(radius=r, height=h, sections=sections,
                                     transform=trimesh.transformations.translation_matrix(center))


def _apple():
    body = _flat_bottom(_squash(trimesh.creation.icosphere(3, 0.038), 1, 1, 0.9), 0.12)
    stem = _cyl(0.003, 0.015, (0, 0, 0.038))
    return [Part(body, (0.72, 0.08, 0.08, 1), 0.4), Part(stem, (0.35, 0.22, 0.1, 1))]


def _tomato():
    body = _flat_bottom(_squash(trimesh.creation.icosphere(3, 0.034), 1, 1, 0.78), 0.1)
    calyx = _cyl(0.012, 0.004, (0, 0, 0.027), 6)
    return [Part(body, (0.92, 0.28, 0.08, 1), 0.25), Part(calyx, (0.2, 0.5, 0.15, 1))]


def _lettuce():
    body = _flat_bottom(_bumpy(_squash(trimesh.creation.icosphere(3, 0.07), 1, 1, 0.85), 0.006, 1), 0.12)
    return [Part(body, (0.45, 0.78, 0.28, 1), 0.8)]


def _potato():
    body = _flat_bottom(_bumpy(_squash(trimesh.creation.icosphere(3, 1.0), 0.055, 0.036, 0.03), 0.003, 2), 0.15)
    return [Part(body, (0.62, 0.46, 0.26, 1), 0.9)]


BOWL_R, BOWL_H, BOWL_WALL = 0.085, 0.06, 0.006


def _bowl():
    profile = np.array([[0, 0], [BOWL_R * 0.55, 0], [BOWL_R, BOWL_H], [BOWL_R - BOWL_WALL, BOWL_H],
                        [BOWL_R * 0.55 - BOWL_WALL, BOWL_WALL], [0, BOWL_WALL]])
    mesh = trimesh.creation.revolve(profile, sections=48)
    mesh.apply_translation([0, 0, -BOWL_H / 2])
    return [Part(mesh, (0.93, 0.9, 0.82, 1), 0.3)]


def _bowl_boxes():
    boxes = [((0, 0, -BOWL_H / 2 + BOWL_WALL / 2), (BOWL_R * 0.5, BOWL_R * 0.5, BOWL_WALL / 2))]
    for k in range(8):  # the wall as eight slabs around the rim
        a = k * np.pi / 4
        r = BOWL_R * 0.8
        boxes.append(((r * np.cos(a), r * np.sin(a), 0.0), (BOWL_WALL, BOWL_R * 0.34, BOWL_H / 2), a))
    return tuple(boxes)


def _mug():
    body = _cyl(0.04, 0.095)
    handle = trimesh.creation.torus(0.028, 0.007)
    handle.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    handle.apply_translation([0.045, 0, 0])
    return [Part(body, (0.15, 0.35, 0.8, 1), 0.3), Part(handle, (0.15, 0.35, 0.8, 1), 0.3)]


def _fork():
    handle = _box((0.12, 0.012, 0.004), (-0.04, 0, 0))
    neck = _box((0.03, 0.022, 0.004), (0.035, 0, 0))
    tines = [_box((0.045, 0.004, 0.004), (0.07, y, 0)) for y in (-0.009, -0.003, 0.003, 0.009)]
    return [Part(trimesh.util.concatenate([handle, neck, *tines]), (0.8, 0.8, 0.83, 1), 0.2, 0.9)]


def _bottle():
    body = _cyl(0.035, 0.17, (0, 0, -0.02))
    shoulder = trimesh.creation.cone(0.035, 0.04, sections=32)
    shoulder.apply_translation([0, 0, 0.065])
    neck = _cyl(0.013, 0.05, (0, 0, 0.1))
    cap = _cyl(0.015, 0.02, (0, 0, 0.13), 16)
    glass = trimesh.util.concatenate([body, shoulder, neck])
    glass.apply_translation([0, 0, -0.015])
    cap.apply_translation([0, 0, -0.015])
    return [Part(glass, (0.75, 0.88, 0.92, 0.35), 0.05, 0.0, 0.9), Part(cap, (0.1, 0.3, 0.7, 1), 0.4)]


def _bread():
    base = _box((0.22, 0.11, 0.05), (0, 0, -0.02))
    top = _cyl(0.055, 0.22, sections=24)
    top.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    top.apply_scale([1, 1, 0.7])
    top.apply_translation([0, 0, 0.005])
    loaf = trimesh.convex.convex_hull(trimesh.util.concatenate([base, top]))
    return [Part(loaf, (0.8, 0.58, 0.32, 1), 0.9)]


def _keys():
    ring = trimesh.creation.torus(0.014, 0.0025)
    k1 = _box((0.05, 0.014, 0.003), (0.038, 0.004, 0))
    k2 = _box((0.045, 0.012, 0.003), (0.005, 0.036, 0))
    fob = _box((0.035, 0.022, 0.008), (-0.03, -0.015, 0))
    return [Part(trimesh.util.concatenate([ring, k1, k2]), (0.82, 0.76, 0.45, 1), 0.3, 0.9),
            Part(fob, (0.1, 0.1, 0.1, 1), 0.5)]


def _wallet():
    return [Part(_box((0.11, 0.09, 0.02)), (0.35, 0.2, 0.1, 1), 0.7)]


def _phone():
    body = _box((0.15, 0.072, 0.008))
    screen = _box((0.14, 0.064, 0.001), (0, 0, 0.0042))
    return [Part(body, (0.08, 0.08, 0.1, 1), 0.3, 0.5), Part(screen, (0.02, 0.05, 0.12, 1), 0.05)]


def _sponge():
    foam = _box((0.1, 0.068, 0.03), (0, 0, -0.006))
    scrub = _box((0.1, 0.068, 0.01), (0, 0, 0.014))
    return [Part(foam, (0.95, 0.85, 0.2, 1), 0.95), Part(scrub, (0.1, 0.55, 0.2, 1), 0.95)]


CATALOGUE: dict[str, ObjectSpec] = {s.name: s for s in [
    ObjectSpec("apple", 0.18, _apple, phrases=("apple", "red apple", "fruit", "the red fruit")),
    ObjectSpec("tomato", 0.12, _tomato, phrases=("tomato", "ripe tomato", "red tomato", "vegetable")),
    ObjectSpec("lettuce", 0.5, _lettuce, phrases=("lettuce", "head of lettuce", "salad", "green leafy vegetable")),
    ObjectSpec("potato", 0.2, _potato, phrases=("potato", "brown potato", "spud", "tuber")),
    ObjectSpec("bowl", 0.3, _bowl, boxes=_bowl_boxes(), phrases=("bowl", "white bowl", "dish", "cereal bowl")),
    ObjectSpec("mug", 0.3, _mug, phrases=("mug", "coffee mug", "cup", "blue cup")),
    ObjectSpec("fork", 0.04, _fork, phrases=("fork", "metal fork", "cutlery", "silverware")),
    ObjectSpec("bottle", 0.35, _bottle, transparent=True, phrases=("bottle", "glass bottle", "water bottle", "clear bottle")),
    ObjectSpec("bread", 0.4, _bread, phrases=("bread", "loaf of bread", "loaf", "baguette")),
    ObjectSpec("keys", 0.05, _keys, phrases=("keys", "key ring", "my keys", "car keys")),
    ObjectSpec("wallet", 0.1, _wallet, phrases=("wallet", "leather wallet", "purse", "billfold")),
    ObjectSpec("phone", 0.17, _phone, phrases=("phone", "smartphone", "cellphone", "mobile phone")),
    ObjectSpec("sponge", 0.02, _sponge, friction=1.2, phrases=("sponge", "kitchen sponge", "scrubber", "dish sponge")),
]}

OBJECT_NAMES: tuple[str, ...] = tuple(CATALOGUE)

_PARTS: dict[str, list[Part]] = {}


def _parts_cached(name: str) -> list[Part]:
    if name not in _PARTS:
        _PARTS[name] = CATALOGUE[name].build()
    return _PARTS[name]


def get_spec(name: str) -> ObjectSpec:
    try:
        return CATALOGUE[name]
    except KeyError:
        raise KeyError(f"unknown object {name!r}; known objects: {', '.join(OBJECT_NAMES)}") from None


def mesh_file(mesh: trimesh.Trimesh) -> str:
    """Write `mesh` to the cache (once per content) and return the .obj path."""
    data = trimesh.exchange.obj.export_obj(mesh, include_normals=True, include_texture=False)
    digest = hashlib.sha1(data.encode()).hexdigest()[:16]
    folder = Path(tempfile.gettempdir()) / "hideseek-meshes"
    folder.mkdir(exist_ok=True)
    path = folder / f"{digest}.obj"
    if not path.exists():
        tmp = path.with_suffix(f".{np.random.randint(1 << 30)}.tmp")
        tmp.write_text(data)
        tmp.replace(path)
    return str(path)
