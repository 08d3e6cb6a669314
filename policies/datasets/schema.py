"""The one HDF5 schema of view datasets (`views.h5`), its writer and its reader.

Both `hideseek dataset views` (staged training views of many kitchens, policies/datasets/views.py)
and `hideseek dataset episodes` (views taken by the robot's skills during sweeps, with ManiSkill's
trajectory, policies/datasets/episodes.py) write it through `ViewsWriter`; the relevancy training
(perception/relevancy/train.py) reads `rgb` and `label` of either. Only numpy and h5py here.

Schema "hideseek-views-v2" (attribute `schema`; N views of H x W pixels, one row per view):
    rgb               (N, H, W, 3) uint8
    depth             (N, H, W) float32   metres, 0 = invalid
    label             (N, H, W) uint8     class index per pixel into attrs["class_names"]; 0 = "other"
    segmentation      (N, H, W) int32     simulator id per pixel; names in attrs["segmentation_labels"]
    K                 (N, 3, 3) float32   OpenCV intrinsics
    world_from_camera (N, 4, 4) float32   OpenCV camera to world
    layout_seed       (N,) int32          the kitchen of the view
    episode           (N,) int32          episode index, traj_<episode> in trajectory.h5; -1: no episode
    trajectory_step   (N,) int32          env steps since that episode's reset when the view was taken:
                                          env_states[trajectory_step] of the trajectory (0..elapsed_steps);
                                          -1: no episode
    joints            (N,) JSON string    every receptacle joint's position at the view, by joint name
    ground_truth      (N,) JSON string    per object at the view: position, quaternion (wxyz), receptacle
    metadata          (N,) JSON string    the producer's notes on the view (episodes: seed, receptacle,
                                          opened, joint_position, sim_time; views: {})
attrs: schema, source (the command that wrote it), class_names (JSON list: "other", the 13 objects,
       the catalogue's other categories (the new world's distractors), then furniture kinds), object_names (JSON), width, height, segmentation_labels (JSON
       {layout_seed: {id: name}}: segmentation ids differ between kitchens), and the producer's own
       (views: layout_seeds, skipped_layout_seeds; episodes: layout_seed, habit, episodes, trajectory; both:
       scene "home" where the views are of homes).
Images are stored one chunk per view, gzip level 4 with shuffle (about 60 kB a 320x240 view).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np

from memory.jsonfiles import dumps
from perception.views_file import SCHEMA, check_schema, open_views

IMAGES = {"rgb": np.uint8, "depth": np.float32, "label": np.uint8, "segmentation": np.int32}
ARRAYS = {"K": (3, 3), "world_from_camera": (4, 4)}
INTS = ("layout_seed", "episode", "trajectory_step")
JSONS = ("joints", "ground_truth", "metadata")


@dataclass
class ViewSample:
    """One row of the schema; `labels` (segmentation id -> name) is stored once per layout seed."""

    rgb: np.ndarray
    depth: np.ndarray
    label: np.ndarray
    segmentation: np.ndarray
    K: np.ndarray
    world_from_camera: np.ndarray
    layout_seed: int
    labels: dict[int, str] = field(default_factory=dict)
    joints: dict[str, float] = field(default_factory=dict)
    ground_truth: dict = field(default_factory=dict)
    metadata: dict = field(default_factory=dict)
    episode: int = -1
    trajectory_step: int = -1


class ViewsWriter:
    """Appends `ViewSample`s to a new views.h5 of SCHEMA (each dataset grows by one row per view);
    `close(**attrs)` adds the segmentation labels and the producer's attributes."""

    def __init__(self, path: str | Path, width: int, height: int, class_names: list[str],
                 object_names: list[str], source: str) -> None:
        import h5py

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.width, self.height = width, height
        self.file = h5py.File(self.path, "w")
        self.file.attrs.update(schema=SCHEMA, source=source, class_names=json.dumps(class_names),
                               object_names=json.dumps(list(object_names)), width=width, height=height)
        self.labels: dict[str, dict[str, str]] = {}
        self.n = 0
        self.d: dict = {}
        for name, dtype in IMAGES.items():
            shape = (height, width, 3) if name == "rgb" else (height, width)
            self.d[name] = self._create(name, shape, dtype, chunks=(1, *shape), compression="gzip",
                                        compression_opts=4, shuffle=True)
        for name, shape in ARRAYS.items():
            self.d[name] = self._create(name, shape, np.float32)
        for name in INTS:
            self.d[name] = self._create(name, (), np.int32)
        for name in JSONS:
            self.d[name] = self._create(name, (), h5py.string_dtype())

    def _create(self, name: str, shape: tuple, dtype, **kw):
        return self.file.create_dataset(name, (0, *shape), dtype, maxshape=(None, *shape), **kw)

    def __len__(self) -> int:
        return self.n

    def __enter__(self) -> ViewsWriter:
        return self

    def __exit__(self, *exc) -> None:
        if self.file:
            self.close()

    def append(self, s: ViewSample) -> None:
        if s.rgb.shape != (self.height, self.width, 3):
            raise ValueError(f"{self.path}: a view of {s.rgb.shape[1]}x{s.rgb.shape[0]} in a file of "
                             f"{self.width}x{self.height}")
        i = self.n
        for d in self.d.values():
            d.resize(i + 1, axis=0)
        for name in (*IMAGES, *ARRAYS, *INTS):
            self.d[name][i] = getattr(s, name)
        for name in JSONS:
            self.d[name][i] = dumps(getattr(s, name), indent=None)
        self.labels.setdefault(str(s.layout_seed), {str(k): v for k, v in s.labels.items()})
        self.n += 1

    def close(self, **attrs) -> None:
        """Write the segmentation labels and `attrs` (JSON-encoded unless str or number), close the file."""
        self.file.attrs["segmentation_labels"] = json.dumps(self.labels)
        for k, v in attrs.items():
            self.file.attrs[k] = v if isinstance(v, (str, int, float)) else dumps(v, indent=None)
        self.file.close()
        self.file = None


def write_views(path: str | Path, samples: list[ViewSample], width: int, height: int, class_names: list[str],
                object_names: list[str], source: str, **attrs) -> Path:
    """One views.h5 of `samples` (a part of a dataset, or a whole one)."""
    with ViewsWriter(path, width, height, class_names, object_names, source) as w:
        for v in samples:
            w.append(v)
        w.close(**attrs)
    return Path(path)


def merge_views(parts: list[Path], path: str | Path, width: int, height: int, class_names: list[str],
                object_names: list[str], source: str, renumber_episodes: bool = False, **attrs) -> int:
    """Concatenate views.h5 parts, in the order given, into one file; with `renumber_episodes`,
    part k's views get episode k (the merged trajectory's traj_<k>). Returns the number of views."""
    with ViewsWriter(path, width, height, class_names, object_names, source) as w:
        for k, part in enumerate(parts):
            for v in iter_views(part):
                if renumber_episodes:
                    v.episode = k
                w.append(v)
        n = len(w)
        w.close(**attrs)
    return n


def iter_views(path: str | Path) -> Iterator[ViewSample]:
    """The views of a views.h5 of SCHEMA, one `ViewSample` at a time (labels from its layout's)."""
    with open_views(path) as f:
        labels = {seed: {int(k): v for k, v in lab.items()}
                  for seed, lab in json.loads(f.attrs["segmentation_labels"]).items()}
        for i in range(len(f["rgb"])):
            row = {name: f[name][i] for name in (*IMAGES, *ARRAYS)}
            row.update({name: int(f[name][i]) for name in INTS})
            row.update({name: json.loads(f[name][i]) for name in JSONS})
            yield ViewSample(**row, labels=labels.get(str(row["layout_seed"]), {}))


def check_parts(parts: Path, config: dict) -> None:
    """A ValueError if the parts folder of a cut-short run holds one made with other settings than
    `config` (reads only; a new folder passes): a command checks this before it starts."""
    cfg = Path(parts) / "config.json"
    if cfg.exists() and json.loads(cfg.read_text()) != config:
        raise ValueError(f"{parts} holds a cut-short run with other settings; remove it or use the same flags")


def start_parts(parts: Path, config: dict) -> None:
    """Create (or resume) the parts folder of a run made with `config`; see `check_parts`."""
    check_parts(parts, config)
    Path(parts).mkdir(parents=True, exist_ok=True)
    (Path(parts) / "config.json").write_text(json.dumps(config))

