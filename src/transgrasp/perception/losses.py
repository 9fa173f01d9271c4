"""Edge supervision of the Edge Branch: targets by morphological erosion and the Dice loss.

``G_edge = G_mask − Erosion(G_mask)`` (3x3 square structuring element, outside of the RoI counts as
background) and ``L_edge = 1 − (2 Σ p g + ε) / (Σ p + Σ g + ε)``, computed per RoI and averaged.
"""

from __future__ import annotations

import torch
from torch import Tensor
from torch.nn import functional
from torchvision.models.detection.roi_heads import project_masks_on_boxes

__all__ = ["dice_loss", "edge_loss", "edge_targets", "erode", "soft_boundary"]


def erode(x: Tensor, size: int = 3) -> Tensor:
    """Grey-scale erosion (min filter) of (K, M, M) or (K, 1, M, M) maps; pixels outside count as 0."""
    squeeze = x.dim() == 3
    x4 = x[:, None] if squeeze else x
    pad = size // 2
    out = -functional.max_pool2d(-functional.pad(x4, (pad, pad, pad, pad), value=0.0), size, stride=1)
    return out[:, 0] if squeeze else out


def edge_targets(mask_targets: Tensor, threshold: float = 0.5) -> Tensor:
    """Edge ground truth in RoI space: binarised mask minus its 3x3 erosion.

    Args:
        mask_targets: (K, M, M) float mask targets in [0, 1] (RoI-aligned GT masks, as Mask R-CNN's).
        threshold: binarisation level of the soft RoI-aligned targets.

    Returns:
        (K, M, M) float in {0, 1}: the 1-pixel inner contour of each mask.
    """
    g = (mask_targets >= threshold).to(mask_targets.dtype)
    return g - erode(g)


def soft_boundary(probs: Tensor) -> Tensor:
    """Contour probability of soft masks, ``p − Erosion(p)`` in [0, 1] (used when there is no Edge Branch)."""
    return (probs - erode(probs)).clamp_(0.0, 1.0)


def dice_loss(probs: Tensor, targets: Tensor, eps: float = 1.0) -> Tensor:
    """Dice loss ``1 − (2Σpg + ε)/(Σp + Σg + ε)`` per leading index, averaged.

    Args:
        probs: (K, ...) probabilities in [0, 1].
        targets: (K, ...) targets in [0, 1], same shape.
        eps: smoothing ε (> 0 keeps an empty target with an empty prediction at loss 0).

    Returns:
        Scalar; 0 for ``probs == targets`` binary. With K = 0 a zero that keeps the graph.
    """
    if probs.shape != targets.shape:
        raise ValueError(f"dice_loss: probs {tuple(probs.shape)} and targets {tuple(targets.shape)} differ")
    if probs.shape[0] == 0:
        return probs.sum() * 0.0
    p = probs.reshape(probs.shape[0], -1)
    g = targets.reshape(targets.shape[0], -1).to(p.dtype)
    dice = (2.0 * (p * g).sum(1) + eps) / (p.sum(1) + g.sum(1) + eps)
    return (1.0 - dice).mean()


def edge_loss(
    edge_logits: Tensor,
    proposals: list[Tensor],
    gt_masks: list[Tensor],
    mask_matched_idxs: list[Tensor],
    eps: float = 1.0,
) -> Tensor:
    """Dice loss of the Edge Branch over the positive RoIs of a batch.

    Args:
        edge_logits: (K, 1, M, M) class-agnostic contour logits of the K positive RoIs.
        proposals: per image (K_i, 4) RoI boxes ``[x1, y1, x2, y2]`` in the resized image.
        gt_masks: per image (G_i, H, W) ground-truth masks.
        mask_matched_idxs: per image (K_i,) index of the GT matched to each RoI.
        eps: Dice ε.
    """
    size = edge_logits.shape[-1]
    targets = [project_masks_on_boxes(m, p, i, size) for m, p, i in zip(gt_masks, proposals, mask_matched_idxs)]
    if not targets:
        return edge_logits.sum() * 0.0
    g = edge_targets(torch.cat(targets, dim=0))
    return dice_loss(torch.sigmoid(edge_logits[:, 0]), g, eps)
