"""`hideseek perceive` / `bench localize` reject bad input in one line, before any simulator starts;
the export helpers write what they promise."""
import numpy as np
import pytest

from perception.export import overlay_heatmap, write_ply
from perception.query import receptacles_for
from perception.relevancy import backend_from_options
from scripts.cli import main

IDS = ["fridge_shelf_0", "fridge_shelf_1", "cabinet_0", "drawer_0", "drawer_1", "countertop_0", "shelf_0", "table_0"]


@pytest.mark.parametrize("argv,words", [
    (["perceive", "--query", "spoon in fridge"], "unknown object 'spoon'"),
    (["perceive", "--query", "in fridge"], "name the target first"),
    (["perceive", "--query", "apple in garage"], "names no receptacle"),
    (["perceive", "--query", "apple", "--relevancy", "nope"], "--relevancy: unknown relevancy backend 'nope'"),
    (["perceive", "--query", "apple", "--place", "apple"], "KEY=VALUE"),
    (["perceive", "--query", "apple", "--place", "apple=drawer_99"], "--place: this kitchen has no drawer_99"),
    (["explore", "--memory", "m.sqlite", "--receptacles", "drawer_0,oven_1"], "--receptacles: this kitchen has no oven_1"),
    (["bench", "localize", "--relevancy", "nope"], "--relevancy: unknown relevancy backend"),
    (["bench", "localize", "--relevancy", "learned", "--noise", "default"], "groundtruth backend only"),
    (["train", "relevancy", "--data", "nowhere.h5", "--out", "w.pt"], "views dataset not found"),
    (["train", "relevancy", "--data", "nowhere.h5", "--out", "w.pt", "--steps", "0"], "at least 1"),
])
def test_bad_input_is_one_line(capsys, tmp_path, monkeypatch, argv, words):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert not any(tmp_path.iterdir()), "bad input writes nothing"
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err


def test_references_name_receptacles():
    assert receptacles_for("fridge", IDS) == ["fridge_shelf_0", "fridge_shelf_1"]
    assert receptacles_for("refrigerator", IDS) == ["fridge_shelf_0", "fridge_shelf_1"]
    assert receptacles_for("drawer_1", IDS) == ["drawer_1"]
    assert receptacles_for("drawer 1", IDS) == ["drawer_1"]
    assert receptacles_for("counter", IDS) == ["countertop_0"]
    assert receptacles_for("shelf", IDS) == ["shelf_0"]
    assert receptacles_for(None, IDS) == IDS
    with pytest.raises(ValueError, match="names no receptacle"):
        receptacles_for("garage", IDS)


def test_backend_options():
    assert backend_from_options("groundtruth", "default").noise.blur_sigma > 0
    assert backend_from_options("groundtruth").noise.is_exact
    with pytest.raises(ValueError, match="unknown relevancy backend"):
        backend_from_options("nope")


def test_overlay_and_ply(tmp_path):
    rgb = np.full((4, 5, 3), 200, np.uint8)
    rel = np.zeros((4, 5), np.float32)
    rel[1, 2] = 1.0
    out = overlay_heatmap(rgb, rel)
    assert out.shape == rgb.shape and out.dtype == np.uint8
    assert not np.array_equal(out[1, 2], out[0, 0])
    xyz = np.arange(12, dtype=np.float32).reshape(4, 3)
    write_ply(tmp_path / "c.ply", xyz, np.zeros((4, 3), np.uint8), np.ones(4))
    data = (tmp_path / "c.ply").read_bytes()
    head, body = data.split(b"end_header\n")
    assert b"element vertex 4" in head and b"property float relevancy" in head
    assert len(body) == 4 * (3 * 4 + 3 + 4)
    assert np.allclose(np.frombuffer(body, np.dtype([("p", "<f4", 3), ("c", "u1", 3), ("r", "<f4")]))["p"], xyz)
