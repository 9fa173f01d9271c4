"""TransGraspNet-Depth: a TDCNet-style dual-branch network composed from parts.

``DepthCompletionNet(depth_branch, rgb_branch, fusions, decoder_channels, ...)`` takes its
encoder branches and one fusion module per scale (EGAG or addition) in its constructor, as
torchvision's ``MaskRCNN`` takes its heads; :func:`build_depth_net` builds them from a
:class:`~transgrasp.depth.config.DepthModelConfig`.

Data flow (320x240 input)::

    depth_m, valid ─► DepthCNNBranch ─► D1 (24, /2) D2 (48, /4) D3 (96, /8) D4 (192, /16)
    rgb            ─► RGBSwinBranch  ─► R1        R2          R3          R4
    E_mask (edges) ─► max-pooled to each scale
    fused_l = fusion_l(R_l, D_l, E_l)                       (EGAG or R_l + D_l)
    decoder: up(fused_4) ⊕ fused_3 → conv → up ⊕ fused_2 → conv → up ⊕ fused_1 → conv → up to H x W
    head: conv over [decoder, depth_m / norm, valid] → conv → ReLU → × depth_norm_m  ⇒ depth_m ≥ 0

Convention: ``depth_m`` is planar z in metres, 0 = missing; ``rgb`` is FloatTensor[B, 3, H, W] in
[0, 1] (normalised with ImageNet statistics inside); H and W must be multiples of 16.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F  # noqa: N812 - the torch convention
from torch import Tensor, nn

from transgrasp.core.errors import InputError
from transgrasp.depth.branches import DepthCNNBranch, RGBSwinBranch
from transgrasp.depth.config import DepthModelConfig
from transgrasp.depth.fusion import AdditiveFusion, EdgeGatedFusion, edge_to_scale

__all__ = ["FUSIONS", "DepthCompletionNet", "build_depth_net", "freeze_encoder_stages"]

#: Fusion parts by config name (``DepthModelConfig.fusion``).
FUSIONS: dict[str, type[nn.Module]] = {"egag": EdgeGatedFusion, "add": AdditiveFusion}

_IMAGENET_MEAN = (0.485, 0.456, 0.406)
_IMAGENET_STD = (0.229, 0.224, 0.225)
#: Initial output bias in units of depth_norm: a tabletop depth, so the final ReLU starts in its
#: linear range (a negative start would pass no gradient).
_INITIAL_DEPTH = 0.6


def _conv_bn_relu(in_ch: int, out_ch: int) -> list[nn.Module]:
    return [nn.Conv2d(in_ch, out_ch, 3, padding=1, bias=False), nn.BatchNorm2d(out_ch), nn.ReLU(inplace=True)]


class DepthCompletionNet(nn.Module):
    """Dual-branch depth completion network.

    Args:
        depth_branch: module mapping FloatTensor[B, 2, H, W] to 4 feature maps (strides 2..16).
        rgb_branch: module mapping FloatTensor[B, 3, H, W] to 4 feature maps of the same shapes.
        fusions: 4 modules ``(f_rgb, f_depth, edge) -> fused``, one per scale.
        channels: encoder widths at strides 2/4/8/16.
        decoder_channels: decoder widths after the stride-8, -4 and -2 skips.
        decoder_convs: conv-BN-ReLU layers per decoder stage.
        head_channels: width of the full-resolution head.
        depth_norm_m: input depth is divided by it, the output multiplied by it.
    """

    rgb_mean: Tensor
    rgb_std: Tensor

    def __init__(
        self,
        *,
        depth_branch: nn.Module,
        rgb_branch: nn.Module,
        fusions: Sequence[nn.Module],
        channels: Sequence[int],
        decoder_channels: Sequence[int],
        decoder_convs: int = 2,
        head_channels: int = 16,
        depth_norm_m: float = 1.0,
    ) -> None:
        super().__init__()
        if len(fusions) != 4 or len(channels) != 4 or len(decoder_channels) != 3:
            raise ValueError("need 4 fusions, 4 encoder widths and 3 decoder widths")
        self.depth_branch = depth_branch
        self.rgb_branch = rgb_branch
        self.fusions = nn.ModuleList(fusions)
        self.uses_edges = any(getattr(f, "uses_edges", False) for f in fusions)
        self.depth_norm_m = float(depth_norm_m)
        self.frozen_stages = 0
        decoder = []
        in_ch = channels[3]
        for level, out_ch in zip((2, 1, 0), decoder_channels):
            layers = _conv_bn_relu(in_ch + channels[level], out_ch)
            for _ in range(decoder_convs - 1):
                layers += _conv_bn_relu(out_ch, out_ch)
            decoder.append(nn.Sequential(*layers))
            in_ch = out_ch
        self.decoder = nn.ModuleList(decoder)
        out_conv = nn.Conv2d(head_channels, 1, 3, padding=1)
        nn.init.zeros_(out_conv.weight)
        nn.init.constant_(out_conv.bias, _INITIAL_DEPTH)  # type: ignore[arg-type]  # bias=True above
        self.head = nn.Sequential(nn.Conv2d(in_ch + 2, head_channels, 3, padding=1), nn.ReLU(inplace=True), out_conv)
        self.register_buffer("rgb_mean", torch.tensor(_IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("rgb_std", torch.tensor(_IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

    def encode(self, rgb: Tensor, depth_m: Tensor, edge: Tensor | None = None) -> tuple[list[Tensor], list[Tensor]]:
        """Encoder features ``(rgb_feats, depth_feats)``, each a list of 4 FloatTensor[B, C_l, h_l, w_l]."""
        _check_inputs(rgb, depth_m, edge)
        valid = (depth_m > 0).to(depth_m.dtype)
        depth_in = torch.cat([depth_m / self.depth_norm_m, valid], dim=1)
        rgb_in = (rgb - self.rgb_mean) / self.rgb_std
        return self.rgb_branch(rgb_in), self.depth_branch(depth_in)

    def forward(self, rgb: Tensor, depth_m: Tensor, edge: Tensor | None = None) -> Tensor:
        """Complete depth.

        Args:
            rgb: FloatTensor[B, 3, H, W] in [0, 1].
            depth_m: FloatTensor[B, 1, H, W] metres, 0 = missing.
            edge: FloatTensor[B, 1, H, W] in [0, 1] (the detector's ``E_mask``), or None = no edges (E = 0).

        Returns:
            FloatTensor[B, 1, H, W]: completed depth in metres, ≥ 0.
        """
        height, width = depth_m.shape[-2:]
        rgb_feats, depth_feats = self.encode(rgb, depth_m, edge)
        if edge is None:
            edge = torch.zeros_like(depth_m)
        fused = [
            fusion(fr, fd, edge_to_scale(edge, (fd.shape[-2], fd.shape[-1])))
            for fusion, fr, fd in zip(self.fusions, rgb_feats, depth_feats)
        ]
        x = fused[3]
        for block, level in zip(self.decoder, (2, 1, 0)):
            x = F.interpolate(x, size=fused[level].shape[-2:], mode="bilinear", align_corners=False)
            x = block(torch.cat([x, fused[level]], dim=1))
        x = F.interpolate(x, size=(height, width), mode="bilinear", align_corners=False)
        valid = (depth_m > 0).to(depth_m.dtype)
        out = self.head(torch.cat([x, depth_m / self.depth_norm_m, valid], dim=1))
        return F.relu(out) * self.depth_norm_m

    def gates(self, rgb: Tensor, depth_m: Tensor, edge: Tensor | None = None) -> list[Tensor]:
        """EGAG gate maps ``alpha`` per scale (FloatTensor[B, C_l, h_l, w_l] in [0, 1]); empty for additive fusion."""
        rgb_feats, depth_feats = self.encode(rgb, depth_m, edge)
        if edge is None:
            edge = torch.zeros_like(depth_m)
        return [
            fusion.gate(fr, fd, edge_to_scale(edge, (fd.shape[-2], fd.shape[-1])))
            for fusion, fr, fd in zip(self.fusions, rgb_feats, depth_feats)
            if isinstance(fusion, EdgeGatedFusion)
        ]

    def encoder_stage_modules(self, index: int) -> list[nn.Module]:
        """Modules of encoder stage ``index`` (0-based) in both branches."""
        mods: list[nn.Module] = []
        for branch in (self.depth_branch, self.rgb_branch):
            stage_modules = getattr(branch, "stage_modules", None)
            if stage_modules is None:
                raise TypeError(f"{type(branch).__name__} does not expose stage_modules(index) for freezing")
            mods += stage_modules(index)
        return mods

    def train(self, mode: bool = True) -> DepthCompletionNet:
        """As ``nn.Module.train``, but frozen encoder stages stay in eval mode (BatchNorm statistics fixed)."""
        super().train(mode)
        for i in range(self.frozen_stages):
            for m in self.encoder_stage_modules(i):
                m.eval()
        return self


def freeze_encoder_stages(model: DepthCompletionNet, n_stages: int) -> list[str]:
    """Partial freezing for fine-tuning: freeze the first ``n_stages`` encoder stages of both branches.

    Their parameters stop requiring gradients and their BatchNorm layers keep their running
    statistics (eval mode, also after ``model.train()``). The fusion gates, the later stages, the
    decoder and the head stay trainable. Returns the names of the frozen parameters.
    """
    if not 0 <= n_stages <= 4:
        raise InputError(f"freeze_stages must be in 0..4 (encoder stages), got {n_stages}")
    frozen_ids = set()
    for i in range(n_stages):
        for m in model.encoder_stage_modules(i):
            for p in m.parameters():
                p.requires_grad_(False)
                frozen_ids.add(id(p))
    model.frozen_stages = n_stages
    model.train(model.training)
    return [name for name, p in model.named_parameters() if id(p) in frozen_ids]


def build_depth_net(cfg: DepthModelConfig | None = None) -> DepthCompletionNet:
    """Build the network of a config (default: EGAG, 24/48/96/192 channels, ResNet-18 depth branch)."""
    cfg = cfg or DepthModelConfig()
    if cfg.input_width % 16 or cfg.input_height % 16:
        raise InputError(
            f"network input {cfg.input_width}x{cfg.input_height} must be a multiple of 16 (4 stride-2 stages)"
        )
    if cfg.fusion not in FUSIONS:
        raise InputError(f"unknown fusion {cfg.fusion!r}; choose one of {sorted(FUSIONS)}")
    fusion_cls = FUSIONS[cfg.fusion]
    return DepthCompletionNet(
        depth_branch=DepthCNNBranch(cfg.channels, cfg.depth_blocks),
        rgb_branch=RGBSwinBranch(cfg.channels, cfg.rgb_blocks, cfg.rgb_heads, cfg.window_size, cfg.mlp_ratio),
        fusions=[fusion_cls(c, gate_kernel=cfg.gate_kernel, phi_kernel=cfg.phi_kernel) for c in cfg.channels],
        channels=cfg.channels,
        decoder_channels=cfg.decoder_channels,
        decoder_convs=cfg.decoder_convs,
        head_channels=cfg.head_channels,
        depth_norm_m=cfg.depth_norm_m,
    )


def _check_inputs(rgb: Tensor, depth_m: Tensor, edge: Tensor | None) -> None:
    if rgb.ndim != 4 or rgb.shape[1] != 3:
        raise InputError(f"rgb must be FloatTensor[B, 3, H, W], got {tuple(rgb.shape)}")
    if depth_m.ndim != 4 or depth_m.shape[1] != 1:
        raise InputError(f"depth_m must be FloatTensor[B, 1, H, W], got {tuple(depth_m.shape)}")
    if rgb.shape[0] != depth_m.shape[0] or rgb.shape[-2:] != depth_m.shape[-2:]:
        raise InputError(f"rgb {tuple(rgb.shape)} and depth_m {tuple(depth_m.shape)} differ in batch or size")
    if depth_m.shape[-2] % 16 or depth_m.shape[-1] % 16:
        raise InputError(
            f"network input {depth_m.shape[-1]}x{depth_m.shape[-2]} must be a multiple of 16; "
            "use transgrasp.depth.Completer, which letterboxes frames to the network size"
        )
    if edge is not None and edge.shape != depth_m.shape:
        raise InputError(f"edge must have depth_m's shape {tuple(depth_m.shape)}, got {tuple(edge.shape)}")
