"""Training views for the learned relevancy model: head-camera-like RGB-D views of many kitchens.

Each scene is one layout seed with a random habit (every object in one of two random receptacles
it fits), receptacles in random open states, and views from random free-floor base poses, torso
heights and head directions aimed at an object, a receptacle or somewhere near the kitchen. This is
data generation, not the agent: joints and the robot are staged (`tasks.staging`) and each view is
`tasks.camera.capture_view`'s. The file is of the one views schema, documented in
policies/datasets/schema.py (and docs/datasets.md).
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Iterator

import numpy as np

from policies.datasets.schema import ViewSample
from tasks.world import CLASSIC, World, distractor_category

FURNITURE = ("cabinet", "drawer", "fridge", "countertop", "shelf", "table", "floor", "wall", "robot")
TRAIN_FIRST_SEED = 1000  # training kitchens start here; evaluation uses 0.. (disjoint)


def clutter_classes() -> list[str]:
    """The new world's distractor categories (tasks.world.clutter_categories), labelled by category
    (the classic world has none of them)."""
    from tasks.world import clutter_categories

    return clutter_categories()


def class_names() -> list[str]:
    """The label classes of a views file: "other", the 13 objects, the catalogue's other categories,
    then furniture kinds (the same list in both worlds, so that their views train together)."""
    from tasks.objects import OBJECT_NAMES

    return ["other", *OBJECT_NAMES, *clutter_classes(), *FURNITURE]



def furniture_class(name: str) -> str | None:
    """Which furniture kind a segmentation entity name belongs to (None: not furniture). A home's
    names carry their room (tasks/home.py): the kitchen's are the kitchen's own names after
    "kitchen_", the other rooms' are their pieces'."""
    from tasks.home import room_of

    n = name.lower()
    room = room_of(n)
    if room is not None:
        n = n[len(room) + 1:]
        if room != "kitchen":
            return _room_piece_class(room, n)
    if re.match(r"cabinet_\d+_(body|door_link)", n):
        return "cabinet"
    if re.match(r"drawers?_\d+_(body|link)", n):
        return "drawer"
    if n.startswith("fridge"):
        return "fridge"
    for k in ("countertop", "shelf", "table", "floor"):
        if n.startswith(k):
            return k
    if re.fullmatch(r"walls?(?:_.*)?", n):  # not "wallet"
        return "wall"
    return None


def _room_piece_class(room: str, n: str) -> str | None:
    """The furniture kind of a piece's entity in a home's room other than the kitchen (`n` without
    the room): drawers and their bodies are drawers, doors and cabinet bodies cabinets, a unit's top
    what tasks.home describes it as (a table, the vanity's a countertop), a surface piece its body
    when that is a kind the labels have (a table, a shelf; a sofa or a bed is none)."""
    from tasks.home import FURNITURE as PIECES, TOP_LIKE

    if re.fullmatch(r".+_drawer_\d+_link", n):
        return "drawer"
    if m := re.fullmatch(r"(.+?)_top_\d+", n):
        like = TOP_LIKE.get(m[1], "table")
        return like if like in FURNITURE else None
    pieces = PIECES.get(room, ())
    if m := re.fullmatch(r"(.+?)(?:_\d+)?_(?:body|door_link)", n):
        unit = next((p.unit for p in pieces if p.name == m[1] and p.unit), "")
        return {"cabinet": "cabinet", "drawers": "drawer"}.get(unit)
    if m := re.fullmatch(r"(.+?)_\d+", n):
        body = next((p.surface for p in pieces if p.name == m[1] and p.surface), "")
        return body if body in FURNITURE else None
    return None


def label_lut(seg_labels: dict[int, str], names: list[str], robot_ids: set[int] = frozenset()) -> np.ndarray:
    """Segmentation id -> class index lookup table (uint8)."""
    index = {n: i for i, n in enumerate(names)}
    lut = np.zeros(max(seg_labels, default=0) + 2, dtype=np.uint8)
    for sid, lab in seg_labels.items():
        if lab in index:
            lut[sid] = index[lab]
        elif (cat := distractor_category(lab)) in index:
            lut[sid] = index[cat]
        elif (f := furniture_class(lab)) is not None:
            lut[sid] = index[f]
        elif sid in robot_ids:
            lut[sid] = index["robot"]
    return lut


def scene_lut(env, names: list[str]) -> np.ndarray:
    """`label_lut` of the current kitchen, the robot's links labelled "robot"."""
    from tasks.robot_model import robot_segmentation_ids

    return label_lut(env.unwrapped.segmentation_labels(), names, robot_segmentation_ids(env))


def sample_of(view, lut: np.ndarray, env, **row) -> ViewSample:
    """A `perception.View` just captured as a row of the views schema: class labels from `lut`,
    joints and ground truth read from `env` now; `row` gives layout_seed and any other fields."""
    u = env.unwrapped
    return ViewSample(rgb=view.rgb, depth=view.depth, label=lut[np.clip(view.segmentation, 0, len(lut) - 1)],
                      segmentation=view.segmentation, K=view.K.astype(np.float32),
                      world_from_camera=view.world_from_camera.astype(np.float32), labels=view.labels,
                      joints=u.joint_positions(), ground_truth=u.ground_truth(), **row)


def random_habit(receptacles, rng: np.random.Generator, shapes: dict | None = None) -> dict:
    """A habit dict: each object in one or two random receptacles it fits (of its shape in `shapes`, a
    new world's instances, else the classic object's), spread widely."""
    from tasks.habits import fits, shape_of
    from tasks.objects import OBJECT_NAMES

    objects = {}
    for name in OBJECT_NAMES:
        ok = [r for r in receptacles if fits(shape_of(name, shapes), r)]
        pick = rng.choice(len(ok), size=min(len(ok), int(rng.integers(1, 3))), replace=False)
        objects[name] = [{"receptacle": ok[i].id, "weight": float(rng.uniform(0.3, 1.0)),
                          "mean": [0.0, 0.0, 0.0], "std": 0.25} for i in pick]
    return {"objects": objects}


def _yaw_to(xy_from, xy_to) -> float:
    d = np.asarray(xy_to, float) - np.asarray(xy_from, float)
    return float(np.arctan2(d[1], d[0]))


def scene_views(env, layout_seed: int, views: int, rng: np.random.Generator, names: list[str],
                p_open: float = 0.6) -> Iterator[ViewSample]:
    """Rebuild the kitchen (or home: the env's scene) for `layout_seed` with a random habit and yield
    `views` views of it."""
    from policies.robot.sweep import HIGH_TORSO
    from tasks.camera import capture_view
    from tasks.habits import PlacementError
    from tasks.scenes import scene_receptacles
    from tasks.staging import aim_head, set_joints
    from tasks.world import kitchen_things

    u = env.unwrapped
    receptacles = scene_receptacles(u.SCENE, layout_seed)  # the layout's, before it is built
    shapes = kitchen_things(layout_seed, u.object_names, receptacles, u.world).shapes
    for attempt in range(5):
        try:  # layout and random habit in one reset: the default habit may not fit a cramped layout
            episode = int(rng.integers(1 << 30))
            env.reset(seed=episode, options={"layout_seed": layout_seed,
                                             "habit": random_habit(receptacles, rng, shapes)})
            break
        except PlacementError:
            continue
    else:
        raise PlacementError(f"layout {layout_seed}: no random habit could be placed in 5 tries")
    joints = {}
    for r in u.receptacles:
        if r.joint and r.joint not in joints:
            lo, hi = r.joint_range
            joints[r.joint] = float(rng.uniform(0.3 * hi, hi)) if rng.random() < p_open else 0.0
    set_joints(env, joints)
    lut = scene_lut(env, names)
    gt = u.ground_truth()
    centres = [r.box_at(r.joint_in(joints)).center for r in u.receptacles]
    for _ in range(views):
        kind = rng.random()
        if kind < 0.75:
            target = np.asarray(gt[names[1 + int(rng.integers(len(gt)))]]["position"], float)
        elif kind < 0.93:
            target = np.asarray(centres[int(rng.integers(len(centres)))], float)
        else:
            target = np.asarray(centres[int(rng.integers(len(centres)))], float) + [0, 0, rng.uniform(-0.6, 0.6)]
        target = target + rng.normal(0, 0.1, 3)
        for _ in range(50):  # a free spot 0.8-2.2 m from the target
            xy = u.floorplan.sample_free(rng)
            if 0.8 <= np.hypot(*(xy - target[:2])) <= 2.2:
                break
        yaw = _yaw_to(xy, target[:2]) + float(rng.uniform(-0.5, 0.5))
        aim_head(env, float(xy[0]), float(xy[1]), yaw, target, torso=float(rng.uniform(0.0, HIGH_TORSO)))
        yield sample_of(capture_view(env), lut, env, layout_seed=layout_seed)


class ViewsWorker:
    """Renders the views of one kitchen (or home: `scene`) a task, keeping its environment between
    them (the `hideseek dataset views` work, in process or as a Ray actor). A layout's random draws
    come from (seed, layout seed) alone, so a file is the same for any number of workers."""

    def __init__(self, width: int, height: int, seed: int, views_per_scene: int, world: dict | None = None,
                 scene: str = "kitchen") -> None:
        self.width, self.height, self.seed, self.views = width, height, seed, views_per_scene
        self.world, self.scene_kind = world, scene  # not `scene`: that is the task method
        self.env = None

    def scene(self, layout_seed: int) -> dict:
        from tasks.habits import PlacementError
        from tasks.make import make_env

        if self.env is None:
            self.env = make_env(layout_seed, self.scene_kind, camera_width=self.width, camera_height=self.height,
                                obs_mode="rgb+depth+segmentation", world=self.world)
        rng = np.random.default_rng([self.seed, layout_seed])
        try:
            return {"layout_seed": layout_seed, "samples": list(scene_views(self.env, layout_seed, self.views, rng,
                                                                            class_names()))}
        except PlacementError as e:  # one cramped layout must not end a long run
            return {"layout_seed": layout_seed, "skipped": str(e)}


def output_paths(out: str | Path) -> tuple[Path, Path]:
    """The views file a run writes (`out` itself when it names an .h5 file, else `out/views.h5`) and
    the parts folder beside it where finished kitchens wait until all are done."""
    out = Path(out)
    path = out if out.suffix in (".h5", ".hdf5") else out / "views.h5"
    return path, path.with_name(path.name + ".parts")


def run_config(scenes: int, views_per_scene: int, first_seed: int, width: int, height: int, seed: int,
               world: World = CLASSIC, scene: str = "kitchen") -> dict:
    """The settings a cut-short run must share to be resumed (`schema.check_parts`); the classic
    world's runs have no "world" key and a kitchen's no "scene" key, as before they existed."""
    cfg = {"scenes": scenes, "views": views_per_scene, "first_seed": first_seed, "width": width,
           "height": height, "seed": seed, **({"scene": scene} if scene != "kitchen" else {})}
    if world.classic:
        return cfg
    from tasks.catalogue import user_folders

    extra = [str(f.resolve()) for f in user_folders()]  # HIDESEEK_ASSETS: more instances (e.g. `assets random`)
    return {**cfg, "world": world.to_dict(), **({"asset_folders": extra} if extra else {})}


def generate(out: str | Path, scenes: int, views_per_scene: int = 20, first_seed: int = TRAIN_FIRST_SEED,
             width: int = 320, height: int = 240, seed: int = 0, progress: bool = True, workers: int = 1,
             address: str | None = None, world: World = CLASSIC, scene: str = "kitchen") -> Path:
    """Write `scenes` x `views_per_scene` views of layouts first_seed.. of `world` to `out` (a folder or
    .h5 path; the file's `world` attribute names it), in kitchens or homes (`scene`: the file's
    `scene` attribute, a home's only).

    Each layout is one task of the benchmark's executor (`workers`, `address`: see
    policies/evaluation/runner.py); finished kitchens are kept in `<file>.parts/` until all are
    done, so the same command resumes a run cut short."""
    import shutil

    from tqdm import tqdm

    from policies.datasets.schema import merge_views, start_parts, write_views
    from policies.evaluation.runner import make_executor
    from tasks.objects import OBJECT_NAMES

    path, parts = output_paths(out)
    cfg = run_config(scenes, views_per_scene, first_seed, width, height, seed, world, scene)
    start_parts(parts, cfg)
    names, seeds = class_names(), list(range(first_seed, first_seed + scenes))
    done = lambda s: (parts / f"{s}.h5").exists() or (parts / f"{s}.skipped").exists()  # noqa: E731
    todo = [s for s in seeds if not done(s)]
    bar = tqdm(total=len(seeds), initial=len(seeds) - len(todo), desc=f"{scene}s", unit=scene, disable=not progress)
    if todo:
        ex = make_executor(ViewsWorker, (width, height, seed, views_per_scene, world.to_dict(), scene), workers, address)
        try:
            for _, res in ex.run(("scene", (s,)) for s in todo):
                s = res["layout_seed"]
                if "skipped" in res:
                    (parts / f"{s}.skipped").write_text(res["skipped"])
                    bar.write(f"skipped: {res['skipped']}")
                else:
                    write_views(parts / f"{s}.tmp.h5", res["samples"], width, height, names, OBJECT_NAMES, "part")
                    (parts / f"{s}.tmp.h5").rename(parts / f"{s}.h5")  # a part is there whole or not at all
                bar.update(1)
        finally:
            ex.close()
    bar.close()
    skipped = [s for s in seeds if (parts / f"{s}.skipped").exists()]
    merge_views([parts / f"{s}.h5" for s in seeds if s not in skipped], path, width, height, names, OBJECT_NAMES,
                "hideseek dataset views", layout_seeds=[s for s in seeds if s not in skipped],
                skipped_layout_seeds=skipped, world=world.to_dict(),
                **{k: cfg[k] for k in ("asset_folders", "scene") if k in cfg})
    shutil.rmtree(parts)
    return path
