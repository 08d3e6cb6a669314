"""Shipped catalogue instances as SAPIEN actors: they build from their files, show in the head
camera's segmentation with their textures' colours (not the grey of an untextured mesh), weigh what
the catalogue says and rest on the table."""
import numpy as np
import pytest

from tasks.camera import capture_view
from tests.conftest import SHOWCASE_IDS

pytestmark = pytest.mark.sim
TABLE_GREY = np.array([0.5, 0.5, 0.5])


def test_instances_render_textured(showcase_env):
    env = showcase_env
    u = env.unwrapped
    env.reset(seed=0)  # the head tilted at the table, the objects on it
    view = capture_view(env)
    assert view.rgb.shape == (240, 320, 3)
    for iid in SHOWCASE_IDS:
        mask = view.segmentation == u.objects[iid].per_scene_id.item()
        assert mask.sum() >= 50, (iid, int(mask.sum()))
        px = view.rgb[mask].astype(float)
        chroma = float(np.ptp(px, axis=1).mean())  # 0 for grey pixels, whatever their brightness
        assert chroma > 25, (iid, chroma, px.mean(0))
    # textures, not flat colours: a printed label or box shows many colours over its pixels
    for iid in ("can_soda", "cereal_box"):
        px = view.rgb[view.segmentation == u.objects[iid].per_scene_id.item()].astype(float)
        assert px.std(0).mean() > 15, (iid, px.std(0))


def test_instances_have_their_mass_and_collision(showcase_env):
    import sapien

    from tasks.asset_build import read_pieces
    from tasks.catalogue import OBJECTS_DIR, load_catalogue

    u = showcase_env.unwrapped
    cat = load_catalogue(OBJECTS_DIR)
    for iid in SHOWCASE_IDS:
        inst = cat.instance(iid)
        assert inst.source in ("procedural", "robosuite"), iid  # shipped ones only
        body = u.objects[iid]._objs[0].find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
        assert len(body.collision_shapes) == len(read_pieces(inst.collision)), iid
        assert body.mass == pytest.approx(inst.mass, rel=0.15), iid


def test_instances_rest_on_the_table(showcase_env):
    env = showcase_env
    u = env.unwrapped
    before = {i: u.objects[i].pose.p[0].numpy().copy() for i in SHOWCASE_IDS}
    for _ in range(20):  # 1 s at 20 Hz
        env.step(None)
    for iid in SHOWCASE_IDS:
        p = u.objects[iid].pose.p[0].numpy()
        assert p[2] > 0.4 and np.linalg.norm(p[:2] - before[iid][:2]) < 0.03, (iid, p, before[iid])
