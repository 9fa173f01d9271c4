"""Typed configs of TransGraspNet-Depth (model, loss, fine-tuning, inference).

Presets live in ``configs/depth_*.yaml``; the ``fusion`` field switches the fusion *part*
(EGAG vs. TDCNet's plain addition) handed to the same network, so the paper's Table II
ablation is two configs, not two code paths.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

__all__ = ["CompleterConfig", "DepthConfig", "DepthLossConfig", "DepthModelConfig", "FusionKind"]

FusionKind = Literal["egag", "add"]


@dataclass
class DepthModelConfig:
    """Architecture of the dual-branch completion network."""

    fusion: FusionKind = "egag"
    """Per-scale fusion of RGB and depth features: ``egag`` (Edge-Guided Attention Gate, ours)
    or ``add`` (plain addition as TDCNet; the Table II baseline)."""
    input_width: int = 320
    """Network input width in pixels; frames are letterboxed to ``input_width x input_height``."""
    input_height: int = 240
    """Network input height in pixels."""
    channels: tuple[int, int, int, int] = (24, 48, 96, 192)
    """Feature channels at strides 2/4/8/16, shared by both branches (they are fused per scale)."""
    depth_blocks: tuple[int, int, int, int] = (2, 2, 2, 2)
    """torchvision ``BasicBlock``s per stage of the CNN depth branch (2,2,2,2 = ResNet-18 layout)."""
    rgb_blocks: tuple[int, int, int, int] = (2, 2, 2, 2)
    """Swin blocks (pairs alternate regular / shifted windows) per stage of the RGB branch."""
    rgb_heads: tuple[int, int, int, int] = (1, 2, 4, 8)
    """Attention heads per Swin stage (head dim = channels / heads)."""
    window_size: int = 5
    """Swin window side in tokens; 5 divides every scale of a 320x240 input (160x120 ... 20x15)."""
    mlp_ratio: float = 2.0
    """Hidden width of the Swin MLP relative to the stage's channels."""
    decoder_channels: tuple[int, int, int] = (96, 48, 32)
    """Decoder widths after fusing the stride-8, stride-4 and stride-2 skips."""
    decoder_convs: int = 2
    """3x3 conv-BN-ReLU layers per decoder stage."""
    head_channels: int = 16
    """Width of the full-resolution output head (it also sees the raw depth and validity)."""
    gate_kernel: int = 1
    """Kernel of ``W_g`` in the EGAG (1 = the paper's linear map per pixel)."""
    phi_kernel: int = 3
    """Kernel of the EGAG's ``phi`` conv over ``Concat(F_depth, alpha ⊙ F_rgb)`` (1 keeps the lite model small)."""
    depth_norm_m: float = 1.0
    """Input depth is divided by this (metres) before the network; the output is multiplied back."""


@dataclass
class DepthLossConfig:
    """Weights of the training loss ``w_l1 L1 + w_normal L_normal + w_mgr L_MGR``."""

    l1_weight: float = 1.0
    """Weight of the masked L1 depth loss over pixels with valid ground truth."""
    l1_object_weight: float = 4.0
    """Extra L1 weight on pixels inside the transparent-object mask (1 = no emphasis)."""
    normal_weight: float = 0.1
    """Weight of the surface-normal cosine loss ``1 - cos(n_pred, n_gt)`` (normals from depth gradients)."""
    normal_object_weight: float = 1.0
    """Extra weight of the normal loss on transparent-object pixels (1 = every pixel counts the same).
    The table dominates the pixel count, so without emphasis the loss barely sees the glass."""
    mgr_weight: float = 0.01
    """Weight of the Masked Geometric Retention loss."""
    mgr_alpha_high: float = 1.0
    """``alpha_high``: MGR weight on object pixels ``M_obj``."""
    mgr_alpha_decay: float = 0.1
    """``alpha_decay``: MGR weight on background pixels ``M_bg = 1 - M_obj``."""
    mgr_on: Literal["prediction", "error"] = "prediction"
    """``prediction``: penalise ``|grad D_pred|`` as the paper writes it; ``error``: penalise
    ``|grad (D_pred - D_gt)|`` so the true curvature is retained instead of flattened."""


@dataclass
class CompleterConfig:
    """Inference behaviour of :class:`transgrasp.depth.Completer`."""

    keep_valid_outside_masks: bool = True
    """Return the measured depth where it is valid and outside the (dilated) object masks; the
    network's depth fills holes and every pixel inside a mask."""
    mask_dilate_px: int = 3
    """Dilation of the object masks before deciding what to keep (boundary pixels bleed)."""
    device: str = "cpu"
    """torch device for the network."""
    num_threads: int = 0
    """torch intra-op threads at inference (0 = leave torch's setting alone)."""


@dataclass
class DepthConfig:
    """Everything a depth run needs besides the data and the shared training-loop settings."""

    model: DepthModelConfig = field(default_factory=DepthModelConfig)
    """Network architecture."""
    loss: DepthLossConfig = field(default_factory=DepthLossConfig)
    """Loss weights."""
    freeze_stages: int = 0
    """Partial freezing for fine-tuning: freeze the first N encoder stages of both branches
    (the paper freezes 3); the decoder, the fusion gates and the later stages train."""
    completer: CompleterConfig = field(default_factory=CompleterConfig)
    """Inference options stored with the weights."""
