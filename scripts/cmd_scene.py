"""`hideseek scene`: build one kitchen and write what it looks like."""
from __future__ import annotations

import argparse
from pathlib import Path


def register(add) -> None:
    p = add(None, "scene", "build a kitchen; write an overview, the head camera's RGB/depth/segmentation, a plan and a JSON")
    from scripts.options import add_kitchen_episode_args

    add_kitchen_episode_args(p)
    p.add_argument("--habit", default=None, help="habit JSON for the placement (default: the built-in habit)")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--out", default="runs/scene", help="output folder")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import imageio.v2 as imageio

    from scripts.common import say, stage, write_json
    from scripts.options import habit_from_args, kitchen_and_episode

    layout, seed = kitchen_and_episode(args)
    if args.habit:
        habit_from_args(args.habit, layout)  # a bad habit file fails here, before the simulator
    from tasks.camera import view_from_obs
    from tasks.make import make_env
    from tasks.snapshot import depth_image, plan_image, scene_record, segmentation_image

    out = Path(args.out)
    with stage(f"building kitchen layout {layout} (the first render compiles shaders)"):
        env = make_env(layout, habit=args.habit, camera_width=args.width, camera_height=args.height,
                       render_mode="rgb_array")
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
    say(f"wrote {out}/overview.png, head_rgb.png, head_depth.png, head_segmentation.png, plan.png, scene.json")
    return 0
