"""E-CBAM: channel then spatial attention on every FPN level (the paper's Eq. 1).

``F' = M_s(M_c(F) ⊗ F) ⊗ (M_c(F) ⊗ F)`` with ``⊗`` element-wise (broadcast) multiplication:

* ``M_c(F) = σ(MLP(AvgPool(F)) + MLP(MaxPool(F)))`` — (B, C, 1, 1), a shared 1x1-conv MLP with a
  ``C / reduction`` bottleneck (CBAM, Woo et al. 2018);
* ``M_s(G) = σ(conv_k×k([mean_c(G); max_c(G)]))`` — (B, 1, H, W).

Both maps lie in (0, 1). The paper gives no further detail of what makes the CBAM "enhanced"; this
module implements exactly the equation.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Iterable
from typing import cast

import torch
from torch import Tensor, nn

from transgrasp.perception.config import AttentionConfig

__all__ = ["ECBAM", "AttentiveFPN", "ChannelAttention", "SpatialAttention", "attention_blocks"]


class ChannelAttention(nn.Module):
    """``M_c``: (B, C, H, W) -> (B, C, 1, 1) weights in (0, 1) from avg- and max-pooled descriptors."""

    def __init__(self, channels: int, reduction: int = 16):
        super().__init__()
        hidden = max(channels // max(reduction, 1), 4)
        self.mlp = nn.Sequential(
            nn.Conv2d(channels, hidden, 1, bias=False),
            nn.ReLU(inplace=True),
            nn.Conv2d(hidden, channels, 1, bias=False),
        )

    def forward(self, x: Tensor) -> Tensor:
        avg = torch.mean(x, dim=(2, 3), keepdim=True)
        mx = torch.amax(x, dim=(2, 3), keepdim=True)
        return torch.sigmoid(self.mlp(avg) + self.mlp(mx))


class SpatialAttention(nn.Module):
    """``M_s``: (B, C, H, W) -> (B, 1, H, W) weights in (0, 1) from a k x k conv over channel mean and max."""

    def __init__(self, kernel_size: int = 7):
        super().__init__()
        self.conv = nn.Conv2d(2, 1, kernel_size, padding=kernel_size // 2, bias=False)

    def forward(self, x: Tensor) -> Tensor:
        desc = torch.cat([torch.mean(x, dim=1, keepdim=True), torch.amax(x, dim=1, keepdim=True)], dim=1)
        return torch.sigmoid(self.conv(desc))


class ECBAM(nn.Module):
    """Channel-then-spatial attention; keeps the shape (B, C, H, W)."""

    def __init__(self, channels: int, reduction: int = 16, kernel_size: int = 7):
        super().__init__()
        self.channel = ChannelAttention(channels, reduction)
        self.spatial = SpatialAttention(kernel_size)

    def forward_with_maps(self, x: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """``(F', M_c (B, C, 1, 1), M_s (B, 1, H, W))``."""
        m_c = self.channel(x)
        g = m_c * x
        m_s = self.spatial(g)
        return m_s * g, m_c, m_s

    def forward(self, x: Tensor) -> Tensor:
        return self.forward_with_maps(x)[0]


def attention_blocks(level_names: Iterable[str], channels: int, cfg: AttentionConfig) -> nn.ModuleDict:
    """One E-CBAM per FPN level, or an identity per level when ``cfg.enabled`` is False (the baseline)."""
    return nn.ModuleDict(
        {
            name: ECBAM(channels, cfg.reduction, cfg.kernel_size) if cfg.enabled else nn.Identity()
            for name in level_names
        }
    )


class AttentiveFPN(nn.Module):
    """A torchvision ``BackboneWithFPN`` followed by a per-level block (E-CBAM or identity).

    Input (B, 3, H, W) normalised images; output ``OrderedDict`` level name -> (B, C, H/s, W/s) with
    names ``"0".."3"`` (strides 4..32) and ``"pool"`` (stride 64), as torchvision's detectors expect.
    """

    def __init__(self, fpn_backbone: nn.Module, attention: nn.ModuleDict):
        super().__init__()
        self.body = fpn_backbone
        self.attention = attention
        self.out_channels: int = cast(int, fpn_backbone.out_channels)

    def forward(self, x: Tensor) -> OrderedDict[str, Tensor]:
        feats = self.body(x)
        return OrderedDict((name, self.attention[name](f)) for name, f in feats.items())

    def attention_maps(self, x: Tensor) -> dict[str, tuple[Tensor, Tensor]]:
        """Level name -> ``(M_c, M_s)`` for inspection (levels without E-CBAM are left out)."""
        feats = self.body(x)
        out = {}
        for name, f in feats.items():
            block = self.attention[name]
            if isinstance(block, ECBAM):
                _, m_c, m_s = block.forward_with_maps(f)
                out[name] = (m_c, m_s)
        return out
