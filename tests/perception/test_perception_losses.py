"""Edge targets by erosion and the Dice edge loss."""

from __future__ import annotations

import pytest
import torch

from transgrasp.perception.losses import dice_loss, edge_loss, edge_targets, soft_boundary


def test_edge_targets_of_square_are_its_one_pixel_border():
    mask = torch.zeros(1, 28, 28)
    mask[0, 8:20, 5:15] = 1.0  # 12 x 10 square
    expected = torch.zeros(1, 28, 28)
    expected[0, 8:20, 5:15] = 1.0
    expected[0, 9:19, 6:14] = 0.0  # hollow: only the 1-pixel border is left
    got = edge_targets(mask)
    torch.testing.assert_close(got, expected)
    assert int(got.sum()) == 2 * 12 + 2 * 10 - 4


def test_mask_filling_the_roi_has_the_roi_border_as_edge():
    full = torch.ones(1, 6, 6)
    got = edge_targets(full)
    assert int(got.sum()) == 20 and float(got[0, 1:5, 1:5].sum()) == 0.0


def test_soft_targets_are_binarised_first():
    soft = torch.full((1, 5, 5), 0.4)
    assert float(edge_targets(soft).sum()) == 0.0


def test_dice_zero_for_perfect_prediction_and_hand_value():
    g = edge_targets(torch.nn.functional.pad(torch.ones(2, 6, 6), (3, 3, 3, 3)))
    assert float(dice_loss(g.clone(), g, eps=1.0)) == 0.0
    p = torch.tensor([[1.0, 0.0, 0.0, 0.0]])
    t = torch.tensor([[1.0, 1.0, 0.0, 0.0]])
    # 1 - (2*1 + 0) / (1 + 2 + 0) = 1/3
    assert float(dice_loss(p, t, eps=0.0)) == pytest.approx(1 / 3)
    # eps keeps empty-vs-empty at zero loss
    assert float(dice_loss(torch.zeros(1, 4), torch.zeros(1, 4), eps=1.0)) == 0.0
    with pytest.raises(ValueError, match="differ"):
        dice_loss(p, t[:, :3])


def test_edge_loss_gradients_flow_to_logits():
    gt = torch.zeros(1, 32, 32)
    gt[0, 8:24, 8:24] = 1
    boxes = [torch.tensor([[8.0, 8.0, 24.0, 24.0], [4.0, 4.0, 28.0, 28.0]])]
    logits = torch.zeros(2, 1, 28, 28, requires_grad=True)
    loss = edge_loss(logits, boxes, [gt], [torch.tensor([0, 0])])
    loss.backward()
    assert 0 < loss.item() < 1
    assert torch.isfinite(logits.grad).all() and float(logits.grad.abs().sum()) > 0
    # a gradient step on the logits lowers the loss
    with torch.no_grad():
        stepped = logits - 200.0 * logits.grad
    assert edge_loss(stepped, boxes, [gt], [torch.tensor([0, 0])]).item() < loss.item() - 0.005


def test_edge_loss_without_positive_rois_is_zero_with_graph():
    logits = torch.zeros(0, 1, 28, 28, requires_grad=True)
    loss = edge_loss(logits, [torch.zeros(0, 4)], [torch.zeros(1, 8, 8)], [torch.zeros(0, dtype=torch.int64)])
    loss.backward()
    assert loss.item() == 0.0


def test_soft_boundary_of_probabilities():
    p = torch.zeros(1, 1, 7, 7)
    p[..., 2:5, 2:5] = 0.8
    b = soft_boundary(p)
    assert float(b[0, 0, 3, 3]) == 0.0 and float(b[0, 0, 2, 2]) == pytest.approx(0.8)
    assert float(b.min()) >= 0 and float(b.max()) <= 1
