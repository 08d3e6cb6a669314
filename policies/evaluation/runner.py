"""The closed-loop benchmark runner: train each layout's memory, then run every episode of a suite,
in this process or on Ray, resumably.

Work is done by `KitchenWorker`s, each keeping one built kitchen and its relevancy backend between
tasks (the first build of a process costs seconds: shader compilation, meshes). Every task resets
the kitchen with a seed, which builds a fresh scene (a quarter of a second), so a record does not depend
on what the worker did before: records are identical for any number of workers, apart from wall
times. With `workers=1` and no address the work runs in this process and Ray is not needed.
On Ray, workers are actors that restart when their process dies, and the task they were running is
retried (`max_restarts`, `max_task_retries`): an episode killed midway is run again, and only the
driver writes results, so nothing is written twice.

In a dynamic scenario (`Scenario`: moved, drift) the memory must chain over the days, so a task is
a whole sequence: for one (layout, object, seed, policy), the days after training in order, each
day's search on the memory the previous days left, then that day's sweep appended to it. The sweeps
do not depend on the memory (a seeded reset is the same scene whatever the memory holds), so each
(layout, seed) day is swept once, by a `days` task, and its sightings are appended by every
sequence of that layout and seed: what a sweep inside every sequence would have written.

Files under the run folder: `config.json` (the suite; a different suite in the same folder is
refused), `layouts/<seed>/memory.sqlite` and `trained.json` (the training days), in a dynamic
scenario `layouts/<seed>/after-<episode seed>.json` (the sweeps of the days after training),
`episodes.jsonl` (one finished episode a line, flushed as it finishes; a sequence's episodes are
written together). Running the same command again continues where it stopped.
"""
from __future__ import annotations

import json
import os
import shutil
import socket
import tempfile
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

from memory.jsonfiles import read_jsonl
from policies.evaluation.suite import Suite, policy_half_life, split_policy

TRAIN_SEED_OFFSET = 100000  # training day d of layout L resets with seed 100000 + 1000 L + first_seed + d
DAY_SEED_OFFSET = 5_000_000  # memory day t after training, sequence seed s: 5e6 + 10000 L + 100 t + s
SWEEP_AT = 0.5  # a day after training: its search in the morning, its sweep at midday (memory days)


def reset_seed(layout: int, seed: int) -> int:
    """The reset seed of episode `seed` in `layout`: placements draw receptacles from the seed alone,
    so without the layout in it every kitchen would hide the objects in the same receptacles."""
    return 1000 * int(layout) + int(seed)


def day_seed(layout: int, seed: int, day: int) -> int:
    """The reset seed of memory day `day` (after training) of sequence `seed` in `layout`, in a
    dynamic scenario: the day's search and sweep share it (the same placement)."""
    return DAY_SEED_OFFSET + 10000 * int(layout) + 100 * int(day) + int(seed)


RECORD_TIMINGS = ("wall_s",)  # the only fields that may differ between runs of the same suite


# ------------------------------------------------------------------------------------ the work
class KitchenWorker:
    """Trains memories and runs episodes of one suite, keeping its kitchen between tasks."""

    def __init__(self, suite: dict, habit: dict | None = None) -> None:
        """`suite`: Suite.to_json(); `habit`: the habit's JSON form (read by the driver, so that a
        worker on another machine needs no file of it; None: the suite's own)."""
        import torch

        # one worker, one core (what a Ray actor asks for): lavapipe would otherwise render with a
        # thread per core and torch compute with two, and N workers would fight over N cores
        os.environ.setdefault("LP_NUM_THREADS", "1")
        torch.set_num_threads(1)
        self.suite = Suite(**suite)
        self.habit_json = habit
        self.env = None
        self.backend = None
        self.enrolled_in: int | None = None  # the layout whose objects the backend has enrolled
        self.enrolled: dict = {}
        self.tmp = Path(tempfile.mkdtemp(prefix="hideseek-worker-"))

    def pid(self) -> int:
        return os.getpid()

    def close(self) -> None:
        """Close the kitchen and remove this worker's scratch folder (its memories in flight)."""
        if self.env is not None:
            self.env.close()
            self.env = None
        shutil.rmtree(self.tmp, ignore_errors=True)

    def _kitchen(self, layout: int):
        from perception.relevancy import backend_from_options
        from policies.evaluation.closed_loop import make_kitchen

        if self.env is None:
            w, h = self.suite.camera
            self.env = make_kitchen(layout, w, h, world=self.suite.world, scene=self.suite.scene)
            self.backend = backend_from_options(self.suite.relevancy, self.suite.noise, seed=0)
        if self.suite.enroll and self.enrolled_in != layout:  # this household's own objects, shown once
            from policies.robot.enrollment import enroll_backend, photograph_kitchen

            self.enrolled = enroll_backend(self.backend, photograph_kitchen(layout, self.suite.world, self.suite.enroll))
            self.enrolled_in = layout
        return self.env

    def _backend(self, seed: int):
        """The relevancy backend for one task: a noisy groundtruth is seeded by the task, so that its
        draws do not depend on what the worker ran before; a noiseless backend is shared."""
        from perception.relevancy import backend_from_options

        if self.suite.noise in (None, "none"):
            return self.backend
        return backend_from_options(self.suite.relevancy, self.suite.noise, seed=seed)

    def _habit(self):
        from policies.evaluation.closed_loop import load_habit
        from tasks.habits import Habit

        return Habit.from_dict(self.habit_json) if self.habit_json is not None else load_habit(self.suite.habit,
                                                                                                self.suite.scene)

    def _day_habit(self, layout: int, day: int):
        """The habit of memory day `day` in `layout` under the suite's scenario."""
        return self.suite.scenario.habit_on(self._habit(), layout, day, self.suite.train_days, self.suite.objects)

    def _fresh(self, name: str) -> Path:
        path = self.tmp / name
        for p in (path, Path(str(path) + ".kitchen.json"), Path(str(path) + "-wal"), Path(str(path) + "-shm")):
            p.unlink(missing_ok=True)
        return path

    def train(self, layout: int) -> dict:
        """Days of habits in `layout` (full sweeps, every object perceived) into a fresh memory;
        returns the days and the memory file's bytes (so that no file system is shared). In a
        dynamic scenario each day is swept under that day's habit."""
        from policies.evaluation.closed_loop import explore, open_memory

        env = self._kitchen(layout)
        path = self._fresh(f"train-{layout}.sqlite")
        store = open_memory(path, layout, scene=self.suite.scene)
        try:
            first = TRAIN_SEED_OFFSET + 1000 * layout + self.suite.first_seed
            if not self.suite.scenario.dynamic:
                days = explore(env, store, self._habit(), self.suite.train_days, layout, self._backend(first),
                               first_seed=first)
            else:
                days = []
                for d in range(self.suite.train_days):
                    days += explore(env, store, self._day_habit(layout, d), 1, layout, self._backend(first + d),
                                    first_seed=first + d, first_day=float(d))
                    days[-1].day = d
        finally:
            store.close()
        return {"layout": layout, "days": [d.to_json() for d in days], "memory": path.read_bytes()}

    def days(self, layout: int, seed: int) -> dict:
        """The sweeps of the days after training of sequence `seed` in `layout` (dynamic scenarios):
        per day, the sweep's DayResult and the sightings it recorded, at the day's SWEEP_AT."""
        from policies.evaluation.closed_loop import explore, open_memory

        env = self._kitchen(layout)
        out = []
        for k in range(self.suite.scenario.days):
            t = self.suite.train_days + k
            rs = day_seed(layout, seed, t)
            store = open_memory(self._fresh("sweep.sqlite"), layout, scene=self.suite.scene)
            try:
                day = explore(env, store, self._day_habit(layout, t), 1, layout, self._backend(rs), first_seed=rs,
                              first_day=t + SWEEP_AT)[0]
                rows = [{"label": o.label, "xyz": list(o.xyz), "receptacle_id": o.receptacle_id, "score": o.score,
                         "time": o.time, "episode": o.episode, "view_id": o.view_id} for o in store.observations()]
            finally:
                store.close()
            out.append({"day": k + 1, "memory_day": t, "sweep": {**day.to_json(), "day": t}, "sightings": rows})
        return {"layout": layout, "seed": seed, "days": out}

    def _config(self, policy: str):
        """The agent's configuration for a policy spec: its @memory sets the half-life."""
        from policies.robot.agent import AgentConfig

        kw = {"max_searches": self.suite.max_searches, "prior": self.suite.prior}
        given, half_life = policy_half_life(policy)
        if given:
            kw["half_life"] = half_life
        return AgentConfig(**kw)

    def episode(self, layout: int, query: str, seed: int, policy: str, memory: bytes) -> dict:
        """One search episode on a private copy of the layout's memory; returns its record."""
        path = self._fresh("episode.sqlite")
        path.write_bytes(memory)
        return self._search(layout, query, seed, policy, path, self._habit(), reset_seed(layout, seed))

    def sequence(self, layout: int, query: str, seed: int, policy: str, memory: bytes,
                 days: list[dict] | None) -> list[dict]:
        """The days after training in order, on one copy of the layout's memory (dynamic scenarios):
        each day's search, then that day's sweep sightings (`days`, from `days()`; None: no sweeps)
        appended; returns one record per day."""
        from memory.store import Observation
        from policies.evaluation.closed_loop import open_memory

        path = self._fresh("sequence.sqlite")
        path.write_bytes(memory)
        out = []
        for k in range(self.suite.scenario.days):
            t = self.suite.train_days + k
            rec = self._search(layout, query, seed, policy, path, self._day_habit(layout, t), day_seed(layout, seed, t),
                               day=t)
            out.append({**rec, "day": k + 1, "memory_day": t})
            if days:
                store = open_memory(path, layout, scene=self.suite.scene)
                try:
                    store.add_observations([Observation(r["label"], tuple(r["xyz"]), r["receptacle_id"], r["score"],
                                                        r["time"], r["episode"], r["view_id"])
                                            for r in days[k]["sightings"]])
                finally:
                    store.close()
        return out

    def _search(self, layout: int, query: str, seed: int, policy: str, path: Path, habit, reset: int,
                day: float | None = None) -> dict:
        """One search on the memory at `path` (it keeps what the search wrote); returns its record."""
        from perception import parse_query
        from policies.evaluation.closed_loop import run_episode
        from tasks.habits import PlacementError
        from tasks.home import room_of

        env = self._kitchen(layout)
        key = {"layout": layout, "object": parse_query(query).target, "query": query, "seed": seed,
               "reset_seed": reset, "policy": policy}
        try:
            res = run_episode(env, path, split_policy(policy)[0], query, reset, layout, habit, self._backend(reset),
                              config=self._config(policy), day=day)
        except PlacementError as e:  # this seed's placement cannot be made: skipped, the run goes on
            return {**key, "skipped": True, "reason": str(e)}
        truth = (res.get("truth") or {}).get("receptacle")
        kinds = {r.id: r.kind for r in env.unwrapped.receptacles}
        # every stop the loop considered (the target detected inside a searched receptacle): its
        # second look's evidence (and what it was made of: the fused score and the look), whether it
        # stopped there, and whether the target was there
        stops = [{"receptacle": d["receptacle"], "evidence": d.get("evidence"), "score": d.get("score"),
                  "second_look": d.get("second_look"), "stopped": bool(s["found"]), "right": d["receptacle"] == truth}
                 for s in res["steps"] if (d := s.get("detection")) and d.get("receptacle") in s["seen"]]
        return {**key, "truth": truth, "truth_kind": kinds.get(truth, "none"),
                "order": [s["chosen"] for s in res["steps"]], "candidates": stops, "found": res["found"],
                "correct": bool(res["found"] and res["correct"]), "receptacle": res["receptacle"],
                "opened": res["opened"], "searched": res["searched"], "skill_failures": res["skill_failures"],
                "sim_s": res["sim_seconds"], "wall_s": res["wall_seconds"], "reason": res["reason"],
                **({"enrolled": self.enrolled} if self.suite.enroll else {}),
                # a home: the room of the truth and of each search, and the base's path (x, y every second)
                **({"truth_room": room_of(truth) if truth else None, "rooms": [room_of(s["chosen"]) for s in res["steps"]],
                    "path": res["path"]} if self.suite.scene != "kitchen" else {})}


# ------------------------------------------------------------------------------------ executors
Call = tuple[str, tuple]  # (method name, arguments)


def check_address(address: str, timeout: float = 3.0) -> None:
    """A cluster address must answer before anything starts: host:port (or ray://host:port) is
    tried with a TCP connection; "auto" and "local" are left to Ray."""
    if address in ("auto", "local"):
        return
    hostport = address.split("://", 1)[-1]
    host, _, port = hostport.rpartition(":")
    if not host or not port.isdigit():
        raise ValueError(f"--address {address!r} is not host:port (or ray://host:port, or auto)")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as e:
        raise ValueError(f"--address {address}: no Ray cluster answers there ({e.strerror or e})") from None


class InProcess:
    """Runs calls one after another in this process."""

    def __init__(self, worker_factory: Callable[[], Any]) -> None:
        self.worker = worker_factory()
        self.workers = 1

    def run(self, calls: Iterable[Call]) -> Iterator[tuple[Call, Any]]:
        for call in calls:
            yield call, getattr(self.worker, call[0])(*call[1])

    def close(self) -> None:
        if hasattr(self.worker, "close"):
            self.worker.close()


def weights_env() -> dict[str, str]:
    """The weights variables of this process, as absolute paths: what a cluster's workers need to load
    the same model (other HIDESEEK_ variables, such as the render backend, are the machine's own)."""
    from perception.relevancy.crops import WEIGHTS_ENV as CROPS
    from perception.relevancy.learned import WEIGHTS_ENV as LEARNED

    return {k: os.path.abspath(os.environ[k]) for k in (LEARNED, CROPS) if os.environ.get(k)}


class RayPool:
    """Ray actors, each a worker; calls go to whichever actor is free. Actors restart when their
    process dies and retry the call they had."""

    def __init__(self, worker_cls: type, args: tuple, workers: int | None, address: str | None) -> None:
        try:
            import ray
        except ImportError:
            raise ValueError("Ray is not installed: pip install 'ray>=2.9', or run with --workers 1") from None
        self.ray = ray
        self.started = not ray.is_initialized()  # a cluster this pool started, it also stops
        if self.started:
            if address:  # the cluster's workers load the weights this process was told of
                env = weights_env()
                ray.init(address=address, include_dashboard=False, log_to_driver=False,
                         runtime_env={"env_vars": env} if env else None)
            else:
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        n = workers or int(ray.cluster_resources().get("CPU", 1))
        remote = ray.remote(num_cpus=1, max_restarts=-1, max_task_retries=-1)(worker_cls)
        self.actors = [remote.remote(*args) for _ in range(n)]
        self.workers = n
        self.closes = hasattr(worker_cls, "close")

    def run(self, calls: Iterable[Call]) -> Iterator[tuple[Call, Any]]:
        """Each call on whichever actor is free, yielded with its result as it finishes.

        Not `ray.util.ActorPool.map_unordered`: it yields a result without the call it answers
        (the pool keeps that pairing private), and the callers need the call (the record's key,
        which kitchen's training finished); pairing them through ActorPool would take every worker
        method echoing its arguments, or one extra remote task per call. The retries do not live in
        this loop: they are the actor options above (max_restarts=-1 restarts a dead actor process,
        max_task_retries=-1 resubmits the call it had), which ActorPool would keep as well."""
        pending = list(calls)[::-1]
        running: dict = {}
        free = list(self.actors)
        while pending or running:
            while free and pending:
                call, actor = pending.pop(), free.pop()
                running[getattr(actor, call[0]).remote(*call[1])] = (call, actor)
            done, _ = self.ray.wait(list(running), num_returns=1)
            call, actor = running.pop(done[0])
            free.append(actor)
            yield call, self.ray.get(done[0])

    def pids(self) -> list[int]:
        return self.ray.get([a.pid.remote() for a in self.actors])

    def close(self) -> None:
        """Let each actor clean up (its scratch folder), then end it."""
        if self.closes:
            try:
                self.ray.get([a.close.remote() for a in self.actors], timeout=60)
            except Exception:  # noqa: BLE001  (a dead or stuck actor: killing it is all that is left)
                pass
        for a in self.actors:
            self.ray.kill(a)
        if self.started:  # the actors' processes outlived the driver, each busy at ~40% of a core
            self.ray.shutdown()


def make_executor(worker_cls: type, args: tuple, workers: int | None, address: str | None):
    """In process for one worker and no address; Ray otherwise."""
    if workers is not None and workers < 1:
        raise ValueError(f"--workers must be at least 1, got {workers}")
    if address is None and workers == 1:
        return InProcess(lambda: worker_cls(*args))
    return RayPool(worker_cls, args, workers, address)


# ------------------------------------------------------------------------------------ the run
def record_key(r: dict) -> tuple:
    """(layout, query, seed, policy, day): day None in the static scenario."""
    return (r["layout"], r["query"], r["seed"], r["policy"], r.get("day"))


def check_run_dir(run_dir: Path, suite: Suite, weights: dict | None = None) -> None:
    """A ValueError if `run_dir` holds a run of another suite, or of other weights (weights.json:
    the files its backend loaded; `weights`: this run's, when known); reads only, a new folder passes."""
    cfg = Path(run_dir) / "config.json"
    if not cfg.exists():
        return
    used = Path(run_dir) / "weights.json"
    # the files and their hashes (a run folder from before networks were recorded resumes too)
    files = lambda w: {k: {f: x for f, x in v.items() if f != "network_sha256"} for k, v in w.items()}  # noqa: E731
    if used.exists() and files(json.loads(used.read_text())) != files(suite_weights(suite) if weights is None else weights):
        raise ValueError(f"{run_dir} holds a run made with other weights ({used}); use another --run-dir, or "
                         "the same HIDESEEK_LEARNED_WEIGHTS and HIDESEEK_CROP_WEIGHTS to resume")
    mine = {k: v for k, v in suite.to_json().items() if k != "name"}
    # read as a suite: a field added since the run began takes its default
    old = {k: v for k, v in Suite.load(cfg).to_json().items() if k != "name"}
    if old != mine:
        diff = sorted(k for k in set(old) | set(mine) if old.get(k) != mine.get(k))
        raise ValueError(f"{run_dir} holds a run of another suite (differs in {', '.join(diff)}); "
                         "use another --run-dir, or the same flags to resume")


def prepare_run_dir(run_dir: Path, suite: Suite) -> None:
    """Create the run folder, or check that it holds this very suite (to resume it)."""
    weights = suite_weights(suite)
    check_run_dir(run_dir, suite, weights)
    run_dir.mkdir(parents=True, exist_ok=True)
    cfg = run_dir / "config.json"
    cfg.write_text(json.dumps(suite.to_json(), indent=2) + "\n")
    (run_dir / "weights.json").write_text(json.dumps(weights, indent=2) + "\n")


def run_suite(suite: Suite, run_dir: str | Path, workers: int | None = 1, address: str | None = None,
              progress: bool = True, worker_cls: type = KitchenWorker, log: Callable[[str], None] | None = None,
              on_executor: Callable[[Any], None] | None = None) -> list[dict]:
    """Train what is not trained, run what is not run; returns every episode record of the suite."""
    from tqdm import tqdm

    run_dir = Path(run_dir)
    prepare_run_dir(run_dir, suite)
    log = log or (lambda s: None)
    jsonl = run_dir / "episodes.jsonl"
    rows = {record_key(r): r for r in read_jsonl(jsonl)}
    dynamic = suite.scenario.dynamic
    after = suite.days_after()
    todo = [(lay, q, s, p) for lay, q, s in suite.episode_keys() for p in suite.policies
            if any((lay, q, s, p, d) not in rows for d in after)]  # a sequence runs again whole
    need = sorted({k[0] for k in todo})
    untrained = [lay for lay in need if not (run_dir / "layouts" / str(lay) / "trained.json").exists()]
    unswept = sorted({(lay, s) for lay, _, s, _ in todo if not _after_path(run_dir, lay, s).exists()}) \
        if dynamic and suite.scenario.sweeps else []
    log(f"{len(rows)} episodes already in {jsonl}; {len(todo) * len(after)} to run; {len(untrained)} layouts to train"
        + (f"; {len(unswept)} sequences of days to sweep" if unswept else ""))
    if not todo:
        return [rows[k] for k in _suite_keys(suite) if k in rows]
    from policies.evaluation.closed_loop import load_habit

    habit = load_habit(suite.habit, suite.scene)
    if dynamic:  # a move with nowhere to go fails here, before any simulator starts
        for lay in need:
            for t in range(suite.train_days + suite.scenario.days):
                suite.scenario.habit_on(habit, lay, t, suite.train_days, suite.objects)
    ex = make_executor(worker_cls, (suite.to_json(), habit.to_dict()), workers, address)
    if on_executor:
        on_executor(ex)
    try:
        prep = [("train", (lay,)) for lay in untrained] + [("days", key) for key in unswept]
        for (name, args), res in ex.run(prep):
            d = run_dir / "layouts" / str(args[0])
            d.mkdir(parents=True, exist_ok=True)
            if name == "days":
                _after_path(run_dir, *args).write_text(json.dumps(res, indent=1) + "\n")
                log(f"swept the days after training of layout {args[0]}, seed {args[1]}")
                continue
            (d / "memory.sqlite").write_bytes(res["memory"])
            (d / "trained.json").write_text(json.dumps(res["days"], indent=1) + "\n")
            log(f"trained layout {args[0]}: {sum(not x['skipped'] for x in res['days'])} days")
        memories = {lay: (run_dir / "layouts" / str(lay) / "memory.sqlite").read_bytes() for lay in need}
        sweeps = {(lay, s): json.loads(_after_path(run_dir, lay, s).read_text())["days"]
                  for lay, s in {(k[0], k[2]) for k in todo}} if dynamic and suite.scenario.sweeps else {}
        if isinstance(ex, RayPool):  # one copy in the object store per layout, not one per episode
            memories = {lay: ex.ray.put(m) for lay, m in memories.items()}
            sweeps = {k: ex.ray.put(v) for k, v in sweeps.items()}
        if dynamic:
            calls = (("sequence", (lay, q, s, p, memories[lay], sweeps.get((lay, s)))) for lay, q, s, p in todo)
        else:
            calls = (("episode", (lay, q, s, p, memories[lay])) for lay, q, s, p in todo)
        bar = tqdm(total=len(todo) * len(after), desc="episodes", unit="ep", disable=not progress, dynamic_ncols=True)
        ok: dict[str, list[bool]] = {}
        with jsonl.open("a") as fh:
            if jsonl.stat().st_size and not jsonl.read_bytes().endswith(b"\n"):
                fh.write("\n")  # a line cut by a kill stays alone (and unread), not glued to the next
            for _, res in ex.run(calls):
                recs = res if isinstance(res, list) else [res]
                fh.write("".join(json.dumps(rec) + "\n" for rec in recs))
                fh.flush()
                os.fsync(fh.fileno())
                for rec in recs:
                    rows[record_key(rec)] = rec
                    if not rec.get("skipped"):
                        ok.setdefault(rec["policy"], []).append(rec["correct"])
                bar.set_postfix_str(" ".join(f"{p} {sum(v)}/{len(v)}" for p, v in ok.items()))
                bar.update(len(recs))
        bar.close()
    finally:
        ex.close()
    return [rows[k] for k in _suite_keys(suite) if k in rows]


def add_wall_time(run_dir: str | Path, wall_s: float) -> float:
    """Add one invocation's wall seconds to the run folder's total (wall.json) and return the total:
    a run resumed after a crash or a kill reports the time of all its invocations, not the last's."""
    path = Path(run_dir) / "wall.json"
    runs = json.loads(path.read_text())["invocations_s"] if path.exists() else []
    runs.append(round(float(wall_s), 1))
    path.write_text(json.dumps({"invocations_s": runs, "wall_s": round(sum(runs), 1)}, indent=1) + "\n")
    return sum(runs)


def _after_path(run_dir: Path, layout: int, seed: int) -> Path:
    return run_dir / "layouts" / str(layout) / f"after-{seed}.json"


def _suite_keys(suite: Suite) -> list[tuple]:
    return [(lay, q, s, p, d) for lay, q, s in suite.episode_keys() for p in suite.policies for d in suite.days_after()]


def summary(suite: Suite, records: list[dict], run_dir: Path, wall_s: float, workers: int) -> dict:
    """The suite's summary JSON: statistics per policy, paired differences, per object and kind,
    the training days, and every episode record."""
    from policies.evaluation.stats import report

    trained = {}
    for lay in suite.layouts:
        p = run_dir / "layouts" / str(lay) / "trained.json"
        if p.exists():
            trained[str(lay)] = json.loads(p.read_text())
    from perception.relevancy import backend_from_options, weights_used

    backend = backend_from_options(suite.relevancy, suite.noise, seed=0)  # as the workers build it
    out = {"suite": suite.to_json(), **report(records, suite.policies, suite.pair_list()), "training": trained,
           "training_sightings": training_sightings(trained, backend, enrolled_labels(records)),
           "weights": weights_used(backend)}
    if suite.scenario.dynamic:
        out["by_day"] = by_day(records, suite)
        out["changes"] = habit_changes(suite)
    return {**out, "episodes": records, "run_dir": str(run_dir), "workers": workers, "wall_s": round(wall_s, 1),
            "success": "found in the receptacle that holds the target (a find elsewhere is wrong_found)"}


def enrolled_labels(records: list[dict]) -> list[str]:
    """The objects the episodes' backend had enrolled (none when the suite enrolls nothing)."""
    return sorted({lab for r in records for lab in (r.get("enrolled") or {})})


def training_sightings(trained: dict, backend, enrolled: list[str] | None = None) -> dict:
    """False sightings over the training days (closed_loop.sighting_errors), with the memory's
    min_score: the verification threshold of the suite's backend (learned weights may carry their own;
    with `enrolled` objects, those the workers' enrolled backend applied to them)."""
    from perception.verify import verify_threshold
    from policies.evaluation.closed_loop import sighting_errors

    if enrolled and hasattr(backend, "thresholds_enrolled"):  # this backend is the summary's own
        backend.thresholds = backend.thresholds_enrolled(enrolled)

    days = [d for t in trained.values() for d in t if not d.get("skipped")]  # trained.json: a layout's days
    return sighting_errors(days, lambda label: verify_threshold(backend, label))


def suite_weights(suite: Suite) -> dict:
    """The weights files the suite's backend loads here, with their hashes (perception.relevancy.weights_used)."""
    from perception.relevancy import backend_from_options, weights_used

    return weights_used(backend_from_options(suite.relevancy, suite.noise, seed=0))


def by_day(records: list[dict], suite: Suite) -> dict:
    """Per day after training: each policy's statistics, the paired differences, and each policy's
    mean opened over the oracle's (None where the oracle opened nothing)."""
    from policies.evaluation.stats import paired, summarise

    out = {}
    for d in suite.days_after():
        rows = [r for r in records if r.get("day") == d and not r.get("skipped")]
        pol = {p: summarise([r for r in rows if r["policy"] == p]) for p in suite.policies}
        oracle = (pol.get("oracle") or {}).get("mean_opened", {}).get("mean")
        out[str(d)] = {"policies": pol,
                       "paired": {f"{a}-{b}": paired(rows, a, b) for a, b in suite.pair_list()
                                  if a in suite.policies and b in suite.policies},
                       "opened_over_oracle": {p: (s["mean_opened"]["mean"] / oracle if oracle and s["mean_opened"]["mean"]
                                                  is not None else None) for p, s in pol.items()}}
    return out


def habit_changes(suite: Suite) -> dict:
    """What the scenario did to the habit, per layout and object: the receptacle probabilities the
    placements follow (what the oracle knows) on the last training day and on each day after."""
    from policies.evaluation.closed_loop import load_habit
    from policies.evaluation.suite import layout_receptacles_of
    from perception import parse_query
    from tasks.habits import effective_law

    base = load_habit(suite.habit)
    names = list(dict.fromkeys(parse_query(o).target for o in suite.objects))
    out: dict = {}
    for lay in suite.layouts:
        recs = layout_receptacles_of(lay)
        days = [suite.train_days - 1] + [suite.train_days + k for k in range(suite.scenario.days)]
        laws = {t: effective_law(suite.scenario.habit_on(base, lay, t, suite.train_days, suite.objects), recs, names)
                for t in days}
        out[str(lay)] = {n: {"before": {r: round(p, 4) for r, p in laws[days[0]].distribution(n).items()},
                             "after": [{r: round(p, 4) for r, p in laws[t].distribution(n).items()} for t in days[1:]]}
                         for n in names}
    return out


def partial_summary(suite: Suite, run_dir: Path, wall_s: float, workers: int) -> dict:
    """The summary of the episodes finished so far (what an interrupted run kept in episodes.jsonl);
    the records alone when they are too few for the statistics."""
    jsonl = Path(run_dir) / "episodes.jsonl"
    records = read_jsonl(jsonl)
    try:
        out = summary(suite, records, Path(run_dir), wall_s, workers)
    except Exception as e:  # noqa: BLE001 - too few episodes for the statistics: the records alone
        out = {"suite": suite.to_json(), "episodes": records, "run_dir": str(run_dir), "statistics_error": str(e)}
    out["resume"] = "run the same command again: finished episodes are kept in " + str(jsonl)
    return out
