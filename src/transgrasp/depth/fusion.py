"""Per-scale fusion of RGB and depth features: the Edge-Guided Attention Gate and TDCNet's addition.

Both parts share one call signature, ``fusion(f_rgb, f_depth, edge) -> fused``, so the network
takes either (the paper's Table II switches this part, not a code path).

EGAG (Sec. III-B)::

    alpha   = sigmoid(W_g * Concat(F_rgb, F_depth, E_mask))         (B, C, h, w), in [0, 1]
    F_fused = phi(F_depth, alpha ⊙ F_rgb) = F_depth + ReLU(BN(Conv_k(Concat(F_depth, alpha ⊙ F_rgb))))

``W_g`` is a ``gate_kernel`` x ``gate_kernel`` convolution (1 = a linear map per pixel, as the
paper writes it) giving one gate per channel and pixel. ``phi`` is a residual k x k conv (``phi_kernel``)
over the concatenation: the depth features always pass through, and the RGB guidance enters only through
``alpha ⊙ F_rgb`` — with ``alpha = 0`` the output does not depend on ``F_rgb`` at all.

``E_mask`` is the detector's full-image edge probability (H, W) in [0, 1], brought to each scale by
max-pooling (:func:`edge_to_scale`) so a one-pixel contour survives down-sampling. A missing edge
map is passed as ``E = 0`` ("no contour anywhere"): the gate then works from features only, the same
input an image without glassware gives; :class:`transgrasp.depth.Completer` warns when it happens.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F  # noqa: N812 - the torch convention
from torch import Tensor, nn

__all__ = ["AdditiveFusion", "EdgeGatedFusion", "edge_to_scale"]


def edge_to_scale(edge: Tensor, size: tuple[int, int]) -> Tensor:
    """Resize an edge map FloatTensor[B, 1, H, W] in [0, 1] to ``size = (h, w)`` by adaptive max-pooling.

    Max (not mean) pooling: a contour present anywhere in a cell marks the cell, so thin edges are
    not averaged away at stride 16. Up-sampling (a larger ``size``) uses nearest neighbour.
    """
    if tuple(edge.shape[-2:]) == tuple(size):
        return edge
    if edge.shape[-2] >= size[0] and edge.shape[-1] >= size[1]:
        return F.adaptive_max_pool2d(edge, size)
    return F.interpolate(edge, size=size, mode="nearest")


class EdgeGatedFusion(nn.Module):
    """Edge-Guided Attention Gate at one scale.

    Args:
        channels: C, the width of both ``F_rgb`` and ``F_depth``.
        gate_kernel: kernel side of ``W_g`` (odd).
        phi_kernel: kernel side of the conv in ``phi`` (odd).

    Shapes: ``f_rgb``, ``f_depth`` FloatTensor[B, C, h, w]; ``edge`` FloatTensor[B, 1, h, w] in [0, 1]
    -> FloatTensor[B, C, h, w].
    """

    uses_edges = True

    def __init__(self, channels: int, gate_kernel: int = 1, phi_kernel: int = 3) -> None:
        super().__init__()
        if gate_kernel % 2 != 1 or phi_kernel % 2 != 1:
            raise ValueError(f"gate_kernel and phi_kernel must be odd, got {gate_kernel}, {phi_kernel}")
        self.w_g = nn.Conv2d(2 * channels + 1, channels, gate_kernel, padding=gate_kernel // 2)
        self.phi = nn.Sequential(
            nn.Conv2d(2 * channels, channels, phi_kernel, padding=phi_kernel // 2, bias=False),
            nn.BatchNorm2d(channels),
            nn.ReLU(inplace=True),
        )

    def gate(self, f_rgb: Tensor, f_depth: Tensor, edge: Tensor) -> Tensor:
        """``alpha = sigmoid(W_g · Concat(F_rgb, F_depth, E))``: FloatTensor[B, C, h, w] in [0, 1]."""
        return torch.sigmoid(self.w_g(torch.cat([f_rgb, f_depth, edge], dim=1)))

    def forward(self, f_rgb: Tensor, f_depth: Tensor, edge: Tensor) -> Tensor:
        alpha = self.gate(f_rgb, f_depth, edge)
        return f_depth + self.phi(torch.cat([f_depth, alpha * f_rgb], dim=1))


class AdditiveFusion(nn.Module):
    """TDCNet's fusion: ``F_fused = F_depth + F_rgb`` (the edge map is not used).

    Shapes as :class:`EdgeGatedFusion`.
    """

    uses_edges = False

    def __init__(self, channels: int, gate_kernel: int = 1, phi_kernel: int = 3) -> None:
        super().__init__()
        self.channels = channels

    def forward(self, f_rgb: Tensor, f_depth: Tensor, edge: Tensor) -> Tensor:
        return f_depth + f_rgb
