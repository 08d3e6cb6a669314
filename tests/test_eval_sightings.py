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
