"""Kitchen styles: the look of a kitchen (materials of its parts, lights), with a fixed train/held-out split.

A style gives every part role of the furniture (`ROLES`: cabinet fronts, carcasses, countertops,
handles, walls, floor, ...) a `Finish` (colour, a procedural texture, roughness, metalness) and the
room a `Lighting` (ambient level, a directional light, ceiling lights: number, intensity, colour
temperature), and two shapes: the bar handles' length and the fronts' profile (slab, or shaker with a
raised frame; tasks/furniture.py builds both). The classic world does not use styles: its kitchens keep the colours their layout
seed draws (tasks/layout.py).

Styles are data fixed by their number: style k is drawn from its own seed, so it is the same on every
machine and run, and the split is a rule on k (every fourth style is held out), never drawn at run
time. Textures are made here with numpy and OpenCV (wood grain, stone, tiles, painted plaster): no
registry package ships a compact, permissively licensed set of kitchen materials, and procedural
ones cost no repository space. Each is written once per content to a cache folder, since SAPIEN loads
textures from files. No simulator import at module level.
"""
from __future__ import annotations

import hashlib
import tempfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from tasks.catalogue import check_split

STYLE_COUNT = 24
HELD_OUT_EVERY = 4  # style k is held out when k % 4 == 3: 18 train styles, 6 held out
TEXTURES = ("none", "wood", "stone", "tiles", "plaster", "speckle")
TEXTURE_PX = 256  # square textures; at most 512 px (the asset budget of docs/objects.md)
# The parts a style dresses. Every _box of tasks/furniture.py names one.
ROLES = ("front", "carcass", "drawer_inner", "toe_kick", "handle", "countertop", "shelf", "bracket", "table",
         "table_leg", "fridge", "fridge_inner", "fridge_shelf", "fridge_plinth", "wall", "ceiling", "floor",
         "upholstery", "linen")  # the last two: a home's sofa and bed (appended: the others keep their textures)


@dataclass(frozen=True)
class Finish:
    """How one part looks: base colour (rgb 0..1), texture kind (TEXTURES), roughness, metalness."""

    color: tuple[float, float, float]
    texture: str = "none"
    roughness: float = 0.6
    metallic: float = 0.0
    scale: float = 1.0  # texture repeats per metre of the larger face side (tiles, wood grain)


@dataclass(frozen=True)
class Lighting:
    ambient: float  # grey level of the ambient light
    sun_direction: tuple[float, float, float]
    sun: float  # intensity of the directional light
    ceiling_lights: int  # point lights under the ceiling, in a grid
    ceiling: float  # intensity of each
    kelvin: float  # colour temperature of every light

    def color(self, intensity: float) -> list[float]:
        return [float(c * intensity) for c in kelvin_rgb(self.kelvin)]


@dataclass(frozen=True)
class Style:
    index: int
    name: str
    split: str
    finishes: dict[str, Finish]
    lighting: Lighting
    handle_length: float = 1.0  # the bar handles' length, a factor of the classic lengths
    front_profile: str = "slab"  # slab, or shaker: a raised frame round each door and drawer front

    def finish(self, role: str) -> Finish:
        return self.finishes[role]


def kelvin_rgb(kelvin: float) -> tuple[float, float, float]:
    """The rgb (0..1, max 1) of a black body at `kelvin` K, by Tanner Helland's fit to the CIE table
    (1000-40000 K): small enough to write out, and no dependency does only this."""
    t = np.clip(kelvin, 1000.0, 40000.0) / 100.0
    r = 255.0 if t <= 66 else 329.698727446 * (t - 60) ** -0.1332047592
    g = 99.4708025861 * np.log(t) - 161.1195681661 if t <= 66 else 288.1221695283 * (t - 60) ** -0.0755148492
    b = 255.0 if t >= 66 else (0.0 if t <= 19 else 138.5177312231 * np.log(t - 10) - 305.0447927307)
    rgb = np.clip([r, g, b], 0, 255) / 255.0
    return tuple(float(x) for x in rgb / rgb.max())


# Palettes the style generator draws from: (name, colour, texture, roughness, metallic)
_FRONTS = [("white", (0.92, 0.92, 0.9), "none", 0.4, 0.0), ("oak", (0.72, 0.55, 0.36), "wood", 0.6, 0.0),
           ("walnut", (0.42, 0.28, 0.18), "wood", 0.55, 0.0), ("navy", (0.16, 0.22, 0.38), "none", 0.45, 0.0),
           ("sage", (0.55, 0.63, 0.5), "none", 0.5, 0.0), ("grey", (0.45, 0.46, 0.48), "none", 0.35, 0.0),
           ("cream", (0.9, 0.86, 0.74), "speckle", 0.5, 0.0), ("black", (0.1, 0.1, 0.11), "none", 0.3, 0.0),
           ("red", (0.62, 0.16, 0.14), "none", 0.35, 0.0), ("birch", (0.86, 0.77, 0.62), "wood", 0.6, 0.0)]
_COUNTERS = [("marble", (0.9, 0.9, 0.88), "stone", 0.2), ("granite", (0.25, 0.25, 0.27), "stone", 0.25),
             ("butcher", (0.65, 0.47, 0.3), "wood", 0.5), ("steel", (0.7, 0.71, 0.73), "none", 0.25),
             ("terrazzo", (0.8, 0.78, 0.74), "speckle", 0.3), ("slate", (0.32, 0.35, 0.38), "stone", 0.5)]
_FLOORS = [("tiles", (0.8, 0.8, 0.78), "tiles", 0.4, 3.0), ("parquet", (0.6, 0.44, 0.28), "wood", 0.6, 2.0),
           ("dark_tiles", (0.3, 0.3, 0.32), "tiles", 0.4, 2.5), ("stone", (0.55, 0.52, 0.48), "stone", 0.7, 1.0),
           ("vinyl", (0.7, 0.62, 0.5), "speckle", 0.6, 1.0), ("checker", (0.85, 0.85, 0.85), "tiles", 0.35, 2.0)]
_WALLS = [("white", (0.93, 0.92, 0.9)), ("warm", (0.9, 0.84, 0.74)), ("blue", (0.7, 0.78, 0.85)),
          ("green", (0.74, 0.8, 0.7)), ("grey", (0.72, 0.72, 0.72)), ("pink", (0.9, 0.78, 0.76))]
HANDLE_LENGTHS = (0.7, 1.0, 1.3, 1.6)  # short pulls to long bars; the bar's section and standoff stay
FRONT_PROFILES = ("slab", "shaker")
_HANDLES = [("steel", (0.75, 0.75, 0.78), 0.25, 0.9), ("brass", (0.78, 0.62, 0.3), 0.3, 0.9),
            ("black", (0.08, 0.08, 0.08), 0.4, 0.3), ("white", (0.9, 0.9, 0.9), 0.4, 0.0)]


_FABRICS = [(0.35, 0.38, 0.45), (0.55, 0.5, 0.42), (0.25, 0.3, 0.25), (0.6, 0.3, 0.25), (0.7, 0.68, 0.64),
            (0.2, 0.2, 0.22)]
_LINENS = [(0.95, 0.95, 0.93), (0.85, 0.88, 0.93), (0.9, 0.86, 0.8), (0.78, 0.84, 0.78)]


def _jitter(rng: np.random.Generator, c, spread: float = 0.04) -> tuple[float, float, float]:
    return tuple(float(np.clip(x + rng.uniform(-spread, spread), 0.03, 0.97)) for x in c)


@lru_cache(maxsize=None)
def style(index: int) -> Style:
    """Style `index` (0 .. STYLE_COUNT-1), the same everywhere: drawn from its own seed."""
    if not 0 <= index < STYLE_COUNT:
        raise ValueError(f"no style {index}: styles are 0..{STYLE_COUNT - 1}")
    rng = np.random.default_rng([index, 2803])
    fname, fcol, ftex, frough, _ = _FRONTS[int(rng.integers(len(_FRONTS)))]
    # carcass: the front's colour (two-tone kitchens half the time)
    cname, ccol, ctex, crough, _ = _FRONTS[int(rng.integers(len(_FRONTS)))] if rng.random() < 0.5 else \
        (fname, fcol, ftex, frough, 0.0)
    kname, kcol, ktex, krough = _COUNTERS[int(rng.integers(len(_COUNTERS)))]
    flname, flcol, fltex, flrough, flscale = _FLOORS[int(rng.integers(len(_FLOORS)))]
    wname, wcol = _WALLS[int(rng.integers(len(_WALLS)))]
    hname, hcol, hrough, hmetal = _HANDLES[int(rng.integers(len(_HANDLES)))]
    front = Finish(_jitter(rng, fcol), ftex, frough, scale=2.0)
    carcass = Finish(_jitter(rng, ccol), ctex, crough, scale=2.0)
    wall = Finish(_jitter(rng, wcol, 0.03), "plaster", 0.9)
    steel = kname == "steel"
    finishes = {
        "front": front, "carcass": carcass,
        "drawer_inner": Finish(tuple(min(1.0, x * 1.15) for x in carcass.color), carcass.texture, carcass.roughness),
        "toe_kick": Finish(tuple(x * 0.5 for x in carcass.color), "none", 0.7),
        "handle": Finish(_jitter(rng, hcol, 0.02), "none", hrough, hmetal),
        "countertop": Finish(_jitter(rng, kcol), ktex, krough, 0.9 if steel else 0.0, scale=1.5),
        "shelf": Finish(carcass.color, carcass.texture, carcass.roughness, scale=2.0),
        "bracket": Finish(hcol, "none", hrough, hmetal),
        "table": Finish(_jitter(rng, _FRONTS[int(rng.integers(len(_FRONTS)))][1]), "wood", 0.6, scale=1.5),
        "table_leg": Finish((0.2, 0.2, 0.2) if rng.random() < 0.5 else (0.55, 0.4, 0.26), "none", 0.5),
        "fridge": Finish(_jitter(rng, (0.93, 0.93, 0.95) if rng.random() < 0.6 else (0.72, 0.73, 0.75), 0.02),
                         "none", 0.3, 0.5 if rng.random() < 0.4 else 0.0),
        "fridge_inner": Finish((0.97, 0.97, 0.97), "none", 0.6),
        "fridge_shelf": Finish((0.85, 0.92, 0.95), "none", 0.1),
        "fridge_plinth": Finish((0.2, 0.2, 0.2), "none", 0.6),
        "wall": wall, "ceiling": Finish(wall.color, "none", 0.9),
        "floor": Finish(_jitter(rng, flcol), fltex, flrough, scale=flscale),
    }
    lighting = Lighting(ambient=float(rng.uniform(0.25, 0.55)),
                        sun_direction=(float(rng.uniform(-0.6, 0.6)), float(rng.uniform(-0.6, 0.6)), -1.0),
                        sun=float(rng.uniform(0.3, 0.9)), ceiling_lights=int(rng.integers(1, 5)),
                        ceiling=float(rng.uniform(0.8, 2.0)), kelvin=float(rng.uniform(2700, 6500)))
    split = "heldout" if index % HELD_OUT_EVERY == HELD_OUT_EVERY - 1 else "train"
    # the shapes come from a seed of their own, so that the finishes and lights above stay as they were drawn
    shapes = np.random.default_rng([index, 2805])
    handle_length = float(shapes.choice(HANDLE_LENGTHS))
    profile = FRONT_PROFILES[int(shapes.integers(len(FRONT_PROFILES)))]
    # a home's sofa and bed, from a seed of their own too (the kitchen's finishes stay as they were drawn)
    soft = np.random.default_rng([index, 2807])
    finishes["upholstery"] = Finish(_jitter(soft, _FABRICS[int(soft.integers(len(_FABRICS)))]), "speckle", 0.9, scale=2.0)
    finishes["linen"] = Finish(_jitter(soft, _LINENS[int(soft.integers(len(_LINENS)))], 0.03), "none", 0.95)
    name = f"{fname}-{kname}-{flname}-{wname}-{hname}-{profile}-x{handle_length:g}"
    return Style(index, name, split, finishes, lighting, handle_length, profile)


def styles(which: str = "all") -> list[Style]:
    """The styles of split `which` (train, heldout or all)."""
    check_split(which)
    return [s for s in map(style, range(STYLE_COUNT)) if which == "all" or s.split == which]


def style_for_layout(layout_seed: int, which: str) -> Style:
    """The style a kitchen of `layout_seed` wears among the styles of split `which`: a fixed draw from
    the layout seed, so a kitchen keeps its look run after run (and its geometry does not change)."""
    pool = styles(which)
    return pool[int(np.random.default_rng([layout_seed, 2804]).integers(len(pool)))]


def style_for_room(layout_seed: int, room_index: int, which: str) -> Style:
    """The style room `room_index` of the home of `layout_seed` wears among the styles of split `which`:
    the kitchen (room 0) the kitchen's own (`style_for_layout`), each other room a fixed draw of its own."""
    if room_index == 0:
        return style_for_layout(layout_seed, which)
    pool = styles(which)
    return pool[int(np.random.default_rng([layout_seed, 2806, room_index]).integers(len(pool)))]


# ------------------------------------------------------------------------------------ textures
def texture_image(kind: str, color: tuple[float, float, float], seed: int, repeats: float = 1.0,
                  px: int = TEXTURE_PX) -> np.ndarray:
    """An RGB uint8 (px, px, 3) texture of `kind` around `color`; `repeats`: planks or tiles per side."""
    if kind not in TEXTURES or kind == "none":
        raise ValueError(f"unknown texture {kind!r}: one of {', '.join(TEXTURES[1:])}")
    import cv2

    rng = np.random.default_rng(seed)

    def noise(sigma: float) -> np.ndarray:  # smooth noise of unit spread, features about `sigma` px
        n = cv2.GaussianBlur(rng.normal(0, 1, (px, px)), (0, 0), sigma)
        return n / (n.std() + 1e-9)

    base = np.asarray(color, float)[None, None, :]
    y, x = np.mgrid[0:px, 0:px] / px
    if kind == "wood":
        warp = noise(px / 16) * 0.6
        rings = np.sin((x * 90 + warp * 4 + 2 * np.sin(y * 6)) * (1 + 0.3 * rng.random())) * 0.5 + 0.5  # grain along the planks
        planks = np.floor(x * max(1, round(3 * repeats)))
        tone = 0.9 + 0.2 * np.random.default_rng(seed + 1).random(int(planks.max()) + 1)[planks.astype(int)]
        shade = (0.82 + 0.18 * rings) * tone
        seam = (np.abs((x * max(1, round(3 * repeats))) % 1 - 0.5) > 0.49)
        shade = np.where(seam, shade * 0.7, shade)
    elif kind == "stone":
        n = sum(noise(s) * w for s, w in ((2, 0.2), (6, 0.3), (18, 0.5)))
        veins = np.exp(-np.abs(np.sin(x * 8 + n * 0.8)) * 12) * 0.25
        shade = 0.92 + 0.04 * n - veins
    elif kind == "tiles":
        k = max(1, round(4 * repeats))
        grout = ((x * k) % 1 < 0.04) | ((y * k) % 1 < 0.04)
        cell = (np.floor(x * k) + np.floor(y * k)) % 2
        shade = np.where(grout, 0.55, 0.95 + 0.05 * rng.normal(0, 1, (px, px)) * 0.2 - 0.06 * cell)
    elif kind == "plaster":
        shade = 0.95 + 0.025 * noise(3)
    else:  # speckle
        shade = 0.94 + 0.03 * noise(1.5)
        dots = rng.random((px, px)) < 0.01
        shade = np.where(dots, 0.6, shade)
    img = (np.clip(base * np.asarray(shade)[..., None], 0, 1) * 255).astype(np.uint8)
    k = int(round(repeats))
    if kind in ("stone", "plaster", "speckle") and k > 1:  # a grain of its real size on a large face
        img = np.tile(cv2.resize(img, (px // k, px // k), interpolation=cv2.INTER_AREA), (k, k, 1))
        img = cv2.resize(img, (px, px), interpolation=cv2.INTER_NEAREST)
    return img


def texture_file(kind: str, color: tuple[float, float, float], seed: int, repeats: float = 1.0) -> str:
    """`texture_image` written once per content to the cache folder; its PNG path."""
    import cv2

    key = hashlib.sha1(repr((kind, tuple(round(c, 4) for c in color), seed, round(repeats, 2), TEXTURE_PX)).encode())
    folder = Path(tempfile.gettempdir()) / "hideseek-textures"
    folder.mkdir(exist_ok=True)
    path = folder / f"{key.hexdigest()[:16]}.png"
    if not path.exists():
        tmp = path.with_suffix(f".{np.random.randint(1 << 30)}.tmp.png")
        cv2.imwrite(str(tmp), cv2.cvtColor(texture_image(kind, color, seed, repeats), cv2.COLOR_RGB2BGR))
        tmp.replace(path)
    return str(path)
