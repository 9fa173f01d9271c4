"""TransGraspNet-Depth: TDCNet-style depth completion with the Edge-Guided Attention Gate and MGR loss.

Public API::

    from transgrasp.depth import Completer, ClassicalCompleter, build_depth_net, DepthConfig
    completer = Completer.from_pretrained("runs/depth_lite")          # run folder or .safetensors
    depth_completed_m = completer(rgb, depth_m, instances.edge_map, instances.masks)

Training goes through the shared loop (:mod:`transgrasp.training`) via
:class:`transgrasp.training.depth.DepthTask` (the training room builds on this one, not the reverse).
"""

from transgrasp.depth.classical import ClassicalCompleter, fill_region, inpaint_fill, ipbasic_fill
from transgrasp.depth.config import CompleterConfig, DepthConfig, DepthLossConfig, DepthModelConfig
from transgrasp.depth.fusion import AdditiveFusion, EdgeGatedFusion, edge_to_scale
from transgrasp.depth.inference import (
    Completer,
    CompletionResult,
    MissingEdgeMapWarning,
    completed_point_cloud,
    merge_with_measured,
)
from transgrasp.depth.letterbox import Letterbox
from transgrasp.depth.losses import depth_completion_loss, masked_l1, mgr_loss, normal_cosine_loss, normals_from_depth_t
from transgrasp.depth.model import DepthCompletionNet, build_depth_net, freeze_encoder_stages

__all__ = [
    "AdditiveFusion",
    "ClassicalCompleter",
    "Completer",
    "CompleterConfig",
    "CompletionResult",
    "DepthCompletionNet",
    "DepthConfig",
    "DepthLossConfig",
    "DepthModelConfig",
    "EdgeGatedFusion",
    "Letterbox",
    "MissingEdgeMapWarning",
    "build_depth_net",
    "completed_point_cloud",
    "depth_completion_loss",
    "edge_to_scale",
    "fill_region",
    "freeze_encoder_stages",
    "inpaint_fill",
    "ipbasic_fill",
    "masked_l1",
    "merge_with_measured",
    "mgr_loss",
    "normal_cosine_loss",
    "normals_from_depth_t",
]
