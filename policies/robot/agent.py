"""The closed-loop agent: belief from memory, choose a receptacle, open it with the gripper, look,
perceive, stop when the object is seen inside, else record the miss, close it and go on.

Everything physical goes through the robot's skills (`policies.robot.skills`): navigation, opening and
closing with the gripper, head look-at; the only simulator state read directly is the ground truth,
for scoring. Receptacles that share a door (the fridge's shelves) are opened once and seen together.
Every sighting on the way, of the target or of anything else, is appended to the memory, and every
miss too, at the memory's clock (`memory.store`: days; a search runs on `day`, by default the day
after everything the memory holds).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Callable, Sequence

import numpy as np

from memory.belief import Belief
from memory.boxes import Box
from memory.recall import Evidence, belief_for
from memory.store import ObservationStore, clock
from perception import Query, parse_query
from perception.query import receptacles_for
from perception.text import PRIORS, language_prior
from perception.verify import detection_thresholds, rejection, verify_threshold
from policies.robot.search import CostModel, SearchContext, make_policy
from policies.robot.sightings import check_sightings, detect, record_sightings, verify_inside
from policies.robot.skills.robot import Robot
from policies.robot.sweep import ViewRecord, stops, visit
from policies.robot.travel import HOME_SPEED, home_travel
from tasks.objects import OBJECT_NAMES

Log = Callable[[str], None]


# ------------------------------------------------------------------------------------ memory -> belief
def belief_from_memory(store: ObservationStore | None, target: str, boxes: Sequence[Box],
                       config: AgentConfig | None = None, now: float | None = None,
                       seed: int = 0) -> tuple[Belief, Evidence]:
    """The belief over receptacles for `target` at `now` (days): `memory.recall.belief_for` with the
    config's forgetting (half_life None: a static memory, misses not read back) and prior (uniform:
    none; semantic: the language prior of `perception.text`). Returns (belief, the evidence behind it)."""
    cfg = config or AgentConfig()
    prior = language_prior(target, boxes) if cfg.prior == "semantic" else None
    belief, evidence = belief_for(store, target, boxes, now=now, half_life=cfg.half_life, miss_weight=cfg.q,
                                  prior=prior, prior_weight=cfg.prior_weight, min_score=cfg.min_score, seed=seed)
    return belief, evidence


# ------------------------------------------------------------------------------------ the agent
def check_target(query: Query) -> None:
    """The query's target must be one of the kitchen's objects."""
    if query.target not in OBJECT_NAMES:
        raise ValueError(f"unknown object {query.target!r} in query {query.text!r}; "
                         f"known objects: {', '.join(OBJECT_NAMES)}")


PATH_EVERY = 20  # control steps (1 s) between the base positions a search keeps (FindResult.path)
KIND_WORDS = {"drawer": "drawer", "cabinet": "cabinet", "fridge": "fridge", "fridge_shelf": "fridge"}


def referenced_receptacles(reference: str, receptacles: Sequence) -> list[str]:
    """The receptacle ids a query's reference names. In a kitchen, `perception.query.receptacles_for`
    (an id, or a kind: "fridge", "drawer"). In a home (receptacles named by room) also a room ("in the
    bedroom", "living room") or a piece ("nightstand", "kitchen table"): a kind word ("drawer",
    "cupboard") names every receptacle of that kind, other words every id holding all of them."""
    from perception.query import REFERENCE_ALIASES

    ids = [r.id for r in receptacles]
    if not any(r.room for r in receptacles):
        return receptacles_for(reference, ids)
    key = reference.strip().lower().replace(" ", "_")
    if key in ids:
        return [key]
    alias = REFERENCE_ALIASES.get(reference.strip().lower(), key)
    if alias in KIND_WORDS:
        found = [r.id for r in receptacles if r.kind == KIND_WORDS[alias]]
    else:
        words = set(alias.split("_"))
        found = [r.id for r in receptacles if words <= set(r.id.split("_"))]
    if not found:
        rooms = sorted({r.room for r in receptacles})
        raise ValueError(f"the query's reference {reference!r} names no receptacle or room of this home; its rooms: "
                         f"{', '.join(rooms)}; its receptacles: {', '.join(ids)}")
    return found


@dataclass
class AgentConfig:
    # fused relevancy a detection must reach (None: the backend's, per object, perception.verify)
    threshold: float | None = None
    # a find must survive a second look: its evidence (perception.verify.evidence) in a zoomed view
    # aimed at the point; None: the backend's threshold for the target, chosen on training kitchens
    # (perception.verify.VERIFY_THRESHOLDS, `hideseek bench verify`); 0 turns verification off
    verify_threshold: float | None = None
    min_score: float | None = None  # sightings below this evidence are ignored by recall (None: verify's)
    voxel_size: float = 0.02
    clusters: int = 3  # the target's clusters inside an opened receptacle given a second look, heaviest first
    prior_weight: float = 0.05  # belief = (1 - w) GMM mass + w uniform
    prior: str = "uniform"  # or "semantic": the language prior, mixed by evidence (memory.recall)
    half_life: float | None = None  # days a sighting takes to count half; None: a static memory
    q: float = 0.95  # probability that looking into the right receptacle finds the object
    # sim seconds the search policies charge for opening, looking into and closing a door or drawer
    # (`bench open`: an open takes about 20 s of sim time, median, on layouts 0-9; a close about as
    # long), and for looking at a surface; travel is charged at 0.5 m/s
    open_time_s: float = 40.0
    look_time_s: float = 2.0
    home_speed: float = HOME_SPEED  # m/s of travel over a home's floor plan (a kitchen: 0.5 m/s in a straight line)
    max_searches: int | None = None  # default: every stop once
    record_others: bool = True  # detections of other objects go into memory too

    def __post_init__(self) -> None:
        if self.prior not in PRIORS:
            raise ValueError(f"unknown prior {self.prior!r}; use {' or '.join(PRIORS)}")


@dataclass
class SearchStep:
    """One receptacle (stop) searched."""

    chosen: str  # the receptacle the policy chose
    seen: list[str]  # every receptacle opened with it (the fridge's shelves share a door)
    belief: dict[str, float]  # the belief before choosing
    opened: bool | None  # open enough to look in (articulate.can_look_in); None: a surface, nothing to open
    skills: list[dict] = field(default_factory=list)
    views: int = 0
    found: bool = False
    rejected: bool = False  # the target was detected here but did not survive the second look
    reject_reason: str = ""  # why (perception.verify.rejection): point out of view, occluded, low score
    detection: dict | None = None
    others: list[dict] = field(default_factory=list)
    sim_time: float = 0.0  # robot sim seconds at the end of the step
    wall_s: float = 0.0


@dataclass
class FindResult:
    query: str
    target: str
    policy: str
    found: bool
    reason: str
    receptacle: str | None = None
    position: list[float] | None = None  # the find in the memory frame (every receptacle closed), as truth's
    seen_at: list[float] | None = None  # where it was seen (the drawer open)
    truth: dict | None = None
    correct: bool | None = None  # the detected receptacle is where the object really is
    opened: int = 0  # receptacles opened (doors and drawers) until found
    searched: int = 0  # stops searched (surfaces included)
    skill_failures: int = 0
    sim_seconds: float = 0.0
    wall_seconds: float = 0.0
    memory_sightings: int = 0  # sightings of the target the belief was fitted on
    recorded: int = 0  # sightings appended to memory in this episode
    steps: list[SearchStep] = field(default_factory=list)
    path: list[list[float]] = field(default_factory=list)  # the base's (x, y) every PATH_EVERY steps, start and end

    def to_json(self) -> dict:
        d = {k: getattr(self, k) for k in ("query", "target", "policy", "found", "reason", "receptacle", "position",
                                            "seen_at", "truth", "correct", "opened", "searched", "skill_failures",
                                            "memory_sightings", "recorded", "path")}
        d["position_frame"] = "memory"
        d["sim_seconds"] = round(self.sim_seconds, 2)
        d["wall_seconds"] = round(self.wall_seconds, 2)
        d["steps"] = [{**s.__dict__, "belief": {k: round(v, 4) for k, v in s.belief.items()},
                       "wall_s": round(s.wall_s, 2), "sim_time": round(s.sim_time, 2)} for s in self.steps]
        return d


class Agent:
    """Finds an object with the robot: memory -> belief -> policy -> open -> look -> perceive."""

    def __init__(self, robot: Robot, store: ObservationStore | None, policy: str, backend, *,
                 episode: str = "0", config: AgentConfig | None = None, truth: dict[str, dict[str, float]] | None = None,
                 log: Log | None = None, on_search: Callable[[SearchStep], None] | None = None,
                 on_view: Callable[[ViewRecord], None] | None = None, day: float | None = None) -> None:
        self.robot, self.u = robot, robot.u
        self.on_view = on_view
        self.store = store
        self.day = float(day) if day is not None else store.next_day() if store is not None else 0.0
        self.policy_name = policy
        self.backend = backend
        self.episode = str(episode)
        self.config = config or AgentConfig()
        self.truth = truth or {}
        self.log = log or (lambda s: None)
        self.on_search = on_search
        self.groups = {r.id: g for g in stops(list(self.u.receptacles)) for r in g}

    def config_for(self, target: str) -> AgentConfig:
        """The config with the verification threshold and recall's min_score of `target` filled in
        (None in the config: the backend's, per object, from perception.verify)."""
        cfg = self.config
        t = verify_threshold(self.backend, target) if cfg.verify_threshold is None else float(cfg.verify_threshold)
        return replace(cfg, verify_threshold=t, min_score=t if cfg.min_score is None else cfg.min_score)

    def detection_thresholds(self, labels: Sequence[str]) -> float | dict[str, float]:
        """The config's detection threshold, or (None) the backend's of each of `labels`."""
        t = self.config.threshold
        return detection_thresholds(self.backend, labels) if t is None else float(t)

    def _now(self) -> float:
        """The memory's clock now: the agent's day plus the robot's simulated seconds."""
        return clock(self.day, self.robot.steps * self.robot.dt)

    def _position(self) -> np.ndarray:
        x, y, _ = self.robot.base_pose()
        return np.array([x, y, 0.8])

    def find(self, query: str | Query, seed: int = 0) -> FindResult:
        t0, s0 = time.perf_counter(), self.robot.steps
        self.robot.trace_every, self.robot.trace = PATH_EVERY, [self.robot.base_pose()[:2]]
        q = parse_query(query) if isinstance(query, str) else query
        check_target(q)
        target, u = q.target, self.u
        cfg = self.config_for(target)
        boxes = [r.box for r in u.receptacles]  # closed interiors, where memory keeps sightings
        ids = [b.id for b in boxes]
        referenced = referenced_receptacles(q.reference, u.receptacles) if q.reference else ids
        memory, evidence = belief_from_memory(self.store, target, boxes, cfg, self._now(), seed)
        n_mem = evidence.sightings
        truth = self.truth.get(target) or {i: 1.0 for i in ids}
        truth = {i: float(truth.get(i, 0.0)) for i in ids}
        if sum(truth.values()) <= 0:
            truth = {i: 1.0 for i in ids}
        # what a search costs: travel, plus opening and closing a door or drawer (a surface is only looked at)
        cost = CostModel(open_time=cfg.open_time_s,
                         open_times={r.id: cfg.look_time_s for r in u.receptacles if not r.articulated},
                         travel=home_travel(self.robot.env, cfg.home_speed))  # a home: over its floor plan
        policy = make_policy(self.policy_name, boxes, cost=cost, q=cfg.q, truth=truth)
        belief = policy.initial_belief(SearchContext(target, tuple(boxes), memory, evidence.receptacles))
        rng = np.random.default_rng(seed)
        labels = list(u.object_names) if cfg.record_others else [target]
        if target not in labels:
            labels.insert(0, target)
        res = FindResult(q.text, target, self.policy_name, False, "", memory_sightings=n_mem)
        gt = u.ground_truth().get(target)
        res.truth = {"receptacle": gt["receptacle"], "position": [round(float(v), 4) for v in gt["position"]]} if gt else None
        searched: set[str] = set()
        unopenable: list[str] = []
        limit = cfg.max_searches or len(set(self.groups[i][0].joint or i for i in ids))
        self.log(f"find {target!r} ({self.policy_name}, day {self.day:g}): memory has {n_mem} sightings of it"
                 + (" (semantic prior)" if cfg.prior == "semantic" else ""))
        while res.searched < limit:
            left = [i for i in ids if i not in searched]
            if not left:
                break
            # the query's reference first; the rest only if the object is not where the user said
            phase = [i for i in left if i in referenced] or left
            b = belief.restricted(phase)
            if policy.needs_truth:
                policy.truth = Belief.from_mapping(truth).restricted(phase) if sum(truth[i] for i in phase) > 0 else b
            chosen = policy.next(b, self._position(), set(ids) - set(phase), rng)
            step = self._search(chosen, b, target, labels, res, cfg)
            res.steps.append(step)
            res.searched += 1
            searched.update(step.seen)
            if step.opened is False:
                unopenable.append(chosen)
            if self.on_search:
                self.on_search(step)
            if step.found:
                break
            if step.opened is not False:  # looked and did not see it: negative evidence
                for rid in step.seen:
                    belief.update_miss(rid, cfg.q)
                    if self.store is not None:
                        self.store.add_miss(rid, time=self._now(), episode=self.episode, label=target)
        res.sim_seconds = (self.robot.steps - s0) * self.robot.dt
        res.wall_seconds = time.perf_counter() - t0
        res.path = [[round(float(x), 2), round(float(y), 2)] for x, y in [*self.robot.trace, self.robot.base_pose()[:2]]]
        self.robot.trace_every = 0
        if res.found:
            res.reason = f"found in {res.receptacle} after {res.searched} searches ({res.opened} opened)"
            if res.truth:
                res.correct = res.receptacle == res.truth["receptacle"]
        elif unopenable:
            res.reason = (f"not found after searching {res.searched} places; could not open "
                          f"{', '.join(unopenable)}, so the object may be there")
        else:
            res.reason = f"not found: searched every receptacle ({res.searched} places)"
        self.log(f"  -> {res.reason}")
        return res

    def _search(self, chosen: str, belief: Belief, target: str, labels: list[str], res: FindResult,
                cfg: AgentConfig) -> SearchStep:
        """Open `chosen` (and what shares its door), look, perceive; a find needs the second look's
        evidence to reach the verification threshold."""
        t0 = time.perf_counter()
        robot = self.robot
        group = self.groups[chosen]
        rec = group[0]
        step = SearchStep(chosen, [r.id for r in group], belief.as_dict(), None)
        self.log(f"  search {chosen} (p={belief[chosen]:.2f})" + (f" with {', '.join(step.seen[1:])}" if len(group) > 1 else ""))

        def inspect(views: list[ViewRecord]) -> None:
            step.views = len(views)
            # the target is looked for inside what was opened: a brighter look-alike elsewhere in
            # the views must not hide it (the others are sightings wherever they are)
            found = detect(robot.env, views, labels, self.backend, self.detection_thresholds(labels), cfg.voxel_size,
                           check=False, within={target: step.seen}, top=cfg.clusters) if views else {}
            s = found.get(target)
            if cfg.verify_threshold > 0:
                candidate = s is not None and s.receptacle in step.seen
                if candidate:  # the find's second look: a new head angle, then the next clusters
                    found[target] = s = verify_inside(robot, s, labels, self.backend, chosen, step.seen,
                                                      cfg.verify_threshold, self.on_view, views)
                check_sightings(found, views, labels, self.backend, skip=[target] if candidate else [])
            now = self._now()
            if cfg.record_others:
                res.recorded += record_sightings(self.store, found, self.episode, now, view_id=f"{self.episode}:{chosen}")
            else:
                res.recorded += record_sightings(self.store, {target: found.get(target)}, self.episode, now)
            step.others = [x.to_json() for k, x in found.items() if x is not None and k != target]
            if s is not None:
                step.detection = s.to_json()
            if s is not None and s.receptacle in step.seen and s.evidence < cfg.verify_threshold:
                step.rejected = True
                step.reject_reason = rejection(s.check, s.evidence, cfg.verify_threshold)
                self.log(f"    {target} seen in {s.receptacle} (score {s.score:.2f}) but not on a second look "
                         f"({step.reject_reason}): not stopping")
            elif s is not None and s.receptacle in step.seen:
                step.found = True
                res.found, res.receptacle = True, s.receptacle
                res.position = [round(float(v), 4) for v in s.position]
                res.seen_at = [round(float(v), 4) for v in s.seen_at]
            self.log(f"    {len(views)} views; {target}: " + (f"seen in {s.receptacle} (score {s.score:.2f})" if s else "not seen")
                     + (f"; also saw {', '.join(o['label'] for o in step.others)}" if step.others else ""))

        v, _ = visit(robot, group, inspect, keep_open=lambda _: step.found, log=self.log, on_view=self.on_view)
        if rec.articulated:
            step.opened = v.looked
            res.opened += 1
        skills = v.skills
        res.skill_failures += sum(not s.success for s in skills)
        step.skills = [s.to_json() for s in skills]
        step.sim_time = robot.steps * robot.dt
        step.wall_s = time.perf_counter() - t0
        return step
