"""TransGraspNet-Det: Mask R-CNN (torchvision) with E-CBAM on the FPN and a dual-stream (mask + edge) head.

:func:`build_detector` composes the network from a :class:`DetModelConfig`; :class:`Segmenter` runs it on
RGB images (the RGB-D variant also on their raw depth, :func:`depth_channels`) and returns
:class:`~transgrasp.core.instances.Instances` with masks and the edge map ``E_mask``.
"""

from __future__ import annotations

from transgrasp.perception.attention import ECBAM, AttentiveFPN, ChannelAttention, SpatialAttention
from transgrasp.perception.config import (
    VARIANTS,
    AttentionConfig,
    BackboneConfig,
    DetModelConfig,
    EdgeConfig,
    resolve_model_config,
    variant_name,
    with_variant,
)
from transgrasp.perception.data import depth_channels, model_input
from transgrasp.perception.heads import EdgeAwareRoIHeads, EdgeBranch
from transgrasp.perception.inference import Segmenter, detections_to_instances
from transgrasp.perception.losses import dice_loss, edge_loss, edge_targets
from transgrasp.perception.model import TransGraspNetDet, build_detector, count_parameters

__all__ = [
    "ECBAM",
    "VARIANTS",
    "AttentionConfig",
    "AttentiveFPN",
    "BackboneConfig",
    "ChannelAttention",
    "DetModelConfig",
    "EdgeAwareRoIHeads",
    "EdgeBranch",
    "EdgeConfig",
    "Segmenter",
    "SpatialAttention",
    "TransGraspNetDet",
    "build_detector",
    "count_parameters",
    "depth_channels",
    "detections_to_instances",
    "dice_loss",
    "edge_loss",
    "edge_targets",
    "model_input",
    "resolve_model_config",
    "variant_name",
    "with_variant",
]
