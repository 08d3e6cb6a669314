"""Camera geometry: the `View` record, back-projection and projection.

Everything here takes and returns plain numpy arrays. The OpenCV camera convention holds
throughout (x right, y down, z forward; pixel (u, v) = column, row). ManiSkill's `sensor_param`
and int16-millimetre depth are converted once, at the simulator's border (`tasks.camera`), so
nothing here ever sees an OpenGL pose or a millimetre.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Mapping

import numpy as np



@dataclass
class View:
    """One RGB-D observation with its camera, in the project's conventions.

    depth is in metres; 0 (or NaN) marks an invalid pixel. world_from_camera maps OpenCV camera
    coordinates to world coordinates. segmentation (optional) holds an integer id per pixel and
    `labels` maps ids to object names, which is all the `groundtruth` relevancy backend needs.
    """

    rgb: np.ndarray
    depth: np.ndarray
    K: np.ndarray
    world_from_camera: np.ndarray
    segmentation: np.ndarray | None = None
    labels: Mapping[int, str] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.rgb = np.asarray(self.rgb)
        if self.rgb.ndim != 3 or self.rgb.shape[2] != 3:
            raise ValueError(f"rgb must be HxWx3, got shape {self.rgb.shape}")
        if self.rgb.dtype != np.uint8:
            raise ValueError(f"rgb must be uint8, got {self.rgb.dtype}")
        self.depth = np.asarray(self.depth, dtype=np.float32)
        if self.depth.ndim == 3 and self.depth.shape[2] == 1:
            self.depth = self.depth[..., 0]
        if self.depth.shape != self.rgb.shape[:2]:
            raise ValueError(f"depth shape {self.depth.shape} != rgb shape {self.rgb.shape[:2]}")
        self.K = np.asarray(self.K, dtype=np.float64)
        if self.K.shape != (3, 3):
            raise ValueError(f"K must be 3x3, got {self.K.shape}")
        self.world_from_camera = np.asarray(self.world_from_camera, dtype=np.float64)
        if self.world_from_camera.shape != (4, 4):
            raise ValueError(f"world_from_camera must be 4x4, got {self.world_from_camera.shape}")
        if self.segmentation is not None:
            seg = np.asarray(self.segmentation)
            if seg.ndim == 3 and seg.shape[2] == 1:
                seg = seg[..., 0]
            if seg.shape != self.rgb.shape[:2]:
                raise ValueError(f"segmentation shape {seg.shape} != rgb shape {self.rgb.shape[:2]}")
            if not np.issubdtype(seg.dtype, np.integer):
                raise ValueError(f"segmentation must be integer ids, got {seg.dtype}")
            self.segmentation = seg
        self.labels = {int(k): str(v) for k, v in dict(self.labels).items()}

    @property
    def height(self) -> int:
        return int(self.rgb.shape[0])

    @property
    def width(self) -> int:
        return int(self.rgb.shape[1])

    @property
    def camera_from_world(self) -> np.ndarray:
        return invert_pose(self.world_from_camera)

    @property
    def camera_position(self) -> np.ndarray:
        return self.world_from_camera[:3, 3].copy()

    def valid_mask(self) -> np.ndarray:
        """Pixels whose depth is a real measurement (finite and positive)."""
        return np.isfinite(self.depth) & (self.depth > 0)

    def points_world(self, mask: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """World points of the valid (and masked) pixels and their flat pixel indices."""
        return backproject(self.depth, self.K, self.world_from_camera, mask=mask)


def invert_pose(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4x4 transform (no general matrix inverse: R^T, -R^T t)."""
    T = np.asarray(T, dtype=np.float64)
    R, t = T[:3, :3], T[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ t
    return out


@lru_cache(maxsize=8)
def _rays(H: int, W: int, fx: float, fy: float, cx: float, cy: float) -> tuple[np.ndarray, np.ndarray]:
    """Flat (H*W,) x/z and y/z of every pixel's ray, cached per camera."""
    u = (np.arange(W, dtype=np.float64) - cx) / fx
    v = (np.arange(H, dtype=np.float64) - cy) / fy
    rx = np.broadcast_to(u[None, :], (H, W)).astype(np.float32).reshape(-1)
    ry = np.broadcast_to(v[:, None], (H, W)).astype(np.float32).reshape(-1)
    rx.flags.writeable = False
    ry.flags.writeable = False
    return rx, ry


def backproject(
    depth: np.ndarray,
    K: np.ndarray,
    world_from_camera: np.ndarray,
    mask: np.ndarray | None = None,
    stride: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """World points (N, 3) float32 of valid pixels and their flat indices into the HxW image.

    Pixel (u, v) is taken at its integer coordinates (OpenCV: integer = pixel centre). Pixels
    with depth <= 0 or non-finite are skipped; `mask` (HxW bool) restricts further; `stride`
    keeps every stride-th row and column. float32 keeps micrometre precision at kitchen scale
    and halves the memory traffic of the fusion hot path.
    """
    depth = np.asarray(depth)
    H, W = depth.shape
    valid = (depth > 0) & (depth < np.inf)  # NaN compares False
    if mask is not None:
        valid &= np.asarray(mask, dtype=bool)
    if stride > 1:
        sub = np.zeros_like(valid)
        sub[::stride, ::stride] = True
        valid &= sub
    idx = np.flatnonzero(valid)
    K = np.asarray(K, dtype=np.float64)
    rx, ry = _rays(H, W, float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]))
    z = depth.reshape(-1).take(idx).astype(np.float32, copy=False)
    x = rx.take(idx) * z
    y = ry.take(idx) * z
    T = np.asarray(world_from_camera, dtype=np.float64)
    R, t = T[:3, :3].astype(np.float32), T[:3, 3].astype(np.float32)
    # p_world = R p_cam + t on contiguous columns; returned as the (N, 3) transpose of a
    # (3, N) array so that each coordinate column stays contiguous for the fusion hot path.
    cols = np.empty((3, idx.size), dtype=np.float32)
    for i in range(3):
        np.multiply(x, R[i, 0], out=cols[i])
        cols[i] += R[i, 1] * y
        cols[i] += R[i, 2] * z
        cols[i] += t[i]
    pts = cols.T
    return pts, idx


def project(
    points_world: np.ndarray, K: np.ndarray, world_from_camera: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (N, 2) as (u, v) floats and camera depth z (N,) of world points."""
    P = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
    T = invert_pose(world_from_camera)
    pc = P @ T[:3, :3].T + T[:3, 3]
    z = pc[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = K[0, 0] * pc[:, 0] / z + K[0, 2]
        v = K[1, 1] * pc[:, 1] / z + K[1, 2]
    return np.stack([u, v], axis=1), z


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray = (0.0, 0.0, 1.0)) -> np.ndarray:
    """World-from-camera (OpenCV axes) of a camera at `eye` looking at `target`; for tests and tools."""
    eye = np.asarray(eye, dtype=np.float64)
    z = np.asarray(target, dtype=np.float64) - eye
    z /= np.linalg.norm(z)
    up = np.asarray(up, dtype=np.float64)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:  # looking straight along `up`: pick any perpendicular
        x = np.cross(z, [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


def intrinsics_from_fov(width: int, height: int, fov_y: float) -> np.ndarray:
    """Pinhole K with square pixels and principal point at the image centre; fov_y in radians."""
    f = 0.5 * height / np.tan(0.5 * fov_y)
    return np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])
