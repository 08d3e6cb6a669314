"""The new world in the simulator: catalogue instances for the query objects, clutter resting where it
was placed, the style's materials on the furniture; the classic world as it was."""
import numpy as np
import pytest

from tasks.camera import capture_view

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def new_env():
    from tasks.make import make_env

    env = make_env(101, control_mode="pd_joint_pos", camera_width=160, camera_height=120,
                   world={"name": "new", "clutter": 2})
    env.reset(seed=4)
    yield env
    env.close()


def test_new_world_objects_are_the_kitchens_instances(new_env):
    u = new_env.unwrapped
    assert set(u.instances) == set(u.object_names)
    for name, inst in u.instances.items():
        assert inst.category == name and inst.split == "train"
        # the catalogue's mass (PhysX cooks the convex pieces a little unlike trimesh: thin ones differ most)
        mass = float(u.objects[name].mass.reshape(-1)[0])
        assert mass == pytest.approx(inst.mass, rel=0.15), name
    assert u.style is not None and u.style.split == "train"


def test_clutter_rests_in_its_receptacle(new_env):
    from tasks.receptacles import locate

    u = new_env.unwrapped
    assert len(u.clutter_placements) >= len(u.distractors) // 2 > 0
    for _ in range(30):  # a second and a half: anything badly placed would fall or jump
        new_env.step(None)
    names = [p.name for p in u.clutter_placements]
    pos = np.stack([u.clutter[n].pose.p.reshape(-1).cpu().numpy() for n in names]).astype(float)
    where = locate(u.receptacles, pos, u.joint_positions())
    assert list(where) == [p.receptacle for p in u.clutter_placements]
    assert np.abs(pos - np.stack([p.position for p in u.clutter_placements])).max() < 0.03
    labels = set(u.segmentation_labels().values())
    assert set(names) <= labels and set(u.object_names) <= labels


def test_a_style_dresses_the_kitchen(new_env, camera_env):
    """The same kitchen in two looks: the style's materials and lights change its pixels; the
    geometry (depth) stays."""
    u = new_env.unwrapped
    c = camera_env.unwrapped
    c.reset(seed=4, options={"layout_seed": 101})
    for env in (u, c):
        env.set_robot_pose(0.0, 0.0, 0.6, head=(0.0, 0.3))
    new, old = capture_view(u), capture_view(c)
    old_rgb = old.rgb[::2, ::2] if old.rgb.shape[0] == 2 * new.rgb.shape[0] else None
    assert old_rgb is not None and old_rgb.shape == new.rgb.shape
    assert np.abs(new.rgb.astype(float) - old_rgb).mean() > 10
    d_new, d_old = new.depth, old.depth[::2, ::2]
    both = (d_new > 0) & (d_old > 0)
    assert np.median(np.abs(d_new[both] - d_old[both])) < 0.05


def test_recoloured_objects_change_colour_and_come_back(new_env):
    """The recolour probe repaints the objects inside its block, and the kitchen looks as before after it."""
    from tasks.recolour import recoloured
    from tasks.staging import open_only, views_towards

    u = new_env.unwrapped
    gt = u.ground_truth()
    name = next(n for n, g in gt.items() if g["receptacle"])
    rid = gt[name]["receptacle"]
    open_only(new_env, rid)
    before = views_towards(new_env, rid, gt[name]["position"], laterals=(0.0,))[0]
    with recoloured(new_env, list(u.object_names)) as given:
        during = capture_view(u)
    after = capture_view(u)
    assert set(given) == set(u.object_names)
    ids = [i for i, lab in before.labels.items() if lab in u.object_names]
    seen = np.isin(before.segmentation, ids)
    assert seen.sum() > 20, "no object in view"
    assert np.abs(during.rgb[seen].astype(float) - before.rgb[seen]).mean() > 15
    assert np.array_equal(after.rgb, before.rgb)
    open_only(new_env, rid, 0.0)


def _door_shapes(env, unit: str):
    """The collision half sizes and the number of visual shapes of a unit's door link."""
    import sapien

    sc = env.unwrapped.scene.sub_scenes[0]
    (link,) = [lk for a in sc.get_all_articulations() for lk in a.get_links() if lk.name.endswith(f"{unit}_door_link")]
    rb = link.entity.find_component_by_type(sapien.render.RenderBodyComponent)
    return [tuple(float(x) for x in c.half_size) for c in link.get_collision_shapes()], len(rb.render_shapes)


def test_a_style_shapes_the_handles_and_fronts(new_env, camera_env):
    """A style's handle length scales the bar the fingers close on (its section stays); a shaker
    front adds its frame as visuals only, so what the gripper touches is the slab's; the classic
    world (no style) keeps the classic bar and slab."""
    from tasks.layout import HANDLE_RADIUS
    from tasks.make import make_env

    slab = new_env.unwrapped.style
    assert (slab.front_profile, slab.handle_length) == ("slab", 1.6)
    env = make_env(104, control_mode="pd_joint_pos", camera_width=160, camera_height=120, world={"name": "new"})
    try:
        env.reset(seed=4)
        shaker = env.unwrapped.style
        assert (shaker.front_profile, shaker.handle_length) == ("shaker", 1.3)
        assert camera_env.unwrapped.style is None
        for e, factor, frame in ((new_env, slab.handle_length, 0), (env, shaker.handle_length, 4), (camera_env, 1.0, 0)):
            boxes, visuals = _door_shapes(e, "cabinet_0")
            bar = boxes[1]  # the front, the bar, its two posts
            assert bar[:2] == pytest.approx((HANDLE_RADIUS, HANDLE_RADIUS), abs=1e-6)
            assert bar[2] == pytest.approx(0.07 * factor, abs=1e-6)
            assert visuals == len(boxes) + frame
    finally:
        env.close()


def test_the_relevancy_bench_scores_every_category_of_the_new_world(new_env):
    """bench relevancy in the new world scores the distractors' categories too, by their names in
    words, and keeps the 13 objects' own mean beside the mean over every category that showed.
    (Last in the module: it rebuilds the kitchen.)"""
    from perception.relevancy import get_backend
    from policies.datasets.views import clutter_classes
    from policies.evaluation.relevancy_bench import _mean, pixel_metrics
    from tasks.objects import OBJECT_NAMES

    asked: list[str] = []

    class Recording:  # the shipped model, recording what it is asked
        def __init__(self):
            self.inner = get_backend("learned")

        def relevancy(self, rgb, phrases, view=None):
            asked.extend(phrases)
            return self.inner.relevancy(rgb, phrases)

    res = pixel_metrics(Recording(), new_env, [101], views=4)
    assert set(res["per_class"]) == {*OBJECT_NAMES, *clutter_classes()}
    assert {"cutting board", "kettle", "duck"} <= set(asked)
    seen = {c for c, r in res["per_class"].items() if r["ap"] is not None}
    assert seen & set(clutter_classes()), "no distractor in view"
    assert res["categories"] == len(seen) and all(0 <= res["per_class"][c]["ap"] <= 1 for c in seen)
    assert res["mean_ap"] == pytest.approx(_mean(res["per_class"][c]["ap"] for c in seen))
    assert res["objects"]["mean_ap"] == _mean(res["per_class"][o]["ap"] for o in OBJECT_NAMES)
