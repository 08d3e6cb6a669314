"""The one observation-to-View conversion (tasks.camera), on a hand-made ManiSkill observation."""
import numpy as np
import torch

from perception.camera import intrinsics_from_fov, invert_pose, look_at
from tasks.camera import depth_metres, view_from_obs


class _Env:
    """Just what view_from_obs reads from an env: its segmentation labels."""

    class unwrapped:  # noqa: N801
        @staticmethod
        def segmentation_labels():
            return {3: "apple"}


def _obs(T, seg=True):
    H, W = 4, 5
    data = {"rgb": torch.randint(0, 255, (1, H, W, 3), dtype=torch.uint8),
            "depth": torch.full((1, H, W, 1), 1000, dtype=torch.int16)}
    if seg:
        data["segmentation"] = torch.arange(H * W, dtype=torch.int16).reshape(1, H, W, 1)
    param = {"intrinsic_cv": torch.as_tensor(intrinsics_from_fov(W, H, 1.0))[None],
             "extrinsic_cv": torch.as_tensor(invert_pose(T)[:3])[None]}
    return {"sensor_data": {"fetch_head": data}, "sensor_param": {"fetch_head": param}}


def test_depth_masks_invalid_and_saturated():
    d = np.array([[0, 1500, -3], [32767, 250, 1000]], dtype=np.int16)
    m = depth_metres(d[..., None])
    assert m.dtype == np.float32 and m.shape == (2, 3)
    np.testing.assert_allclose(m, [[0, 1.5, 0], [0, 0.25, 1.0]])


def test_view_from_obs_converts_once():
    T = look_at([0.3, -0.4, 1.3], [1.5, 0.2, 0.5])
    v = view_from_obs(_Env, _obs(T), {"receptacle": "drawer_0"})
    np.testing.assert_allclose(v.world_from_camera, T, atol=1e-6)
    assert v.rgb.dtype == np.uint8 and v.rgb.shape == (4, 5, 3)
    assert v.depth.dtype == np.float32 and np.allclose(v.depth, 1.0)
    assert v.segmentation.shape == (4, 5) and v.segmentation.dtype == np.int32
    assert v.labels == {3: "apple"} and v.metadata == {"receptacle": "drawer_0"}
    assert view_from_obs(_Env, _obs(T, seg=False)).segmentation is None


def test_an_observation_without_images_is_a_clear_error():
    import pytest

    with pytest.raises(ValueError, match="no images of camera"):
        view_from_obs(_Env, {"agent": {}, "extra": {}})
