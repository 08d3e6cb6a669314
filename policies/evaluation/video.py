"""The closed loop's video: frames of the follow camera (`tasks.follow_camera`: high, behind the
robot, aimed at the robot and the receptacle being searched), the head view as an inset, and a
caption (the search step, the receptacle, its belief). Every frame is also measured: the share of
the picture the robot covers, from the camera's segmentation, so a run says how often the robot
was really in view (`stats()`: `follow_camera_robot_visible_fraction`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from tasks import follow_camera


class Recorder:
    """Frames of the follow camera every `every` control steps (the head view inset when one is given)."""

    def __init__(self, env, every: int = 4, title: str = "") -> None:
        self.env = env
        self.every = max(1, int(every))
        self.title = title
        self.frames: list[np.ndarray] = []
        self.inset: np.ndarray | None = None
        self.receptacle: str | None = None  # being searched now
        self.belief: float | None = None  # its belief when it was chosen
        self.search = 0  # 1-based search step (0: before the first choice)
        self.timeline: list[dict] = []  # per frame: step, receptacle, robot and receptacle share of the picture
        self._n = 0
        self._robot_ids: set[int] | None = None

    # ---------------------------------------------------------------- what is being searched
    def searching(self, receptacle: str, belief: float | None = None) -> None:
        """A new search step: aim at `receptacle` and caption it with its belief."""
        self.search += 1
        self.receptacle, self.belief = receptacle, belief

    def attach(self, agent) -> None:
        """Follow an `Agent`'s choices: each search step is announced before the robot moves. (The agent
        reports a step only once it is done, so its step method is wrapped.)"""
        inner = agent._search

        def search(chosen, belief, *args, **kwargs):
            self.searching(chosen, float(belief[chosen]))
            return inner(chosen, belief, *args, **kwargs)

        agent._search = search

    # ---------------------------------------------------------------- frames
    def on_step(self) -> None:
        self._n += 1
        if self._n % self.every == 0:
            self.frame()

    def frame(self) -> None:
        follow_camera.aim(self.env, self.receptacle)
        img, seg = follow_camera.render(self.env, segmentation=True)
        if self._robot_ids is None:
            self._robot_ids = follow_camera.robot_ids(self.env)
        robot = follow_camera.visible_fraction(seg, self._robot_ids)
        rec = (follow_camera.visible_fraction(seg, follow_camera.receptacle_ids(self.env, self.receptacle))
               if self.receptacle else None)
        self.timeline.append({"frame": len(self.frames), "control_step": self._n, "search": self.search,
                              "receptacle": self.receptacle, "robot": round(robot, 5),
                              "receptacle_share": None if rec is None else round(rec, 5)})
        if self.inset is not None:
            h, w = img.shape[:2]
            ins = self.inset
            s = max(1, int(np.ceil(ins.shape[0] / (h // 3))))
            ins = ins[::s, ::s]
            img[8:8 + ins.shape[0], w - 8 - ins.shape[1]:w - 8] = ins[: h - 8, : w - 16]
        self.frames.append(caption(img, self._caption(), self.title))

    def _caption(self) -> str:
        t = self._n / float(getattr(self.env.unwrapped, "control_freq", 20))
        if self.receptacle is None:
            return f"t {t:5.1f} s"
        p = "" if self.belief is None else f" (belief {self.belief:.2f})"
        return f"step {self.search}: searching {self.receptacle}{p}   t {t:5.1f} s"

    def stats(self) -> dict:
        """How often the robot (and the searched receptacle) was in view: a frame counts when it covers
        at least `follow_camera.MIN_VISIBLE` of the picture."""
        robot = np.array([f["robot"] for f in self.timeline])
        rec = np.array([f["receptacle_share"] for f in self.timeline if f["receptacle_share"] is not None])
        return {"frames": len(self.timeline), "min_share": follow_camera.MIN_VISIBLE,
                "robot_share_min": round(float(robot.min()), 4) if robot.size else None,
                "robot_share_median": round(float(np.median(robot)), 4) if robot.size else None,
                "follow_camera_robot_visible_fraction":
                    round(float((robot >= follow_camera.MIN_VISIBLE).mean()), 4) if robot.size else None,
                "follow_camera_receptacle_visible_fraction":
                    round(float((rec >= follow_camera.MIN_VISIBLE).mean()), 4) if rec.size else None}

    def write(self, path: str | Path, fps: int = 10) -> Path | None:
        if not self.frames:
            return None
        import imageio.v2 as imageio

        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        imageio.mimwrite(p, self.frames, fps=fps, macro_block_size=8)
        return p


def caption(img: np.ndarray, text: str, title: str = "") -> np.ndarray:
    """`img` with `text` on a dark strip along its bottom edge (and `title` top left)."""
    import cv2

    out = np.ascontiguousarray(img).copy()
    h, w = out.shape[:2]
    strip = 26
    out[h - strip:] = (0.35 * out[h - strip:]).astype(np.uint8)
    cv2.putText(out, text, (8, h - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
    if title:
        (tw, th), _ = cv2.getTextSize(title, cv2.FONT_HERSHEY_SIMPLEX, 0.55, 1)
        out[:th + 12, :tw + 16] = (0.35 * out[:th + 12, :tw + 16]).astype(np.uint8)
        cv2.putText(out, title, (8, th + 6), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
    return out
