"""TransGraspNet-Det assembled from torchvision parts: ResNet+FPN, E-CBAM, dual-stream mask head.

:func:`build_detector` is the one builder; the Table I variants differ only in the parts it hands
over (``nn.Identity`` instead of E-CBAM, no Edge Branch), never in code paths.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

from torch import Tensor, nn
from torchvision.models import resnet
from torchvision.models.detection import MaskRCNN
from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.backbone_utils import BackboneWithFPN
from torchvision.models.detection.faster_rcnn import FastRCNNPredictor, TwoMLPHead
from torchvision.models.detection.mask_rcnn import MaskRCNNHeads, MaskRCNNPredictor
from torchvision.models.detection.roi_heads import RoIHeads
from torchvision.models.detection.rpn import RPNHead
from torchvision.models.detection.transform import GeneralizedRCNNTransform
from torchvision.ops import MultiScaleRoIAlign
from torchvision.ops import misc as misc_nn_ops
from torchvision.ops.feature_pyramid_network import LastLevelMaxPool

from transgrasp.checkpoint import describe_mismatch, expand_input_channels, read_weights
from transgrasp.core.errors import CheckpointError, InputError
from transgrasp.perception.attention import AttentiveFPN, attention_blocks
from transgrasp.perception.config import BackboneConfig, DetModelConfig, num_input_channels, resolve_model_config
from transgrasp.perception.heads import EdgeAwareRoIHeads, EdgeAwareTransform, EdgeBranch

__all__ = [
    "CONV1_KEY",
    "FPN_LEVELS",
    "IMAGE_MEAN",
    "IMAGE_STD",
    "TransGraspNetDet",
    "build_backbone",
    "build_detector",
    "count_parameters",
    "fpn_level_names",
    "load_backbone_weights",
]

FPN_LEVELS = ("0", "1", "2", "3", "pool")
"""Names of the FPN outputs with all four stages returned (strides 4, 8, 16, 32, 64)."""


CONV1_KEY = "backbone.body.body.conv1.weight"
"""State-dict name of the ResNet stem conv, the one weight whose shape depends on ``input_channels``."""

IMAGE_MEAN = (0.485, 0.456, 0.406)
"""ImageNet RGB mean of torchvision's detection transform; the depth channels get 0 (they are already scaled)."""
IMAGE_STD = (0.229, 0.224, 0.225)
"""ImageNet RGB std; the depth channels get 1. With (0, 1) a zero-padded border stays 0 = no depth."""


def fpn_level_names(returned_layers: tuple[int, ...]) -> tuple[str, ...]:
    """FPN output names for the returned ResNet stages: ``"0"..`` per stage, then ``"pool"``."""
    return (*(str(i) for i in range(len(returned_layers))), "pool")

_RESNETS: dict[int, Callable[..., resnet.ResNet]] = {
    18: resnet.resnet18,
    34: resnet.resnet34,
    50: resnet.resnet50,
    101: resnet.resnet101,
}


def _norm_layer(norm: str) -> Callable[..., nn.Module]:
    layers: dict[str, Callable[..., nn.Module]] = {
        "gn": functools.partial(nn.GroupNorm, 32),
        "bn": nn.BatchNorm2d,
        "frozen_bn": misc_nn_ops.FrozenBatchNorm2d,
    }
    return layers[norm]


def load_backbone_weights(body: resnet.ResNet, path: str | Path) -> None:
    """Load a torchvision ImageNet ResNet weight file (safetensors or ``torch.load(weights_only=True)``).

    ``num_batches_tracked`` entries are ignored where the model's norm layers have none (FrozenBatchNorm2d).
    A file of another depth raises :class:`CheckpointError` naming the mismatched keys.
    """
    state = read_weights(path)
    expected = body.state_dict()
    state = {k: v for k, v in state.items() if not (k.endswith("num_batches_tracked") and k not in expected)}
    problems = describe_mismatch(expected, state)
    if problems:
        raise CheckpointError(
            f"{path} does not fit a torchvision ResNet-{_depth_of(body)} (use the ImageNet file of the configured "
            "model.backbone.depth):\n  - " + "\n  - ".join(problems)
        )
    body.load_state_dict(state, strict=True)


def _depth_of(body: resnet.ResNet) -> int:
    blocks = sum(len(getattr(body, f"layer{i}")) for i in range(1, 5))
    per_block = 3 if isinstance(body.layer1[0], resnet.Bottleneck) else 2
    return blocks * per_block + 2


def _widen_stem(body: resnet.ResNet, in_channels: int, pretrained: bool) -> None:
    """Give the ResNet stem conv ``in_channels`` inputs: RGB weights kept and zeros beside them when
    ``pretrained`` (the network starts as the RGB one), else a fresh conv with ResNet's initialisation."""
    old = body.conv1
    conv = nn.Conv2d(in_channels, old.out_channels, old.kernel_size, old.stride, old.padding, bias=False)  # type: ignore[arg-type]
    if pretrained:
        conv.weight.data.copy_(expand_input_channels(old.weight.data, in_channels))
    else:
        nn.init.kaiming_normal_(conv.weight, mode="fan_out", nonlinearity="relu")
    body.conv1 = conv


def build_backbone(
    cfg: BackboneConfig, weights_path: str | Path | None = None, in_channels: int = 3
) -> BackboneWithFPN:
    """ResNet-``cfg.depth`` + FPN (``cfg.fpn_channels``), P2..P5 plus a max-pooled P6 (``"pool"``).

    Random initialisation unless ``weights_path`` names a local torchvision ImageNet ResNet file.
    ``in_channels`` > 3 widens the stem conv; ImageNet weights then fill its RGB part and the extra
    input channels start at zero. Stages outside the top ``cfg.trainable_layers`` are frozen
    (``requires_grad=False``).
    """
    if cfg.norm == "auto":
        raise InputError("resolve backbone.norm first (resolve_model_config)")
    body = _RESNETS[cfg.depth](weights=None, norm_layer=_norm_layer(cfg.norm))
    if weights_path is not None:
        load_backbone_weights(body, weights_path)
    if in_channels != 3:
        _widen_stem(body, in_channels, pretrained=weights_path is not None)
    trainable = ["layer4", "layer3", "layer2", "layer1", "conv1"][: cfg.trainable_layers]
    if cfg.trainable_layers == 5:
        trainable.append("bn1")
    for name, param in body.named_parameters():
        if not any(name.startswith(layer) for layer in trainable):
            param.requires_grad_(False)
    stage2 = body.inplanes // 8
    fpn_in = [stage2 * 2 ** (i - 1) for i in cfg.returned_layers]
    return BackboneWithFPN(
        body,
        return_layers={f"layer{k}": str(v) for v, k in enumerate(cfg.returned_layers)},
        in_channels_list=fpn_in,
        out_channels=cfg.fpn_channels,
        extra_blocks=LastLevelMaxPool(),
    )


class TransGraspNetDet(MaskRCNN):
    """torchvision ``MaskRCNN`` whose RoI heads carry an optional Edge Branch and whose output has edges.

    Same inputs and outputs as ``MaskRCNN`` (list of (3, H, W) float images in [0, 1], any size), plus
    ``"edges"`` (n, 1, H, W) contour probabilities at inference and ``"loss_edge"`` (already × λ) in training.
    With ``in_channels=6`` (the RGB-D variant) each image is (6, H, W): RGB, then
    :func:`~transgrasp.perception.data.depth_channels`. Images of another channel count raise :class:`InputError`.
    """

    def __init__(
        self,
        backbone: nn.Module,
        *,
        in_channels: int = 3,
        edge_branch: nn.Module | None = None,
        edge_loss_weight: float = 1.0,
        dice_eps: float = 1.0,
        **maskrcnn_kwargs: Any,
    ):
        super().__init__(backbone, **maskrcnn_kwargs)
        self.in_channels = int(in_channels)
        heads = cast(RoIHeads, getattr(self, "roi_heads"))  # noqa: B009 (mypy cannot type torchvision's attribute)
        self.roi_heads = EdgeAwareRoIHeads.from_roi_heads(
            heads, edge_branch=edge_branch, edge_loss_weight=edge_loss_weight, dice_eps=dice_eps
        )
        t = cast(GeneralizedRCNNTransform, getattr(self, "transform"))  # noqa: B009 (as above)
        self.transform = EdgeAwareTransform(t.min_size, t.max_size, t.image_mean, t.image_std)

    def forward(self, images: list[Tensor], targets: list[dict[str, Tensor]] | None = None) -> Any:  # type: ignore[override]
        for i, img in enumerate(images):
            if not isinstance(img, Tensor) or img.dim() != 3 or img.shape[0] != self.in_channels:
                shape = tuple(img.shape) if isinstance(img, Tensor) else type(img).__name__
                if self.in_channels == 3:
                    raise InputError(
                        f"image {i} has shape {shape}; the detector takes RGB tensors (3, H, W) in [0, 1] "
                        "(convert grey or RGBA images to RGB first)"
                    )
                raise InputError(
                    f"image {i} has shape {shape}; this RGB-D detector (model.input_channels=rgbd) takes "
                    f"({self.in_channels}, H, W) tensors: RGB in [0, 1], then depth_channels(depth_m, K) "
                    "(build them with transgrasp.perception.data.model_input(rgb, depth_m, K, 'rgbd'))"
                )
        return super().forward(images, targets)


def build_detector(cfg: DetModelConfig, *, backbone_weights: str | Path | None = None) -> TransGraspNetDet:
    """Compose TransGraspNet-Det from ``cfg`` (keyword-only; random init unless ``backbone_weights``).

    Parts: ResNet+FPN backbone wrapped in :class:`AttentiveFPN` (E-CBAM or identity per level), RPN
    with ``cfg.anchor_sizes``, two-layer box head, ``MaskRCNNHeads`` mask stream, optional
    :class:`EdgeBranch`, and a ``MaskRCNNPredictor`` over the fused (mask + edge) channels.
    ``cfg.input_channels="rgbd"`` widens the stem conv to 6 inputs and normalises the 3 depth channels
    with mean 0, std 1 (RGB keeps the ImageNet statistics).
    """
    cfg = resolve_model_config(cfg, has_backbone_weights=backbone_weights is not None)
    in_channels = num_input_channels(cfg)
    fpn = build_backbone(cfg.backbone, backbone_weights, in_channels)
    channels = cfg.backbone.fpn_channels
    levels = fpn_level_names(cfg.backbone.returned_layers)
    backbone = AttentiveFPN(fpn, attention_blocks(levels, channels, cfg.attention))
    anchors = AnchorGenerator(
        sizes=tuple((s,) for s in cfg.anchor_sizes), aspect_ratios=(tuple(cfg.aspect_ratios),) * len(levels)
    )
    pooled = list(levels[:-1])  # RoIs are pooled from the stage levels, as torchvision does (not from "pool")
    rpn_head = RPNHead(channels, anchors.num_anchors_per_location()[0])
    box_head = TwoMLPHead(channels * 7 * 7, cfg.box_representation_size)
    box_predictor = FastRCNNPredictor(cfg.box_representation_size, cfg.num_classes)
    mask_head = MaskRCNNHeads(channels, list(cfg.mask_layers), 1)
    edge_branch = EdgeBranch(channels, cfg.edge.channels, cfg.edge.num_convs) if cfg.edge.enabled else None
    fused_channels = cfg.mask_layers[-1] + (cfg.edge.channels if cfg.edge.enabled else 0)
    mask_predictor = MaskRCNNPredictor(fused_channels, cfg.mask_layers[-1], cfg.num_classes)
    extra = in_channels - len(IMAGE_MEAN)
    return TransGraspNetDet(
        backbone,
        in_channels=in_channels,
        image_mean=[*IMAGE_MEAN, *(0.0,) * extra],
        image_std=[*IMAGE_STD, *(1.0,) * extra],
        edge_branch=edge_branch,
        edge_loss_weight=cfg.edge.loss_weight,
        dice_eps=cfg.edge.dice_eps,
        min_size=cfg.min_size,
        max_size=cfg.max_size,
        rpn_anchor_generator=anchors,
        rpn_head=rpn_head,
        rpn_pre_nms_top_n_train=cfg.rpn_pre_nms_top_n_train,
        rpn_pre_nms_top_n_test=cfg.rpn_pre_nms_top_n_test,
        rpn_post_nms_top_n_train=cfg.rpn_post_nms_top_n_train,
        rpn_post_nms_top_n_test=cfg.rpn_post_nms_top_n_test,
        rpn_batch_size_per_image=cfg.rpn_batch_size_per_image,
        box_roi_pool=MultiScaleRoIAlign(featmap_names=pooled, output_size=7, sampling_ratio=2),
        box_head=box_head,
        box_predictor=box_predictor,
        box_score_thresh=cfg.box_score_thresh,
        box_nms_thresh=cfg.box_nms_thresh,
        box_detections_per_img=cfg.box_detections_per_img,
        box_batch_size_per_image=cfg.box_batch_size_per_image,
        mask_roi_pool=MultiScaleRoIAlign(featmap_names=pooled, output_size=14, sampling_ratio=2),
        mask_head=mask_head,
        mask_predictor=mask_predictor,
    )


def count_parameters(model: nn.Module) -> dict[str, int]:
    """``{"total", "trainable"}`` parameter counts."""
    total = sum(p.numel() for p in model.parameters())
    trainable = sum(p.numel() for p in model.parameters() if p.requires_grad)
    return {"total": int(total), "trainable": int(trainable)}
