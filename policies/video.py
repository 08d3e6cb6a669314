"""Videos of what the robot does: the follow camera behind the robot, with the head camera's
last view inset in a corner."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np


class Recorder:
    """Call `step()` from the robot's on_step; `inset(rgb)` when a head view is captured; `save(path)`."""

    def __init__(self, env, every: int = 3, camera: str = "follow") -> None:
        self.u = env.unwrapped
        self.every = max(1, int(every))
        self.camera = camera
        self.frames: list[np.ndarray] = []
        self.head: np.ndarray | None = None
        self._n = 0

    def inset(self, rgb: np.ndarray) -> None:
        self.head = rgb

    def step(self) -> None:
        self._n += 1
        if self._n % self.every:
            return
        frame = self.u.render_rgb_array(self.camera)[0].cpu().numpy().copy()
        if self.head is not None:
            h, w = frame.shape[:2]
            small = cv2.resize(self.head, (w // 3, h // 3), interpolation=cv2.INTER_AREA)
            frame[8:8 + small.shape[0], w - 8 - small.shape[1]:w - 8] = small
        self.frames.append(frame)

    def save(self, path: Path, fps: int = 20) -> None:
        import imageio.v2 as imageio

        path.parent.mkdir(parents=True, exist_ok=True)
        if self.frames:
            imageio.mimsave(str(path), self.frames, fps=fps, macro_block_size=1)
