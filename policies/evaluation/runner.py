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

Files under the run folder: `config.json` (the suite; a different suite in the same folder is
refused), `layouts/<seed>/memory.sqlite` and `trained.json` (the training days), `episodes.jsonl`
(one finished episode a line, flushed as it finishes). Running the same command again continues
where it stopped.
"""
from __future__ import annotations

import json
import os
import socket
import tempfile
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

from policies.evaluation.suite import Suite

TRAIN_SEED_OFFSET = 100000  # training day d of layout L resets with seed 100000 + 1000 L + first_seed + d


def reset_seed(layout: int, seed: int) -> int:
    """The reset seed of episode `seed` in `layout`: placements draw receptacles from the seed alone,
    so without the layout in it every kitchen would hide the objects in the same receptacles."""
    return 1000 * int(layout) + int(seed)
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
        self.tmp = Path(tempfile.mkdtemp(prefix="hideseek-worker-"))

    def pid(self) -> int:
        return os.getpid()

    def _kitchen(self, layout: int):
        from perception.relevancy import backend_from_options
        from policies.evaluation.closed_loop import make_kitchen

        if self.env is None:
            w, h = self.suite.camera
            self.env = make_kitchen(layout, w, h)
            self.backend = backend_from_options(self.suite.relevancy, self.suite.noise, seed=0)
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

        return Habit.from_dict(self.habit_json) if self.habit_json is not None else load_habit(self.suite.habit)

    def train(self, layout: int) -> dict:
        """Days of habits in `layout` (full sweeps, every object perceived) into a fresh memory;
        returns the days and the memory file's bytes (so that no file system is shared)."""
        from policies.evaluation.closed_loop import explore, open_memory

        env = self._kitchen(layout)
        path = self.tmp / f"train-{layout}.sqlite"
        for p in (path, Path(str(path) + ".kitchen.json")):
            p.unlink(missing_ok=True)
        store = open_memory(path, layout)
        try:
            first = TRAIN_SEED_OFFSET + 1000 * layout + self.suite.first_seed
            days = explore(env, store, self._habit(), self.suite.train_days, layout, self._backend(first),
                           first_seed=first)
        finally:
            store.close()
        return {"layout": layout, "days": [d.to_json() for d in days], "memory": path.read_bytes()}

    def episode(self, layout: int, query: str, seed: int, policy: str, memory: bytes) -> dict:
        """One search episode on a private copy of the layout's memory; returns its record."""
        from perception import parse_query
        from policies.evaluation.closed_loop import run_episode
        from policies.robot.agent import AgentConfig
        from tasks.habits import PlacementError

        env = self._kitchen(layout)
        path = self.tmp / "episode.sqlite"
        for p in (path, Path(str(path) + ".kitchen.json"), Path(str(path) + "-wal"), Path(str(path) + "-shm")):
            p.unlink(missing_ok=True)
        path.write_bytes(memory)
        key = {"layout": layout, "object": parse_query(query).target, "query": query, "seed": seed,
               "reset_seed": reset_seed(layout, seed), "policy": policy}
        try:
            res = run_episode(env, path, policy, query, reset_seed(layout, seed), layout, self._habit(),
                              self._backend(reset_seed(layout, seed)),
                              config=AgentConfig(max_searches=self.suite.max_searches, prior=self.suite.prior))
        except PlacementError as e:  # this seed's placement cannot be made: skipped, the run goes on
            return {**key, "skipped": True, "reason": str(e)}
        truth = (res.get("truth") or {}).get("receptacle")
        kinds = {r.id: r.kind for r in env.unwrapped.receptacles}
        return {**key, "truth": truth, "truth_kind": kinds.get(truth, "none"),
                "order": [s["chosen"] for s in res["steps"]], "found": res["found"],
                "correct": bool(res["found"] and res["correct"]), "receptacle": res["receptacle"],
                "opened": res["opened"], "searched": res["searched"], "skill_failures": res["skill_failures"],
                "sim_s": res["sim_seconds"], "wall_s": res["wall_seconds"], "reason": res["reason"]}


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
        pass


class RayPool:
    """Ray actors, each a worker; calls go to whichever actor is free. Actors restart when their
    process dies and retry the call they had."""

    def __init__(self, worker_cls: type, args: tuple, workers: int | None, address: str | None) -> None:
        try:
            import ray
        except ImportError:
            raise ValueError("Ray is not installed: pip install 'ray>=2.9', or run with --workers 1") from None
        self.ray = ray
        if not ray.is_initialized():
            if address:
                ray.init(address=address, include_dashboard=False, log_to_driver=False)
            else:
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        n = workers or int(ray.cluster_resources().get("CPU", 1))
        remote = ray.remote(num_cpus=1, max_restarts=-1, max_task_retries=-1)(worker_cls)
        self.actors = [remote.remote(*args) for _ in range(n)]
        self.workers = n

    def run(self, calls: Iterable[Call]) -> Iterator[tuple[Call, Any]]:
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
        for a in self.actors:
            self.ray.kill(a)


def make_executor(worker_cls: type, args: tuple, workers: int | None, address: str | None):
    """In process for one worker and no address; Ray otherwise."""
    if workers is not None and workers < 1:
        raise ValueError(f"--workers must be at least 1, got {workers}")
    if address is None and workers == 1:
        return InProcess(lambda: worker_cls(*args))
    return RayPool(worker_cls, args, workers, address)


# ------------------------------------------------------------------------------------ the run
def _read_jsonl(path: Path) -> list[dict]:
    rows = []
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                pass  # a line cut by a kill: that episode runs again
    return rows


def record_key(r: dict) -> tuple:
    return (r["layout"], r["query"], r["seed"], r["policy"])


def prepare_run_dir(run_dir: Path, suite: Suite) -> None:
    """Create the run folder, or check that it holds this very suite (to resume it)."""
    run_dir.mkdir(parents=True, exist_ok=True)
    cfg = run_dir / "config.json"
    mine = {k: v for k, v in suite.to_json().items() if k != "name"}
    if cfg.exists():  # read as a suite: a field added since the run began takes its default
        old = {k: v for k, v in Suite.load(cfg).to_json().items() if k != "name"}
        if old != mine:
            diff = sorted(k for k in set(old) | set(mine) if old.get(k) != mine.get(k))
            raise ValueError(f"{run_dir} holds a run of another suite (differs in {', '.join(diff)}); "
                             "use another --run-dir, or the same flags to resume")
    cfg.write_text(json.dumps(suite.to_json(), indent=2) + "\n")


def run_suite(suite: Suite, run_dir: str | Path, workers: int | None = 1, address: str | None = None,
              progress: bool = True, worker_cls: type = KitchenWorker, log: Callable[[str], None] | None = None,
              on_executor: Callable[[Any], None] | None = None) -> list[dict]:
    """Train what is not trained, run what is not run; returns every episode record of the suite."""
    from tqdm import tqdm

    run_dir = Path(run_dir)
    prepare_run_dir(run_dir, suite)
    log = log or (lambda s: None)
    jsonl = run_dir / "episodes.jsonl"
    rows = {record_key(r): r for r in _read_jsonl(jsonl)}
    todo_eps = [(lay, q, s, p) for lay, q, s in suite.episode_keys() for p in suite.policies
                if (lay, q, s, p) not in rows]
    need = sorted({k[0] for k in todo_eps})
    untrained = [lay for lay in need if not (run_dir / "layouts" / str(lay) / "trained.json").exists()]
    log(f"{len(rows)} episodes already in {jsonl}; {len(todo_eps)} to run; {len(untrained)} layouts to train")
    if not todo_eps:
        return [rows[k] for k in _suite_keys(suite) if k in rows]
    from policies.evaluation.closed_loop import load_habit

    ex = make_executor(worker_cls, (suite.to_json(), load_habit(suite.habit).to_dict()), workers, address)
    if on_executor:
        on_executor(ex)
    try:
        for (_, (lay,)), res in ex.run(("train", (lay,)) for lay in untrained):
            d = run_dir / "layouts" / str(lay)
            d.mkdir(parents=True, exist_ok=True)
            (d / "memory.sqlite").write_bytes(res["memory"])
            (d / "trained.json").write_text(json.dumps(res["days"], indent=1) + "\n")
            log(f"trained layout {lay}: {sum(not x['skipped'] for x in res['days'])} days")
        memories = {lay: (run_dir / "layouts" / str(lay) / "memory.sqlite").read_bytes() for lay in need}
        if isinstance(ex, RayPool):  # one copy in the object store per layout, not one per episode
            memories = {lay: ex.ray.put(m) for lay, m in memories.items()}
        calls = (("episode", (lay, q, s, p, memories[lay])) for lay, q, s, p in todo_eps)
        bar = tqdm(total=len(todo_eps), desc="episodes", unit="ep", disable=not progress, dynamic_ncols=True)
        ok: dict[str, list[bool]] = {}
        with jsonl.open("a") as fh:
            if jsonl.stat().st_size and not jsonl.read_bytes().endswith(b"\n"):
                fh.write("\n")  # a line cut by a kill stays alone (and unread), not glued to the next
            for _, rec in ex.run(calls):
                fh.write(json.dumps(rec) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
                rows[record_key(rec)] = rec
                if not rec.get("skipped"):
                    ok.setdefault(rec["policy"], []).append(rec["correct"])
                bar.set_postfix_str(" ".join(f"{p} {sum(v)}/{len(v)}" for p, v in ok.items()))
                bar.update(1)
        bar.close()
    finally:
        ex.close()
    return [rows[k] for k in _suite_keys(suite) if k in rows]


def _suite_keys(suite: Suite) -> list[tuple]:
    return [(lay, q, s, p) for lay, q, s in suite.episode_keys() for p in suite.policies]


def summary(suite: Suite, records: list[dict], run_dir: Path, wall_s: float, workers: int) -> dict:
    """The suite's summary JSON: statistics per policy, paired differences, per object and kind,
    the training days, and every episode record."""
    from policies.evaluation.stats import report
    from policies.evaluation.suite import PAIRS

    trained = {}
    for lay in suite.layouts:
        p = run_dir / "layouts" / str(lay) / "trained.json"
        if p.exists():
            trained[str(lay)] = json.loads(p.read_text())
    return {"suite": suite.to_json(), **report(records, suite.policies, PAIRS), "training": trained,
            "episodes": records, "run_dir": str(run_dir), "workers": workers, "wall_s": round(wall_s, 1),
            "success": "found in the receptacle that holds the target (a find elsewhere is wrong_found)"}
