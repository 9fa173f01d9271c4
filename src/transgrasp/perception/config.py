"""Typed configuration of TransGraspNet-Det (Mask R-CNN + E-CBAM + Edge Branch).

The four ablation variants of the paper's Table I switch parts through
``attention.enabled`` and ``edge.enabled``; :data:`VARIANTS` names them. ``input_channels`` picks
the RGB detector of the paper (the default) or its RGB-D variant (:data:`INPUT_CHANNELS`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Literal

from transgrasp.core.errors import InputError

__all__ = [
    "INPUT_CHANNELS",
    "VARIANTS",
    "AttentionConfig",
    "BackboneConfig",
    "DetModelConfig",
    "EdgeConfig",
    "num_input_channels",
    "resolve_model_config",
    "variant_name",
    "with_variant",
]


@dataclass
class BackboneConfig:
    """ResNet + FPN feature extractor."""

    depth: Literal[18, 34, 50, 101] = 101
    """ResNet depth; the paper uses 101, the CPU ``lite`` preset 18."""
    fpn_channels: int = 256
    """Channels of every FPN level (and of the RoI features)."""
    returned_layers: tuple[int, ...] = (1, 2, 3, 4)
    """ResNet stages (1..4, strides 4..32) the FPN is built on; its extra max-pooled level comes after the last.
    Leaving out stage 4 drops most of ResNet-18's weights (8.4 M of 11.2 M) for the lite preset."""
    trainable_layers: int = 5
    """ResNet stages left trainable, counted from the top (5 = all, as needed from random init)."""
    norm: Literal["auto", "gn", "bn", "frozen_bn"] = "auto"
    """ResNet normalisation: ``gn`` (GroupNorm(32), trains from scratch with small batches), ``bn``,
    ``frozen_bn`` (for ImageNet weights); ``auto`` = ``frozen_bn`` with backbone weights, else ``gn``."""


@dataclass
class AttentionConfig:
    """E-CBAM on every FPN level: ``F' = M_s(M_c(F) ⊗ F) ⊗ (M_c(F) ⊗ F)``."""

    enabled: bool = True
    """Use E-CBAM (False = identity on each level, the Mask R-CNN baseline)."""
    reduction: int = 16
    """Channel-attention MLP bottleneck ratio."""
    kernel_size: int = 7
    """Spatial-attention convolution size."""


@dataclass
class EdgeConfig:
    """Lightweight Edge Branch beside the mask stream, fused by concatenation before the mask logits."""

    enabled: bool = True
    """Use the Edge Branch and its Dice loss (False = the plain Mask R-CNN mask head)."""
    channels: int = 64
    """Channels of the edge features F_edge concatenated to the mask features."""
    num_convs: int = 2
    """3x3 conv layers of the branch on the 14x14 RoI features."""
    loss_weight: float = 1.0
    """λ in ``L_total = L_cls + L_box + L_mask + λ L_edge``."""
    dice_eps: float = 1.0
    """ε of the Dice loss ``1 - (2Σpg + ε)/(Σp + Σg + ε)``."""


@dataclass
class DetModelConfig:
    """Every setting that shapes the detector (saved with its weights; the same config rebuilds it)."""

    num_classes: int = 2
    """Classes including background (2 = background + transparent object)."""
    input_channels: Literal["rgb", "rgbd"] = "rgb"
    """What the network sees: ``rgb`` (the paper's detector, the default) or ``rgbd`` = RGB plus three channels
    from the raw sensor depth (:func:`transgrasp.perception.data.depth_channels`: scaled depth, validity, height
    above the dominant plane). A D435 loses or sees through most glass pixels, so raw depth marks where glass is.
    An ``rgbd`` model needs the raw depth and intrinsics of every image, in training and at inference."""
    min_size: int = 800
    """Images are resized so their short side is ``min_size`` pixels (capped by ``max_size``)."""
    max_size: int = 1333
    """Cap on the long side after resizing."""
    backbone: BackboneConfig = field(default_factory=BackboneConfig)
    """Feature extractor."""
    attention: AttentionConfig = field(default_factory=AttentionConfig)
    """E-CBAM."""
    edge: EdgeConfig = field(default_factory=EdgeConfig)
    """Edge Branch."""
    anchor_sizes: tuple[int, ...] = (32, 64, 128, 256, 512)
    """RPN anchor size (pixels, after resizing) per FPN level (one per returned layer, plus the pooled level)."""
    aspect_ratios: tuple[float, ...] = (0.5, 1.0, 2.0)
    """RPN anchor aspect ratios (height / width), the same on every level."""
    rpn_pre_nms_top_n_train: int = 2000
    """Proposals per level kept before NMS while training."""
    rpn_pre_nms_top_n_test: int = 1000
    """Proposals per level kept before NMS at inference."""
    rpn_post_nms_top_n_train: int = 2000
    """Proposals kept after NMS while training."""
    rpn_post_nms_top_n_test: int = 1000
    """Proposals kept after NMS at inference."""
    rpn_batch_size_per_image: int = 256
    """Anchors sampled per image for the RPN loss."""
    box_batch_size_per_image: int = 512
    """RoIs sampled per image for the box and mask losses."""
    box_representation_size: int = 1024
    """Width of the two-layer box head."""
    box_detections_per_img: int = 100
    """Detections kept per image at inference."""
    box_score_thresh: float = 0.05
    """Detections below this score are dropped inside the network."""
    box_nms_thresh: float = 0.5
    """Class-wise NMS IoU of the detections."""
    mask_layers: tuple[int, ...] = (256, 256, 256, 256)
    """Channels of the 3x3 convs of the mask stream (torchvision ``MaskRCNNHeads``)."""
    score_threshold: float = 0.5
    """Detections below this score are left out of the returned :class:`Instances`."""
    mask_threshold: float = 0.5
    """Mask probability at or above which a pixel belongs to an instance."""


INPUT_CHANNELS: dict[str, int] = {"rgb": 3, "rgbd": 6}
"""``DetModelConfig.input_channels`` -> channels of the network's input tensor."""


def num_input_channels(cfg: DetModelConfig) -> int:
    """Channels of the image tensors ``cfg``'s network takes (3 for ``rgb``, 6 for ``rgbd``)."""
    try:
        return INPUT_CHANNELS[cfg.input_channels]
    except KeyError:
        raise InputError(
            f"model.input_channels must be one of {sorted(INPUT_CHANNELS)}, got {cfg.input_channels!r}"
        ) from None


VARIANTS: dict[str, tuple[bool, bool]] = {
    "baseline": (False, False),
    "attention": (True, False),
    "edge": (False, True),
    "full": (True, True),
}
"""Table I ablation variants: name -> (E-CBAM on, Edge Branch on)."""


def variant_name(cfg: DetModelConfig) -> str:
    """The Table I variant a config builds (``baseline``, ``attention``, ``edge`` or ``full``)."""
    key = (cfg.attention.enabled, cfg.edge.enabled)
    return next(name for name, flags in VARIANTS.items() if flags == key)


def with_variant(cfg: DetModelConfig, variant: str) -> DetModelConfig:
    """A copy of ``cfg`` switched to a Table I variant (all other settings kept)."""
    if variant not in VARIANTS:
        raise InputError(f"unknown variant {variant!r}; choose one of {sorted(VARIANTS)}")
    attention, edge = VARIANTS[variant]
    return dataclasses.replace(
        cfg,
        attention=dataclasses.replace(cfg.attention, enabled=attention),
        edge=dataclasses.replace(cfg.edge, enabled=edge),
    )


def resolve_model_config(cfg: DetModelConfig, has_backbone_weights: bool = False) -> DetModelConfig:
    """Validate ``cfg`` and resolve ``backbone.norm="auto"`` (so the saved config rebuilds the same network)."""
    if cfg.input_channels not in INPUT_CHANNELS:
        raise InputError(f"model.input_channels must be one of {sorted(INPUT_CHANNELS)}, got {cfg.input_channels!r}")
    if cfg.num_classes < 2:
        raise InputError(f"model.num_classes must be >= 2 (background + at least one class), got {cfg.num_classes}")
    if not 0 <= cfg.backbone.trainable_layers <= 5:
        raise InputError(f"model.backbone.trainable_layers must be in 0..5, got {cfg.backbone.trainable_layers}")
    if cfg.input_channels == "rgbd" and cfg.backbone.trainable_layers < 5:
        raise InputError(
            "model.input_channels=rgbd needs model.backbone.trainable_layers=5: the depth channels enter through "
            f"the stem conv, which trainable_layers={cfg.backbone.trainable_layers} freezes (its depth weights "
            "would stay at their initial values)"
        )
    layers = cfg.backbone.returned_layers
    if not layers or list(layers) != sorted(set(layers)) or not set(layers) <= {1, 2, 3, 4}:
        raise InputError(f"model.backbone.returned_layers must be increasing stages from 1..4, got {list(layers)}")
    if len(cfg.anchor_sizes) != len(layers) + 1:
        raise InputError(
            f"model.anchor_sizes needs one size per FPN level ({len(layers)} returned layers + the pooled level = "
            f"{len(layers) + 1}), got {list(cfg.anchor_sizes)}"
        )
    if cfg.min_size < 32 or cfg.max_size < cfg.min_size:
        raise InputError(f"model.min_size ({cfg.min_size}) must be >= 32 and <= model.max_size ({cfg.max_size})")
    if not cfg.mask_layers:
        raise InputError("model.mask_layers needs at least one layer")
    if cfg.backbone.norm == "gn" and has_backbone_weights:
        raise InputError(
            "ImageNet backbone weights carry BatchNorm statistics; set model.backbone.norm to frozen_bn (or bn, auto)"
        )
    if cfg.backbone.norm != "auto":
        return cfg
    norm: Literal["frozen_bn", "gn"] = "frozen_bn" if has_backbone_weights else "gn"
    return dataclasses.replace(cfg, backbone=dataclasses.replace(cfg.backbone, norm=norm))
