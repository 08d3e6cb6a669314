"""`hideseek scene`: build one kitchen and write what it looks like, or a contact sheet of several."""
from __future__ import annotations

import argparse
from pathlib import Path


def register(add) -> None:
    p = add(None, "scene", "build a kitchen or a home; write an overview, the head camera's RGB/depth/segmentation, a "
                           "plan and a JSON (a home's: its rooms and doorways) (or, with --sheet, one overview per "
                           "kitchen of --layouts on a contact sheet, a home's beside its plan)")
    from scripts.options import add_kitchen_episode_args, add_layouts_arg, add_scene_arg, add_world_args

    add_scene_arg(p)
    add_kitchen_episode_args(p)
    add_world_args(p)
    p.add_argument("--habit", default=None, help="habit JSON for the placement (default: the built-in habit)")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--out", default="runs/scene", help="output folder")
    p.add_argument("--sheet", default=None, metavar="PNG",
                   help="write a contact sheet of the overviews of --layouts (4 a row, each labelled with its style) here")
    add_layouts_arg(p, None, "the kitchens of --sheet")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import imageio.v2 as imageio

    from scripts.common import say, stage, write_json
    from scripts.options import InputError, habit_from_args, kitchen_and_episode, layouts_from_args, world_from_args

    layout, seed = kitchen_and_episode(args)
    world = world_from_args(args)
    if args.habit:
        habit_from_args(args.habit, layout, args.scene)  # a bad habit file fails here, before the simulator
    if (args.sheet is None) != (args.layouts is None):
        raise InputError("--sheet and --layouts go together: --sheet PNG --layouts 100-115")
    if args.sheet:
        return _sheet(layouts_from_args(args), seed, world, args)
    from tasks.camera import view_from_obs
    from tasks.make import make_env
    from tasks.snapshot import depth_image, plan_image, scene_record, segmentation_image

    out = Path(args.out)
    with stage(f"building {args.scene} layout {layout}, {world.label()} world (the first render compiles shaders)"):
        env = make_env(layout, args.scene, habit=args.habit, camera_width=args.width, camera_height=args.height,
                       render_mode="rgb_array", world=world)
        obs, _ = env.reset(seed=seed)
    out.mkdir(parents=True, exist_ok=True)
    head = view_from_obs(env, obs)
    imageio.imwrite(out / "overview.png", env.unwrapped.render_rgb_array("render_camera")[0].cpu().numpy())
    imageio.imwrite(out / "head_rgb.png", head.rgb)
    imageio.imwrite(out / "head_depth.png", depth_image(head.depth))
    imageio.imwrite(out / "head_segmentation.png", segmentation_image(head.segmentation, head.labels))
    plan_image(env, out / "plan.png")
    record = scene_record(env)
    write_json(record, out / "scene.json")
    env.close()
    if record["style"]:
        say(f"style {record['style']['index']} ({record['style']['split']}): {record['style']['name']}")
    for room in record.get("rooms", []):
        say(f"{room['name']}: {room['area_m2']} m2, doorways to "
            + ", ".join(next(r for r in d["rooms"] if r != room["name"]) for d in room["doorways"]))
    say(f"wrote {out}/overview.png, head_rgb.png, head_depth.png, head_segmentation.png, plan.png, scene.json")
    return 0


def _sheet(layouts: list[int], seed: int, world, args: argparse.Namespace) -> int:
    import imageio.v2 as imageio

    from scripts.common import progress, say
    from tasks.make import make_env
    from tasks.snapshot import contact_sheet, plan_array, scene_label

    frames, labels = [], []
    env = make_env(layouts[0], args.scene, habit=args.habit, camera_width=64, camera_height=48, render_mode="rgb_array",
                   world=world)  # the overview camera is what the sheet shows: the head camera small
    try:
        for lay in progress(layouts, "kitchens" if args.scene == "kitchen" else "homes", unit=args.scene):
            env.reset(seed=seed, options={"layout_seed": lay})
            frame = env.unwrapped.render_rgb_array("render_camera")[0].cpu().numpy()
            if args.scene == "home":  # the overview beside the plan, both as high as the overview
                u = env.unwrapped
                frame = _side_by_side(frame, plan_array(u.layout, u.receptacles, u.floorplan, frame.shape[0]))
            frames.append(frame)
            labels.append(scene_label(env))
    finally:
        env.close()
    path = Path(args.sheet)
    path.parent.mkdir(parents=True, exist_ok=True)
    width = args.width // 2 if args.scene == "kitchen" else args.width
    imageio.imwrite(path, contact_sheet(_same_size(frames), labels, width=width, cols=4 if args.scene == "kitchen" else 2))
    say(f"wrote {path} ({len(frames)} {args.scene}s)")
    return 0


def _side_by_side(a, b):
    """Two RGB images of one height, side by side."""
    import numpy as np

    h = a.shape[0]
    if b.shape[0] != h:
        import cv2

        b = cv2.resize(b, (int(round(b.shape[1] * h / b.shape[0])), h), interpolation=cv2.INTER_AREA)
    return np.concatenate([a[..., :3], b[..., :3]], axis=1)


def _same_size(frames):
    """The frames padded with white to the widest (a home's plan is as wide as the home)."""
    import numpy as np

    w = max(f.shape[1] for f in frames)
    return [np.pad(f, ((0, 0), (0, w - f.shape[1]), (0, 0)), constant_values=255) for f in frames]
