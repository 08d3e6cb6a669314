"""A household's own objects, taught once: exemplar views of each, stored beside the memory.

An exemplar is an image of one object and its mask: rendered by the project on a neutral surface
(tasks/studio.py) or a user's own photograph with a mask. `ExemplarSet` holds them by label (the
name a query uses for the object: "keys") and keeps them in a folder beside the memory file,
`kitchen0.sqlite` -> `kitchen0.enroll/`, as PNGs and a manifest, so that any backend can read them
and the records can say what was enrolled. Matching them is the backend's job (the pretrained
backend compares them with a view in its backbone's feature space, perception/relevancy/pretrained.py).
Pure numpy/OpenCV.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping

import cv2
import numpy as np

MANIFEST = "manifest.json"
FORMAT = "hideseek-exemplars-v1"
MIN_MASK_PX = 12  # fewer of the object's pixels than this is no exemplar


@dataclass(frozen=True)
class Exemplar:
    """One view of an object: rgb (H, W, 3) uint8 and its mask (H, W) bool."""

    rgb: np.ndarray
    mask: np.ndarray
    source: str = ""  # where it came from: an instance id ("keys_steel") or the user's file

    def __post_init__(self):
        rgb, mask = np.asarray(self.rgb), np.asarray(self.mask)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(f"an exemplar's rgb must be HxWx3 uint8, got {rgb.shape} {rgb.dtype}")
        if mask.shape != rgb.shape[:2]:
            raise ValueError(f"an exemplar's mask is {mask.shape}, its image {rgb.shape[:2]}")
        if int(mask.astype(bool).sum()) < MIN_MASK_PX:
            raise ValueError(f"an exemplar's mask ({self.source or 'unnamed'}) has fewer than {MIN_MASK_PX} pixels")


@dataclass
class ExemplarSet:
    """Exemplars by label, with where each label's came from (`sources`: label -> instance id or
    "user")."""

    views: dict[str, list[Exemplar]] = field(default_factory=dict)

    def add(self, label: str, exemplars: Iterable[Exemplar]) -> None:
        label = label.strip().lower()
        if not label:
            raise ValueError("an enrolled object needs a name")
        self.views.setdefault(label, []).extend(exemplars)

    @property
    def labels(self) -> list[str]:
        return sorted(self.views)

    def __len__(self) -> int:
        return len(self.views)

    def summary(self) -> dict[str, dict]:
        """What was enrolled, for the records: label -> views and sources."""
        return {lab: {"views": len(ex), "sources": sorted({e.source for e in ex})} for lab, ex in sorted(self.views.items())}

    def save(self, folder: str | Path) -> Path:
        """Write the exemplars to `folder` (replacing what it held): label/NN.png, label/NN_mask.png
        and a manifest listing them."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        manifest: dict = {"format": FORMAT, "objects": {}}
        for lab, exs in sorted(self.views.items()):
            d = folder / lab
            d.mkdir(exist_ok=True)
            for old in d.glob("*.png"):
                old.unlink()
            files = []
            for k, e in enumerate(exs):
                cv2.imwrite(str(d / f"{k:02d}.png"), cv2.cvtColor(e.rgb, cv2.COLOR_RGB2BGR))
                cv2.imwrite(str(d / f"{k:02d}_mask.png"), e.mask.astype(np.uint8) * 255)
                files.append({"image": f"{lab}/{k:02d}.png", "mask": f"{lab}/{k:02d}_mask.png", "source": e.source})
            manifest["objects"][lab] = files
        (folder / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n")
        return folder

    @classmethod
    def load(cls, folder: str | Path) -> "ExemplarSet":
        """The exemplars `save` wrote (or a user's folder with the same manifest)."""
        folder = Path(folder)
        path = folder / MANIFEST
        if not path.is_file():
            raise FileNotFoundError(f"no exemplars at {folder} (no {MANIFEST}); make them with `hideseek enroll`")
        data = json.loads(path.read_text())
        if data.get("format") != FORMAT:
            raise ValueError(f"{path}: not an exemplars manifest (format {data.get('format')!r})")
        out = cls()
        for lab, files in data["objects"].items():
            out.add(lab, [Exemplar(read_rgb(folder / f["image"]), read_mask(folder / f["mask"]), f.get("source", ""))
                          for f in files])
        return out

    @classmethod
    def from_images(cls, label: str, pairs: Iterable[tuple[str | Path, str | Path]]) -> "ExemplarSet":
        """A user's own photographs of one object: (image, mask) file pairs; the mask's non-zero
        pixels are the object."""
        out = cls()
        out.add(label, [Exemplar(read_rgb(img), read_mask(mask), str(img)) for img, mask in pairs])
        return out

    def only(self, labels: Iterable[str]) -> "ExemplarSet":
        keep = set(labels)
        return ExemplarSet({k: v for k, v in self.views.items() if k in keep})


def read_rgb(path: str | Path) -> np.ndarray:
    """An image file as (H, W, 3) uint8 RGB (a clear error when it is not one)."""
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise FileNotFoundError(f"cannot read an image at {path}")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def read_mask(path: str | Path) -> np.ndarray:
    """A mask file as (H, W) bool: its non-zero pixels."""
    m = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if m is None:
        raise FileNotFoundError(f"cannot read a mask at {path}")
    return m > 0


def beside(memory: str | Path) -> Path:
    """The exemplars folder that belongs to a memory file: kitchen0.sqlite -> kitchen0.enroll/."""
    memory = Path(memory)
    return memory.with_name(memory.stem + ".enroll")


def as_set(views: Mapping[str, Iterable[Exemplar]]) -> ExemplarSet:
    out = ExemplarSet()
    for lab, exs in views.items():
        out.add(lab, exs)
    return out


__all__ = ["Exemplar", "ExemplarSet", "beside", "read_rgb", "read_mask", "as_set"]
