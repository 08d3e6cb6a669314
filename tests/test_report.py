"""The run report (policies/evaluation/report.py): self-contained HTML for find, demo, eval closed-loop
and eval search, rendered in headless Chromium (screenshot not blank, no console messages), and the
follow camera's placement (inside the room, above the furniture). No simulation runs here."""
from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest

from policies.evaluation.report import kind_of, write_report

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _find_result(video=None) -> dict:
    belief1 = {"drawer_0": 0.2, "drawer_1": 0.6, "drawer_2": 0.15, "drawer_3": 0.05}
    belief2 = {"drawer_0": 0.45, "drawer_1": 0.0, "drawer_2": 0.45, "drawer_3": 0.1}
    det = {"label": "keys", "position": [2.23, -1.28, 0.73], "seen_at": [1.83, -1.31, 0.73],
           "receptacle": "drawer_2", "score": 0.9}
    return {"query": "keys in a drawer", "target": "keys", "policy": "bayes", "found": True,
            "reason": "found in drawer_2 after 2 searches (2 opened)", "receptacle": "drawer_2",
            "position": det["position"], "seen_at": det["seen_at"], "position_frame": "memory",
            "truth": {"receptacle": "drawer_2", "position": [2.23, -1.28, 0.733]}, "correct": True,
            "opened": 2, "searched": 2, "skill_failures": 0, "memory_sightings": 3, "recorded": 2,
            "sim_seconds": 55.4, "wall_seconds": 18.9, "seed": 0, "layout_seed": 0, "video": video,
            "follow_camera": {"frames": 5, "follow_camera_robot_visible_fraction": 1.0,
                              "follow_camera_receptacle_visible_fraction": 0.8},
            "steps": [{"chosen": "drawer_1", "seen": ["drawer_1"], "belief": belief1, "opened": True, "views": 1,
                       "found": False, "detection": None, "others": [], "sim_time": 30.3, "wall_s": 10.3},
                      {"chosen": "drawer_2", "seen": ["drawer_2"], "belief": belief2, "opened": True, "views": 1,
                       "found": True, "detection": det, "others": [{"label": "bottle"}], "sim_time": 55.4,
                       "wall_s": 8.5}]}


def _stat(m):
    return {"mean": m, "ci95": [m - 0.5, m + 0.5], "n": 4}


def _closed_loop() -> dict:
    pol = {p: {"success_rate": _stat(1.0), "mean_opened": _stat(o), "episodes": 4} for p, o in
           (("random", 5.0), ("bayes", 1.5))}
    return {"suite": {"name": "tiny", "layouts": [100], "policies": ["random", "bayes"], "relevancy": "groundtruth"},
            "policies": pol, "paired": {"bayes-random": {"mean_opened": _stat(-3.5), "episodes": 4}},
            "by_object": {"keys": pol}, "by_kind": {}, "skipped": 0, "training": {},
            "episodes": [{"layout": 100, "object": "keys", "seed": 0, "policy": "bayes", "truth": "drawer_1",
                          "order": ["drawer_1"], "found": True, "correct": True, "receptacle": "drawer_1",
                          "opened": 1, "searched": 1, "skill_failures": 0, "sim_s": 30.0, "wall_s": 9.0}],
            "run_dir": "runs/x", "workers": 1, "wall_s": 10.0, "success": "found where it is"}


def _search() -> dict:
    return {"config": {"sizes": [5], "policies": ["random", "bayes"], "habits": [{"name": "one"}]},
            "results": [{"distribution": "one", "policy": p, "train_size": 5, "repeats": 20,
                         "first_try_success": _stat(s), "expected_checks": c}
                        for p, s, c in (("random", 0.3, 2.0), ("bayes", 0.9, 1.1))],
            "points": [{"distribution": "one", "train_size": 5, "repeats": 20, "gap_to_ideal": {"bayes": _stat(0.01)}}],
            "timing": {"sweep_cpu_s": 1.0}, "wall_s": 1.0, "plots": []}


@pytest.fixture
def video(tmp_path):
    import imageio.v2 as imageio

    frames = []
    for k in range(12):
        f = np.zeros((120, 160, 3), np.uint8)
        f[..., 0] = np.linspace(0, 255, 160, dtype=np.uint8)[None, :]
        f[20:60, 10 + 8 * k:50 + 8 * k] = (40, 200, 90)
        frames.append(f)
    p = tmp_path / "find.mp4"
    imageio.mimwrite(p, frames, fps=10, macro_block_size=8)
    return p


def _self_contained(page: str) -> None:
    refs = re.findall(r'(?:src|href)\s*=\s*"([^"]*)"', page)
    assert all(r.startswith("data:") for r in refs), [r[:40] for r in refs if not r.startswith("data:")]
    assert "<script" not in page and "http://" not in page and "https://" not in page


def test_kinds_are_told_apart():
    assert kind_of(_find_result()) == "find"
    assert kind_of(_closed_loop()) == "closed-loop"
    assert kind_of(_search()) == "search"
    assert kind_of({"episodes": {}, "days": []}) == "demo"
    with pytest.raises(ValueError, match="not a run JSON"):
        kind_of({"foo": 1})


def test_reports_are_self_contained(tmp_path, video):
    res = _find_result(str(video))
    pages = {"find": write_report(tmp_path / "find.html", res),
             "demo": write_report(tmp_path / "demo.html", {"query": "keys", "episodes": {"bayes": {
                 "found": True, "order": ["drawer_1", "drawer_2"]}}, "days": []}, episodes={"bayes": res}),
             "closed-loop": write_report(tmp_path / "cl.html", _closed_loop()),
             "search": write_report(tmp_path / "search.html", _search())}
    for p in pages.values():
        _self_contained(p.read_text())
    find = pages["find"].read_text()
    assert 'src="data:video/mp4;base64,' in find  # the video, inlined
    assert find.count('src="data:image/png;base64,') >= 3  # belief bars, map, stills
    assert "drawer_2" in find and "memory frame" in find
    assert "bayes-random" in pages["closed-loop"].read_text()


def test_two_closed_loop_runs_in_one_folder_keep_their_reports(tmp_path):
    from policies.evaluation.report import report_beside

    a = report_beside(tmp_path / "learned.json", _closed_loop(), name="learned.html")
    b = report_beside(tmp_path / "groundtruth.json", _closed_loop(), name="groundtruth.html")
    assert a != b and a.exists() and b.exists()
    assert report_beside(tmp_path, _closed_loop()) == tmp_path / "report.html"  # a folder: the default name
    assert report_beside(None, _closed_loop()) is None


@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (make chromium, or apt-get install chromium)")
def test_report_renders_in_headless_chromium(tmp_path, video):
    from PIL import Image

    page = write_report(tmp_path / "report.html", _find_result(str(video)))
    shot = tmp_path / "shot.png"
    proc = subprocess.run([CHROMIUM, "--headless", "--disable-gpu", "--no-sandbox", "--no-first-run",
                           f"--user-data-dir={tmp_path / 'profile'}", "--enable-logging=stderr", "--v=0",
                           "--virtual-time-budget=3000", f"--screenshot={shot}", "--window-size=1200,900",
                           page.resolve().as_uri()], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    # the page's own messages (console.*, uncaught errors) are logged as CONSOLE lines
    console = [line for line in proc.stderr.splitlines() if ":CONSOLE" in line]
    assert not console, console
    im = np.asarray(Image.open(shot).convert("RGB")).astype(float)
    assert im.shape[:2] == (900, 1200)
    assert im.std() > 10, "the screenshot is blank"
    assert len(np.unique(im.reshape(-1, 3)[::7], axis=0)) > 50, "the screenshot has hardly any content"


def test_follow_eye_stays_in_the_room_above_the_furniture():
    from tasks.follow_camera import EYE_HEIGHT, WALL_MARGIN, follow_eye

    room = (4.8, 4.4)
    rng = np.random.default_rng(0)
    for _ in range(200):
        robot = rng.uniform(-2.0, 2.0, 2)
        normal = [(-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)][rng.integers(3)]
        front = np.append(rng.uniform(-2.0, 2.0, 2), rng.uniform(0.1, 1.6))
        eye, look = follow_eye(room, robot, front if rng.random() < 0.8 else None, normal)
        assert abs(eye[0]) <= room[0] / 2 - WALL_MARGIN + 1e-9 and abs(eye[1]) <= room[1] / 2 - WALL_MARGIN + 1e-9
        assert eye[2] == EYE_HEIGHT > 1.9 and look[2] < eye[2]
    # in front of a drawer on the back wall (fronts face -x), the eye is behind the robot, in the room
    eye, look = follow_eye(room, (1.3, 0.0), (2.0, 0.0, 0.6), (-1.0, 0.0))
    assert eye[0] < 1.3 and np.allclose(look[:2], (1.65, 0.0))


def test_segmentation_image_has_a_legend():
    from tasks.snapshot import segmentation_image

    seg = np.zeros((120, 160), np.int32)
    seg[10:60, 10:90] = 5
    seg[70:110, 40:150] = 17
    plain = segmentation_image(seg)
    legend = segmentation_image(seg, {5: "drawers_0", 17: "keys"})
    assert plain.shape == (120, 160, 3) and legend.shape[0] == 120 and legend.shape[1] > 160
    assert np.array_equal(legend[:, :160], plain)
    side = legend[:, 160:].reshape(-1, 3)
    for sid in (5, 17):  # each segment's colour has a swatch in the legend
        assert (side == plain[seg == sid][0]).all(axis=1).sum() > 20


@pytest.mark.sim
def test_follow_camera_sees_the_robot_at_a_drawer():
    """In front of a drawer, the placed follow camera has the robot and the drawer in the picture, and
    the frame carries its caption (the bottom strip)."""
    from policies.evaluation.closed_loop import make_kitchen, reset_kitchen
    from policies.evaluation.video import Recorder
    from scripts.options import habit_from_args
    from tasks.staging import aim_head, set_open

    env = make_kitchen(0)
    try:
        reset_kitchen(env, 0, 0, habit_from_args(None))
        r = env.unwrapped.receptacle("drawer_1")
        x, y, yaw = r.standoff()
        aim_head(env, x, y, yaw, r.box.center)
        set_open(env, "drawer_1", 0.9)
        rec = Recorder(env, title="keys (bayes)")
        rec.searching("drawer_1", 0.6)
        rec.frame()
        stats = rec.stats()
        assert stats["follow_camera_robot_visible_fraction"] == 1.0
        assert stats["follow_camera_receptacle_visible_fraction"] == 1.0
        frame = rec.frames[0]
        assert frame.shape == (480, 640, 3)
        assert frame[-26:].mean() < frame[:-26].mean()  # the caption's dark strip
    finally:
        env.close()
