"""Losses: masked L1, normals from depth gradients, the normal term and the MGR loss (hand-computed values)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from depth_toys import toy_intrinsics, toy_scene

from transgrasp.depth import DepthLossConfig, depth_completion_loss, masked_l1, mgr_loss, normals_from_depth_t
from transgrasp.depth.losses import normal_cosine_loss
from transgrasp.geometry import normals_from_depth


def _K(width: int = 16, height: int = 12) -> torch.Tensor:
    return torch.from_numpy(toy_intrinsics(width, height).K).float()


def test_masked_l1_ignores_pixels_without_ground_truth():
    pred = torch.tensor([[[[1.0, 2.0], [3.0, 4.0]]]])
    gt = torch.tensor([[[[1.5, 0.0], [2.0, 4.0]]]])  # pixel (0, 1) has no ground truth
    valid = gt > 0
    assert float(masked_l1(pred, gt, valid)) == pytest.approx((0.5 + 1.0 + 0.0) / 3)
    weight = torch.tensor([[[[1.0, 1.0], [3.0, 1.0]]]])
    assert float(masked_l1(pred, gt, valid, weight)) == pytest.approx((0.5 + 3.0 * 1.0) / 5)


def test_mgr_loss_is_zero_on_constant_depth():
    depth = torch.full((2, 1, 12, 16), 0.73)
    obj = torch.zeros(2, 1, 12, 16)
    obj[:, :, 3:8, 4:10] = 1
    assert float(mgr_loss(depth, obj, 1.0, 0.1)) == 0.0


def test_mgr_loss_grows_with_gradient_and_weights_objects():
    u = torch.arange(16.0).view(1, 1, 1, 16).expand(1, 1, 12, 16)
    obj = torch.zeros(1, 1, 12, 16)
    obj[:, :, :, :8] = 1  # left half is object
    losses = []
    for slope in (0.001, 0.002, 0.004):
        depth = 0.5 + slope * u
        losses.append(float(mgr_loss(depth, obj, alpha_high=1.0, alpha_decay=0.1)))
        # |grad D| = slope everywhere; over the 11 x 15 cropped grid, 8 of 15 columns are object
        expected = slope * (1.0 * 8 + 0.1 * 7) / 15
        assert losses[-1] == pytest.approx(expected, rel=1e-3)
    assert losses[0] < losses[1] < losses[2]
    only_obj = float(mgr_loss(0.5 + 0.002 * u, obj, alpha_high=1.0, alpha_decay=0.0))
    only_bg = float(mgr_loss(0.5 + 0.002 * u, obj, alpha_high=0.0, alpha_decay=1.0))
    assert only_obj == pytest.approx(0.002 * 8 / 15, rel=1e-3) and only_bg == pytest.approx(0.002 * 7 / 15, rel=1e-3)


def test_convention_fronto_parallel_plane_normal_points_at_camera():
    depth = torch.full((1, 1, 12, 16), 0.6)
    n, valid = normals_from_depth_t(depth, _K())
    inner = valid[0, 0]
    assert inner.sum() == 12 * 16  # the border takes the one-sided difference toward the image
    torch.testing.assert_close(n[0, :, inner].T, torch.tensor([[0.0, 0.0, -1.0]]).expand(192, 3), atol=1e-6, rtol=0)


def test_tilted_plane_normal_matches_hand_computation():
    # plane z = 1 + 0.5 x  =>  normal toward the camera (0.5, 0, -1) / sqrt(1.25)
    K = toy_intrinsics(16, 12)
    u = np.arange(16.0)[None, :].repeat(12, 0)
    z = 1.0 / (1.0 - 0.5 * (u - K.cx) / K.fx)
    n, valid = normals_from_depth_t(torch.from_numpy(z).float()[None, None], _K())
    expected = torch.tensor([0.5, 0.0, -1.0]) / np.sqrt(1.25)
    torch.testing.assert_close(n[0, :, valid[0, 0]].T, expected.expand(int(valid.sum()), 3), atol=1e-4, rtol=0)


def test_normals_agree_with_geometry_module_on_a_cylinder():
    scene = toy_scene(3, 64, 48)
    depth = scene["depth_gt_m"]
    n_t, valid = normals_from_depth_t(torch.from_numpy(depth)[None, None], torch.from_numpy(scene["intrinsics"].K))
    n_ref = normals_from_depth(depth, scene["intrinsics"])
    inside = scene["masks"][0] & valid[0, 0].numpy() & np.all(np.isfinite(n_ref), axis=-1)
    # compare away from the silhouette where one-sided and central differences agree
    from scipy.ndimage import binary_erosion

    inside &= binary_erosion(scene["masks"][0], iterations=2)
    assert inside.sum() > 10
    cos = np.sum(n_t[0].permute(1, 2, 0).numpy()[inside] * n_ref[inside], axis=-1)
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 3.0


def test_normal_loss_zero_for_identical_and_positive_for_different_shapes():
    flat = torch.full((1, 1, 12, 16), 0.6)
    u = torch.arange(16.0).view(1, 1, 1, 16).expand(1, 1, 12, 16)
    assert float(normal_cosine_loss(flat, flat, _K())) == pytest.approx(0.0, abs=1e-7)
    assert float(normal_cosine_loss(0.6 + 0.01 * u, flat, _K())) > 0.01


def test_total_loss_terms_and_gradients():
    scene = toy_scene(0, 32, 24)
    gt = torch.from_numpy(scene["depth_gt_m"])[None, None]
    batch = {
        "depth_gt_m": gt,
        "obj_mask": torch.from_numpy(scene["masks"].any(0)).float()[None, None],
        "K": torch.from_numpy(scene["intrinsics"].K).float()[None],
    }
    pred = (gt + 0.01 * torch.randn_like(gt)).requires_grad_(True)
    cfg = DepthLossConfig(mgr_on="error")
    total, terms = depth_completion_loss(pred, batch, cfg)
    assert set(terms) == {"l1", "normal", "mgr", "total"}
    expected = cfg.l1_weight * terms["l1"] + cfg.normal_weight * terms["normal"] + cfg.mgr_weight * terms["mgr"]
    assert terms["total"] == pytest.approx(expected, rel=1e-5)
    total.backward()
    assert torch.all(torch.isfinite(pred.grad)) and float(pred.grad.abs().sum()) > 0
    # perfect prediction: L1 and normal terms vanish, MGR on the error too
    _, perfect = depth_completion_loss(gt.clone(), batch, cfg)
    assert perfect["l1"] == 0.0 and perfect["mgr"] == 0.0 and perfect["normal"] == pytest.approx(0.0, abs=1e-6)


def test_loss_of_a_half_precision_prediction_is_finite():
    """Under CUDA autocast the network output is float16; the loss runs in float32 regardless."""
    scene = toy_scene(1, 32, 24)
    gt = torch.from_numpy(scene["depth_gt_m"])[None, None]
    batch = {"depth_gt_m": gt, "obj_mask": torch.from_numpy(scene["masks"].any(0)).float()[None, None],
             "K": torch.from_numpy(scene["intrinsics"].K).float()[None]}
    pred = torch.full_like(gt, 0.6).half().requires_grad_(True)  # constant: |grad D| = 0 exactly
    total, _ = depth_completion_loss(pred, batch, DepthLossConfig())
    total.backward()
    assert torch.isfinite(total) and torch.all(torch.isfinite(pred.grad))


def test_normal_object_weight_is_a_weighted_mean_over_the_glass():
    """With the glass weighted w, the loss is (Σ_bg e + w Σ_obj e) / (n_bg + w n_obj) over pixels with both normals."""
    flat = torch.full((1, 1, 12, 16), 0.6)
    v, u = torch.meshgrid(torch.arange(12.0), torch.arange(16.0), indexing="ij")
    pred = (0.6 + 0.004 * u + 0.002 * v * (u > 7)).view(1, 1, 12, 16)  # two differently tilted halves
    obj = torch.zeros(1, 1, 12, 16)
    obj[..., 3:9, 4:12] = 1.0
    n_p, v_p = normals_from_depth_t(pred, _K())
    n_g, v_g = normals_from_depth_t(flat, _K())
    err = (1.0 - (n_p * n_g).sum(1, keepdim=True))[v_p & v_g].numpy()
    o = obj[v_p & v_g].numpy()
    w = 8.0
    by_hand = (err[o == 0].sum() + w * err[o == 1].sum()) / ((o == 0).sum() + w * (o == 1).sum())
    weighted = float(normal_cosine_loss(pred, flat, _K(), weight=1.0 + (w - 1.0) * obj))
    assert weighted == pytest.approx(by_hand, rel=1e-5)
    assert float(normal_cosine_loss(pred, flat, _K())) == pytest.approx(err.mean(), rel=1e-5)
    assert weighted != pytest.approx(err.mean(), rel=1e-2)  # the weight changes the answer here
    cfg = DepthLossConfig(normal_weight=1.0, normal_object_weight=w, mgr_weight=0.0, l1_weight=0.0)
    _, terms = depth_completion_loss(pred, {"depth_gt_m": flat, "obj_mask": obj, "K": _K()}, cfg)
    assert terms["normal"] == pytest.approx(by_hand, rel=1e-5)
