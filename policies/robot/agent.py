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
from typing import Callable, Mapping, Sequence

import numpy as np

from memory.belief import Belief
from memory.boxes import Box
from memory.recall import belief_for
from memory.store import ObservationStore, clock
from perception import Query, parse_query
from perception.pipeline import locate
from perception.query import receptacles_for
from perception.text import PRIORS, language_prior
from perception.camera import View
from perception.verify import (LOOK_MAGNIFICATION, SecondLook, best_view, detection_thresholds, evidence, rejection,
                               second_look, verify_threshold)
from policies.robot.search import CostModel, make_policy
from policies.robot.skills.look import look_at
from policies.robot.skills.robot import Robot, SkillResult
from policies.robot.sweep import ViewRecord, greedy_order, stops, visit
from tasks.camera import capture_view, max_zoom
from tasks.objects import OBJECT_NAMES
from tasks.receptacles import boxes_at

Log = Callable[[str], None]


# ------------------------------------------------------------------------------------ perception
@dataclass
class Sighting:
    """One object seen: world position as if its receptacle were closed (memory's frame).

    `score` is the fused detection's relevancy; `check` the second look at it (`perception.verify`),
    whose score is the evidence the sighting carries into memory and the find's test."""

    label: str
    position: np.ndarray  # memory frame: a drawer's contents mapped back to the closed drawer
    seen_at: np.ndarray  # where it was seen (the drawer open)
    receptacle: str | None
    score: float
    check: SecondLook | None = None
    # the next clusters of the label inside the receptacle asked about (`detect(within=, top=)`),
    # heaviest first: where the object may be when this one is a look-alike
    alternatives: list["Sighting"] = field(default_factory=list)

    @property
    def evidence(self) -> float:
        """What the sighting is worth: the detection's score and its second look, combined by
        `perception.verify.evidence` (the detection's score without a look)."""
        return evidence(self.score, self.check)

    def to_json(self) -> dict:
        return {"label": self.label, "position": [round(float(v), 4) for v in self.position],
                "seen_at": [round(float(v), 4) for v in self.seen_at], "receptacle": self.receptacle,
                "score": round(float(self.score), 4), "evidence": round(self.evidence, 4),
                "second_look": None if self.check is None else self.check.to_json(), "frame": "memory (closed)"}


def _joint_at_views(u, views: Sequence[ViewRecord]) -> dict[str, float]:
    """Each joint's position as it was in the opened views (the largest opening seen), by joint name
    as `tasks.receptacles.boxes_at` takes it; a joint no view opened is absent (closed)."""
    q: dict[str, float] = {}
    for v in views:
        joint = u.receptacle(v.receptacle).joint
        if joint and v.opened and v.joint_position is not None:
            q[joint] = max(q.get(joint, v.joint_position), v.joint_position)
    return q


def to_memory_frame(rec, q: float, p: np.ndarray) -> np.ndarray:
    """A point seen inside `rec` at joint position q, moved with the receptacle to where it is closed
    (drawers carry their contents; for a door's shelves this is the identity)."""
    b_q, b_0 = rec.box_at(q), rec.box_at(0.0)
    local = np.asarray(b_q.rotation).T @ (np.asarray(p, float) - np.asarray(b_q.center))
    return np.asarray(b_0.center) + np.asarray(b_0.rotation) @ local


def detect(env, views: Sequence[ViewRecord], labels: Sequence[str], backend,
           threshold: float | Mapping[str, float] = 0.5, voxel_size: float = 0.02, check: bool = True,
           within: dict[str, Sequence[str]] | None = None, top: int = 1) -> dict[str, Sighting | None]:
    """Relevancy of every label in the opened views, fused, localised against the receptacles' boxes
    as they were in the views (a label of `within` only inside the receptacles of those ids, with
    up to `top` - 1 further clusters, there or anywhere, as the sighting's `alternatives`); with `check`, each
    detection looked at again in a close crop of the view that sees it best
    (`perception.verify.second_look`). Returns label -> Sighting (None: not seen)."""
    u = env.unwrapped
    seen = [v for v in views if v.opened]
    out: dict[str, Sighting | None] = {lab: None for lab in labels}
    if not seen:
        return out
    q = _joint_at_views(u, seen)
    boxes = boxes_at(list(u.receptacles), q)
    by_id = {b.id: b for b in boxes}
    located = locate([v.view for v in seen], labels, backend, boxes, u.layout.bounds(), threshold=threshold,
                     voxel_size=voxel_size, within={k: [by_id[i] for i in ids] for k, ids in (within or {}).items()},
                     top=top)

    def sighting(lab: str, det) -> Sighting:
        pos = np.asarray(det.position, float)
        rec = u.receptacle(det.receptacle) if det.receptacle else None
        mem = to_memory_frame(rec, rec.joint_in(q), pos) if rec else pos
        return Sighting(lab, mem, pos, det.receptacle, float(det.score))

    for lab, det in located.detections.items():
        if not det.found or det.position is None:
            continue
        out[lab] = sighting(lab, det)
        out[lab].alternatives = [sighting(lab, d) for d in located.candidates[lab][1:] if d.found]
    if check:
        check_sightings(out, seen, labels, backend)
    return out


def check_sightings(found: dict[str, Sighting | None], views: Sequence[ViewRecord], labels: Sequence[str],
                    backend, skip: Sequence[str] = ()) -> None:
    """Each sighting (but those of `skip`) looked at again in a close crop of the view that sees it
    best (`perception.verify.second_look`); one that does not reach its object's threshold
    (`verify_threshold`) is replaced by the first of its `alternatives` that does, else by the one
    of them all with the most evidence."""
    seen = [r.view for r in views if r.opened]
    name = getattr(backend, "name", "")

    def look(c: Sighting) -> SecondLook | None:
        v = best_view(seen, c.seen_at)
        return None if v is None else second_look(v, c.seen_at, c.label, labels, backend)

    for lab, s in list(found.items()):
        if s is not None and lab not in skip:
            found[lab] = first_verified([s, *s.alternatives], look, verify_threshold(name, lab)) or s


def first_verified(candidates: Sequence[Sighting], look: Callable[[Sighting], SecondLook | None],
                   threshold: float) -> Sighting | None:
    """The candidates given their second look (`look`; None: nothing sees it) in turn until one
    reaches `threshold`: that one, else the one looked at with the most evidence (None: none was)."""
    looked = []
    for c in candidates:
        if (check := look(c)) is None:
            continue
        c.check = check
        looked.append(c)
        if c.evidence >= threshold:
            return c
    return max(looked, key=lambda c: c.evidence) if looked else None


def look_closely(env, point, label: str, labels: Sequence[str], backend,
                 metadata: dict | None = None) -> tuple[View, SecondLook]:
    """The second look from where the head points now: a render zoomed as far as the sensor's
    native density allows, cropped for the rest of LOOK_MAGNIFICATION. A small object (keys, a fork)
    gets real pixels, not an upsampled search view's."""
    optical = min(LOOK_MAGNIFICATION, max_zoom(env))
    view = capture_view(env, metadata, zoom=optical)
    return view, second_look(view, point, label, labels, backend, zoom=LOOK_MAGNIFICATION / optical)


def look_again(robot: Robot, s: Sighting, labels: Sequence[str], backend, receptacle: str,
               on_view: Callable[[ViewRecord], None] | None = None,
               views: Sequence[ViewRecord] = ()) -> SecondLook:
    """Aim the head at the detected point (a new head angle) from where the views were taken, take
    a zoomed view and look closely. When that view does not see the point (out of view, or
    occluded: the head's new angle moves the camera), the look is a crop of the one of `views`
    (those the detection came from) that sees it best: a point seen once is not rejected because
    the new angle hides it."""
    look_at(robot, s.seen_at, s.label)
    view, look = look_closely(robot.env, s.seen_at, s.label, labels, backend,
                              {"receptacle": receptacle, "opened": True, "second_look": s.label})
    if on_view:
        on_view(ViewRecord(view, receptacle, True, None, robot.steps * robot.dt))
    look = replace(look, source="zoomed")
    if not look.visible and (first := best_view([r.view for r in views if r.opened], s.seen_at)) is not None:
        again = second_look(first, s.seen_at, s.label, labels, backend)
        if again.visible:
            return replace(again, source="first view")
    return look


def verify_inside(robot: Robot, s: Sighting, labels: Sequence[str], backend, chosen: str, seen: Sequence[str],
                  threshold: float, on_view: Callable[[ViewRecord], None] | None = None,
                  views: Sequence[ViewRecord] = ()) -> Sighting | None:
    """The second look (`look_again`) at a detection's heaviest cluster, then at its next ones inside
    `seen` (what was opened) until one reaches `threshold` (the heaviest can be a look-alike beside
    it); returns the first that does, else the one with the most evidence. `views`: the views the
    detection came from, looked at when the new angle does not see a point."""
    return first_verified([s, *[a for a in s.alternatives if a.receptacle in seen]],
                          lambda c: look_again(robot, c, labels, backend, chosen, on_view, views), threshold)


def revisit_doubtful(robot: Robot, found: dict[str, Sighting | None], labels: Sequence[str], backend,
                     clusters: int = 3, receptacles: Sequence[str] | None = None, log: Log | None = None,
                     on_view: Callable[[ViewRecord], None] | None = None) -> tuple[list[str], list[SkillResult]]:
    """Sightings whose evidence is below their object's threshold (`verify_threshold`: a crop of the
    sweep's views confirmed none of their clusters) looked for again as a search would: each stop
    holding one of their clusters is revisited once, reopened with the gripper and seen again, the
    object detected inside it and its `clusters` heaviest there given a zoomed second look
    (`look_again`). A crop of a 320x240 view has too few pixels of a bowl deep in a cabinet or of
    the keys on a shelf; the zoomed look sees them. Each such sighting becomes the first revisited
    find that reaches the threshold (stops in the order of its clusters' mass), else the candidate
    with the most evidence. Only clusters in `receptacles` are revisited (None: anywhere; a day
    that sweeps some receptacles goes back to those only). Returns the stops revisited, in order,
    and the skills it took (the opens and closes)."""
    u, name = robot.u, getattr(backend, "name", "")
    doubtful = {lab: [s, *s.alternatives] for lab, s in found.items()
                if s is not None and s.evidence < verify_threshold(name, lab)}
    groups = {r.id: g for g in stops(list(u.receptacles)) for r in g}
    wanted: dict[str, set[str]] = {}  # stop (its first receptacle) -> the doubtful labels to look for there
    for lab, cands in doubtful.items():
        for c in cands:
            if c.receptacle is not None and (receptacles is None or c.receptacle in receptacles):
                wanted.setdefault(groups[c.receptacle][0].id, set()).add(lab)
    tour = [g[0].id for g in greedy_order([groups[k] for k in wanted], robot.base_pose()[:2])]
    thresholds = detection_thresholds(name, labels)
    finds: dict[str, dict[str, Sighting]] = {lab: {} for lab in doubtful}  # label -> stop -> its find there
    skills: list[SkillResult] = []
    for stop in tour:
        group, rec = groups[stop], groups[stop][0]
        ids, labs = [r.id for r in group], sorted(wanted[stop])
        if log:
            log(f"  again at {rec.joint or stop}: {', '.join(labs)}")

        def inspect(views: list[ViewRecord]) -> None:
            here = detect(robot.env, views, labels, backend, thresholds, check=False,
                          within={lab: ids for lab in labs}, top=clusters)
            for lab in labs:
                if (s := here.get(lab)) is None or s.receptacle not in ids:
                    continue
                best = verify_inside(robot, s, labels, backend, stop, ids, verify_threshold(name, lab), on_view,
                                     views)
                if best is not None:
                    finds[lab][stop] = best
                    if log:
                        log(f"    {lab} in {best.receptacle}: evidence {best.evidence:.2f}")

        v, _ = visit(robot, group, inspect, log=log, on_view=on_view)
        skills += v.skills
    for lab, cands in doubtful.items():
        t = verify_threshold(name, lab)
        order = list(dict.fromkeys(groups[c.receptacle][0].id for c in cands if c.receptacle is not None))
        again = [finds[lab][k] for k in order if k in finds[lab]]
        pool = [c for c in cands if c.check is not None] + again
        found[lab] = next((c for c in again if c.evidence >= t), None) or max(pool, key=lambda c: c.evidence,
                                                                               default=found[lab])
    return tour, skills


def record_sightings(store: ObservationStore | None, sightings: dict[str, Sighting | None], episode: str,
                     time: float, view_id: str | None = None) -> int:
    """Append every sighting to the memory in one transaction, at `time` (the store's clock, days),
    each with its evidence as its score (the memory's recall weighs and rejects by it); returns how many."""
    from memory.store import Observation

    rows = [Observation(s.label, tuple(float(v) for v in s.position), s.receptacle, s.evidence, time, episode, view_id)
            for s in sightings.values() if s is not None]
    if store is not None and rows:
        store.add_observations(rows)
    return len(rows)


# ------------------------------------------------------------------------------------ memory -> belief
def belief_from_memory(store: ObservationStore | None, target: str, boxes: Sequence[Box],
                       config: AgentConfig | None = None, now: float | None = None,
                       seed: int = 0) -> tuple[Belief, int]:
    """The belief over receptacles for `target` at `now` (days): `memory.recall.belief_for` with the
    config's forgetting (half_life None: a static memory, misses not read back) and prior (uniform:
    none; semantic: the language prior of `perception.text`). Returns (belief, sightings used)."""
    cfg = config or AgentConfig()
    prior = language_prior(target, boxes) if cfg.prior == "semantic" else None
    belief, evidence = belief_for(store, target, boxes, now=now, half_life=cfg.half_life, miss_weight=cfg.q,
                                  prior=prior, prior_weight=cfg.prior_weight, min_score=cfg.min_score, seed=seed)
    return belief, evidence.sightings


def restrict(belief: Belief, ids: Sequence[str]) -> Belief:
    """The belief conditioned on the object being in one of `ids` (what "in the fridge" means)."""
    keep = set(ids)
    p = np.array([p if i in keep else 0.0 for i, p in zip(belief.ids, belief.p)])
    if p.sum() <= 0:
        p = np.array([1.0 if i in keep else 0.0 for i in belief.ids])
    return Belief(belief.ids, p)


# ------------------------------------------------------------------------------------ the agent
def check_target(query: Query) -> None:
    """The query's target must be one of the kitchen's objects."""
    if query.target not in OBJECT_NAMES:
        raise ValueError(f"unknown object {query.target!r} in query {query.text!r}; "
                         f"known objects: {', '.join(OBJECT_NAMES)}")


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

    def to_json(self) -> dict:
        d = {k: getattr(self, k) for k in ("query", "target", "policy", "found", "reason", "receptacle", "position",
                                            "seen_at", "truth", "correct", "opened", "searched", "skill_failures",
                                            "memory_sightings", "recorded")}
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
        cfg, name = self.config, getattr(self.backend, "name", "")
        t = verify_threshold(name, target) if cfg.verify_threshold is None else float(cfg.verify_threshold)
        return replace(cfg, verify_threshold=t, min_score=t if cfg.min_score is None else cfg.min_score)

    def detection_thresholds(self, labels: Sequence[str]) -> float | dict[str, float]:
        """The config's detection threshold, or (None) the backend's of each of `labels`."""
        t = self.config.threshold
        return detection_thresholds(getattr(self.backend, "name", ""), labels) if t is None else float(t)

    def _now(self) -> float:
        """The memory's clock now: the agent's day plus the robot's simulated seconds."""
        return clock(self.day, self.robot.steps * self.robot.dt)

    def _position(self) -> np.ndarray:
        x, y, _ = self.robot.base_pose()
        return np.array([x, y, 0.8])

    def find(self, query: str | Query, seed: int = 0) -> FindResult:
        t0, s0 = time.perf_counter(), self.robot.steps
        q = parse_query(query) if isinstance(query, str) else query
        check_target(q)
        target, u = q.target, self.u
        cfg = self.config_for(target)
        boxes = [r.box for r in u.receptacles]  # closed interiors, where memory keeps sightings
        ids = [b.id for b in boxes]
        referenced = receptacles_for(q.reference, ids) if q.reference else ids
        belief, n_mem = belief_from_memory(self.store, target, boxes, cfg, self._now(), seed)
        truth = self.truth.get(target) or {i: 1.0 for i in ids}
        truth = {i: float(truth.get(i, 0.0)) for i in ids}
        if sum(truth.values()) <= 0:
            truth = {i: 1.0 for i in ids}
        # what a search costs: travel, plus opening and closing a door or drawer (a surface is only looked at)
        cost = CostModel(open_time=cfg.open_time_s,
                         open_times={r.id: cfg.look_time_s for r in u.receptacles if not r.articulated})
        policy = make_policy(self.policy_name, boxes, cost=cost, q=cfg.q, truth=truth)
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
            b = restrict(belief, phase)
            if self.policy_name == "oracle":
                policy.truth = restrict(Belief.from_mapping(truth), phase) if sum(truth[i] for i in phase) > 0 else b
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
