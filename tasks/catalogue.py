"""The object catalogue: categories (with the phrases queries name them by) and their instances, each
with a fixed split (`train` or `heldout`) and its built asset files (textured visual GLB, convex
collision OBJ).

The catalogue is read from the `catalogue.json` that `hideseek assets build` writes beside the assets:
the shipped one under tasks/assets/objects (procedural and robosuite instances), merged with the
folders named in the HIDESEEK_ASSETS environment variable (a user's build of the models that may not
ship here, or their own imports; docs/objects.md). The split is part of the selection manifest, never
drawn at run time, so a held-out instance stays held out in every run. No simulator import here:
tests and the command line read it cheaply.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ASSETS_DIR = Path(__file__).resolve().parent / "assets"
OBJECTS_DIR = ASSETS_DIR / "objects"
SELECTION = ASSETS_DIR / "selection.json"
CATALOGUE_FILE = "catalogue.json"
ASSETS_ENV = "HIDESEEK_ASSETS"  # more built folders to merge after the shipped one, os.pathsep between them
SPLITS = ("train", "heldout")
SPLIT_CHOICES = ("train", "heldout", "all")
# the 13 objects of tasks/objects.py, which queries and habits name today
QUERY_CATEGORIES = ("apple", "tomato", "lettuce", "potato", "bowl", "mug", "fork", "bottle", "bread", "keys",
                    "wallet", "phone", "sponge")


class ManifestError(ValueError):
    """A selection manifest or catalogue that does not follow the format (docs/objects.md); one line."""


@dataclass(frozen=True)
class Instance:
    """One object instance: a category member with its own mesh, texture, size and mass."""

    id: str
    category: str
    split: str
    source: str  # procedural, robosuite (these two ship), pybullet-urdf, ycb-sim, folder (a user's)
    model: str  # the source's model name (or the procedural generator, or a path in the user's folder)
    mass: float  # kg
    friction: float = 0.8
    extents: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, x y z in the rest pose, centred at the origin
    visual: Path | None = None  # textured GLB
    collision: Path | None = None  # OBJ, one object per convex piece
    texture: str = "source"  # source: the model's own texture; generated: made by the build
    attribution: str = ""


@dataclass(frozen=True)
class Category:
    name: str
    phrases: tuple[str, ...]
    instances: tuple[Instance, ...] = field(default=())

    def split(self, which: str = "all") -> tuple[Instance, ...]:
        which = check_split(which)
        return tuple(i for i in self.instances if which == "all" or i.split == which)


def check_split(which: str) -> str:
    """`which` if it is train, heldout or all; else a one-line ValueError naming the choices."""
    if which not in SPLIT_CHOICES:
        raise ValueError(f"unknown instance split {which!r}: choose one of {', '.join(SPLIT_CHOICES)}")
    return which


@dataclass(frozen=True)
class Catalogue:
    categories: dict[str, Category]
    folder: Path | None = None

    def instances(self, which: str = "all", category: str | None = None) -> list[Instance]:
        """Instances of the split `which` (train, heldout or all), optionally of one category."""
        check_split(which)
        cats = [self.category(category)] if category is not None else self.categories.values()
        return [i for c in cats for i in c.split(which)]

    def category(self, name: str) -> Category:
        try:
            return self.categories[name]
        except KeyError:
            raise KeyError(f"unknown category {name!r}; known: {', '.join(sorted(self.categories))}") from None

    def instance(self, instance_id: str) -> Instance:
        for c in self.categories.values():
            for i in c.instances:
                if i.id == instance_id:
                    return i
        raise KeyError(f"unknown instance {instance_id!r}")


# ------------------------------------------------------------------------------------ validation
def _fail(where: str, msg: str):
    raise ManifestError(f"{where}: {msg}")


def _number(where: str, rec: dict, key: str, positive: bool = True, required: bool = True) -> float | None:
    if key not in rec:
        if required:
            _fail(where, f"missing {key!r}")
        return None
    v = rec[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or (positive and not v > 0):
        _fail(where, f"{key!r} must be a {'positive ' if positive else ''}number, not {v!r}")
    return float(v)


def validate_manifest(data: Any, where: str = "manifest") -> dict:
    """Check a selection manifest (the build's input) and return it; a ManifestError (one line naming
    the file, the record and the field) on the first problem. Rules: categories have phrases;
    instances have a unique id, a known category, source, model, positive mass, a split; a
    category with two or more instances holds at least one out, unless the manifest is `train_only`
    (more training instances for a catalogue whose held-out ones are elsewhere: every one is train)."""
    if not isinstance(data, dict):
        _fail(where, "must be a JSON object with 'categories' and 'instances'")
    cats, insts = data.get("categories"), data.get("instances")
    if not isinstance(cats, dict) or not cats:
        _fail(where, "'categories' must be a non-empty object: name -> {\"phrases\": [...]}")
    if not isinstance(insts, list) or not insts:
        _fail(where, "'instances' must be a non-empty list")
    train_only = data.get("train_only", False)
    if not isinstance(train_only, bool):
        _fail(where, "'train_only' must be true or false")
    for name, c in cats.items():
        w = f"{where}: category {name!r}"
        if not name or name != name.lower() or any(ch.isspace() for ch in name):
            _fail(w, "a category name is a lower-case word (use _ between words)")
        phrases = c.get("phrases") if isinstance(c, dict) else None
        if not isinstance(phrases, list) or not phrases or not all(isinstance(p, str) and p.strip() for p in phrases):
            _fail(w, "'phrases' must be a non-empty list of strings")
    seen: set[str] = set()
    count: dict[str, int] = {}
    held: dict[str, int] = {}
    for k, rec in enumerate(insts):
        if not isinstance(rec, dict):
            _fail(where, f"instances[{k}] must be an object")
        iid = rec.get("id")
        w = f"{where}: instances[{k}] ({iid})"
        if not isinstance(iid, str) or not iid or any(ch in iid for ch in "/\\ "):
            _fail(w, "'id' must be a non-empty string without spaces or slashes")
        if iid in seen:
            _fail(w, f"duplicate id {iid!r}")
        seen.add(iid)
        if rec.get("category") not in cats:
            _fail(w, f"category {rec.get('category')!r} is not among 'categories'")
        for key in ("source", "model"):
            if not isinstance(rec.get(key), str) or not rec[key]:
                _fail(w, f"missing {key!r} (a string)")
        if rec.get("split") not in SPLITS:
            _fail(w, f"'split' must be one of {', '.join(SPLITS)}, not {rec.get('split')!r}")
        if train_only and rec["split"] != "train":
            _fail(w, "a train_only manifest holds train instances only")
        _number(w, rec, "mass")
        _number(w, rec, "scale", required=False)
        _number(w, rec, "size", required=False)
        _number(w, rec, "friction", required=False)
        if "scale" in rec and "size" in rec:
            _fail(w, "give 'scale' (a factor) or 'size' (the longest side in m), not both")
        if "rotate" in rec and (not isinstance(rec["rotate"], list) or len(rec["rotate"]) != 3):
            _fail(w, "'rotate' must be three angles in degrees (x, y, z)")
        if "stretch" in rec and (not isinstance(rec["stretch"], list) or len(rec["stretch"]) != 3 or not all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and 0.2 <= x <= 5 for x in rec["stretch"])):
            _fail(w, "'stretch' must be three factors in 0.2..5 (x, y, z)")
        if "flat_base" in rec and (isinstance(rec["flat_base"], bool) or not isinstance(rec["flat_base"], (int, float))
                                   or not 0 < rec["flat_base"] < 0.5):
            _fail(w, "'flat_base' must be a fraction of the height in (0, 0.5)")
        if "includes" in rec and (not isinstance(rec["includes"], list)
                                  or not all(isinstance(x, str) and x for x in rec["includes"])):
            _fail(w, "'includes' must be a list of file names (the MuJoCo files the model needs)")
        if "texture_image" in rec and (not isinstance(rec["texture_image"], str) or not rec["texture_image"]
                                       or "/" in rec["texture_image"] or "\\" in rec["texture_image"]):
            _fail(w, "'texture_image' must be a file name in the source's textures folder")
        if "color" in rec and (not isinstance(rec["color"], list) or len(rec["color"]) != 3
                               or not all(isinstance(x, (int, float)) and 0 <= x <= 1 for x in rec["color"])):
            _fail(w, "'color' must be three numbers in 0..1 (r, g, b)")
        count[rec["category"]] = count.get(rec["category"], 0) + 1
        held[rec["category"]] = held.get(rec["category"], 0) + (rec["split"] == "heldout")
    for name, n in count.items():
        if n >= 2 and not held.get(name) and not train_only:
            _fail(where, f"category {name!r} has {n} instances and none held out: mark one \"split\": \"heldout\"")
    return data


def read_manifest(path: str | Path) -> dict:
    """Read and validate a manifest file (JSON); one-line errors for a missing file or bad JSON too."""
    path = Path(path)
    if not path.is_file():
        raise ManifestError(f"{path}: no such manifest file")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ManifestError(f"{path}: not valid JSON ({exc.msg}, line {exc.lineno})") from None
    return validate_manifest(data, str(path))


# ------------------------------------------------------------------------------------ loading
def user_folders() -> list[Path]:
    """The built folders HIDESEEK_ASSETS names (os.pathsep between them), in order."""
    return [Path(p) for p in os.environ.get(ASSETS_ENV, "").split(os.pathsep) if p.strip()]


def load_catalogue(*folders: str | Path) -> Catalogue:
    """The catalogue of built assets in `folders`, merged in order; by default the shipped folder
    (tasks/assets/objects) and then those of HIDESEEK_ASSETS. A category named in several folders
    gathers their instances and phrases. An instance id already loaded is replaced by a later
    folder's copy when both are the same manifest entry (category, split, source, model: a full
    build beside the shipped one), and refused otherwise."""
    folders = folders or (OBJECTS_DIR, *user_folders())
    cats: dict[str, dict] = {}
    seen: dict[str, dict] = {}
    for folder in map(Path, folders):
        path = folder / CATALOGUE_FILE
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no built catalogue (run `hideseek assets build`"
                                    f"{'' if folder == OBJECTS_DIR else ' --out ' + str(folder)})")
        data = json.loads(path.read_text())
        validate_manifest(data, str(path))
        if data.get("train_only"):
            new = sorted(set(data["categories"]) - set(cats))
            if new:  # its categories would have no held-out instance
                raise ManifestError(f"{path}: a train_only folder adds train instances to categories loaded before "
                                    f"it; {', '.join(new)} is not among them")
        for name, c in data["categories"].items():
            entry = cats.setdefault(name, {"phrases": [], "instances": {}})
            entry["phrases"] += [p for p in c["phrases"] if p not in entry["phrases"]]
        for rec in data["instances"]:
            key = {k: rec[k] for k in ("category", "split", "source", "model")}
            if rec["id"] in seen and seen[rec["id"]] != key:
                raise ManifestError(f"{path}: instance {rec['id']!r} is already in an earlier folder as another "
                                    f"model ({seen[rec['id']]['source']} {seen[rec['id']]['model']!r}); rename it")
            seen[rec["id"]] = key
            cats[rec["category"]]["instances"][rec["id"]] = Instance(
                id=rec["id"], category=rec["category"], split=rec["split"], source=rec["source"],
                model=rec["model"], mass=float(rec["mass"]), friction=float(rec.get("friction", 0.8)),
                extents=tuple(rec.get("extents", (0.0, 0.0, 0.0))),
                visual=folder / rec["visual"] if rec.get("visual") else None,
                collision=folder / rec["collision"] if rec.get("collision") else None,
                texture=rec.get("texture", "source"), attribution=rec.get("attribution", ""))
    return Catalogue({n: Category(n, tuple(c["phrases"]), tuple(c["instances"].values())) for n, c in cats.items()},
                     Path(folders[0]))
