"""Procedural object instances for categories the public model sets lack (keys, wallet, phone, ...).

Each generator takes the instance's `params` from the selection manifest (shape numbers, colours) and
returns textured parts: a trimesh mesh with UVs and a small generated texture (noise, speckles,
stripes), so that instances of one category differ in shape, colour and material. `build_variant`
packs the parts into one mesh with one texture atlas, the form every catalogue asset takes.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import cv2
import numpy as np
import trimesh

TEXTURE_CELL = 128  # px: one part's square of the atlas


@dataclass
class TexturedPart:
    """A mesh with UVs in [0, 1] and its texture (uint8 HxWx3 RGB), plus its PBR numbers."""

    mesh: trimesh.Trimesh
    texture: np.ndarray
    roughness: float = 0.6
    metallic: float = 0.0


@dataclass
class Variant:
    """One procedural instance: a single mesh with UVs, its atlas texture and material numbers."""

    mesh: trimesh.Trimesh
    uv: np.ndarray
    texture: np.ndarray
    roughness: float
    metallic: float
    parts: list[TexturedPart] = field(default_factory=list)


def make_texture(color, noise: float = 0.06, blur: float = 3.0, speckle: float = 0.0,
                 speckle_color=None, stripes: float = 0.0, seed: int = 0, size: int = TEXTURE_CELL) -> np.ndarray:
    """A small RGB texture: a base colour (0-1 floats) with blurred noise, optional speckles and stripes."""
    rng = np.random.default_rng(seed)
    base = np.ones((size, size, 3), np.float32) * np.asarray(color[:3], np.float32)
    n = cv2.GaussianBlur(rng.standard_normal((size, size)).astype(np.float32), (0, 0), blur)
    n /= max(float(np.abs(n).max()), 1e-6)
    img = base * (1.0 + noise * n[..., None] * 3)
    if stripes:
        y = np.linspace(0, 2 * np.pi * 6, size, dtype=np.float32)[:, None]
        img *= (1.0 + stripes * np.sin(y + n * 2))[..., None]
    if speckle:
        mask = rng.random((size, size)) < speckle
        img[mask] = np.asarray(speckle_color if speckle_color is not None else np.asarray(color[:3]) * 0.5)
        img = cv2.GaussianBlur(img, (0, 0), 0.7)
    return (np.clip(img, 0, 1) * 255).astype(np.uint8)


def _uv_spherical(mesh: trimesh.Trimesh) -> np.ndarray:
    v = mesh.vertices - mesh.bounds.mean(0)
    u = np.arctan2(v[:, 1], v[:, 0]) / (2 * np.pi) + 0.5
    w = np.arctan2(v[:, 2], np.hypot(v[:, 0], v[:, 1])) / np.pi + 0.5
    return np.stack([u, w], 1)


def _uv_planar(mesh: trimesh.Trimesh) -> np.ndarray:
    lo, hi = mesh.bounds
    span = np.maximum(hi - lo, 1e-6)
    v = (mesh.vertices - lo) / span
    return np.stack([v[:, 0] * 0.5 + v[:, 2] * 0.5, v[:, 1]], 1)  # x and z both vary the texture


def _uv_box(mesh: trimesh.Trimesh) -> tuple[trimesh.Trimesh, np.ndarray]:
    """Per-face projection (each face along its normal's largest axis) of a copy of `mesh` whose faces
    have vertices of their own. The sides take (across, height), so a printed band runs around a
    carton; the top and bottom take (x, y) in the texture's lowest 30% (below a band). A single
    planar projection smears the faces it runs along into one row of texels."""
    m = mesh.copy()
    m.unmerge_vertices()
    lo, hi = m.bounds
    v = (m.vertices - lo) / np.maximum(hi - lo, 1e-6)
    axis = np.argmax(np.abs(m.face_normals), 1)
    uv = np.zeros((len(m.vertices), 2))
    for a, (i, j) in enumerate(((1, 2), (0, 2), (0, 1))):  # the face's normal along x, y, z
        corners = m.faces[axis == a].ravel()
        uv[corners] = v[corners][:, [i, j]]
    caps = m.faces[axis == 2].ravel()
    uv[caps, 1] *= 0.3
    return m, uv


def part(mesh: trimesh.Trimesh, texture: np.ndarray, roughness: float = 0.6, metallic: float = 0.0,
         uv: str = "planar") -> TexturedPart:
    """A TexturedPart with UVs by spherical, planar or per-face ("box") projection (the textures are
    stationary noise or bands, so the projection's seams do not show)."""
    if uv == "box":
        mesh, coords = _uv_box(mesh)
    else:
        mesh = mesh.copy()
        coords = _uv_spherical(mesh) if uv == "spherical" else _uv_planar(mesh)
    mesh.visual = trimesh.visual.TextureVisuals(uv=np.clip(coords, 0, 1))
    return TexturedPart(mesh, texture, roughness, metallic)


def pack(parts: list[TexturedPart]) -> Variant:
    """One mesh and one atlas (parts side by side): what a single GLB with one material holds.
    The material's roughness and metalness are the parts' area-weighted means."""
    n = len(parts)
    cell = TEXTURE_CELL
    atlas = np.zeros((cell, cell * n, 3), np.uint8)
    meshes, uvs = [], []
    margin = 2.0 / cell
    for i, p in enumerate(parts):
        atlas[:, i * cell:(i + 1) * cell] = cv2.resize(p.texture, (cell, cell), interpolation=cv2.INTER_AREA)
        uv = np.asarray(p.mesh.visual.uv, np.float64)
        uv = margin + uv * (1 - 2 * margin)
        uvs.append(np.stack([(uv[:, 0] + i) / n, uv[:, 1]], 1))
        m = trimesh.Trimesh(p.mesh.vertices, p.mesh.faces, process=False)
        meshes.append(m)
    mesh = trimesh.util.concatenate(meshes)
    areas = np.array([p.mesh.area for p in parts])
    w = areas / areas.sum()
    return Variant(mesh, np.concatenate(uvs), atlas, float(w @ [p.roughness for p in parts]),
                   float(w @ [p.metallic for p in parts]), parts)


# --------------------------------------------------------------------- shape helpers
def _box(ext, center=(0, 0, 0)) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=ext, transform=trimesh.transformations.translation_matrix(center))


def _cyl(r, h, center=(0, 0, 0), sections=32) -> trimesh.Trimesh:
    return trimesh.creation.cylinder(radius=r, height=h, sections=sections,
                                     transform=trimesh.transformations.translation_matrix(center))


def _blob(radius, scale, flat: float, bump: float, seed: int, subdiv: int = 3) -> trimesh.Trimesh:
    """An icosphere scaled, roughened along its normals and flattened at the bottom (to rest still)."""
    m = trimesh.creation.icosphere(subdiv, radius)
    m.apply_scale(scale)
    if bump:
        rng = np.random.default_rng(seed)
        m.vertices = m.vertices + m.vertex_normals * rng.uniform(-bump, bump, (len(m.vertices), 1))
    z0, z1 = m.vertices[:, 2].min(), m.vertices[:, 2].max()
    v = m.vertices.copy()
    v[:, 2] = np.maximum(v[:, 2], z0 + flat * (z1 - z0))
    m.vertices = v
    return m


def _p(params: dict, key: str, default):
    return params.get(key, default)


# --------------------------------------------------------------------- generators, one per category
def apple(p: dict, seed: int) -> list[TexturedPart]:
    r = _p(p, "radius", 0.038)
    body = _blob(r, [1, 1, _p(p, "squash", 0.9)], 0.12, r * 0.02, seed)
    stem = _cyl(0.003, 0.016, (0, 0, r * 0.95))
    return [part(body, make_texture(_p(p, "color", [0.7, 0.1, 0.1]), 0.05, 6, 0.02, _p(p, "speckle", [0.9, 0.8, 0.4]),
                                    stripes=0.08, seed=seed), 0.4, uv="spherical"),
            part(stem, make_texture([0.35, 0.22, 0.1], seed=seed + 1), 0.8)]


def tomato(p: dict, seed: int) -> list[TexturedPart]:
    r = _p(p, "radius", 0.034)
    body = _blob(r, [1, _p(p, "elong", 1.0), _p(p, "squash", 0.78)], 0.1, r * 0.015, seed)
    calyx = _cyl(r * 0.35, 0.004, (0, 0, r * _p(p, "squash", 0.78) * 0.98), 6)
    return [part(body, make_texture(_p(p, "color", [0.9, 0.25, 0.08]), 0.03, 8, seed=seed), 0.25, uv="spherical"),
            part(calyx, make_texture([0.2, 0.5, 0.15], seed=seed + 1), 0.7)]


def lettuce(p: dict, seed: int) -> list[TexturedPart]:
    r = _p(p, "radius", 0.07)
    body = _blob(r, [1, _p(p, "elong", 1.0), _p(p, "squash", 0.85)], 0.12, r * _p(p, "bump", 0.09), seed)
    tex = make_texture(_p(p, "color", [0.45, 0.78, 0.28]), 0.12, 2, 0.05, _p(p, "vein", [0.8, 0.95, 0.6]),
                       stripes=0.15, seed=seed)
    return [part(body, tex, 0.8, uv="spherical")]


def potato(p: dict, seed: int) -> list[TexturedPart]:
    size = _p(p, "size", [0.055, 0.036, 0.03])
    body = _blob(1.0, size, 0.15, 0.003 / max(size) * max(size), seed)
    tex = make_texture(_p(p, "color", [0.62, 0.46, 0.26]), 0.1, 2, 0.03, _p(p, "eyes", [0.35, 0.25, 0.12]), seed=seed)
    return [part(body, tex, 0.9, uv="spherical")]


def bowl(p: dict, seed: int) -> list[TexturedPart]:
    r, h, wall = _p(p, "radius", 0.085), _p(p, "height", 0.06), 0.006
    foot = _p(p, "foot", 0.55)
    profile = np.array([[0, 0], [r * foot, 0], [r, h], [r - wall, h], [r * foot - wall, wall], [0, wall]])
    mesh = trimesh.creation.revolve(profile, sections=48)
    mesh.apply_translation([0, 0, -h / 2])
    return [part(mesh, make_texture(_p(p, "color", [0.93, 0.9, 0.82]), 0.02, 8, seed=seed), 0.3)]


def mug(p: dict, seed: int) -> list[TexturedPart]:
    r, h = _p(p, "radius", 0.04), _p(p, "height", 0.095)
    body = _cyl(r, h, sections=40)
    handle = trimesh.creation.torus(h * 0.29, 0.007)
    handle.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    handle.apply_translation([r + 0.005, 0, 0])
    tex = make_texture(_p(p, "color", [0.15, 0.35, 0.8]), 0.03, 6, stripes=_p(p, "stripes", 0.0), seed=seed)
    return [part(body, tex, 0.3), part(handle, tex, 0.3)]


def fork(p: dict, seed: int) -> list[TexturedPart]:
    length, width = _p(p, "length", 0.19), _p(p, "width", 0.024)
    n_tines = int(_p(p, "tines", 4))
    hl = length * 0.62
    handle = _box((hl, width * 0.5, 0.004), (-length / 2 + hl / 2, 0, 0))
    neck = _box((length * 0.16, width, 0.004), (-length / 2 + hl + length * 0.08, 0, 0))
    tl = length * 0.22
    ys = np.linspace(-width / 2 + 0.002, width / 2 - 0.002, n_tines)
    tines = [_box((tl, 0.0035, 0.004), (length / 2 - tl / 2, y, 0)) for y in ys]
    mesh = trimesh.util.concatenate([handle, neck, *tines])
    return [part(mesh, make_texture(_p(p, "color", [0.8, 0.8, 0.83]), 0.04, 4, seed=seed),
                 _p(p, "roughness", 0.2), _p(p, "metallic", 0.9))]


def bottle(p: dict, seed: int) -> list[TexturedPart]:
    r, h = _p(p, "radius", 0.035), _p(p, "height", 0.17)
    neck_r = _p(p, "neck", 0.013)
    profile = np.array([[0, 0], [r, 0], [r, h * 0.62], [neck_r, h * 0.82], [neck_r, h], [0, h]])
    glass = trimesh.creation.revolve(profile, sections=32)
    cap = _cyl(neck_r * 1.15, 0.02, (0, 0, h + 0.008), 16)
    for m in (glass, cap):
        m.apply_translation([0, 0, -(h + 0.018) / 2])
    label = _p(p, "label", None)
    body_tex = make_texture(_p(p, "color", [0.6, 0.8, 0.7]), 0.02, 8, stripes=0.25 if label else 0.0, seed=seed)
    return [part(glass, body_tex, _p(p, "roughness", 0.08)),
            part(cap, make_texture(_p(p, "cap", [0.1, 0.3, 0.7]), seed=seed + 1), 0.4)]


def bread(p: dict, seed: int) -> list[TexturedPart]:
    L, W, H = _p(p, "size", [0.22, 0.11, 0.1])
    shape = _p(p, "shape", "loaf")
    if shape == "round":
        body = _blob(1.0, [L / 2, W / 2, H / 2], 0.2, 0.002, seed)
    else:
        base = _box((L, W, H * 0.5), (0, 0, -H * 0.2))
        top = _cyl(W / 2, L * (0.98 if shape == "loaf" else 0.9), sections=24)
        top.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
        top.apply_scale([1, 1, H * 0.7 / W])
        top.apply_translation([0, 0, H * 0.05])
        body = trimesh.convex.convex_hull(trimesh.util.concatenate([base, top]))
        if shape == "baguette":
            body = _blob(1.0, [L / 2, W / 2, H / 2], 0.15, 0.0, seed)
    tex = make_texture(_p(p, "color", [0.8, 0.58, 0.32]), 0.12, 3, _p(p, "flour", 0.0), [0.95, 0.92, 0.85],
                       stripes=_p(p, "scores", 0.0), seed=seed)
    return [part(body, tex, 0.9, uv="spherical")]


def keys(p: dict, seed: int) -> list[TexturedPart]:
    n = int(_p(p, "count", 2))
    ring = trimesh.creation.torus(_p(p, "ring", 0.014), 0.0025)
    blades = []
    for k in range(n):
        a = k * 2.2 / max(n, 1) - 0.4
        length = _p(p, "length", 0.05) * (1 - 0.1 * k)
        b = _box((length, 0.014 - 0.002 * (k % 2), 0.003), (length / 2 + 0.012, 0, 0.0008 * k))
        b.apply_transform(trimesh.transformations.rotation_matrix(a, [0, 0, 1]))
        blades.append(b)
    metal = trimesh.util.concatenate([ring, *blades])
    fob_size = _p(p, "fob", [0.035, 0.022, 0.008])
    fob = _box(fob_size, (-0.014 - fob_size[0] / 2, -0.006, 0))
    return [part(metal, make_texture(_p(p, "metal", [0.82, 0.76, 0.45]), 0.05, 2, seed=seed), 0.3, 0.9),
            part(fob, make_texture(_p(p, "fob_color", [0.1, 0.1, 0.1]), 0.05, 3, seed=seed + 1), 0.5)]


def wallet(p: dict, seed: int) -> list[TexturedPart]:
    L, W, H = _p(p, "size", [0.11, 0.09, 0.02])
    body = _box((L, W, H))
    strap = _box((L * 0.3, W * 1.02, H * 0.4), (L * 0.25, 0, H * 0.32))
    leather = make_texture(_p(p, "color", [0.35, 0.2, 0.1]), 0.1, 1.2, 0.01, seed=seed)
    parts = [part(body, leather, _p(p, "roughness", 0.7))]
    if _p(p, "strap", False):
        parts.append(part(strap, make_texture(_p(p, "strap_color", [0.2, 0.12, 0.06]), seed=seed + 1), 0.6))
    return parts


def phone(p: dict, seed: int) -> list[TexturedPart]:
    L, W, H = _p(p, "size", [0.15, 0.072, 0.008])
    body = _box((L, W, H))
    screen = _box((L * 0.93, W * 0.89, 0.001), (0, 0, H / 2 + 0.0002))
    return [part(body, make_texture(_p(p, "color", [0.08, 0.08, 0.1]), 0.02, 8, seed=seed), 0.3, _p(p, "metallic", 0.5)),
            part(screen, make_texture(_p(p, "screen", [0.02, 0.05, 0.12]), 0.05, 12, seed=seed + 1), 0.05)]


def sponge(p: dict, seed: int) -> list[TexturedPart]:
    L, W, H = _p(p, "size", [0.1, 0.068, 0.04])
    scrub_h = _p(p, "scrub", 0.01)
    foam = _box((L, W, H - scrub_h), (0, 0, -scrub_h / 2))
    parts = [part(foam, make_texture(_p(p, "color", [0.95, 0.85, 0.2]), 0.15, 1.0, 0.08, seed=seed), 0.95)]
    if scrub_h > 0:
        scrub = _box((L, W, scrub_h), (0, 0, H / 2 - scrub_h / 2))
        parts.append(part(scrub, make_texture(_p(p, "scrub_color", [0.1, 0.55, 0.2]), 0.2, 0.8, 0.1, seed=seed + 1), 0.95))
    return parts


def lemon(p: dict, seed: int) -> list[TexturedPart]:
    r = _p(p, "radius", 0.027)
    body = _blob(r, [_p(p, "elong", 1.3), 1, 0.95], 0.1, r * 0.01, seed)
    v = body.vertices.copy()  # the tips: the long axis drawn out where the fruit narrows
    v[:, 0] *= 1 + 0.15 * (np.abs(v[:, 0]) / np.abs(v[:, 0]).max()) ** 4
    body.vertices = v
    return [part(body, make_texture(_p(p, "color", [0.95, 0.85, 0.2]), 0.04, 2, 0.04, _p(p, "speckle", [0.85, 0.7, 0.15]),
                                    seed=seed), 0.5, uv="spherical")]


def _carton(L: float, W: float, H: float, print_color, band, stripes: float, seed: int) -> TexturedPart:
    tex = make_texture(print_color, 0.05, 4, 0.0, stripes=stripes, seed=seed)
    h = tex.shape[0]
    tex[int(h * 0.35):int(h * 0.6)] = (np.asarray(band[:3]) * 255).astype(np.uint8)  # a printed band
    return part(_box((L, W, H)), cv2.GaussianBlur(tex, (0, 0), 1.0), 0.7, uv="box")


def box(p: dict, seed: int) -> list[TexturedPart]:
    """A small printed food box (a packet of tea, gelatin, pudding)."""
    L, W, H = _p(p, "size", [0.12, 0.07, 0.06])
    return [_carton(L, W, H, _p(p, "color", [0.2, 0.5, 0.3]), _p(p, "band", [0.95, 0.9, 0.7]), 0.1, seed)]


def cereal(p: dict, seed: int) -> list[TexturedPart]:
    """A tall printed cereal box."""
    L, W, H = _p(p, "size", [0.19, 0.06, 0.28])
    return [_carton(L, W, H, _p(p, "color", [0.85, 0.5, 0.15]), _p(p, "band", [0.95, 0.95, 0.9]), 0.25, seed)]


def milk(p: dict, seed: int) -> list[TexturedPart]:
    """A gable-top milk carton: a box under a ridged roof."""
    W, H = _p(p, "width", 0.07), _p(p, "height", 0.19)
    body_h = H * 0.82
    top, ridge = -H / 2 + body_h, -H / 2 + H
    pts = [(x, y, top) for x in (-W / 2, W / 2) for y in (-W / 2, W / 2)] + [(0.004 * sx, y, ridge) for sx in (-1, 1)
                                                                          for y in (-W / 2, W / 2)]
    roof = trimesh.convex.convex_hull(np.array(pts))
    paper = _carton(W, W, body_h, _p(p, "color", [0.95, 0.95, 0.93]), _p(p, "band", [0.2, 0.4, 0.8]), 0.0, seed)
    paper.mesh.apply_translation([0, 0, -H / 2 + body_h / 2])
    return [paper, part(roof, make_texture(_p(p, "color", [0.95, 0.95, 0.93]), 0.03, 4, seed=seed + 1), 0.7, uv="box")]


GENERATORS: dict[str, Callable[[dict, int], list[TexturedPart]]] = {
    f.__name__: f for f in (apple, tomato, lettuce, potato, bowl, mug, fork, bottle, bread, keys, wallet, phone, sponge,
                            lemon, box, cereal, milk)
}


def build_variant(generator: str, params: dict[str, Any], seed: int = 0) -> Variant:
    """The procedural instance `generator` (a GENERATORS key) with `params`: one mesh, one atlas."""
    try:
        gen = GENERATORS[generator]
    except KeyError:
        raise ValueError(f"unknown procedural generator {generator!r}; known: {', '.join(GENERATORS)}") from None
    return pack(gen(dict(params), seed))
