"""`hideseek find`: one closed-loop search episode with the robot's own skills."""
from __future__ import annotations

import argparse


def add_kitchen_args(p: argparse.ArgumentParser) -> None:
    """Flags every closed-loop command shares: the kitchen, the habit, perception."""
    from perception.relevancy import DEFAULT_BACKEND
    from scripts.common import add_relevancy_args

    p.add_argument("--layout-seed", type=int, default=0, help="the kitchen: one layout seed (default 0)")
    p.add_argument("--habit", default=None, help="habit JSON (tasks/habits.py); default: the four-drawer "
                                                 "habit for keys plus the default habit for the rest")
    add_relevancy_args(p, DEFAULT_BACKEND)  # learned; groundtruth is the oracle reference
    p.add_argument("--width", type=int, default=320, help="head camera width (default 320)")
    p.add_argument("--height", type=int, default=240, help="head camera height (default 240)")


def add_prior_arg(p: argparse.ArgumentParser, default: str | None = "uniform") -> None:
    """--prior: what the search starts from before the memory has evidence of the object."""
    from perception.text import PRIORS

    p.add_argument("--prior", default=default, choices=PRIORS,
                   help="uniform (default) or semantic: a belief from the object's name alone (MiniLM against "
                        "a description of each receptacle kind), mixed with the memory by its evidence")


def habit_from_args(path: str | None, layout_seeds: int | list[int] | None = None):
    """The habit a command runs with: a file, or the default habit with keys in four drawers.
    With `layout_seeds`, a habit file is checked against those kitchens before any simulator
    starts: every receptacle it names exists there and can hold its object."""
    from policies.evaluation.closed_loop import DRAWER_HABIT
    from tasks.habits import DEFAULT_HABIT, Habit

    if path is not None:
        h = Habit.load(path)
        if layout_seeds is not None:
            check_habit_layouts(h, path, [layout_seeds] if isinstance(layout_seeds, int) else layout_seeds)
        return h
    h = Habit(dict(DEFAULT_HABIT.clusters))
    h.clusters.update(Habit.from_dict(DRAWER_HABIT).clusters)
    return h


def check_habit_layouts(habit, path: str, layout_seeds: list[int]) -> None:
    """A habit file that names a receptacle a kitchen lacks (or one too small for its object) is a
    ValueError naming the file and the layout: from the layouts alone, no simulator."""
    from tasks.habits import effective_law
    from tasks.layout import generate_layout
    from tasks.receptacles import layout_receptacles

    for seed in layout_seeds:
        try:
            effective_law(habit, layout_receptacles(generate_layout(seed)))
        except ValueError as e:
            raise ValueError(f"habit file {path}, kitchen layout {seed}: {e}") from None


def backend_from_args(args: argparse.Namespace):
    from perception.relevancy import backend_from_options
    from scripts.common import check_relevancy

    check_relevancy(args.relevancy)
    return backend_from_options(args.relevancy, args.noise, seed=getattr(args, "seed", 0) or 0)


def check_query(text: str, layout_seed: int | None = None) -> str:
    """The query's target must be a kitchen object and its reference a receptacle of the layout."""
    from perception import parse_query
    from perception.query import receptacles_for
    from policies.robot.agent import check_target

    q = parse_query(text)
    check_target(q)
    if q.reference and layout_seed is not None:
        from tasks.layout import generate_layout
        from tasks.receptacles import layout_receptacles

        receptacles_for(q.reference, [r.id for r in layout_receptacles(generate_layout(layout_seed))])
    return q.target


def check_placement(placement: dict, layout_seed: int, flag: str = "--place") -> None:
    """--place OBJECT=RECEPTACLE: a known object, and a receptacle of this kitchen (from the layout)."""
    if not placement:
        return
    from tasks.layout import generate_layout
    from tasks.objects import OBJECT_NAMES
    from tasks.receptacles import check_ids, layout_receptacles

    bad = [o for o in placement if o not in OBJECT_NAMES]
    if bad:
        raise ValueError(f"{flag}: unknown object {bad[0]!r}; the objects are {', '.join(OBJECT_NAMES)}")
    check_ids(placement.values(), layout_receptacles(generate_layout(layout_seed)), flag)


def check_memory(path: str | None, layout_seed: int, must_exist: bool = True) -> None:
    """Refuse a missing, corrupt or foreign memory before the simulator starts (minutes saved)."""
    from pathlib import Path

    if path is None or (not must_exist and not Path(path).exists()):
        return  # nothing to check, and nothing is created before the command can run
    from memory.store import check_file
    from policies.evaluation.closed_loop import open_memory

    if Path(path).is_file():
        try:
            check_file(path)  # PRAGMA quick_check: a damaged page fails here, not mid-episode
        except ValueError as e:
            raise ValueError(f"--memory: {e}") from None
    open_memory(path, layout_seed, create=False).close()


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
                   help=f"search policy: {', '.join(POLICY_NAMES)}; @forget searches with the forgetting memory "
                        "(memory.recall.DEFAULT_HALF_LIFE), @DAYS with that half-life, @static (the default) "
                        "with every sighting forever, as in suites (default %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="episode seed: the placement drawn from the habit")
    p.add_argument("--place", action="append", default=[], metavar="OBJECT=RECEPTACLE",
                   help="put an object in a receptacle instead of drawing it from the habit; repeatable")
    p.add_argument("--video", default=None, help="write an MP4 of the follow camera here")
    p.add_argument("--video-every", type=int, default=4, help="a video frame every N control steps (default 4)")
    p.add_argument("--json", default=None, help="write the result here (default: print it on stdout)")
    add_prior_arg(p)
    add_kitchen_args(p)
    p.set_defaults(func=run)


def _strip_query(text: str) -> str:
    t = text.strip()
    for prefix in ("find the ", "find my ", "find a ", "find ", "where is the ", "where are the ", "where is my "):
        if t.lower().startswith(prefix):
            return t[len(prefix):]
    return t


def run(args: argparse.Namespace) -> int:
    from scripts.cmd_perceive import parse_pairs
    from scripts.common import check_at_least, say, stage, write_json

    check_at_least(args.video_every, "--video-every")
    if (args.query is None) == (args.query_flag is None):
        raise ValueError("give the query once: `hideseek find keys` or `hideseek find --query keys`")
    query = _strip_query(args.query if args.query is not None else args.query_flag)
    check_query(query, args.layout_seed)
    from policies.evaluation.suite import policy_half_life, split_policy
    from policies.robot.search import check_policy_names

    policy = check_policy_names([split_policy(args.policy)[0]])[0]
    half_life = policy_half_life(args.policy)[1]
    habit = habit_from_args(args.habit, args.layout_seed)
    check_memory(args.memory, args.layout_seed)
    placement = parse_pairs(args.place, "--place")
    check_placement(placement, args.layout_seed)
    backend = backend_from_args(args)

    from policies.evaluation.closed_loop import make_kitchen, run_episode
    from policies.robot.agent import AgentConfig

    with stage(f"building kitchen layout {args.layout_seed}"):
        env = make_kitchen(args.layout_seed, args.width, args.height)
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
    result = {**result, "policy": args.policy, "half_life": half_life}
    write_json(result, args.json)
    from policies.evaluation.report import report_beside

    report_beside(args.json or args.video, result)
    return 0 if result["found"] else 1
