"""`hideseek sweep`: one full sweep of a kitchen with the robot's skills, with a video and a JSON."""
from __future__ import annotations

import argparse
from pathlib import Path


def register(add) -> None:
    p = add(None, "sweep", "visit every receptacle: look closed, open it with the gripper, look inside, close it")
    from scripts.options import add_kitchen_episode_args, add_scene_arg

    add_kitchen_episode_args(p)
    add_scene_arg(p)
    p.add_argument("--receptacles", default=None, help="comma-separated receptacle ids (default: all)")
    p.add_argument("--video", default=None, help="third-person MP4 with the head view inset")
    p.add_argument("--json", default=None, help="skill results and view list as JSON (default: print it on stdout)")
    p.add_argument("--video-every", type=int, default=3, help="record a frame every N control steps")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from scripts.common import progress, say, stage, write_json
    from scripts.options import check_at_least, kitchen_and_episode, receptacles_from_args

    layout, seed = kitchen_and_episode(args)
    check_at_least(args.video_every, "--video-every")
    scene = args.scene
    ids = receptacles_from_args(args.receptacles, layout, scene=scene)  # from the layout, before the simulator

    from policies.evaluation.video import Recorder
    from policies.robot.skills.robot import CONTROL_MODE, Robot
    from policies.robot.sweep import sweep
    from tasks.make import make_env

    kw = {}
    if scene == "home":  # a sweep of every room runs past a search's horizon (truncation only flags it)
        from tasks.home_env import HOME_SWEEP_EPISODE_STEPS

        kw["max_episode_steps"] = HOME_SWEEP_EPISODE_STEPS
    with stage(f"building {scene} layout {layout}"):
        env = make_env(layout, scene, control_mode=CONTROL_MODE, render_mode="rgb_array" if args.video else None, **kw)
        env.reset(seed=seed)
    rec = Recorder(env, every=args.video_every) if args.video else None
    robot = Robot(env, on_step=rec.on_step if rec else None)
    with progress(None, "receptacles", total=len(ids) if ids else None, unit="stop") as bar:
        def on_stop(name, k, total):
            bar.total = total
            bar.n = k
            bar.set_postfix_str(name)
            bar.refresh()

        res = sweep(robot, ids, on_stop=on_stop, log=say,
                    on_view=(lambda v: setattr(rec, "inset", v.view.rgb)) if rec else None)
        bar.n = bar.total or bar.n
        bar.refresh()
    if rec:
        rec.write(Path(args.video))
    out = {"layout_seed": layout, "seed": seed, **({"scene": scene} if scene != "kitchen" else {}),
           "order": res.order, "wall_seconds": round(res.wall_seconds, 2),
           "sim_seconds": round(res.sim_seconds, 2), "skills": [s.to_json() for s in res.skills],
           "views": [{"receptacle": v.receptacle, "opened": v.opened, "joint_position": v.joint_position,
                      "sim_time": round(v.sim_time, 2)} for v in res.views],
           "open_success_rate": _rate(res.skills, "open"), "close_success_rate": _rate(res.skills, "close")}
    write_json(out, args.json)
    env.close()
    return 0


def _rate(skills, name):
    s = [r.success for r in skills if r.skill == name]
    return sum(s) / len(s) if s else None
