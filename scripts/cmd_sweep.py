"""`hideseek sweep`: one full sweep of a kitchen with the robot's skills, with a video and a JSON."""
from __future__ import annotations

import argparse
from pathlib import Path


def register(add) -> None:
    p = add(None, "sweep", "visit every receptacle: look closed, open it with the gripper, look inside, close it")
    p.add_argument("--seed", type=int, default=0, help="layout seed (also the episode seed)")
    p.add_argument("--receptacles", default=None, help="comma-separated receptacle ids (default: all)")
    p.add_argument("--video", default=None, help="third-person MP4 with the head view inset")
    p.add_argument("--json", default=None, help="skill results and view list as JSON")
    p.add_argument("--video-every", type=int, default=3, help="record a frame every N control steps")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from policies.evaluation.closed_loop import Recorder
    from policies.robot.skills.robot import CONTROL_MODE, Robot
    from policies.robot.sweep import sweep
    from scripts.common import write_json
    from tasks.make import make_env

    env = make_env(args.seed, control_mode=CONTROL_MODE, render_mode="rgb_array" if args.video else None)
    env.reset(seed=args.seed)
    ids = [r.strip() for r in args.receptacles.split(",")] if args.receptacles else None
    if ids:
        for r in ids:
            env.unwrapped.receptacle(r)  # a clear error for an unknown id
    rec = Recorder(env, every=args.video_every) if args.video else None
    robot = Robot(env, on_step=rec.on_step if rec else None)
    res = sweep(robot, ids, on_stop=lambda n, k, t: print(f"[{k + 1}/{t}] {n}", flush=True), log=print,
                on_view=(lambda v: setattr(rec, "inset", v.view.rgb)) if rec else None)
    if rec:
        rec.write(Path(args.video))
    out = {"layout_seed": args.seed, "order": res.order, "wall_seconds": round(res.wall_seconds, 2),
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
