"""Objects painted in other plausible colours: the relevancy bench's recolour probe (a green apple, a red
mug), which asks whether the model knows the shape or only the colour.

`recoloured(env, names)` repaints each named object of the current kitchen for the length of a `with`
block and restores its materials after it (SAPIEN may share a loaded model's materials between
kitchens). A textured material keeps its texture's pattern: every texel takes the new colour's hue,
its saturation and value scaled so that their means are the new colour's (OpenCV's HSV); an untextured
one takes the colour itself. The new colour is the one of the category's plausible colours
(`PLAUSIBLE`, colours real members of the category come in) farthest from the object's own mean
colour, so an apple that is red turns green and a green one red.
"""
from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator, Sequence

import numpy as np

RGB = tuple[float, float, float]

PLAUSIBLE: dict[str, tuple[RGB, ...]] = {
    "apple": ((0.75, 0.10, 0.10), (0.45, 0.72, 0.20), (0.90, 0.80, 0.25)),
    "tomato": ((0.80, 0.12, 0.08), (0.90, 0.70, 0.15), (0.35, 0.60, 0.20)),
    "lettuce": ((0.40, 0.70, 0.25), (0.50, 0.15, 0.25), (0.75, 0.85, 0.50)),
    "potato": ((0.65, 0.50, 0.30), (0.60, 0.20, 0.20), (0.85, 0.75, 0.40)),
    "bowl": ((0.92, 0.92, 0.90), (0.20, 0.35, 0.70), (0.70, 0.30, 0.15), (0.25, 0.55, 0.30)),
    "mug": ((0.92, 0.92, 0.90), (0.80, 0.15, 0.12), (0.20, 0.35, 0.70), (0.15, 0.15, 0.15)),
    "fork": ((0.75, 0.75, 0.78), (0.10, 0.10, 0.10), (0.92, 0.92, 0.90), (0.30, 0.60, 0.30)),
    "bottle": ((0.25, 0.55, 0.30), (0.45, 0.25, 0.10), (0.20, 0.40, 0.75), (0.85, 0.88, 0.90)),
    "bread": ((0.75, 0.55, 0.30), (0.40, 0.25, 0.12), (0.90, 0.82, 0.65)),
    "keys": ((0.75, 0.75, 0.78), (0.80, 0.65, 0.30), (0.80, 0.15, 0.12)),
    "wallet": ((0.45, 0.28, 0.15), (0.10, 0.10, 0.10), (0.70, 0.15, 0.15), (0.20, 0.30, 0.55)),
    "phone": ((0.10, 0.10, 0.10), (0.92, 0.92, 0.90), (0.20, 0.35, 0.70), (0.80, 0.20, 0.20)),
    "sponge": ((0.95, 0.85, 0.20), (0.20, 0.45, 0.80), (0.95, 0.55, 0.65), (0.35, 0.70, 0.30)),
}


def tinted(texture: np.ndarray, rgb: Sequence[float]) -> np.ndarray:
    """`texture` (H x W x 3 or 4, uint8) in the colour `rgb` (0..1), its pattern kept; alpha untouched."""
    import cv2

    tex = np.asarray(texture, np.uint8)
    hsv = cv2.cvtColor(np.ascontiguousarray(tex[..., :3]), cv2.COLOR_RGB2HSV).astype(np.float64)
    want = cv2.cvtColor(np.uint8([[np.clip(np.asarray(rgb[:3]) * 255, 0, 255)]]), cv2.COLOR_RGB2HSV)[0, 0].astype(float)
    hsv[..., 0] = want[0]
    for c in (1, 2):
        mean = hsv[..., c].mean()
        hsv[..., c] = want[c] if mean < 1 else hsv[..., c] * (want[c] / mean)
    out = tex.copy()
    out[..., :3] = cv2.cvtColor(np.clip(hsv, 0, 255).astype(np.uint8), cv2.COLOR_HSV2RGB)
    return out


def other_colour(category: str, own: Sequence[float]) -> RGB:
    """The plausible colour of `category` farthest from its own mean colour `own` (RGB, 0..1)."""
    if category not in PLAUSIBLE:
        raise KeyError(f"no plausible colours for {category!r}: add them to tasks.recolour.PLAUSIBLE")
    options = np.asarray(PLAUSIBLE[category])
    return tuple(float(v) for v in options[int(np.argmax(np.linalg.norm(options - np.asarray(own[:3]), axis=1)))])


def _materials(actor) -> list:
    import sapien

    out = []
    for obj in actor._objs:
        body = obj.find_component_by_type(sapien.render.RenderBodyComponent)
        for shape in body.render_shapes if body is not None else ():
            parts = getattr(shape, "parts", None)
            out.extend(p.material for p in parts) if parts is not None else out.append(shape.material)
    unique = []
    for m in out:  # parts may share one material
        if not any(m == u for u in unique):
            unique.append(m)
    return unique


def _mean_colour(materials) -> np.ndarray:
    cols = []
    for m in materials:
        base = np.asarray(m.base_color[:3], float)
        tex = m.base_color_texture
        cols.append(base * (tex.download()[..., :3].reshape(-1, 3).mean(0) / 255.0 if tex is not None else 1.0))
    return np.mean(cols, axis=0) if cols else np.ones(3)


@contextmanager
def recoloured(env, names: Sequence[str], categories: dict[str, str] | None = None) -> Iterator[dict[str, RGB]]:
    """Repaint each object of `names` (its category: `categories[name]`, else the name) inside the block;
    yields {name: the colour given}. The materials are restored on leaving."""
    import sapien

    u = env.unwrapped
    saved: list[tuple] = []
    given: dict[str, RGB] = {}
    try:
        for name in names:
            mats = _materials(u.objects[name])
            colour = other_colour((categories or {}).get(name, name), _mean_colour(mats))
            given[name] = colour
            for m in mats:
                tex = m.base_color_texture
                saved.append((m, list(m.base_color), tex))
                if tex is not None:
                    m.set_base_color_texture(sapien.render.RenderTexture2D(
                        tinted(tex.download(), colour), tex.format, srgb=True))
                    m.set_base_color([1.0, 1.0, 1.0, m.base_color[3]])
                else:
                    m.set_base_color([*colour, m.base_color[3]])
        yield given
    finally:
        for m, base, tex in reversed(saved):
            m.set_base_color(base)
            m.set_base_color_texture(tex)
