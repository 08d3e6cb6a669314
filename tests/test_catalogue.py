"""The shipped object catalogue without the simulator: what ships (counts, sources, licences), the
fixed held-out split, every asset within its budget, a build without sources reproducing the shipped
folder byte for byte, one-line refusals, the robosuite source on a tiny folder of its shape, and a
user's import merged through HIDESEEK_ASSETS."""
from __future__ import annotations

import filecmp
import json
import os
from pathlib import Path

import cv2
import numpy as np
import pytest
import trimesh

from scripts.cli import main
from tasks.asset_build import MAX_FACES, MAX_PIECES, MAX_TEXTURE, SOURCES, build_assets, plan_build
from tasks.catalogue import (ASSETS_ENV, OBJECTS_DIR, QUERY_CATEGORIES, SELECTION, ManifestError, load_catalogue,
                             read_manifest, validate_manifest)
from tasks.objects import OBJECT_NAMES
from tasks.random_instances import COLOUR_KEYS as COLOURS

TOTAL_BYTES = 40 * 1024 * 1024
GLB_BYTES = 400 * 1024  # one instance's visual: about 3000 triangles and a 512 px JPEG
COLLISION_BYTES = 100 * 1024
SHIPPING = {name for name, info in SOURCES.items() if info.ships}


@pytest.fixture(scope="module")
def cat():
    return load_catalogue(OBJECTS_DIR)  # the shipped folder only, whatever HIDESEEK_ASSETS says


@pytest.fixture(autouse=True)
def _no_user_assets(monkeypatch):
    monkeypatch.delenv(ASSETS_ENV, raising=False)


REGISTRY = {"robosuite", "metaworld", "gymnasium-robotics", "genesis", "myosuite"}  # models from PyPI packages


def test_what_ships(cat):
    assert SHIPPING == {"procedural"} | REGISTRY
    # the floor: at least 25 categories and 80 instances in what the repository holds
    assert len(cat.categories) == 26 and len(cat.instances()) == 85
    assert set(QUERY_CATEGORIES) == set(OBJECT_NAMES)  # the 13 query objects keep their names
    for name in QUERY_CATEGORIES:
        assert len(cat.category(name).instances) >= 3, name
    assert {i.source for i in cat.instances()} == SHIPPING
    real = [i for i in cat.instances() if i.source in REGISTRY and i.texture == "source"]
    assert len(real) == 19
    # every category that is not a query object's has a real model (painted variants of one aside)
    for c in cat.categories.values():
        if c.name not in QUERY_CATEGORIES:
            assert any(i.source in REGISTRY and i.texture == "source" for i in c.instances), c.name
    # the selection keeps naming the models that may not ship, for a build from one's own checkouts
    sel = read_manifest(SELECTION)["instances"]
    assert sum(r["source"] in ("pybullet-urdf", "ycb-sim") for r in sel) == 58
    assert {r["id"] for r in sel if r["source"] in SHIPPING} == {i.id for i in cat.instances()}


def test_shipped_folder_holds_only_what_may_ship(cat):
    """Every file under tasks/assets/objects is a shipped instance's, a shipping source's licence, the
    catalogue or the attribution: nothing built from a source that may not ship."""
    expected = {"catalogue.json", "ATTRIBUTION.md", "LICENSES/YCB-CC-BY-4.0.txt"}  # YCB's: MyoSuite's gelatin box
    expected |= {f"LICENSES/{s}.txt" for s in SHIPPING if SOURCES[s].licence_files}
    for i in cat.instances():
        expected |= {str(i.visual.relative_to(OBJECTS_DIR)), str(i.collision.relative_to(OBJECTS_DIR))}
    files = {str(p.relative_to(OBJECTS_DIR)) for p in OBJECTS_DIR.rglob("*") if p.is_file()}
    assert files == expected


def test_licences_for_every_shipped_source(cat):
    for src in {i.source for i in cat.instances()}:
        if SOURCES[src].licence_files:
            text = (OBJECTS_DIR / "LICENSES" / f"{src}.txt").read_text()
            # every licence the source names is there in full, not only the first
            for name, words in (("MIT", "Permission is hereby granted"), ("Apache-2.0", "Apache License")):
                if name in SOURCES[src].licence:
                    assert words in text, (src, name)
    assert "Stanford Vision and Learning Lab" in (OBJECTS_DIR / "LICENSES" / "robosuite.txt").read_text()
    attribution = (OBJECTS_DIR / "ATTRIBUTION.md").read_text()
    assert all(f"| {i.id} |" in attribution for i in cat.instances())
    assert "**robosuite**" in attribution and "MIT" in attribution
    assert "Copyright 2020 Google LLC" in (OBJECTS_DIR / "LICENSES" / "gymnasium-robotics.txt").read_text()
    # the YCB scan that MyoSuite ships carries YCB's notice
    assert "CC BY 4.0" in (OBJECTS_DIR / "LICENSES" / "YCB-CC-BY-4.0.txt").read_text()
    for i in cat.instances():
        assert i.attribution, i.id


def test_split_is_fixed_and_held_out_per_category(cat):
    train, held, every = cat.instances("train"), cat.instances("heldout"), cat.instances("all")
    assert {i.id for i in train} | {i.id for i in held} == {i.id for i in every}
    assert not {i.id for i in train} & {i.id for i in held}
    for c in cat.categories.values():
        assert c.split("train"), c.name  # a shipped category is never held out whole
        assert c.split("heldout"), c.name  # every category holds one out: each axis can score all 26
    # the split is the selection manifest's, not drawn: the built catalogue carries it unchanged
    selection = {r["id"]: r["split"] for r in read_manifest(SELECTION)["instances"]}
    assert all(selection[i.id] == i.split for i in every)
    assert {i.id for i in held} == {"apple_green", "tomato_plum", "lettuce_romaine", "potato_red", "bowl_terracotta",
                                    "mug_striped", "fork_steel", "bottle_water", "bread_baguette", "keys_steel",
                                    "wallet_black", "phone_white", "sponge_pink", "can_tin", "kettle_red",
                                    "thermos_steel", "laptop_silver", "ball_basketball", "cutting_board_walnut",
                                    "duck_blue", "camera_silver", "hammer_blue", "lemon_meyer", "box_tea",
                                    "cereal_bran", "milk_gable"}


def test_bad_split_is_one_clear_line(cat):
    with pytest.raises(ValueError, match="train, heldout, all") as exc:
        cat.instances("test")
    assert "\n" not in str(exc.value)
    with pytest.raises(KeyError, match="unknown category"):
        cat.instances("all", category="spaceship")


def test_every_asset_loads_within_budget(cat):
    from tasks.object_actors import collision_volume

    total = sum(p.stat().st_size for p in OBJECTS_DIR.rglob("*") if p.is_file())
    assert total <= TOTAL_BYTES, f"assets {total / 1e6:.1f} MB"
    for i in cat.instances():
        assert i.visual.stat().st_size <= GLB_BYTES, i.id
        assert i.collision.stat().st_size <= COLLISION_BYTES, i.id
        scene = trimesh.load(str(i.visual))
        (mesh,) = scene.geometry.values()
        assert len(mesh.faces) <= MAX_FACES, i.id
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
        density = i.mass / collision_volume(i)
        assert 10 <= density <= 20000, (i.id, density)


def test_phrases_name_each_category(cat):
    for c in cat.categories.values():
        assert len(c.phrases) >= 2 and all(p == p.strip() and p for p in c.phrases), c.name


def test_build_without_sources_is_the_shipped_folder(tmp_path, capsys):
    """No --source: the procedural instances are rebuilt, the registry packages' ones kept as shipped, the
    pybullet-urdf and ycb-sim ones left out with one line; the folder equals the shipped one byte
    for byte."""
    out = tmp_path / "again"
    assert main(["assets", "build", "--out", str(out)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and err[1].startswith("built 85 instances in 26 categories"), err
    assert "left out 58 instances" in err[0] and "49 pybullet-urdf, 9 ycb-sim" in err[0], err[0]
    assert "--source pybullet-urdf=DIR --source ycb-sim=DIR --out runs/assets" in err[0]
    cmp = filecmp.dircmp(out, OBJECTS_DIR)
    files = {str(p.relative_to(OBJECTS_DIR)) for p in OBJECTS_DIR.rglob("*") if p.is_file()}
    assert files == {str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()}, cmp.report()
    _, mismatch, errors = filecmp.cmpfiles(out, OBJECTS_DIR, sorted(files), shallow=False)
    assert not mismatch and not errors, mismatch


def test_a_changed_shipped_instance_needs_its_source(tmp_path):
    """A robosuite instance whose selection entry changed is not kept from the old build: left out."""
    sel = json.loads(SELECTION.read_text())
    for rec in sel["instances"]:
        if rec["id"] == "can_soda":
            rec["mass"] = 0.4
    (tmp_path / "sel.json").write_text(json.dumps(sel))
    plan = plan_build(tmp_path / "sel.json", {}, tmp_path / "out")
    assert plan.left_out["robosuite"] == ["can_soda"]
    assert {r["id"] for r, how in plan.steps if how == "keep"} == {i for i in plan.kept} and "can_tin" in plan.kept
    assert not (tmp_path / "out").exists(), "planning writes nothing"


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
    (lambda d: d["instances"][0].update(texture_image="../x.png"), "'texture_image'"),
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




def test_unshippable_sources_never_build_into_the_shipped_folder(tmp_path, capsys):
    before = (OBJECTS_DIR / "catalogue.json").stat().st_mtime_ns
    (tmp_path / "LICENSE").write_text("MIT")
    assert main(["assets", "build", "--source", f"pybullet-urdf={tmp_path}"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "may not be committed here" in err and "--out" in err, err
    assert (OBJECTS_DIR / "catalogue.json").stat().st_mtime_ns == before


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


def test_user_import_from_a_folder(tmp_path, monkeypatch):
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
    assert "CC0" in (out / "ATTRIBUTION.md").read_text()
    # merged with the shipped catalogue through HIDESEEK_ASSETS: the user's mug joins the mugs, the
    # widget is a new category; every command that loads the catalogue sees them
    monkeypatch.setenv(ASSETS_ENV, str(out))
    both = load_catalogue()
    assert "widget" in both.categories and both.instance("mug_user") in both.category("mug").instances
    assert len(both.instances()) == len(load_catalogue(OBJECTS_DIR).instances()) + 3
    assert main(["assets", "list", "--category", "widget"]) == 0


def test_a_later_folder_replaces_a_rebuilt_instance_and_refuses_another_model(tmp_path):
    """A full build beside the shipped one (same ids, same entries) merges; an id reused for another
    model is refused in one line."""
    (tmp_path / "full").mkdir()
    shipped = json.loads((OBJECTS_DIR / "catalogue.json").read_text())
    full = {"categories": shipped["categories"], "instances": [
        dict(r, visual=str(OBJECTS_DIR / r["visual"]), collision=str(OBJECTS_DIR / r["collision"]))
        for r in shipped["instances"]]}
    (tmp_path / "full" / "catalogue.json").write_text(json.dumps(full))
    both = load_catalogue(OBJECTS_DIR, tmp_path / "full")
    assert len(both.instances()) == len(shipped["instances"])
    full["instances"][0]["model"] = "something_else"
    (tmp_path / "full" / "catalogue.json").write_text(json.dumps(full))
    with pytest.raises(ManifestError, match="already in an earlier folder as another model") as exc:
        load_catalogue(OBJECTS_DIR, tmp_path / "full")
    assert "\n" not in str(exc.value)


def test_build_refusals_are_one_line(tmp_path, capsys):
    d = _user_folder(tmp_path)
    m = json.loads((d / "manifest.json").read_text())
    m["instances"].append({"id": "fork_x", "category": "mug", "source": "folder", "model": "missing.obj",
                           "mass": 0.04, "split": "heldout"})
    (d / "bad.json").write_text(json.dumps(m))
    for argv, words in [
        (["assets", "build", "--manifest", str(d / "manifest.json"), "--source", "robosuite",
          "--out", str(tmp_path / "o")], "expected NAME=DIR"),
        (["assets", "build", "--manifest", str(d / "manifest.json"), "--source", f"nope={tmp_path}",
          "--out", str(tmp_path / "o")], "unknown source 'nope'"),
        (["assets", "build", "--manifest", str(d / "manifest.json"), "--source", f"robosuite={tmp_path / 'none'}",
          "--out", str(tmp_path / "o")], "no such folder"),
        (["assets", "build", "--manifest", str(d / "manifest.json"), "--source", f"robosuite={d}",
          "--out", str(tmp_path / "o")], "no robosuite-1.5.2.dist-info/licenses/LICENSE"),
        (["assets", "build", "--manifest", str(d / "bad.json"), "--out", str(tmp_path / "o")],
         "missing.obj (model 'missing.obj' is not beside the manifest)"),
        (["assets", "build", "--manifest", str(d / "manifest.json")], "only the selection manifest builds into"),
        (["assets", "list", "--instances", "test"], "train, heldout, all"),
    ]:
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and words in err, err
        assert not (tmp_path / "o").exists(), "a refused build writes nothing"


def _robosuite_folder(tmp_path: Path) -> Path:
    """A folder shaped like the unpacked robosuite wheel: one object's MuJoCo XML (a mesh with a
    scale, a material with a texture), its STL's OBJ twin with UVs, the PNG and the licence."""
    root = tmp_path / "wheel"
    objects = root / "robosuite" / "models" / "assets" / "objects"
    (objects / "meshes").mkdir(parents=True)
    (root / "robosuite" / "models" / "assets" / "textures").mkdir()
    box = trimesh.creation.box(extents=(0.04, 0.02, 0.1))
    box.unmerge_vertices()
    uv = (box.vertices[:, [0, 2]] - box.vertices[:, [0, 2]].min(0)) / np.ptp(box.vertices[:, [0, 2]], 0)
    box.visual = trimesh.visual.TextureVisuals(uv=uv)
    (objects / "meshes" / "juice.obj").write_text(trimesh.exchange.obj.export_obj(box, include_texture=True))
    tex = np.zeros((64, 64, 3), np.uint8)
    tex[:32] = (20, 160, 240)  # BGR: orange top half
    cv2.imwrite(str(root / "robosuite" / "models" / "assets" / "textures" / "juice.png"), tex)
    (objects / "juice.xml").write_text(
        '<mujoco model="juice"><asset><mesh file="meshes/juice.stl" name="juice_mesh" scale="2 2 2"/>'
        '<texture file="../textures/juice.png" type="2d" name="tex-juice"/>'
        '<material name="juice" texrepeat="3 3" texture="tex-juice"/></asset>'
        '<worldbody><body><body name="object"><geom mesh="juice_mesh" type="mesh" material="juice"/></body>'
        '</body></worldbody></mujoco>')
    return _with_licence(root, "robosuite-1.5.2")


def _with_licence(root: Path, dist: str) -> Path:
    """The wheel folder `root` with an MIT licence in its <dist>.dist-info, as a wheel has it."""
    lic = root / f"{dist}.dist-info" / "licenses"
    lic.mkdir(parents=True)
    (lic / "LICENSE").write_text("MIT License\nCopyright (c) the test\n")
    return root


def test_robosuite_source_reads_xml_mesh_and_texture(tmp_path):
    root = _robosuite_folder(tmp_path)
    m = {"categories": {"juice": {"phrases": ["juice", "juice box"]}},
         "instances": [{"id": "juice_box", "category": "juice", "source": "robosuite", "model": "juice",
                        "mass": 0.2, "split": "train"}]}
    (tmp_path / "m.json").write_text(json.dumps(m))
    res = build_assets(tmp_path / "m.json", {"robosuite": root}, tmp_path / "out")
    assert res.instances == 1 and not res.left_out
    (juice,) = load_catalogue(tmp_path / "out").instances()
    assert juice.texture == "source" and np.allclose(juice.extents, (0.08, 0.04, 0.2), atol=1e-5)  # XML scale 2
    (mesh,) = trimesh.load(str(juice.visual)).geometry.values()
    img = np.asarray(mesh.visual.material.baseColorTexture.convert("RGB"))
    assert (img[..., 0] > 200).any() and (img[..., 0] < 40).any()  # robosuite's texture, both halves
    assert "Copyright (c) the test" in (tmp_path / "out" / "LICENSES" / "robosuite.txt").read_text()
    assert "juice from robosuite 1.5.2" in juice.attribution


def _metaworld_folder(tmp: Path) -> Path:
    """A folder of the unpacked Meta-World wheel's shape: a body file (a red mesh cup and a grey box
    lid in a child body, turned 90 degrees about x as the compiler's radians say, and one colliding
    cylinder) and its dependencies file (materials, the mesh with a scale, a default class)."""
    root = tmp / "mw"
    objects = root / "metaworld" / "assets" / "objects"
    (objects / "meshes" / "cup").mkdir(parents=True)
    (objects / "assets").mkdir()
    cup = trimesh.creation.cylinder(radius=0.02, height=0.05, sections=24)
    cup.export(str(objects / "meshes" / "cup" / "cup.stl"))
    (root / "metaworld" / "assets" / "textures").mkdir()
    green = np.zeros((16, 16, 3), np.uint8)
    green[..., 1] = 200  # BGR: green
    cv2.imwrite(str(root / "metaworld" / "assets" / "textures" / "green.png"), green)
    (objects / "assets" / "cup_dependencies.xml").write_text(
        '<mujocoinclude><compiler angle="radian"/><asset>'
        '<mesh name="cup" file="../objects/meshes/cup/cup.stl" scale="2 2 2"/>'
        '<texture name="T_green" type="cube" file="../textures/green.png"/>'
        '<material name="red" rgba="0.9 0.1 0.1 1"/><material name="grey" rgba="0.5 0.5 0.5 1"/>'
        '<material name="green" texture="T_green" rgba="1 1 1 1"/></asset>'
        '<default><default class="cup_viz"><geom contype="0" conaffinity="0" group="1" type="mesh"/></default>'
        '</default></mujocoinclude>')
    (objects / "assets" / "cup.xml").write_text(
        '<mujocoinclude><body name="cup" childclass="cup_viz">'
        '<geom mesh="cup" material="red"/>'
        '<body pos="0 0 0.06"><geom type="box" size="0.05 0.05 0.005" material="grey" euler="1.5708 0 0"/></body>'
        '<geom type="sphere" size="0.01" pos="0 0 -0.04" material="red" rgba="0 0 1 1"/>'
        '<geom type="sphere" size="0.01" pos="0 0 0" material="green"/>'
        '<geom type="cylinder" size="0.04 0.05" contype="1" conaffinity="1" group="4"/>'
        '</body></mujocoinclude>')
    return _with_licence(root, "metaworld-3.1.2")


def test_mujoco_body_source_compiles_meshes_primitives_and_collision(tmp_path):
    """A Meta-World body becomes one mesh of its visual geoms where MuJoCo puts them (the mesh scaled
    2x, the lid in its child body and turned upright), coloured as MuJoCo colours them (a material's
    colour, a geom's own rgba over its material's, a material's cube texture), one atlas cell a look,
    and its colliding cylinder the convex piece."""
    root = _metaworld_folder(tmp_path)
    m = {"categories": {"cup": {"phrases": ["cup", "a cup"]}},
         "instances": [{"id": "cup_red", "category": "cup", "source": "metaworld", "model": "cup.xml",
                        "includes": ["cup_dependencies.xml"], "mass": 0.2, "split": "train"}]}
    (tmp_path / "m.json").write_text(json.dumps(m))
    res = build_assets(tmp_path / "m.json", {"metaworld": root}, tmp_path / "out")
    assert res.instances == 1 and not res.left_out
    (cup,) = load_catalogue(tmp_path / "out").instances()
    # x: the lid's 0.1; y: the scaled cup's 0.08 (the upright lid is 0.01 thick); z: from the cup's
    # bottom (-0.05) to the upright lid's top (0.06 + 0.05)
    assert np.allclose(cup.extents, (0.1, 0.08, 0.16), atol=2e-3), cup.extents
    (mesh,) = trimesh.load(str(cup.visual)).geometry.values()
    img = np.asarray(mesh.visual.material.baseColorTexture.convert("RGB")).reshape(-1, 3).astype(int)
    r, g, b = img.T
    assert ((r > 180) & (g < 60) & (b < 60)).any()  # the red material
    assert ((b > 180) & (r < 60)).any()  # the sphere's own blue over its red material
    assert ((g > 150) & (r < 60) & (b < 60)).any()  # the green cube texture
    assert ((abs(r - b) < 20) & (abs(r - 128) < 40)).any()  # the grey lid
    assert len(mesh.visual.material.baseColorTexture.size) == 2 and mesh.visual.material.baseColorTexture.size[0] == 4 * 128
    pieces = trimesh.load(str(cup.collision), force="scene", split_object=True, group_material=False)
    (piece,) = pieces.geometry.values()
    assert np.allclose(piece.extents, (0.08, 0.08, 0.1), atol=2e-3)  # the collision cylinder, not the visual hull
    assert "cup.xml from Meta-World 3.1.2" in cup.attribution
    assert "Copyright (c) the test" in (tmp_path / "out" / "LICENSES" / "metaworld.txt").read_text()
    # a body drawn only by colliding geoms: those make its mesh too
    (root / "metaworld/assets/objects/assets/block.xml").write_text(
        "<mujocoinclude><body><geom type='box' size='0.03 0.02 0.01' rgba='0.1 0.2 0.9 1'/></body></mujocoinclude>")
    m["instances"][0].update(model="block.xml", includes=[])
    (tmp_path / "m.json").write_text(json.dumps(m))
    build_assets(tmp_path / "m.json", {"metaworld": root}, tmp_path / "out3")
    (block,) = load_catalogue(tmp_path / "out3").instances()
    assert np.allclose(block.extents, (0.06, 0.04, 0.02), atol=1e-3)
    # a missing include is refused before anything is written; a file MuJoCo cannot compile: one line
    m["instances"][0].update(model="cup.xml", includes=["nope.xml"])
    (tmp_path / "m.json").write_text(json.dumps(m))
    with pytest.raises(ManifestError, match="an include of 'cup.xml'"):
        plan_build(tmp_path / "m.json", {"metaworld": root}, tmp_path / "out4")
    assert not (tmp_path / "out4").exists()
    m["instances"][0]["includes"] = ["cup_dependencies.xml"]
    (root / "metaworld/assets/objects/assets/bad.xml").write_text("<mujocoinclude><body><geom type='nope'/></body>"
                                                                  "</mujocoinclude>")
    m["instances"][0]["model"] = "bad.xml"
    (tmp_path / "m.json").write_text(json.dumps(m))
    with pytest.raises(ManifestError, match="MuJoCo cannot compile it") as exc:
        build_assets(tmp_path / "m.json", {"metaworld": root}, tmp_path / "out2")
    assert "\n" not in str(exc.value)


def test_a_flat_base_gives_a_round_bottom_a_foot():
    """flat_base presses the lowest part of the hull onto its bottom plane: a sphere's hull gains a
    flat foot as wide as the sphere at that height, and keeps its box."""
    from tasks.asset_build import _flat_base

    ball = trimesh.creation.icosphere(3, 0.05).convex_hull
    foot = _flat_base(ball, 0.25)
    assert np.allclose(foot.bounds, ball.bounds, atol=1e-6)
    bottom = foot.vertices[np.isclose(foot.vertices[:, 2], -0.05)]
    assert len(bottom) >= 3 and np.ptp(bottom[:, 0]) > 0.07  # about 2 * sqrt(0.05^2 - 0.025^2) = 0.087
    assert len(ball.vertices[np.isclose(ball.vertices[:, 2], -0.05)]) == 1  # the round one has a point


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


def test_decimation_keeps_uvs_within_budget():
    """The GitHub sets' meshes are decimated (the shipped ones need none); fast_simplification is a
    dependency of the project (`make setup` installs it)."""
    pytest.importorskip("fast_simplification", reason="fast_simplification is not installed (make setup installs "
                                                       "it): only building the GitHub sets needs it")
    from tasks.asset_build import decimate

    sphere = trimesh.creation.icosphere(5, 0.05)  # 20480 faces
    uv = (sphere.vertices[:, :2] - sphere.vertices[:, :2].min(0)) / np.ptp(sphere.vertices[:, :2], 0)
    mesh, out_uv = decimate(sphere, uv, MAX_FACES)
    assert len(mesh.faces) <= MAX_FACES * 1.05 and out_uv.shape == (len(mesh.vertices), 2)
    # a kept vertex keeps its own UV: about the same function of its (slightly moved) position as before
    expect = (mesh.vertices[:, :2] - sphere.vertices[:, :2].min(0)) / np.ptp(sphere.vertices[:, :2], 0)
    err = np.abs(out_uv - expect)
    assert np.median(err) < 0.02 and err.max() < 0.15


def test_assets_list_heldout(capsys, cat):
    assert main(["assets", "list", "--instances", "heldout"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["count"] == len(cat.instances("heldout")) and all(r["split"] == "heldout" for r in out["rows"])


def test_random_training_instances_vary_train_ones_only(tmp_path, monkeypatch, cat):
    from tasks.catalogue import read_manifest
    from tasks.random_instances import random_manifest

    sel = read_manifest(SELECTION)
    m = random_manifest(sel, 3, seed=5, categories=["bread", "mug"])
    assert m == random_manifest(sel, 3, seed=5, categories=["bread", "mug"])  # deterministic for a seed
    # ... in another process too, whatever its string hashing (a set's order would change the draws)
    import subprocess
    import sys

    code = ("import json; from tasks.catalogue import read_manifest, SELECTION; from tasks.random_instances import "
            "random_manifest; print(json.dumps(random_manifest(read_manifest(SELECTION), 3, 5, ['keys', 'mug'])))")
    runs = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                           env={**os.environ, "PYTHONHASHSEED": h}).stdout for h in ("1", "2")}
    assert len(runs) == 1
    train = {r["id"]: r for r in sel["instances"] if r["split"] == "train" and r["source"] == "procedural"}
    held = [r for r in sel["instances"] if r["split"] == "heldout"]
    for rec in m["instances"]:
        assert rec["split"] == "train" and rec["category"] in ("bread", "mug")
        assert all(0.8 - 1e-6 <= s <= 1.25 + 1e-6 for s in rec["stretch"])
        base = [b for b in train.values() if b["category"] == rec["category"]
                and {k: v for k, v in b.get("params", {}).items() if k not in COLOURS}
                == {k: v for k, v in rec["params"].items() if k not in COLOURS}]
        assert base, f"{rec['id']} keeps a train instance's shape choices"
    # the held-out baguette's shape and the held-out mug's stripes are never drawn
    assert not any(r["params"].get("shape") == "baguette" or r["params"].get("stripes") for r in m["instances"])
    assert held and m["train_only"]
    with pytest.raises(ValueError, match="no procedural train instance"):
        random_manifest(sel, 2, categories=["lemon"])
    # built through the command into a folder of one's own, merged by HIDESEEK_ASSETS: more train
    # instances, the held-out split unchanged
    out = tmp_path / "random"
    assert main(["assets", "random", "--per-category", "2", "--categories", "apple,keys", "--out", str(out)]) == 0
    assert main(["assets", "random", "--per-category", "2", "--out", str(OBJECTS_DIR)]) == 2
    other = tmp_path / "other"
    other.mkdir()
    (other / "catalogue.json").write_text(json.dumps({"categories": {}, "instances": []}))
    assert main(["assets", "random", "--per-category", "2", "--out", str(other)]) == 2  # another build: kept
    with pytest.raises(ManifestError, match="train_only folder adds train instances"):
        load_catalogue(out)  # alone, its categories have no held-out instance
    monkeypatch.setenv(ASSETS_ENV, str(out))
    both = load_catalogue()
    assert len(both.category("apple").split("train")) == len(cat.category("apple").split("train")) + 2
    assert both.instances("heldout") == cat.instances("heldout")
    keys = [i for i in both.category("keys").instances if "random" in i.id]
    assert len(keys) == 2 and all(i.visual.is_file() and i.collision.is_file() for i in keys)


def test_a_train_only_manifest_holds_no_held_out_instance(tmp_path):
    from tasks.catalogue import validate_manifest

    data = {"train_only": True, "categories": {"apple": {"phrases": ["apple"]}},
            "instances": [{"id": f"a{k}", "category": "apple", "source": "procedural", "model": "apple", "mass": 0.1,
                           "split": "train"} for k in range(2)]}
    assert validate_manifest(data)
    data["instances"][0]["split"] = "heldout"
    with pytest.raises(ManifestError, match="train_only manifest holds train instances only"):
        validate_manifest(data)
    data["train_only"] = "yes"
    with pytest.raises(ManifestError, match="'train_only' must be true or false"):
        validate_manifest(data)


def test_a_cartons_faces_each_show_their_print():
    """Cartons (box, cereal, milk) project the texture per face: every side spans its texture in
    both directions (a single planar projection gave the long sides one row of texels)."""
    from tasks.object_variants import build_variant

    for gen in ("box", "cereal", "milk"):
        v = build_variant(gen, {}, 0)
        n = v.mesh.face_normals
        sides = np.abs(n[:, 2]) < 0.1
        for f in v.mesh.faces[sides]:
            span = np.ptp(v.uv[f], axis=0)
            assert (span > 0.1).all(), (gen, span)
