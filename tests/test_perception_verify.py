"""The second look (perception.verify) on ray-cast views: no simulator."""
import numpy as np
import pytest

from perception.camera import intrinsics_from_fov, look_at, project
from perception.relevancy import get_backend
from perception.synthetic import SceneBox, cabinet_scene, render_boxes
from perception.verify import best_view, crop_view, detection_threshold, projects_into, second_look, verify_threshold

W, H = 160, 120
K = intrinsics_from_fov(W, H, np.deg2rad(50))
APPLE = np.array([1.5, 0.0, 0.45])


def _view(eye=(0.3, 0.0, 0.9), target=APPLE, decoy=None):
    boxes, _ = cabinet_scene(decoy_color=decoy)
    return render_boxes(boxes, K, look_at(np.array(eye), np.asarray(target)), W, H)


class LabelBackend:
    """Relevancy 1 on the pixels of a segmentation label (the 'apple' phrase may light the ball too)."""

    name = "test"

    def __init__(self, also=None):
        self.also = also or {}

    def relevancy(self, rgb, phrases, view=None):
        out = np.zeros((len(phrases), *rgb.shape[:2]), np.float32)
        for i, p in enumerate(phrases):
            for sid, lab in view.labels.items():
                if lab == p or lab in self.also.get(p, ()):
                    out[i][view.segmentation == sid] = 0.9 if lab != p else 1.0
        return out


def test_crop_keeps_the_world_geometry():
    v = _view()
    (u, vv), = project(APPLE[None], v.K, v.world_from_camera)[0]
    c = crop_view(v, (u, vv), zoom=2.0)
    assert (c.width, c.height) == (W // 2, H // 2)
    (u2, v2), = project(APPLE[None], c.K, c.world_from_camera)[0]
    x0, y0 = c.metadata["crop"][:2]
    assert u2 + x0 == pytest.approx(u) and v2 + y0 == pytest.approx(vv)
    pts, idx = c.points_world(c.segmentation == 3)
    assert len(pts) and np.linalg.norm(pts.mean(0) - APPLE) < 0.06  # the apple's visible face
    with pytest.raises(ValueError):
        crop_view(v, (u, vv), zoom=0.5)


def test_second_look_confirms_the_object_and_refuses_elsewhere():
    v = _view()
    ok = second_look(v, APPLE, "apple", ["ball"], LabelBackend())
    assert ok.visible and ok.score == pytest.approx(1.0, abs=1e-3) and ok.winner == "apple"
    # a point on the empty shelf: visible, but the apple's relevancy is not there
    empty = second_look(v, APPLE + [0.0, 0.3, 0.0], "apple", [], LabelBackend())
    assert empty.visible and empty.score == pytest.approx(0.0, abs=1e-3)
    # behind the camera: no evidence
    assert not second_look(v, [-1.0, 0.0, 0.9], "apple", [], LabelBackend()).visible


def test_a_look_alike_that_another_label_explains_is_not_evidence():
    decoy = np.array([1.0, 0.3, 0.05])
    v = _view(target=(1.2, 0.15, 0.3), decoy=(200, 30, 30))
    backend = LabelBackend(also={"apple": ["ball"]})  # "apple" lights the red ball at 0.9
    alone = second_look(v, decoy, "apple", [], backend)
    assert alone.score == pytest.approx(0.9)  # nothing to compare with: the look-alike passes
    judged = second_look(v, decoy, "apple", ["ball"], backend)
    assert judged.score == pytest.approx(0.0, abs=1e-3) and judged.winner == "ball"


def test_best_view_prefers_the_centred_one():
    a, b = _view(target=APPLE + [0, 0.35, 0]), _view()
    assert best_view([a, b], APPLE) is b
    assert projects_into(b, APPLE) < projects_into(a, APPLE)
    assert best_view([a], [-5.0, 0.0, 0.0]) is None


def test_thresholds_per_backend_and_object(monkeypatch):
    from perception import verify
    from tasks.objects import OBJECT_NAMES

    assert 0 < verify_threshold(get_backend("groundtruth").name, "keys") <= 1
    assert verify_threshold(LabelBackend().name, "apple") > 0
    for name, t in verify.VERIFY_THRESHOLDS.items():  # a table per object covers every object, within bounds
        per = t if isinstance(t, dict) else {o: t for o in OBJECT_NAMES}
        assert set(OBJECT_NAMES) <= set(per), name
        assert all(verify.MIN_VERIFY_THRESHOLD <= v <= 1 for v in per.values()), name
    for name, t in verify.DETECTION_THRESHOLDS.items():
        per = t if isinstance(t, dict) else {o: t for o in OBJECT_NAMES}
        assert set(OBJECT_NAMES) <= set(per), name
        assert all(0 < v < 1 for v in per.values()), name
    monkeypatch.setitem(verify.VERIFY_THRESHOLDS, "test", {"apple": 0.6})
    monkeypatch.setitem(verify.DETECTION_THRESHOLDS, "test", {"apple": 0.15})
    assert verify_threshold("test", "apple") == 0.6 and detection_threshold("test", "apple") == 0.15
    assert detection_threshold("no-such-backend", "apple") == verify.DEFAULT_DETECTION_THRESHOLD
    with pytest.raises(ValueError, match="bench verify"):
        verify_threshold("test", "spoon")
    with pytest.raises(ValueError, match="no detection threshold for 'spoon'"):
        detection_threshold("test", "spoon")


class TwoHigh:
    """Both phrases high on the apple's pixels; which is higher decides (as a learned model does)."""

    name = "test"

    def __init__(self, apple, ball):
        self.v = {"apple": apple, "ball": ball}

    def relevancy(self, rgb, phrases, view=None):
        out = np.zeros((len(phrases), *rgb.shape[:2]), np.float32)
        sid = next(k for k, lab in view.labels.items() if lab == "apple")
        for i, p in enumerate(phrases):
            out[i][view.segmentation == sid] = self.v[p]
        return out


def test_the_margin_is_taken_in_logits_where_near_one_relevancies_differ():
    v = _view()
    right = second_look(v, APPLE, "apple", ["ball"], TwoHigh(0.999, 0.99)).score
    wrong = second_look(v, APPLE, "apple", ["ball"], TwoHigh(0.99, 0.999)).score
    assert right > 0.85 and wrong < 0.15  # a relevancy difference of 0.009 either way


def _case(label, right, *clusters):
    """A bench candidate: its clusters as (fused score, classifier evidence of the second look)."""
    looks = [{"score": sc, "look": {"score": p, "classifier": p}} for sc, p in clusters]
    return {"label": label, "right": right, "clusters": looks, **looks[0]}


def test_bench_chooses_a_threshold_per_object():
    """The bench's rule per object: the smallest threshold (>= the floor) with at most max_false
    false accepts per absent pair of that object; a look-alike-prone object gets a higher one."""
    from collections import Counter

    from policies.evaluation.verify_bench import choose_per_object

    grid = np.round(np.arange(0, 1.0001, 0.02), 3)
    cases = [_case("bowl", True, (0.9, 0.9)), _case("bowl", True, (0.9, 0.8)), _case("bowl", False, (0.9, 0.95)),
             _case("bowl", False, (0.9, 0.93)),
             _case("keys", True, (0.9, 0.62)), _case("keys", True, (0.9, 0.7)), _case("keys", False, (0.9, 0.3))]
    out = choose_per_object(cases, Counter(bowl=100, keys=100), grid, max_false=0.01, detections=[0.5])
    bowl, keys = out["objects"]["bowl"], out["objects"]["keys"]
    assert bowl["threshold"] == pytest.approx(0.94) and bowl["wrong_accepted"] == 1  # 1 in 100 allowed
    assert keys["threshold"] == pytest.approx(0.5) and keys["recall"] == 1.0  # the floor: 0.3 is below it
    assert out["accepted"] == 3 and out["wrong_accepted"] == 1 and out["false_per_absent_pair"] == 1 / 200


def test_bench_chooses_the_detection_threshold_with_the_verification_one():
    """A faint right cluster is a candidate only at a low detection threshold; the pair that accepts
    the most right candidates within the false budget wins, ties going to fewer false accepts."""
    from collections import Counter

    from policies.evaluation.verify_bench import choose_per_object, look_scores

    cases = [_case("fork", True, (0.6, 0.9)), _case("fork", True, (0.6, 0.1), (0.12, 0.95)),  # faint, behind a look-alike
             _case("fork", False, (0.15, 0.8)),
             _case("keys", True, (0.6, 0.9)), _case("keys", False, (0.12, 0.7))]
    assert look_scores(cases, 0.1).tolist() == [0.9, 0.95, 0.8, 0.9, 0.7]
    assert look_scores(cases, 0.2).tolist() == [0.9, 0.1, 0.0, 0.9, 0.0]  # under its threshold no cluster counts
    grid = np.round(np.arange(0, 1.0001, 0.02), 3)
    out = choose_per_object(cases, Counter(fork=100, keys=100), grid, max_false=0.0, detections=[0.1, 0.2])
    fork, keys = out["objects"]["fork"], out["objects"]["keys"]
    assert (fork["detection_threshold"], fork["threshold"], fork["recall"]) == (0.1, pytest.approx(0.82), 1.0)
    assert (keys["detection_threshold"], keys["threshold"]) == (0.1, pytest.approx(0.72))  # a tie: the lower
    assert out["recall"] == 1.0 and out["wrong_accepted"] == 0
    out = choose_per_object(cases, Counter(fork=100, keys=100), grid, max_false=0.01, detections=[0.1, 0.2])
    keys = out["objects"]["keys"]  # one false accept allowed: at 0.1 it is made, at 0.2 not
    assert (keys["detection_threshold"], keys["threshold"], keys["wrong_accepted"]) == (0.2, pytest.approx(0.5), 0)


def test_enrolled_thresholds_take_the_evidence_rule_that_accepts_the_most():
    """With enrollment the bench chooses the evidence rule too (the one accepting the most right
    candidates, EVIDENCE_RULE on a tie); without it the rule stays EVIDENCE_RULE. The choice is a pure
    function of the saved candidates: `cases_of` gives them back."""
    from collections import Counter

    from perception.verify import EVIDENCE_RULE
    from policies.evaluation.verify_bench import cases_of, choose_thresholds

    def case(label, right, score, margin, p):
        look = {"score": margin, "classifier": p}
        k = {"score": score, "look": look, "crop": look}
        return {"label": label, "right": right, "clusters": [k], **k}

    # the classifier cannot tell these apart (0.9 right and wrong), the look's margin can
    cases = [case("keys", True, 0.9, 0.9, 0.9), case("keys", True, 0.9, 0.85, 0.9), case("keys", False, 0.9, 0.1, 0.9),
             case("mug", True, 0.9, 0.9, 0.9), case("mug", False, 0.9, 0.2, 0.9)]
    absent = Counter(keys=50, mug=50)
    backend = "test"
    plain = choose_thresholds(cases, absent, backend, 0.1, max_false=0.0)
    assert plain["evidence_rule"] == EVIDENCE_RULE and plain["per_object"]["recall"] == 0.0
    enrolled = choose_thresholds(cases, absent, backend, 0.1, max_false=0.0, enrolled=True)
    assert enrolled["evidence_rule"] in ("geometric", "relevancy") and enrolled["per_object"]["recall"] == 1.0
    assert enrolled["per_evidence_rule"][enrolled["evidence_rule"]]["thresholds"] == enrolled["chosen_thresholds"]
    again = choose_thresholds(*cases_of(enrolled), backend, 0.1, max_false=0.0, enrolled=True)
    assert again["chosen_thresholds"] == enrolled["chosen_thresholds"] and again["evidence_rule"] == enrolled["evidence_rule"]
    with pytest.raises(ValueError, match="not a `bench verify"):
        cases_of({"candidates": 3})


def test_a_look_carries_the_rule_its_backend_chose_for_the_label():
    """`evidence` combines a look under the rule the look records (its backend's thresholds name
    one per object), else EVIDENCE_RULE; an explicit rule still wins."""
    from dataclasses import replace

    from perception.verify import EVIDENCE_RULE, SecondLook, evidence, evidence_rule

    look = SecondLook("keys", 0.81, True, 30, "keys", classifier=0.25)
    assert look.rule == EVIDENCE_RULE and evidence(0.9, look) == pytest.approx(0.25)
    geo = replace(look, rule="geometric")
    assert evidence(0.9, geo) == pytest.approx(0.45) and evidence(0.9, geo.to_json()) == pytest.approx(0.45)
    assert evidence(0.9, geo, "classifier") == pytest.approx(0.25)
    assert evidence(0.9, {"score": 0.81, "classifier": 0.25}) == pytest.approx(0.25)  # a record from before the rule

    class Calibrated:
        name = "learned"
        thresholds = {"verification": {"keys": 0.6}, "detection": {"keys": 0.2}, "evidence_rule": {"keys": "geometric"}}

    assert evidence_rule(Calibrated(), "keys") == "geometric" and evidence_rule(Calibrated(), "mug") == EVIDENCE_RULE
    assert evidence_rule("learned", "keys") == EVIDENCE_RULE
    Calibrated.thresholds = {"evidence_rule": {"keys": "vote"}}
    with pytest.raises(ValueError, match="unknown evidence rule"):
        evidence_rule(Calibrated(), "keys")
    b = LabelBackend()
    v = _view()
    assert second_look(v, APPLE, "apple", ["apple", "ball"], b).rule == EVIDENCE_RULE


def _loop_run(episodes, relevancy="learned"):
    return {"suite": {"relevancy": relevancy}, "policies": {}, "episodes": episodes}


def test_loop_candidates_raise_thresholds_above_the_loops_wrong_stops():
    """An object whose loop episodes met a wrong candidate above its staged threshold gets the
    smallest grid threshold that rejects it; one whose loop was clean keeps the staged one."""
    from perception.verify import EVIDENCE_RULE
    from policies.evaluation.verify_bench import loop_candidates, raise_for_loop

    def stop(rid, ev, right):  # the evidence is recomputed from the fused score and the look
        look = {"score": ev if EVIDENCE_RULE == "relevancy" else 0.1, "classifier": ev}
        return {"receptacle": rid, "evidence": 0.0, "score": 0.95, "second_look": look, "stopped": True, "right": right}

    eps = [{"layout": 4, "object": "tomato", "policy": "bayes", "candidates": [stop("table_0", 0.57, False)]},
           {"layout": 5, "object": "tomato", "policy": "bayes", "candidates": [stop("fridge_shelf_0", 0.81, True)]},
           {"layout": 4, "object": "mug", "policy": "bayes",
            "candidates": [stop("drawer_0", 0.9, True),
                           {"receptacle": "drawer_1", "evidence": None, "stopped": False, "right": False}]},
           {"layout": 5, "object": "mug", "policy": "random", "skipped": True}]
    cases, episodes = loop_candidates([_loop_run(eps)], "learned")
    assert len(cases) == 3 and episodes == {"tomato": 2, "mug": 1}  # no evidence, skipped: not counted
    grid = np.round(np.arange(0, 1.0001, 0.02), 3)
    out = raise_for_loop({"tomato": 0.5, "mug": 0.68}, cases, episodes, grid, max_wrong=0.02)
    tomato, mug = out["objects"]["tomato"], out["objects"]["mug"]
    assert tomato["threshold"] == pytest.approx(0.58) and tomato["wrong_accepted_at_staged"] == 1
    assert tomato["wrong_accepted"] == 0 and tomato["right_accepted"] == 1
    assert mug["threshold"] == pytest.approx(0.68) and mug["right_accepted"] == 1
    # one wrong stop in two episodes is allowed at max_wrong 0.5: the staged threshold stands
    assert raise_for_loop({"tomato": 0.5}, cases, episodes, grid, 0.5)["objects"]["tomato"]["threshold"] == 0.5
    old = [{**c, "second_look": None} for c in cases]  # a run from before stops kept their look
    with pytest.raises(ValueError, match="predates"):
        raise_for_loop({"tomato": 0.5, "mug": 0.68}, old, episodes, grid, max_wrong=0.02)


def test_loop_candidates_refuse_held_out_kitchens_and_other_backends():
    from policies.evaluation.verify_bench import loop_candidates

    ep = {"layout": 102, "object": "keys", "policy": "bayes", "candidates": []}
    with pytest.raises(ValueError, match="held-out layout 102"):
        loop_candidates([_loop_run([ep])], "learned")
    with pytest.raises(ValueError, match="relevancy 'groundtruth'"):
        loop_candidates([_loop_run([{**ep, "layout": 4}], "groundtruth")], "learned")
    enrolled = {**_loop_run([{**ep, "layout": 4}]), "suite": {"relevancy": "learned", "enroll": 8}}
    with pytest.raises(ValueError, match="enrolled 8 views per object, not 0"):  # an enrolled run for category thresholds
        loop_candidates([enrolled], "learned")
    with pytest.raises(ValueError, match="enrolled 0 views per object, not 8"):
        loop_candidates([_loop_run([{**ep, "layout": 4}])], "learned", enroll=8)
    assert loop_candidates([enrolled], "learned", enroll=8)[1] == {"keys": 1}
    new = {"name": "new", "instances": "train", "styles": "train", "clutter": 2}
    with pytest.raises(ValueError, match="world classic, not new"):  # a classic run for the new world's thresholds
        loop_candidates([_loop_run([{**ep, "layout": 4}])], "learned", new)
    run = _loop_run([{**ep, "layout": 4}])
    run["suite"]["world"] = new
    assert loop_candidates([run], "learned", new)[1] == {"keys": 1}


def test_loop_candidates_need_the_network_and_crop_classifier_they_choose_for(tmp_path):
    """Thresholds for weights W come from loop runs of W's network (a calibrated copy of W counts: the
    same network in another file) and of the crop classifier they will be used with."""
    torch = pytest.importorskip("torch")
    from perception.relevancy import weights_used
    from perception.relevancy.learned import LearnedRelevancy, RelevancyNet, calibrate_weights, save_weights
    from policies.evaluation.verify_bench import loop_candidates

    tiny = dict(widths=(8, 8, 16, 16, 16), decoder=8, embed=8, depth=(1, 1, 1, 1))
    torch.manual_seed(0)
    w = save_weights(tmp_path / "w.pt", RelevancyNet(**tiny), {}, {})
    other = save_weights(tmp_path / "other.pt", RelevancyNet(**tiny), {}, {})
    cal = calibrate_weights(w, tmp_path / "w-cal.pt", {"keys": 0.7}, {"keys": 0.2}, {})
    here = weights_used(LearnedRelevancy(weights=w, crops=None))
    ep = {"layout": 4, "object": "keys", "policy": "bayes", "candidates": []}

    def run(weights):
        r = _loop_run([ep])
        r["weights"] = weights
        return [r]

    ran_cal = weights_used(LearnedRelevancy(weights=cal, crops=None))
    assert ran_cal["relevancy"]["sha256"] != here["relevancy"]["sha256"]
    assert loop_candidates(run(ran_cal), "learned", weights=here)[1] == {"keys": 1}
    older = {"relevancy": {k: v for k, v in ran_cal["relevancy"].items() if k != "network_sha256"}}
    assert loop_candidates(run(older), "learned", weights=here)[1] == {"keys": 1}  # from the file it names
    with pytest.raises(ValueError, match="another network"):
        loop_candidates(run(weights_used(LearnedRelevancy(weights=other, crops=None))), "learned", weights=here)
    with pytest.raises(ValueError, match="crop classifier"):
        loop_candidates(run({**ran_cal, "crops": {"path": "c.pt", "sha256": "ab"}}), "learned", weights=here)
    gone = {"relevancy": {**older["relevancy"], "path": str(tmp_path / "moved.pt")}}
    with pytest.raises(ValueError, match="another network"):  # nothing says which network it was
        loop_candidates(run(gone), "learned", weights=here)
    plugin = {"relevancy": {"path": "a.bin", "sha256": "aa"}}  # a backend that records no network: the file only
    assert loop_candidates(run(plugin), "learned", weights=plugin)[1] == {"keys": 1}
    with pytest.raises(ValueError, match="another network"):
        loop_candidates(run({"relevancy": {"path": "b.bin", "sha256": "bb"}}), "learned", weights=plugin)
    with pytest.raises(ValueError, match="records no weights"):
        loop_candidates([_loop_run([ep])], "learned", weights=here)


def test_a_rejection_says_why():
    from perception.verify import SecondLook, rejection

    seen = SecondLook("keys", 0.2, True, 40, "keys")
    assert rejection(seen, 0.2, 0.5) == "low score (0.20 < 0.50)"
    assert rejection(seen, 0.6, 0.5) == ""
    assert rejection(SecondLook("keys", 0.0, False, 0, None, in_view=False), 0.0, 0.5) == "point out of view"
    assert rejection(SecondLook("keys", 0.0, False, 0, None), 0.0, 0.5) == "occluded"
    assert rejection(seen.to_json() | {"visible": False, "in_view": False}, 0.0, 0.5) == "point out of view"
    assert rejection(None, 0.3, 0.5) == "no view sees the point"
