"""Perception on rendered views of the kitchen (320x240 head camera): geometry, open/closed, end to end."""
import numpy as np
import pytest

from perception import get_backend
from perception.pipeline import locate
from policies.evaluation.localize_bench import perceive
from tasks.camera import capture_view
from tasks.staging import aim_head, observe_receptacle, set_open

pytestmark = pytest.mark.sim
PLACEMENT = {"apple": {"receptacle": "drawer_1", "local": [0.05, 0.0]},
             "potato": {"receptacle": "cabinet_0", "local": [0.0, 0.05]}}


@pytest.fixture
def kitchen(camera_env):
    """Layout 0 with an apple in drawer_1 and a potato in cabinet_0, everything closed."""
    camera_env.reset(seed=0, options={"layout_seed": 0, "placement": PLACEMENT})
    return camera_env


def test_drawer_carries_its_contents(kitchen):
    u = kitchen.unwrapped
    before = u.ground_truth()["apple"]["position"]
    q = set_open(kitchen, "drawer_1", 1.0)
    opened = u.ground_truth()["apple"]
    assert q == pytest.approx(u.receptacle("drawer_1").joint_range[1])
    assert opened["receptacle"] == "drawer_1"
    assert np.linalg.norm(opened["position"] - before) == pytest.approx(q, abs=1e-3)
    set_open(kitchen, "drawer_1", 0.0)
    assert np.allclose(u.ground_truth()["apple"]["position"], before, atol=1e-3)


def test_rendered_view_backprojects_onto_the_object(kitchen):
    rv = observe_receptacle(kitchen, "drawer_1", with_closed=True)
    view, closed = rv.open[0], rv.closed[0]
    assert view.rgb.shape == (240, 320, 3) and view.depth.dtype == np.float32
    gt = get_backend("groundtruth")
    mask = gt.object_mask(view, "apple")
    assert mask.sum() > 50, "the apple is not in view of the opened drawer"
    assert gt.object_mask(closed, "apple").sum() == 0, "seen through the closed drawer"
    pts, _ = view.points_world(mask)
    truth = rv.ground_truth["apple"]["position"]
    # visible surface points lie on the apple (radius 4 cm), their mean just in front of its centre
    assert np.percentile(np.linalg.norm(pts - truth, axis=1), 95) < 0.06
    assert np.linalg.norm(pts.mean(axis=0) - truth) < 0.04
    # open-minus-closed keeps the apple and drops what did not change
    diff = np.abs(gt.relevancy(view.rgb, ["apple"], view=view) - gt.relevancy(closed.rgb, ["apple"], view=closed))
    assert np.array_equal(diff[0] > 0.5, mask)


def test_fused_views_locate_object_and_receptacle(kitchen):
    rv = observe_receptacle(kitchen, "cabinet_0", leave_open=True)
    gt = get_backend("groundtruth")
    u = kitchen.unwrapped
    boxes = [r.box_at(u.joint_positions().get(r.joint, 0.0)) for r in u.receptacles]
    det = locate(rv.open, ["potato"], gt, boxes, u.layout.bounds()).detections["potato"]
    assert det.found and det.receptacle == "cabinet_0"
    assert np.linalg.norm(det.position - rv.ground_truth["potato"]["position"]) < 0.05
    set_open(kitchen, "cabinet_0", 0.0)


def test_perceive_query_finds_or_reports_not_found(kitchen):
    backend = get_backend("groundtruth", noise="default", seed=0)
    _, observed, loc, record = perceive(kitchen, "apple in drawer_1", backend)
    assert record["receptacles_viewed"] == ["drawer_1"] and record["opened"]
    assert record["detection"]["found"] and record["receptacle_correct"]
    assert record["error_m"] < 0.05
    assert record["views_taken_by"].startswith("staging")
    assert kitchen.unwrapped.joint_positions()["drawer_1"] == 0.0, "perceive leaves receptacles closed"
    _, _, loc, record = perceive(kitchen, "apple in the closed drawer_1", get_backend("groundtruth"))
    assert not record["opened"] and not record["detection"]["found"]


def test_aimed_head_centres_the_target(kitchen):
    """Staging aims the head from the camera link's kinematics: the target lands at the image centre."""
    u = kitchen.unwrapped
    target = u.receptacle("cabinet_0").box.center
    x, y, yaw = u.receptacle("cabinet_0").standoff(1.3)
    aim_head(kitchen, x, y, yaw, target, torso=0.2)
    view = capture_view(kitchen)
    p = view.camera_from_world @ np.append(target, 1.0)
    uv = (view.K @ p[:3])[:2] / p[2]
    assert np.allclose(uv, [view.width / 2, view.height / 2], atol=3.0)


def test_zoomed_view_is_the_centre_at_the_sensors_density(kitchen):
    """A zoom-2 render at 320x240 shows the aimed-at object 4x the pixels, back-projecting onto it
    (its intrinsics follow the zoom), and leaves the camera as it was."""
    from tasks.camera import max_zoom

    set_open(kitchen, "drawer_1", 1.0)
    u = kitchen.unwrapped
    apple = u.ground_truth()["apple"]["position"]
    x, y, yaw = u.receptacle("drawer_1").standoff(1.3)
    aim_head(kitchen, x, y, yaw, apple, torso=0.2)
    gt = get_backend("groundtruth")
    plain, zoomed = capture_view(kitchen), capture_view(kitchen, zoom=2.0)
    after = capture_view(kitchen)
    set_open(kitchen, "drawer_1", 0.0)
    assert max_zoom(kitchen) == 2.0 and zoomed.rgb.shape == plain.rgb.shape
    assert zoomed.K[0, 0] == pytest.approx(2 * plain.K[0, 0], rel=1e-3)
    n_plain, mask = gt.object_mask(plain, "apple").sum(), gt.object_mask(zoomed, "apple")
    assert 3.0 < mask.sum() / n_plain < 5.0
    pts, _ = zoomed.points_world(mask)
    assert np.percentile(np.linalg.norm(pts - apple, axis=1), 95) < 0.06
    assert np.allclose(after.K, plain.K) and np.array_equal(after.rgb, plain.rgb)
    with pytest.raises(ValueError, match="native density"):
        capture_view(kitchen, zoom=3.0)
