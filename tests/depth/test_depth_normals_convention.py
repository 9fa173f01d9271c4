"""One image-space normals convention for the metric (numpy) and the loss (torch), on a synthetic depth step."""

from __future__ import annotations

import numpy as np
import torch

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.depth.losses import normals_from_depth_t
from transgrasp.geometry import normals_from_depth
from transgrasp.geometry.normals import MAX_DEPTH_JUMP_M

H, W = 24, 32
K = CameraIntrinsics(fx=40.0, fy=40.0, cx=15.5, cy=11.5, width=W, height=H)
#: plane z = 0.7 + 0.3 x + 0.4 y: gradient of z - 0.3 x - 0.4 y is (-0.3, -0.4, 1); toward the camera
#: (n . p = 0.3 x + 0.4 y - z = -0.7 < 0) the unit normal is (0.3, 0.4, -1) / sqrt(0.09 + 0.16 + 1)
TILTED_NORMAL = np.array([0.3, 0.4, -1.0]) / np.sqrt(1.25)


def _step_scene() -> tuple[np.ndarray, np.ndarray]:
    """Depth (H, W) float32 and a label image: 1 = plane at 0.5 m, 2 = plane at 0.6 m, 3 = the tilted plane,
    0 = missing (a hole, and the ring around an isolated pixel, which is label 4)."""
    v, u = np.mgrid[0:H, 0:W].astype(np.float64)
    label = np.where(u < 10, 1, np.where(u < 20, 2, 3))
    depth = np.where(label == 1, 0.5, 0.6)
    # planar z on z = 0.7 + 0.3 x + 0.4 y with x = (u - cx) z / fx, y = (v - cy) z / fy
    tilted = 0.7 / (1.0 - 0.3 * (u - K.cx) / K.fx - 0.4 * (v - K.cy) / K.fy)
    depth = np.where(label == 3, tilted, depth)
    label[4:8, 3:7] = 0  # a hole of missing depth in the near plane
    label[15:20, 12:17] = 0  # an isolated measured pixel in the far plane: no neighbour has depth
    label[17, 14] = 4
    depth[label == 0] = 0.0
    return depth.astype(np.float32), label


def _torch_normals(depth: np.ndarray, dtype: torch.dtype) -> tuple[np.ndarray, np.ndarray]:
    n, valid = normals_from_depth_t(torch.from_numpy(depth).to(dtype)[None, None], torch.from_numpy(K.K))
    return n[0].permute(1, 2, 0).double().numpy(), valid[0, 0].numpy()


def test_convention_step_scene_is_built_as_documented():
    depth, label = _step_scene()
    assert np.all(depth[label > 0] > 0) and np.all(depth[label == 0] == 0)
    # every step between the regions is an occlusion edge; inside the tilted plane neighbours are close
    assert np.abs(depth[:, 10] - depth[:, 9])[depth[:, 9] > 0].min() > MAX_DEPTH_JUMP_M
    assert np.abs(depth[:, 20] - depth[:, 19])[depth[:, 19] > 0].min() > MAX_DEPTH_JUMP_M
    assert np.abs(np.diff(depth[:, 20:], axis=1)).max() < MAX_DEPTH_JUMP_M
    assert np.abs(np.diff(depth[:, 20:], axis=0)).max() < MAX_DEPTH_JUMP_M


def test_numpy_and_torch_normals_agree_on_a_depth_step():
    depth, _ = _step_scene()
    n_np = normals_from_depth(depth, K)
    n_t, valid = _torch_normals(depth, torch.float64)
    defined_np = np.isfinite(n_np).all(axis=-1)
    np.testing.assert_array_equal(defined_np, valid)  # the same undefined pixels
    np.testing.assert_allclose(n_t[valid], n_np[valid], atol=1e-5, rtol=0)
    assert np.all(n_t[~valid] == 0.0)
    # float32 (training) gives the same normals to float32's resolution of a few-mm difference
    n_t32, valid32 = _torch_normals(depth, torch.float32)
    np.testing.assert_array_equal(valid32, valid)
    np.testing.assert_allclose(n_t32[valid], n_np[valid], atol=1e-4, rtol=0)


def test_convention_normals_never_straddle_the_step_and_face_the_camera():
    depth, label = _step_scene()
    n = normals_from_depth(depth, K).astype(np.float64)
    defined = np.isfinite(n).all(axis=-1)
    # the planes' normals hold up to their edges, the image border and the hole (one-sided differences there)
    for region in (1, 2):
        sel = defined & (label == region)
        assert sel.sum() > 100
        np.testing.assert_allclose(n[sel], np.broadcast_to([0.0, 0.0, -1.0], (int(sel.sum()), 3)), atol=1e-6)
    sel = defined & (label == 3)
    assert sel.sum() == (label == 3).sum()  # every pixel of the tilted plane has a normal
    np.testing.assert_allclose(n[sel], np.broadcast_to(TILTED_NORMAL, (int(sel.sum()), 3)), atol=1e-4)
    # undefined: missing depth, and the measured pixel with no neighbour
    np.testing.assert_array_equal(~defined, (label == 0) | (label == 4))


def test_convention_a_pixel_with_neighbours_along_one_axis_only_is_undefined():
    depth = np.zeros((5, 5), np.float32)
    depth[2, 1:4] = 0.5  # a horizontal line: du is defined, dv is not
    K5 = CameraIntrinsics(40.0, 40.0, 2.0, 2.0, 5, 5)
    n_np = normals_from_depth(depth, K5)
    _, valid = normals_from_depth_t(torch.from_numpy(depth)[None, None], torch.from_numpy(K5.K))
    assert not np.isfinite(n_np).any() and not bool(valid.any())


def test_torch_normals_are_differentiable_away_from_the_jump_threshold():
    depth, _ = _step_scene()
    z = torch.from_numpy(depth[:10, 14:26].astype(np.float64))[None, None].requires_grad_(True)  # step and tilt
    K64 = torch.from_numpy(K.cropped(14, 0, 12, 10).K)

    def f(d: torch.Tensor) -> torch.Tensor:
        n, valid = normals_from_depth_t(d, K64)
        return n * valid

    assert torch.autograd.gradcheck(f, (z,), eps=1e-7, atol=1e-5)
