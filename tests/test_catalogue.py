"""The object catalogue without the simulator: counts, the fixed held-out split, every asset file
loading within its budget, one-line manifest errors, and a user's import from a folder."""
from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import trimesh

from scripts.cli import main
from tasks.asset_build import MAX_PIECES, MAX_TEXTURE, build_assets
from tasks.catalogue import (OBJECTS_DIR, QUERY_CATEGORIES, SELECTION, ManifestError, load_catalogue, read_manifest,
                             validate_manifest)
from tasks.objects import OBJECT_NAMES

TOTAL_BYTES = 40 * 1024 * 1024
GLB_BYTES = 400 * 1024  # one instance's visual: about 3000 triangles and a 512 px JPEG
COLLISION_BYTES = 100 * 1024
MAX_VISUAL_FACES = 6000  # the decimation's target is 3000; UV seams held fixed may keep more


@pytest.fixture(scope="module")
def cat():
    return load_catalogue()


def test_counts(cat):
    assert len(cat.categories) >= 25
    assert len(cat.instances()) >= 80
    assert set(QUERY_CATEGORIES) == set(OBJECT_NAMES)  # the 13 query objects keep their names
    for name in QUERY_CATEGORIES:
        assert len(cat.category(name).instances) >= 3, name
    real = [i for i in cat.instances() if i.source in ("pybullet-urdf", "ycb-sim")]
    assert len(real) >= 40 and sum(i.texture == "source" for i in real) >= 35


def test_split_is_fixed_and_held_out_per_category(cat):
    train, held, every = cat.instances("train"), cat.instances("heldout"), cat.instances("all")
    assert {i.id for i in train} | {i.id for i in held} == {i.id for i in every}
    assert not {i.id for i in train} & {i.id for i in held}
    for c in cat.categories.values():
        if len(c.instances) >= 2:
            assert c.split("heldout") and c.split("train"), c.name
    # the split is the selection manifest's, not drawn: the built catalogue carries it unchanged
    selection = {r["id"]: r["split"] for r in read_manifest(SELECTION)["instances"]}
    assert {i.id: i.split for i in every} == selection


def test_bad_split_is_one_clear_line(cat):
    with pytest.raises(ValueError, match="train, heldout, all") as exc:
        cat.instances("test")
    assert "\n" not in str(exc.value)
    with pytest.raises(KeyError, match="unknown category"):
        cat.instances("all", category="spaceship")


def test_every_asset_loads_within_budget(cat):
    total = sum(p.stat().st_size for p in OBJECTS_DIR.rglob("*") if p.is_file())
    assert total <= TOTAL_BYTES, f"assets {total / 1e6:.1f} MB"
    for i in cat.instances():
        assert i.visual.stat().st_size <= GLB_BYTES, i.id
        assert i.collision.stat().st_size <= COLLISION_BYTES, i.id
        scene = trimesh.load(str(i.visual))
        (mesh,) = scene.geometry.values()
        assert len(mesh.faces) <= MAX_VISUAL_FACES, i.id
        img = mesh.visual.material.baseColorTexture
        assert img is not None and max(img.size) <= MAX_TEXTURE, i.id
        uv = np.asarray(mesh.visual.uv)
        assert uv.shape == (len(mesh.vertices), 2) and np.isfinite(uv).all(), i.id
        pieces = trimesh.load(str(i.collision), force="scene", split_object=True, group_material=False)
        assert 1 <= len(pieces.geometry) <= MAX_PIECES + 1, i.id
        # real sizes: centred, longest side 1-50 cm, a density a household object can have
        lo, hi = mesh.bounds
        assert np.allclose((lo + hi) / 2, 0, atol=2e-3), i.id
        assert 0.01 <= max(i.extents) <= 0.5, (i.id, i.extents)
        assert np.allclose(mesh.extents, i.extents, atol=1e-3), i.id
        from tasks.object_actors import collision_volume

        density = i.mass / collision_volume(i)
        assert 10 <= density <= 20000, (i.id, density)
    for src in ("pybullet-urdf", "ycb-sim"):
        assert (OBJECTS_DIR / "LICENSES" / f"{src}.txt").is_file()
    attribution = (OBJECTS_DIR / "ATTRIBUTION.md").read_text()
    assert all(f"| {i.id} |" in attribution for i in cat.instances())


def test_phrases_name_each_category(cat):
    for c in cat.categories.values():
        assert len(c.phrases) >= 2 and all(p == p.strip() and p for p in c.phrases), c.name


GOOD = {"categories": {"widget": {"phrases": ["widget", "gadget"]}},
        "instances": [{"id": "widget_a", "category": "widget", "source": "folder", "model": "a.obj", "mass": 0.2,
                       "split": "train"}]}


@pytest.mark.parametrize("change, words", [
    (lambda d: d.pop("categories"), "'categories'"),
    (lambda d: d["categories"]["widget"].update(phrases=[]), "'phrases'"),
    (lambda d: d["categories"].update({"Big Widget": {"phrases": ["x"]}}), "lower-case"),
    (lambda d: d["instances"][0].update(mass=-1), "'mass' must be a positive number"),
    (lambda d: d["instances"][0].pop("mass"), "missing 'mass'"),
    (lambda d: d["instances"][0].update(split="test"), "'split' must be one of train, heldout"),
    (lambda d: d["instances"][0].update(category="gizmo"), "category 'gizmo' is not among"),
    (lambda d: d["instances"][0].update(scale=2, size=0.1), "not both"),
    (lambda d: d["instances"][0].update(color=[1, 2, 3]), "'color'"),
    (lambda d: d["instances"].append(dict(d["instances"][0])), "duplicate id"),
    (lambda d: d["instances"].append(dict(d["instances"][0], id="widget_b")), "none held out"),
])
def test_manifest_errors_are_one_line(change, words):
    data = json.loads(json.dumps(GOOD))
    validate_manifest(data, "m.json")  # the good one passes
    change(data)
    with pytest.raises(ManifestError) as exc:
        validate_manifest(data, "m.json")
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith("m.json") and words in msg, msg


def test_manifest_file_errors(tmp_path):
    with pytest.raises(ManifestError, match="no such manifest"):
        read_manifest(tmp_path / "none.json")
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(ManifestError, match="not valid JSON"):
        read_manifest(tmp_path / "bad.json")


def _user_folder(tmp_path: Path) -> Path:
    """A user's folder: a textured OBJ (box with UVs, PNG texture, MTL) and its manifest."""
    d = tmp_path / "mine"
    d.mkdir()
    box = trimesh.creation.box(extents=(2.0, 1.0, 0.5))  # in the user's units: scaled to 'size'
    box.unmerge_vertices()
    uv = (box.vertices[:, :2] - box.vertices[:, :2].min(0)) / np.ptp(box.vertices[:, :2], 0)
    tex = np.zeros((64, 64, 3), np.uint8)
    tex[:, :32] = (200, 30, 30)
    tex[:, 32:] = (30, 30, 200)
    cv2.imwrite(str(d / "tex.png"), tex)
    from PIL import Image

    box.visual = trimesh.visual.TextureVisuals(uv=uv, image=Image.open(d / "tex.png"))
    obj, files = trimesh.exchange.obj.export_obj(box, include_texture=True, return_texture=True, mtl_name="box.mtl")
    (d / "box.obj").write_text(obj)
    for name, data in files.items():
        (d / name).write_bytes(data)
    manifest = {"licence": "CC0 (the test made it)",
                "categories": {"widget": {"phrases": ["widget", "blue gadget"]}, "mug": {"phrases": ["mug"]}},
                "instances": [
                    {"id": "widget_a", "category": "widget", "source": "folder", "model": "box.obj", "mass": 0.2,
                     "size": 0.12, "split": "train"},
                    {"id": "widget_b", "category": "widget", "source": "folder", "model": "box.obj", "mass": 0.3,
                     "scale": 0.05, "rotate": [0, 0, 90], "split": "heldout"},
                    {"id": "mug_user", "category": "mug", "source": "folder", "model": "box.obj", "mass": 0.3,
                     "size": 0.1, "split": "train"}]}
    (d / "manifest.json").write_text(json.dumps(manifest))
    return d


def test_user_import_from_a_folder(tmp_path):
    d = _user_folder(tmp_path)
    out = tmp_path / "built"
    assert main(["assets", "build", "--manifest", str(d / "manifest.json"), "--out", str(out)]) == 0
    mine = load_catalogue(out)
    a, b = mine.instance("widget_a"), mine.instance("widget_b")
    assert a.texture == "source" and a.source == "folder"
    assert np.isclose(max(a.extents), 0.12, atol=1e-4)  # scaled to its size
    assert np.allclose(b.extents, (0.05, 0.1, 0.025), atol=1e-4)  # scale 0.05, turned 90 degrees
    (mesh,) = trimesh.load(str(a.visual)).geometry.values()
    img = np.asarray(mesh.visual.material.baseColorTexture.convert("RGB"))
    assert img[..., 0].max() > 150 and img[..., 2].max() > 150  # the user's texture, both halves
    assert mine.category("widget").split("heldout") == (b,)
    # merged with the shipped catalogue: the user's mug joins the mugs, the widget is a new category
    both = load_catalogue(OBJECTS_DIR, out)
    assert "widget" in both.categories and both.instance("mug_user") in both.category("mug").instances
    assert len(both.instances()) == len(load_catalogue().instances()) + 3
    assert "CC0" in (out / "ATTRIBUTION.md").read_text()


def test_build_refusals_are_one_line(tmp_path, capsys):
    d = _user_folder(tmp_path)
    m = json.loads((d / "manifest.json").read_text())
    m["instances"].append({"id": "fork_x", "category": "mug", "source": "pybullet-urdf", "model": "fork",
                           "mass": 0.04, "split": "heldout"})
    (d / "manifest.json").write_text(json.dumps(m))
    for argv, words in [
        (["assets", "build", "--manifest", str(d / "manifest.json"), "--out", str(tmp_path / "o")],
         "needs --source pybullet-urdf=DIR"),
        (["assets", "build", "--manifest", str(d / "manifest.json"), "--source", "pybullet-urdf",
          "--out", str(tmp_path / "o")], "expected NAME=DIR"),
        (["assets", "build", "--manifest", str(d / "manifest.json"), "--source", f"nope={tmp_path}",
          "--out", str(tmp_path / "o")], "unknown source 'nope'"),
        (["assets", "list", "--instances", "test"], "train, heldout, all"),
    ]:
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and words in err, err
        assert not (tmp_path / "o").exists(), "a refused build writes nothing"


def test_untextured_model_needs_a_colour(tmp_path):
    d = tmp_path / "plain"
    d.mkdir()
    (d / "cube.obj").write_text(trimesh.exchange.obj.export_obj(trimesh.creation.box(extents=(0.1, 0.1, 0.1))))
    rec = {"id": "cube_a", "category": "cube", "source": "folder", "model": "cube.obj", "mass": 0.1, "split": "train"}
    m = {"categories": {"cube": {"phrases": ["cube", "block"]}}, "instances": [rec]}
    (d / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(ManifestError, match="has no texture .* give it a \"color\""):
        build_assets(d / "manifest.json", {}, tmp_path / "o")
    rec["color"] = [0.9, 0.5, 0.1]
    (d / "manifest.json").write_text(json.dumps(m))
    build_assets(d / "manifest.json", {}, tmp_path / "o")
    (cube,) = load_catalogue(tmp_path / "o").instances()
    assert cube.texture == "generated" and np.allclose(cube.extents, 0.1)


def test_assets_list_heldout(capsys, cat):
    assert main(["assets", "list", "--instances", "heldout"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["count"] == len(cat.instances("heldout")) and all(r["split"] == "heldout" for r in out["rows"])


def test_procedural_instances_rebuild_the_same(tmp_path, cat):
    """The build is reproducible: the procedural instances (no source folder needed) rebuild to the
    shipped sizes and triangle counts."""
    sel = read_manifest(SELECTION)
    proc = [r for r in sel["instances"] if r["source"] == "procedural"][:6]
    m = {"categories": {r["category"]: sel["categories"][r["category"]] for r in proc},
         "instances": [dict(r, split="heldout") for r in proc]}
    (tmp_path / "m.json").write_text(json.dumps(m))
    build_assets(tmp_path / "m.json", {}, tmp_path / "out")
    again = load_catalogue(tmp_path / "out")
    shipped = json.loads((OBJECTS_DIR / "catalogue.json").read_text())["instances"]
    faces = {r["id"]: r["faces"] for r in shipped}
    for i in again.instances():
        assert np.allclose(i.extents, cat.instance(i.id).extents, atol=1e-5), i.id
        (mesh,) = trimesh.load(str(i.visual)).geometry.values()
        assert len(mesh.faces) == faces[i.id], i.id
