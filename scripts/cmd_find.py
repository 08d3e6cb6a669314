"""`hideseek find`: one closed-loop search episode with the robot's own skills."""
from __future__ import annotations

import argparse


def register(add) -> None:
    p = add(None, "find", "one search episode: belief from memory, open the predicted receptacles with the gripper "
                          "until the object is seen inside; JSON result, optional MP4")
    from policies.robot.search import POLICY_NAMES

    p.add_argument("query", nargs="?", default=None, metavar="QUERY",
                   help='what to find: "keys", "find the apple", "apple in fridge" (or give --query)')
    p.add_argument("--query", dest="query_flag", default=None, metavar="QUERY",
                   help="what to find, as the other commands take it (the same as the positional QUERY)")
    p.add_argument("--memory", default=None, help="memory file (SQLite) from `hideseek explore`; omit to search by the prior")
    p.add_argument("--policy", default="bayes", metavar="POLICY[@MEMORY]",
                   help=f"search policy: {', '.join(POLICY_NAMES)}, or your own as module:Class (docs/plugins.md); "
                        "@forget searches with the forgetting memory "
                        "(memory.recall.DEFAULT_HALF_LIFE), @DAYS with that half-life, @static (the default) "
                        "with every sighting forever, as in suites (default %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="episode seed: the placement drawn from the habit")
    p.add_argument("--place", action="append", default=[], metavar="OBJECT=RECEPTACLE",
                   help="put an object in a receptacle instead of drawing it from the habit; repeatable")
    p.add_argument("--video", default=None, help="write an MP4 of the follow camera here")
    p.add_argument("--video-every", type=int, default=4, help="a video frame every N control steps (default 4)")
    p.add_argument("--json", default=None, help="write the result here (default: print it on stdout)")
    from scripts.options import add_enroll_arg, add_kitchen_args, add_prior_arg, add_scene_arg

    add_prior_arg(p)
    add_kitchen_args(p)
    add_scene_arg(p)
    add_enroll_arg(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from perception import parse_query
    from policies.evaluation.suite import policy_half_life, split_policy
    from policies.robot.search import check_policy_names
    from scripts.common import say, stage, write_json
    from scripts.options import (InputError, backend_from_args, check_at_least, check_enroll, check_memory,
                                 check_placement, check_query, checking, habit_from_args, parse_pairs, world_from_args)

    check_at_least(args.video_every, "--video-every")
    if (args.query is None) == (args.query_flag is None):
        raise InputError("give the query once: `hideseek find keys` or `hideseek find --query keys`")
    text = args.query if args.query is not None else args.query_flag
    scene = args.scene
    check_query(text, args.layout_seed, scene)
    query = str(parse_query(text))  # "find the keys" -> "keys"
    with checking("--policy"):
        policy = check_policy_names([split_policy(args.policy)[0]])[0]
        half_life = policy_half_life(args.policy)[1]
    habit = habit_from_args(args.habit, args.layout_seed, scene)
    check_memory(args.memory, args.layout_seed, scene=scene)
    placement = parse_pairs(args.place, "--place")
    check_placement(placement, args.layout_seed, scene=scene)
    backend = backend_from_args(args)
    world = world_from_args(args)
    check_enroll(args.enroll, world, args.relevancy, backend)
    warn_unseeable(placement, args.layout_seed, world, scene)

    from policies.evaluation.closed_loop import make_kitchen, run_episode
    from policies.robot.agent import AgentConfig

    enrolled = {}
    if args.enroll:
        from policies.robot.enrollment import enroll_backend, exemplars_for

        with stage(f"enrolling the {scene}'s objects ({args.enroll} views each)"):
            enrolled = enroll_backend(backend, exemplars_for(args.layout_seed, world, args.enroll, args.memory))
    with stage(f"building {scene} layout {args.layout_seed}"):
        env = make_kitchen(args.layout_seed, args.width, args.height, world, scene=scene)
    try:
        result = run_episode(env, args.memory, policy, query, args.seed, args.layout_seed, habit, backend,
                             video=args.video, video_every=args.video_every, placement=placement, log=say,
                             config=AgentConfig(prior=args.prior, half_life=half_life))
    except KeyboardInterrupt:  # run_episode wrote the video so far
        from scripts.common import write_partial

        write_partial({"query": query, "policy": args.policy, "seed": args.seed, "layout_seed": args.layout_seed,
                       "found": False, "video": args.video}, args.json)
        raise
    finally:
        env.close()
    # the policy as asked (bayes@forget), and the memory's half-life it stands for (None: static)
    result = {**result, "policy": args.policy, "half_life": half_life, "enrolled": enrolled}
    write_json(result, args.json)
    from policies.evaluation.report import report_beside

    report_beside(args.json or args.video, result)
    return 0 if result["found"] else 1


def warn_unseeable(placement: dict, layout_seed: int, world, scene: str = "kitchen") -> list:
    """Before the search: a --place that puts an object where the visibility model (tasks.visibility)
    says the head camera cannot, or may not, see it is named with why (a search there may end
    "not found" with the object in the place searched). Returns what it warned of."""
    if not placement:
        return []
    from scripts.common import warn
    from tasks.habit_check import unseeable_placement
    from tasks.objects import OBJECT_NAMES
    from tasks.scenes import scene_receptacles
    from tasks.world import kitchen_things

    recs = scene_receptacles(scene, layout_seed)
    shapes = kitchen_things(layout_seed, OBJECT_NAMES, recs, world).shapes  # the world's instances, as the env draws them
    found = unseeable_placement(placement, recs, shapes)
    for u in found:
        warn(f"--place {u.object}={u.receptacle}: {u.message()}; the search may not find it there")
    return found
