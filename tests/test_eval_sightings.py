"""False sightings of training days, counted from their JSON (no simulator)."""
from policies.evaluation.closed_loop import sighting_errors


def test_false_sightings_over_all_and_over_those_memory_uses():
    days = [{"sightings": {"keys": "drawer_1", "mug": "drawer_3"}, "truth": {"keys": "drawer_1", "mug": "cabinet_0"},
             "evidence": {"keys": 0.9, "mug": 0.2}},
            {"sightings": {"keys": "table_0"}, "truth": {"keys": "table_0", "mug": "cabinet_0"}}]  # no evidence kept
    out = sighting_errors(days, min_score=0.5)
    assert (out["sightings"], out["false"], out["used"], out["used_false"]) == (3, 1, 2, 0)
    assert out["false_rate"] == 1 / 3 and out["used_false_rate"] == 0.0
    assert sighting_errors([], 0.5)["false_rate"] is None
    assert sighting_errors(days)["used_false"] == 1


def test_enrolled_suites_count_used_sightings_at_the_enrolled_thresholds():
    """The workers' backend was enrolled: memory used a sighting at the threshold it applied to an
    enrolled object, not at the category one the summary's fresh backend would carry."""
    from policies.evaluation.runner import enrolled_labels, training_sightings

    class Backend:
        name = "pretrained"
        thresholds = {"verification": {"keys": 0.9, "mug": 0.9}}

        def thresholds_enrolled(self, labels):
            return {"verification": {lab: (0.3 if lab in labels else 0.9) for lab in ("keys", "mug")}}

    trained = {"100": [{"sightings": {"keys": "drawer_1", "mug": "drawer_3"},
                        "truth": {"keys": "drawer_1", "mug": "drawer_3"}, "evidence": {"keys": 0.5, "mug": 0.5}}]}
    records = [{"enrolled": {"keys": {"views": 8}}}, {"enrolled": {}}]
    assert enrolled_labels(records) == ["keys"] and enrolled_labels([{}]) == []
    assert training_sightings(trained, Backend())["used"] == 0
    out = training_sightings(trained, Backend(), enrolled_labels(records))
    assert out["used"] == 1 and out["min_score"] == {"keys": 0.3, "mug": 0.9}
