"""The two encoder branches of TDCNet-style depth completion.

Both produce four feature maps at strides 2/4/8/16 with the same channel widths
(24/48/96/192 by default) so that they can be fused scale by scale.

* :class:`DepthCNNBranch` — ResNet-18-like CNN on ``[depth / depth_norm, valid]`` built from
  torchvision's ``BasicBlock`` (stem at stride 2 without max-pool, as TDCNet).
* :class:`RGBSwinBranch` — Swin-style windowed attention on RGB, built from torchvision's
  ``SwinTransformerBlock`` and ``PatchMerging`` (``torchvision.models.swin_transformer``):
  a 2x2 patch embedding gives stride 2, each later stage starts with a patch merging (x2
  stride, x2 channels). torchvision pads feature maps that a window does not divide and
  disables the shift where the window covers the whole map.
"""

from __future__ import annotations

from collections.abc import Sequence

from torch import Tensor, nn
from torchvision.models.resnet import BasicBlock
from torchvision.models.swin_transformer import PatchMerging, SwinTransformerBlock

__all__ = ["DepthCNNBranch", "RGBSwinBranch"]


def _basic_stage(in_ch: int, out_ch: int, blocks: int, stride: int) -> nn.Sequential:
    downsample = None
    if stride != 1 or in_ch != out_ch:
        downsample = nn.Sequential(
            nn.Conv2d(in_ch, out_ch, 1, stride=stride, bias=False), nn.BatchNorm2d(out_ch)
        )
    layers: list[nn.Module] = [BasicBlock(in_ch, out_ch, stride=stride, downsample=downsample)]
    layers += [BasicBlock(out_ch, out_ch) for _ in range(blocks - 1)]
    return nn.Sequential(*layers)


class DepthCNNBranch(nn.Module):
    """CNN over the (normalised) depth and its validity mask.

    Args:
        channels: widths at strides 2/4/8/16.
        blocks: ``BasicBlock`` count per stage (ResNet-18: 2, 2, 2, 2).
        in_channels: input planes (2: depth / depth_norm, valid).

    Forward: ``x`` FloatTensor[B, in_channels, H, W] -> list of 4 FloatTensor[B, C_l, H/2^(l+1), W/2^(l+1)].
    """

    def __init__(self, channels: Sequence[int], blocks: Sequence[int], in_channels: int = 2) -> None:
        super().__init__()
        c0 = channels[0]
        self.stem = nn.Sequential(
            nn.Conv2d(in_channels, c0, 3, stride=2, padding=1, bias=False), nn.BatchNorm2d(c0), nn.ReLU(inplace=True)
        )
        stages = [_basic_stage(c0, c0, blocks[0], 1)]
        for i in range(1, 4):
            stages.append(_basic_stage(channels[i - 1], channels[i], blocks[i], 2))
        self.stages = nn.ModuleList(stages)

    def stage_modules(self, index: int) -> list[nn.Module]:
        """Modules of encoder stage ``index`` (0-based); stage 0 includes the stem."""
        return [self.stem, self.stages[0]] if index == 0 else [self.stages[index]]

    def forward(self, x: Tensor) -> list[Tensor]:
        x = self.stem(x)
        feats = []
        for stage in self.stages:
            x = stage(x)
            feats.append(x)
        return feats


class RGBSwinBranch(nn.Module):
    """Swin-style windowed-attention encoder over RGB.

    Args:
        channels: widths at strides 2/4/8/16 (each stage doubles, as Swin's patch merging does).
        blocks: Swin blocks per stage; odd-indexed blocks use shifted windows.
        heads: attention heads per stage.
        window_size: window side in tokens.
        mlp_ratio: MLP hidden width / channels.

    Forward: ``rgb`` FloatTensor[B, 3, H, W] (normalised) -> list of 4 FloatTensor[B, C_l, H/2^(l+1), W/2^(l+1)].
    """

    def __init__(
        self,
        channels: Sequence[int],
        blocks: Sequence[int],
        heads: Sequence[int],
        window_size: int = 5,
        mlp_ratio: float = 2.0,
    ) -> None:
        super().__init__()
        for i in range(1, 4):
            if channels[i] != 2 * channels[i - 1]:
                raise ValueError(f"Swin patch merging doubles channels; got {tuple(channels)}")
        self.patch_embed = nn.Sequential(nn.Conv2d(3, channels[0], kernel_size=2, stride=2))
        self.embed_norm = nn.LayerNorm(channels[0])
        self.merges = nn.ModuleList([nn.Identity()] + [PatchMerging(channels[i - 1]) for i in range(1, 4)])
        half = window_size // 2
        self.stages = nn.ModuleList(
            nn.Sequential(
                *[
                    SwinTransformerBlock(
                        channels[i],
                        heads[i],
                        window_size=[window_size, window_size],
                        shift_size=[0, 0] if j % 2 == 0 else [half, half],
                        mlp_ratio=mlp_ratio,
                    )
                    for j in range(blocks[i])
                ]
            )
            for i in range(4)
        )
        self.out_norms = nn.ModuleList(nn.LayerNorm(c) for c in channels)

    def stage_modules(self, index: int) -> list[nn.Module]:
        """Modules of encoder stage ``index`` (0-based); stage 0 includes the patch embedding."""
        mods: list[nn.Module] = [self.merges[index], self.stages[index], self.out_norms[index]]
        return [self.patch_embed, self.embed_norm, *mods] if index == 0 else mods

    def forward(self, rgb: Tensor) -> list[Tensor]:
        x = self.embed_norm(self.patch_embed(rgb).permute(0, 2, 3, 1))  # B, H/2, W/2, C (channels last)
        feats = []
        for merge, stage, norm in zip(self.merges, self.stages, self.out_norms):
            x = stage(merge(x))
            feats.append(norm(x).permute(0, 3, 1, 2).contiguous())
        return feats
