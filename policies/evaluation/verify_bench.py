"""`hideseek bench verify`: how well the second look separates right detections from wrong ones,
and the threshold the loop uses (`perception.verify.VERIFY_THRESHOLDS`), chosen on training kitchens.

Per kitchen (objects placed by the habit), every receptacle is opened by staging and viewed as in
`bench localize`; every one of the 13 objects is looked for in those views through the one
pipeline. Each detection inside the opened receptacle is a *candidate*, the moment the loop would
stop: it is right when the object really is there. Each candidate gets the agent's second look
(a new view aimed at the point from the same base, a close crop of it, `perception.verify`).
A threshold is judged by the candidates it accepts: recall (accepted among right) and the false
accepts per *absent pair* (an opened receptacle and an object that is not in it: what the loop
meets each time it opens a receptacle that does not hold its target), with precision beside them.
Per object, the pair chosen is a detection threshold (of DETECTION_GRID, from the run's own up)
and the smallest verification threshold at which its false accepts per absent pair are at most
`max_false`, the pair accepting the most right candidates (0.5%: a search opens about two wrong
receptacles before the right one, so about 1% of searches would stop at a wrong one; a training
day opens all of about a dozen, so a few percent of its sightings could be false).

Staged views undercount the loop's look-alikes: the loop opens the places its memory favours,
where the habit keeps similar objects together (the fruit on one table), and looks from where
its gripper left it. So the closed loop's own candidates on training kitchens (the `candidates`
of `eval closed-loop` episode records) can raise each object's threshold further: to the smallest
at which at most `max_wrong` of that object's loop episodes met a wrong candidate it would accept.
"""
from __future__ import annotations

import time
from collections import Counter
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from perception.pipeline import locate
from perception.relevancy import file_sha256, weights_used
from perception.verify import (EVIDENCE_RULE, EVIDENCE_RULES, MIN_VERIFY_THRESHOLD, best_view, detection_threshold,
                               evidence, evidence_rule, second_look, verify_threshold)
from policies.evaluation.localize_bench import boxes_as_observed
from policies.robot.enrollment import enroll_backend, photograph_kitchen
from policies.robot.sightings import look_closely
from tasks.staging import aim_head, observe_receptacle, set_open

REPORT_LAYOUTS = range(100, 200)  # the kitchens results are reported on: never chosen on
# The detection thresholds a run chooses among per object: those of these at least its own
# (`--threshold`), which is where its candidates start.
DETECTION_GRID = (0.1, 0.15, 0.2, 0.3, 0.5)


def candidates(env, backend, seed: int, threshold: float = 0.5, top: int = 3) -> tuple[list[dict], Counter]:
    """The candidate detections of one kitchen (reset to layout `seed`), with their second looks,
    and the number of absent pairs (receptacle opened, object not in it) per object. A candidate
    is an object detected inside an opened receptacle; up to `top` of its clusters there are looked
    at, as the agent does (`clusters`), and the one with the most evidence stands for it."""
    env.reset(seed=seed, options={"layout_seed": seed})
    u = env.unwrapped
    labels = list(u.object_names)
    out, absent = [], Counter()
    for rec in u.receptacles:
        rv = observe_receptacle(env, rec.id, opened=True, leave_open=True)
        absent.update(lab for lab in labels if rv.ground_truth.get(lab, {}).get("receptacle") != rec.id)
        boxes = boxes_as_observed(env, [rv])
        inside = [b for b in boxes if b.id == rec.id]  # as the loop asks: is it in what was opened
        loc = locate(rv.open, labels, backend, boxes, u.layout.bounds(), threshold=threshold,
                     within={lab: inside for lab in labels}, top=top)
        for lab in labels:
            looked = []
            for det in [d for d in loc.candidates[lab] if d.found and d.receptacle == rec.id]:
                pos = np.asarray(det.position, float)
                v = best_view(rv.open, pos)
                crop = second_look(v, pos, lab, labels, backend) if v is not None else None
                look = None
                if v is not None:
                    x, y, yaw = v.metadata["base"]
                    aim_head(env, x, y, yaw, pos, torso=v.metadata["torso"])
                    _, look = look_closely(env, pos, lab, labels, backend, {"receptacle": rec.id})
                looked.append({"score": float(det.score), "crop": None if crop is None else crop.to_json(),
                               "look": None if look is None else look.to_json()})
            if not looked:
                continue
            truth = rv.ground_truth.get(lab, {})
            best = max(looked, key=lambda c: evidence(c["score"], c["look"]) if c["look"] else 0.0)
            out.append({"seed": int(seed), "receptacle": rec.id, "label": lab, **best,
                        "right": truth.get("receptacle") == rec.id, "truth_receptacle": truth.get("receptacle"),
                        "clusters": looked})
        if rec.joint:
            set_open(env, rec.id, 0.0)
    return out, absent


def operating_points(scores: np.ndarray, right: np.ndarray, grid: Sequence[float], absent: int) -> list[dict]:
    """Precision, recall and false accepts per absent pair of accepting candidates whose score is
    at least t, for t in grid."""
    rows = []
    for t in grid:
        acc = scores >= t
        wrong = int((acc & ~right).sum())
        rows.append({"threshold": round(float(t), 3), "accepted": int(acc.sum()),
                     "precision": float(right[acc].mean()) if acc.any() else None,
                     "recall": float(acc[right].mean()) if right.any() else None,
                     "wrong_accepted": wrong, "false_per_absent_pair": wrong / absent if absent else None})
    return rows


def choose(rows: list[dict], max_false: float) -> dict | None:
    """The smallest threshold with at most `max_false` false accepts per absent pair (None: none)."""
    ok = [r for r in rows if r["false_per_absent_pair"] is not None and r["false_per_absent_pair"] <= max_false]
    return min(ok, key=lambda r: r["threshold"]) if ok else None


def look_scores(cases: Sequence[dict], detection: float | Sequence[float], rule: str | None = EVIDENCE_RULE,
                key: str = "look") -> np.ndarray:
    """Per candidate, the most evidence under `rule` of its clusters whose fused score reaches the
    detection threshold (`detection`: one, or one per candidate; 0 when none does): what the loop
    detecting at that threshold would accept it on. `key`: the second look ("look") or the crop."""
    det = np.broadcast_to(np.asarray(detection, float), (len(cases),))
    return np.array([max([evidence(k["score"], k[key], rule) if k[key] else 0.0
                          for k in c.get("clusters", [c]) if k["score"] >= d] or [0.0])
                     for c, d in zip(cases, det)])


def choose_per_object(cases: Sequence[dict], absent: Counter, grid: Sequence[float], max_false: float,
                      detections: Sequence[float], rule: str = EVIDENCE_RULE) -> dict:
    """Per object, the pair (detection threshold of `detections`, verification threshold of `grid`, at
    least MIN_VERIFY_THRESHOLD) that accepts the most of its right candidates with at most
    `max_false` false accepts per absent pair of that object: at each detection threshold the
    smallest verification threshold that keeps within it; on a tie the one with fewer false accepts,
    then the lower detection threshold (staged views undercount the loop's faint views, an object
    at the edge of what it opened; a lower threshold costs only second looks). Returns them and the
    operating point of them all."""
    labels = np.asarray([c["label"] for c in cases])
    right = np.array([c["right"] for c in cases], bool)
    grid = [t for t in grid if t >= MIN_VERIFY_THRESHOLD]
    objects = {}
    for lab in sorted(absent):
        m = labels == lab
        mine = [c for c, k in zip(cases, m) if k]
        picks = [{"detection_threshold": float(d), **p} for d in sorted(detections)
                 if (p := choose(operating_points(look_scores(mine, d, rule), right[m], grid, absent[lab]), max_false))]
        pick = max(picks, key=lambda p: (p["recall"] or 0.0, -p["wrong_accepted"]))  # the first best: the lowest
        objects[lab] = {**pick, "candidates": int(m.sum()), "right": int(right[m].sum()), "absent_pairs": absent[lab]}
    det = [objects[lab]["detection_threshold"] for lab in labels]
    t = np.array([objects[lab]["threshold"] for lab in labels], float)
    return {"objects": objects, **accepting(look_scores(cases, det, rule), right, t, sum(absent.values()))}


def accepting(look: np.ndarray, right: np.ndarray, thresholds: np.ndarray, absent: int) -> dict:
    """The operating point of accepting each candidate whose look reaches its own threshold."""
    acc = look >= thresholds
    wrong = int((acc & ~right).sum())
    return {"accepted": int(acc.sum()), "precision": float(right[acc].mean()) if acc.any() else None,
            "recall": float(acc[right].mean()) if right.any() else None,
            "wrong_accepted": wrong, "false_per_absent_pair": wrong / absent if absent else None}


def _same_network(ran: dict | None, here: dict | None) -> bool:
    """Whether a run's recorded relevancy weights (`weights_used`) hold the network of `here`'s: the
    same file, the same recorded network, or (runs from before networks were recorded) the file the
    run names, unchanged, with that network. Weights of a backend that records no network match only
    the very file."""
    from perception.relevancy.learned import weights_network_sha256

    if ran is None or here is None:
        return ran is None and here is None
    if ran.get("sha256") == here.get("sha256"):
        return True
    if not here.get("network_sha256"):
        return False
    if ran.get("network_sha256"):
        return ran["network_sha256"] == here["network_sha256"]
    # a weights file the run names, read only if its hash is the recorded one (the file that run loaded)
    path = Path(ran.get("path", ""))
    return (path.is_file() and file_sha256(path) == ran.get("sha256")
            and weights_network_sha256(path) == here["network_sha256"])


def loop_candidates(runs: Sequence[dict], backend: str, world: dict | None = None,
                    weights: dict | None = None, enroll: int = 0) -> tuple[list[dict], Counter]:
    """The stops the closed loop considered in `runs` (`eval closed-loop` JSON), each with its
    object, and the number of episodes per object. The runs must be on training kitchens of `world`
    (a World's dict; None: classic) and use the backend of this name: thresholds are chosen where
    nothing is reported, for the world they are used in. With `weights` (the backend's
    `weights_used`), they must also have used its network and its crop classifier: the stops'
    evidence is those models' (a calibrated copy of the weights is the same network). The runs must
    have enrolled as many views per object as `enroll` (0: none): an enrolled search's scores are
    another model's than a category search's."""
    from tasks.world import World

    want = World.of(world).to_dict()
    cases, episodes = [], Counter()
    for run in runs:
        if run.get("interrupted"):
            raise ValueError("a loop run was interrupted (its summary is partial): finish it with the same "
                             "command, then choose thresholds on it")
        relevancy = run.get("suite", {}).get("relevancy")
        if relevancy != backend:
            raise ValueError(f"a loop run used relevancy {relevancy!r}, not {backend!r}: its candidates say nothing "
                             f"about {backend!r}'s second look")
        ran_enroll = int(run.get("suite", {}).get("enroll") or 0)
        if ran_enroll != enroll:
            raise ValueError(f"a loop run enrolled {ran_enroll} views per object, not {enroll}: choose --enroll "
                             f"{enroll}'s thresholds on loop runs made with --enroll {enroll}")
        if weights is not None:
            if "weights" not in run:
                raise ValueError("a loop run records no weights (it predates that record): rerun it with "
                                 "`hideseek eval closed-loop` before choosing thresholds on it")
            ran = run["weights"] or {}
            if not _same_network(ran.get("relevancy"), weights.get("relevancy")):
                raise ValueError(f"a loop run used relevancy weights {(ran.get('relevancy') or {}).get('path')}, another "
                                 f"network than {(weights.get('relevancy') or {}).get('path')}'s: choose its thresholds "
                                 "on loop runs of this network (HIDESEEK_LEARNED_WEIGHTS)")
            mine, theirs = (weights.get("crops") or {}).get("sha256"), (ran.get("crops") or {}).get("sha256")
            if mine != theirs:
                raise ValueError(f"a loop run used crop classifier {(ran.get('crops') or {}).get('path', 'none')}, not "
                                 f"{(weights.get('crops') or {}).get('path', 'none')}: set HIDESEEK_CROP_WEIGHTS to the one "
                                 "the thresholds are for")
        ran = World.of(run.get("suite", {}).get("world")).to_dict()
        if ran != want:
            raise ValueError(f"a loop run was made in world {World.of(ran).label()}, not {World.of(want).label()}: "
                             "choose a world's thresholds on its own runs")
        for ep in run.get("episodes", []):
            if ep.get("skipped") or "candidates" not in ep:
                continue
            if ep["layout"] in REPORT_LAYOUTS:
                raise ValueError(f"a loop run has held-out layout {ep['layout']} (100-199 are for reporting): "
                                 f"choose thresholds on training kitchens (0-99, 1000+)")
            episodes[ep["object"]] += 1
            cases += [{"layout": ep["layout"], "policy": ep["policy"], "label": ep["object"], **c}
                      for c in ep["candidates"] if c.get("evidence") is not None]
    return cases, episodes


def loop_evidence(stop: dict) -> float:
    """A loop stop's evidence under the rule its look records (else EVIDENCE_RULE), recomputed from
    its fused score and second look (records of runs older than that record hold only an evidence
    of another rule)."""
    if stop.get("second_look") is None or stop.get("score") is None:
        raise ValueError(f"a loop stop at {stop.get('receptacle')!r} has no fused score and second look: the run "
                         "predates them; rerun `hideseek eval closed-loop` on training layouts")
    return evidence(stop["score"], stop["second_look"])


def raise_for_loop(thresholds: dict[str, float], cases: Sequence[dict], episodes: Counter, grid: Sequence[float],
                   max_wrong: float) -> dict:
    """Per object, the smallest threshold of `grid`, at least its staged one, at which at most
    `max_wrong` of its loop episodes hold a wrong candidate it would accept (an episode stops at its
    first accepted candidate, so each wrong one accepted is a wrong find)."""
    objects = {}
    for lab, t0 in sorted(thresholds.items()):
        mine = [c for c in cases if c["label"] == lab]
        wrong = np.array([loop_evidence(c) for c in mine if not c["right"]], float)
        right = np.array([loop_evidence(c) for c in mine if c["right"]], float)
        allowed = max_wrong * episodes[lab]
        t = min((g for g in grid if g >= t0 and (wrong >= g).sum() <= allowed), default=1.0)
        objects[lab] = {"threshold": round(float(t), 3), "staged": t0, "episodes": episodes[lab],
                        "right": int(right.size), "right_accepted": int((right >= t).sum()),
                        "wrong": int(wrong.size), "wrong_accepted": int((wrong >= t).sum()),
                        "wrong_accepted_at_staged": int((wrong >= t0).sum())}
    total = {k: sum(o[k] for o in objects.values())
             for k in ("episodes", "right", "right_accepted", "wrong", "wrong_accepted", "wrong_accepted_at_staged")}
    return {"max_wrong_per_episode": max_wrong, "objects": objects, **total}


def bench_verify(env, seeds: Sequence[int], backend, max_false: float = 0.005, threshold: float = 0.5,
                 progress: Callable | None = None, loop: Sequence[dict] = (), max_wrong: float = 0.02,
                 top: int = 3, enroll: int = 0) -> dict:
    """Candidates over `seeds`, and the operating points of the fused score alone, the crop and
    the new look; the chosen threshold is the new look's (the one the agent applies to a find),
    raised by the `loop` runs' stops (`raise_for_loop`) when any are given. `enroll` > 0: each
    kitchen's objects are enrolled first (that many photographs each, as `--enroll` does in the
    loop), so the thresholds are chosen on the scores an enrolled search sees (`choose_thresholds`)."""
    t0 = time.perf_counter()
    from_loop = loop_candidates(loop, backend.name, env.unwrapped.world.to_dict(),  # bad runs fail first
                                weights_used(backend), enroll)
    cases: list[dict] = []
    per_label: Counter = Counter()
    enrolled: dict[str, dict] = {}
    for seed in (progress(seeds) if progress else seeds):
        if enroll:
            enrolled[str(seed)] = enroll_backend(backend, photograph_kitchen(seed, env.unwrapped.world, enroll))
        c, a = candidates(env, backend, seed, threshold, top)
        cases, per_label = cases + c, per_label + a
    # the backend's own thresholds are judged as they stand: its enrolled ones while enrolled
    out = choose_thresholds(cases, per_label, backend, threshold, max_false, from_loop if loop else None,
                            max_wrong, bool(enroll))
    if enroll:  # the last kitchen's objects would stay enrolled
        enroll_backend(backend, None)
    return {"relevancy": backend.name, "seeds": [int(s) for s in seeds], **out, "clusters": top,
            "weights": weights_used(backend),
            "enroll": int(enroll), **({"enrolled": enrolled} if enroll else {}),
            "wall_s": round(time.perf_counter() - t0, 1),
            "views_taken_by": "staging (tasks.staging: teleported robot and joints)"}


def choose_thresholds(cases: Sequence[dict], per_label: Counter, backend, threshold: float, max_false: float,
                      loop: tuple[list[dict], Counter] | None = None, max_wrong: float = 0.02,
                      enrolled: bool = False) -> dict:
    """What `bench verify` reports of its candidates (`cases`, with `per_label` absent pairs per
    object): operating points, each evidence rule's per-object thresholds, the chosen ones (raised
    by the `loop` candidates and episodes, `loop_candidates`, when given) and how the backend's
    own do. Without enrollment the thresholds are EVIDENCE_RULE's (the learned backend's); with
    (`enrolled`) the rule is the one accepting the most right candidates (EVIDENCE_RULE on a tie),
    recorded beside them: an enrolled object's fused score and look are not the category's. Pure:
    a saved run's cases give the same choice again (`cases_of`)."""
    absent = sum(per_label.values())
    right = np.array([c["right"] for c in cases], bool)
    grid = np.round(np.arange(0.0, 1.0001, 0.02), 3)

    detections = sorted({threshold, *(d for d in DETECTION_GRID if d >= threshold)})
    look = look_scores(cases, threshold, EVIDENCE_RULE)
    points = {"score": operating_points(np.array([c["score"] for c in cases]), right, grid, absent),
              "crop": operating_points(look_scores(cases, threshold, EVIDENCE_RULE, key="crop"), right, grid, absent),
              "look": operating_points(look, right, grid, absent)}
    chosen = {k: choose(v, max_false) for k, v in points.items()}
    # every evidence rule, each with its own per-object thresholds (the choice of EVIDENCE_RULE)
    by_rule, full = {}, {}
    for rule in EVIDENCE_RULES:
        r = full[rule] = choose_per_object(cases, per_label, grid, max_false, detections, rule)
        by_rule[rule] = {**{k: v for k, v in r.items() if k != "objects"},
                         "thresholds": {k: v["threshold"] for k, v in r["objects"].items()},
                         "detection_thresholds": {k: v["detection_threshold"] for k, v in r["objects"].items()},
                         "recall_per_object": {k: v["recall"] for k, v in r["objects"].items()}}
    rule = EVIDENCE_RULE
    if enrolled:
        rule = max(EVIDENCE_RULES, key=lambda k: ((by_rule[k]["recall"] or 0.0), k == EVIDENCE_RULE))
    per_object = full[rule]
    chosen_thresholds = {k: v["threshold"] for k, v in per_object["objects"].items()}
    chosen_detection = {k: v["detection_threshold"] for k, v in per_object["objects"].items()}
    labels = [c["label"] for c in cases]
    loop_choice = None
    if loop:
        loop_choice = raise_for_loop(chosen_thresholds, *loop, grid, max_wrong)
        chosen_thresholds = {k: v["threshold"] for k, v in loop_choice["objects"].items()}
        t = np.array([chosen_thresholds[lab] for lab in labels], float)
        at = look_scores(cases, [chosen_detection[lab] for lab in labels], rule)
        loop_choice["staged"] = accepting(at, right, t, absent)  # the raised thresholds on the staged candidates
    # the backend's own thresholds (its enrolled ones while enrolled), under its own rule per object
    shipped = np.array([verify_threshold(backend, lab) for lab in labels], float)
    shipped_look = np.array([look_scores([c], detection_threshold(backend, c["label"]), evidence_rule(backend, c["label"]))[0]
                             for c in cases])
    return {"candidates": len(cases), "right": int(right.sum()), "wrong": int((~right).sum()), "absent_pairs": absent,
            "max_false_per_absent_pair": max_false, "detection_threshold": threshold,
            "without_second_look": {"precision": float(right.mean()) if len(right) else None},
            "chosen": chosen, "chosen_threshold": None if chosen["look"] is None else chosen["look"]["threshold"],
            "per_object": per_object, "evidence_rule": rule, "per_evidence_rule": by_rule,
            "loop": loop_choice, "chosen_thresholds": chosen_thresholds,
            "chosen_detection_thresholds": chosen_detection,
            "shipped_thresholds": accepting(shipped_look, right, shipped, absent), "operating_points": points,
            "per_case": list(cases)}


def cases_of(run: dict) -> tuple[list[dict], Counter]:
    """A saved `bench verify` run's candidates and absent pairs per object (what `choose_thresholds`
    takes), to choose again without the simulator."""
    if "per_case" not in run or "per_object" not in run:
        raise ValueError("not a `bench verify --json` run (no per_case and per_object)")
    absent = Counter({lab: int(o["absent_pairs"]) for lab, o in run["per_object"]["objects"].items()})
    return list(run["per_case"]), absent
