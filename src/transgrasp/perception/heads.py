"""Dual-stream mask head: torchvision's mask stream plus a lightweight Edge Branch.

Per positive RoI (K of them) with pooled features ``X`` (K, C, 14, 14):

* mask stream ``F_mask = MaskRCNNHeads(X)`` (K, Cm, 14, 14);
* Edge Branch ``F_edge, P_edge = EdgeBranch(X)``: (K, Ce, 14, 14) features and (K, 1, 28, 28) contour logits;
* fusion ``F_fused = Concat(F_mask, F_edge)`` -> ``MaskRCNNPredictor`` -> (K, num_classes, 28, 28) mask logits.

:class:`EdgeAwareRoIHeads` is torchvision's ``RoIHeads`` with that mask path and the extra loss
``loss_edge = λ · Dice(P_edge, G_mask − Erosion(G_mask))``; with ``edge_branch=None`` it is exactly
torchvision's Mask R-CNN head (the baseline), and the edge map it reports is the soft boundary of the
predicted masks. Keypoint heads are not supported (not used by this detector).
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor, nn
from torchvision.models.detection.roi_heads import (
    RoIHeads,
    fastrcnn_loss,
    maskrcnn_inference,
    maskrcnn_loss,
    paste_masks_in_image,
)
from torchvision.models.detection.transform import GeneralizedRCNNTransform
from torchvision.ops.misc import Conv2dNormActivation

from transgrasp.perception.losses import edge_loss, soft_boundary

__all__ = ["EdgeAwareRoIHeads", "EdgeAwareTransform", "EdgeBranch"]


class EdgeBranch(nn.Module):
    """Lightweight contour stream on RoI features.

    Input (K, C, S, S); returns ``(F_edge (K, channels, S, S), edge logits (K, 1, 2S, 2S))``.
    """

    def __init__(self, in_channels: int, channels: int = 64, num_convs: int = 2):
        super().__init__()
        layers = []
        prev = in_channels
        for _ in range(num_convs):
            layers.append(Conv2dNormActivation(prev, channels, kernel_size=3, norm_layer=None))
            prev = channels
        self.convs = nn.Sequential(*layers)
        self.upsample = nn.ConvTranspose2d(channels, channels, 2, 2)
        self.logits = nn.Conv2d(channels, 1, 1)
        for m in self.modules():
            if isinstance(m, (nn.Conv2d, nn.ConvTranspose2d)):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
                if m.bias is not None:
                    nn.init.zeros_(m.bias)

    def forward(self, x: Tensor) -> tuple[Tensor, Tensor]:
        f_edge = self.convs(x)
        return f_edge, self.logits(torch.relu(self.upsample(f_edge)))


class EdgeAwareRoIHeads(RoIHeads):
    """torchvision ``RoIHeads`` (box + mask) with an optional Edge Branch fused into the mask path.

    Inference adds ``"edges"`` (n, 1, 28, 28) contour probabilities per detection beside ``"masks"``.
    """

    def __init__(self, *args: Any, edge_branch: nn.Module | None = None, edge_loss_weight: float = 1.0,
                 dice_eps: float = 1.0, **kwargs: Any):
        super().__init__(*args, **kwargs)
        self.edge_branch = edge_branch
        self.edge_loss_weight = float(edge_loss_weight)
        self.dice_eps = float(dice_eps)

    @classmethod
    def from_roi_heads(cls, heads: RoIHeads, **edge_kwargs: Any) -> EdgeAwareRoIHeads:
        """The same box/mask parts and sampling settings as ``heads``, plus the edge arguments."""
        return cls(
            heads.box_roi_pool,
            heads.box_head,
            heads.box_predictor,
            heads.proposal_matcher.high_threshold,
            heads.proposal_matcher.low_threshold,
            heads.fg_bg_sampler.batch_size_per_image,
            heads.fg_bg_sampler.positive_fraction,
            heads.box_coder.weights,
            heads.score_thresh,
            heads.nms_thresh,
            heads.detections_per_img,
            mask_roi_pool=heads.mask_roi_pool,
            mask_head=heads.mask_head,
            mask_predictor=heads.mask_predictor,
            **edge_kwargs,
        )

    def mask_forward(self, roi_features: Tensor) -> tuple[Tensor, Tensor | None]:
        """(K, C, 14, 14) pooled features -> (mask logits (K, classes, 28, 28), edge logits (K, 1, 28, 28) or None)."""
        f_mask = self.mask_head(roi_features)
        if self.edge_branch is None:
            return self.mask_predictor(f_mask), None
        f_edge, edge_logits = self.edge_branch(roi_features)
        return self.mask_predictor(torch.cat([f_mask, f_edge], dim=1)), edge_logits

    def forward(  # type: ignore[override]
        self,
        features: dict[str, Tensor],
        proposals: list[Tensor],
        image_shapes: list[tuple[int, int]],
        targets: list[dict[str, Tensor]] | None = None,
    ) -> tuple[list[dict[str, Tensor]], dict[str, Tensor]]:
        if self.training:
            if targets is None:
                raise ValueError("targets are required in training mode")
            proposals, matched_idxs, labels, regression_targets = self.select_training_samples(proposals, targets)
        box_features = self.box_head(self.box_roi_pool(features, proposals, image_shapes))
        class_logits, box_regression = self.box_predictor(box_features)

        result: list[dict[str, Tensor]] = []
        losses: dict[str, Tensor] = {}
        if self.training:
            loss_cls, loss_box = fastrcnn_loss(class_logits, box_regression, labels, regression_targets)
            losses = {"loss_classifier": loss_cls, "loss_box_reg": loss_box}
            mask_proposals, pos_matched = [], []
            for props, lab, idx in zip(proposals, labels, matched_idxs):
                pos = torch.where(lab > 0)[0]
                mask_proposals.append(props[pos])
                pos_matched.append(idx[pos])
        else:
            boxes, scores, det_labels = self.postprocess_detections(
                class_logits, box_regression, proposals, image_shapes
            )
            result = [{"boxes": b, "labels": lb, "scores": s} for b, lb, s in zip(boxes, det_labels, scores)]
            mask_proposals = boxes

        mask_logits, edge_logits = self.mask_forward(self.mask_roi_pool(features, mask_proposals, image_shapes))
        if self.training:
            gt_masks = [t["masks"] for t in targets]  # type: ignore[union-attr]
            gt_labels = [t["labels"] for t in targets]  # type: ignore[union-attr]
            losses["loss_mask"] = maskrcnn_loss(mask_logits, mask_proposals, gt_masks, gt_labels, pos_matched)
            if edge_logits is not None:
                l_edge = edge_loss(edge_logits, mask_proposals, gt_masks, pos_matched, self.dice_eps)
                losses["loss_edge"] = self.edge_loss_weight * l_edge
            return result, losses

        mask_probs = maskrcnn_inference(mask_logits, [r["labels"] for r in result])
        counts = [len(r["labels"]) for r in result]
        if edge_logits is not None:
            edge_probs = list(torch.sigmoid(edge_logits).split(counts, dim=0))
        else:
            edge_probs = [soft_boundary(m) for m in mask_probs]
        for r, m, e in zip(result, mask_probs, edge_probs):
            r["masks"] = m
            r["edges"] = e
        return result, losses


class EdgeAwareTransform(GeneralizedRCNNTransform):
    """torchvision's resize/normalise transform that also pastes ``"edges"`` into the original image size."""

    def postprocess(  # type: ignore[override]
        self,
        result: list[dict[str, Tensor]],
        image_shapes: list[tuple[int, int]],
        original_image_sizes: list[tuple[int, int]],
    ) -> list[dict[str, Tensor]]:
        result = super().postprocess(result, image_shapes, original_image_sizes)
        if self.training:
            return result
        for pred, size in zip(result, original_image_sizes):
            if "edges" in pred:
                pred["edges"] = paste_masks_in_image(pred["edges"], pred["boxes"], size)
        return result
