"""A relevancy backend of one's own: the groundtruth oracle, blurred.

`BlurredGroundTruth` wraps the `groundtruth` backend and blurs its maps with a Gaussian of
`sigma` pixels: masks with soft edges that spill onto the neighbours, as a learned model's maps
do, while keeping the oracle's choice of object. A backend is any object with a `name` and
`relevancy(rgb, phrases, view=None) -> float32 (Q, H, W)`; `calibrated_as` says whose detection
and verification thresholds (perception/verify.py) it uses, here the oracle's.
"""
from __future__ import annotations

from typing import Sequence

import cv2
import numpy as np

from perception.relevancy import check_output, get_backend


class BlurredGroundTruth:
    name = "blurred-groundtruth"
    calibrated_as = "groundtruth"

    def __init__(self, sigma: float = 2.0) -> None:
        if sigma <= 0:
            raise ValueError(f"sigma must be positive, got {sigma}")
        self.sigma = float(sigma)
        self.inner = get_backend("groundtruth")

    def relevancy(self, rgb: np.ndarray, phrases: Sequence[str], view=None) -> np.ndarray:
        maps = self.inner.relevancy(rgb, phrases, view)
        blurred = [cv2.GaussianBlur(m, (0, 0), self.sigma) for m in maps]
        return check_output(np.stack(blurred) if blurred else maps, rgb, phrases)
