"""What the robot saw: detections fused from its views into sightings, the second look that checks
one (a zoomed view from a new head angle, or a crop of the view that saw it), a training day's
second visit of doubtful sightings, and writing sightings to memory.

The glue between perception (`perception.pipeline.locate`, `perception.verify`) and the robot: the
views come from `policies.robot.sweep.visit`, the positions go into memory in its closed frame
(`to_memory_frame`). The agent (`policies.robot.agent`) and a training day
(`policies.evaluation.closed_loop.explore`) use it.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable, Mapping, Sequence

import numpy as np

from memory.store import ObservationStore
from perception.camera import View
from perception.pipeline import locate
from perception.verify import (LOOK_MAGNIFICATION, SecondLook, best_view, detection_thresholds, evidence,
                               second_look, verify_threshold)
from policies.robot.skills.look import look_at
from policies.robot.skills.robot import Robot, SkillResult
from policies.robot.sweep import ViewRecord, greedy_order, stops, visit
from tasks.camera import capture_view, max_zoom
from tasks.receptacles import boxes_at

Log = Callable[[str], None]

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

    def look(c: Sighting) -> SecondLook | None:
        v = best_view(seen, c.seen_at)
        return None if v is None else second_look(v, c.seen_at, c.label, labels, backend)

    for lab, s in list(found.items()):
        if s is not None and lab not in skip:
            found[lab] = first_verified([s, *s.alternatives], look, verify_threshold(backend, lab)) or s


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
    u = robot.u
    doubtful = {lab: [s, *s.alternatives] for lab, s in found.items()
                if s is not None and s.evidence < verify_threshold(backend, lab)}
    groups = {r.id: g for g in stops(list(u.receptacles)) for r in g}
    wanted: dict[str, set[str]] = {}  # stop (its first receptacle) -> the doubtful labels to look for there
    for lab, cands in doubtful.items():
        for c in cands:
            if c.receptacle is not None and (receptacles is None or c.receptacle in receptacles):
                wanted.setdefault(groups[c.receptacle][0].id, set()).add(lab)
    tour = [g[0].id for g in greedy_order([groups[k] for k in wanted], robot.base_pose()[:2])]
    thresholds = detection_thresholds(backend, labels)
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
                best = verify_inside(robot, s, labels, backend, stop, ids, verify_threshold(backend, lab), on_view,
                                     views)
                if best is not None:
                    finds[lab][stop] = best
                    if log:
                        log(f"    {lab} in {best.receptacle}: evidence {best.evidence:.2f}")

        v, _ = visit(robot, group, inspect, log=log, on_view=on_view)
        skills += v.skills
    for lab, cands in doubtful.items():
        t = verify_threshold(backend, lab)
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
