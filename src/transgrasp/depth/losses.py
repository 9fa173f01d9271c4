"""Training losses of TransGraspNet-Depth as pure functions on tensors.

``L = w_l1 · L1_masked + w_normal · L_normal + w_mgr · L_MGR`` (weights in
:class:`~transgrasp.depth.config.DepthLossConfig`).

Convention: depth tensors are FloatTensor[B, 1, H, W] in metres, planar z, 0 = missing; ``K`` is
FloatTensor[B, 3, 3] (or [3, 3]) pinhole intrinsics of the tensors' own resolution, OpenCV camera
frame (x right, y down, z forward), pixel centres at integer coordinates.
"""

from __future__ import annotations

from collections.abc import Mapping

import torch
import torch.nn.functional as F  # noqa: N812 - the torch convention
from torch import Tensor

from transgrasp.depth.config import DepthLossConfig
from transgrasp.geometry.normals import MAX_DEPTH_JUMP_M

__all__ = [
    "depth_completion_loss",
    "depth_to_points",
    "gradient_magnitude",
    "masked_l1",
    "mgr_loss",
    "normal_cosine_loss",
    "normals_from_depth_t",
]

#: Smooths |grad D| at 0 (metres per pixel); the value subtracted back keeps a constant image at exactly 0.
_GRAD_EPS = 1e-6


def masked_l1(pred: Tensor, target: Tensor, valid: Tensor, weight: Tensor | None = None) -> Tensor:
    """Weighted mean ``Σ w |pred - target| / Σ w`` over ``valid`` pixels (0 when none is valid).

    Args:
        pred, target: FloatTensor[B, 1, H, W] metres.
        valid: BoolTensor or FloatTensor[B, 1, H, W]; pixels that count.
        weight: optional FloatTensor[B, 1, H, W] per-pixel weights.
    """
    w = valid.to(pred.dtype)
    if weight is not None:
        w = w * weight
    return (w * (pred - target).abs()).sum() / w.sum().clamp_min(1e-12)


def _as_batch_K(K: Tensor, batch: int, like: Tensor) -> Tensor:
    K = K.to(like.dtype).to(like.device)
    return K.expand(batch, 3, 3) if K.ndim == 2 else K


def depth_to_points(depth_m: Tensor, K: Tensor) -> Tensor:
    """Back-project planar depth to an organised point map FloatTensor[B, 3, H, W] in the camera frame.

    ``X = (u - cx) z / fx``, ``Y = (v - cy) z / fy``, ``Z = z``; pixel (cx, cy) at depth z maps to (0, 0, z).
    """
    b, _, h, w = depth_m.shape
    K = _as_batch_K(K, b, depth_m)
    v, u = torch.meshgrid(
        torch.arange(h, dtype=depth_m.dtype, device=depth_m.device),
        torch.arange(w, dtype=depth_m.dtype, device=depth_m.device),
        indexing="ij",
    )
    fx, fy = K[:, 0, 0].view(b, 1, 1, 1), K[:, 1, 1].view(b, 1, 1, 1)
    cx, cy = K[:, 0, 2].view(b, 1, 1, 1), K[:, 1, 2].view(b, 1, 1, 1)
    x = (u - cx) * depth_m / fx
    y = (v - cy) * depth_m / fy
    return torch.cat([x, y, depth_m], dim=1)


def _axis_difference(pts: Tensor, has: Tensor, dim: int, max_jump_m: float) -> tuple[Tensor, Tensor]:
    """``(dP along dim, defined)``: central where both neighbours count, one-sided where one does (see the
    Convention of :mod:`transgrasp.geometry.normals`)."""
    h, w = pts.shape[-2:]
    pad_p = F.pad(pts, (1, 1, 1, 1))
    pad_h = F.pad(has, (1, 1, 1, 1), value=False)
    if dim == 3:  # along u (columns)
        nxt_p, prv_p = pad_p[:, :, 1 : h + 1, 2:], pad_p[:, :, 1 : h + 1, : w]
        nxt_h, prv_h = pad_h[:, :, 1 : h + 1, 2:], pad_h[:, :, 1 : h + 1, : w]
    else:  # along v (rows)
        nxt_p, prv_p = pad_p[:, :, 2:, 1 : w + 1], pad_p[:, :, : h, 1 : w + 1]
        nxt_h, prv_h = pad_h[:, :, 2:, 1 : w + 1], pad_h[:, :, : h, 1 : w + 1]
    fwd, bwd = nxt_p - pts, pts - prv_p
    fwd_ok = has & nxt_h & (fwd[:, 2:3].abs() <= max_jump_m)
    bwd_ok = has & prv_h & (bwd[:, 2:3].abs() <= max_jump_m)
    d = torch.where(fwd_ok & bwd_ok, 0.5 * (fwd + bwd), torch.where(fwd_ok, fwd, bwd))
    return d, fwd_ok | bwd_ok


def normals_from_depth_t(
    depth_m: Tensor, K: Tensor, max_depth_jump_m: float = MAX_DEPTH_JUMP_M
) -> tuple[Tensor, Tensor]:
    """Unit surface normals from differences of the back-projected points, differentiable.

    The convention of :func:`transgrasp.geometry.normals_from_depth` (the Convention block of
    :mod:`transgrasp.geometry.normals`): per axis the central difference where both 4-neighbours have depth
    within ``max_depth_jump_m``, the one-sided difference where one has, undefined where none has (and where
    the pixel has no depth), so the loss and the metric see the same normals.

    Returns:
        ``(normals, valid)``: FloatTensor[B, 3, H, W] oriented toward the camera (a fronto-parallel
        plane gives (0, 0, -1)), 0 where undefined; and BoolTensor[B, 1, H, W], true where defined.
    """
    pts = depth_to_points(depth_m, K)
    has = depth_m > 0
    d_du, ok_u = _axis_difference(pts, has, 3, max_depth_jump_m)
    d_dv, ok_v = _axis_difference(pts, has, 2, max_depth_jump_m)
    # dP/dv x dP/du points toward the camera for positive depth in the x-right, y-down, z-forward frame:
    # its dot with P is -z_0 z_u z_v / (fx fy) for any choice of one-sided or central differences
    n = torch.cross(d_dv, d_du, dim=1)
    norm = n.norm(dim=1, keepdim=True)
    valid = ok_u & ok_v & (norm > 1e-15)
    n = torch.where(valid, n / norm.clamp_min(1e-15), torch.zeros_like(n))
    return n, valid


def normal_cosine_loss(
    pred_m: Tensor, target_m: Tensor, K: Tensor, valid: Tensor | None = None, weight: Tensor | None = None
) -> Tensor:
    """Mean ``1 - cos(n_pred, n_gt)`` over pixels where both normals are defined (and ``valid``).

    ``weight`` (FloatTensor[B, 1, H, W]) makes it the weighted mean ``Σ w (1 - cos) / Σ w``.
    """
    n_pred, v_pred = normals_from_depth_t(pred_m, K)
    n_gt, v_gt = normals_from_depth_t(target_m, K)
    m = v_pred & v_gt
    if valid is not None:
        m = m & valid.bool()
    cos = (n_pred * n_gt).sum(dim=1, keepdim=True)
    mf = m.to(pred_m.dtype)
    if weight is not None:
        mf = mf * weight
    return ((1.0 - cos) * mf).sum() / mf.sum().clamp_min(1e-12 if weight is not None else 1.0)


def gradient_magnitude(depth_m: Tensor) -> Tensor:
    """``|∇D|`` from forward differences: FloatTensor[B, 1, H-1, W-1] metres per pixel.

    ``sqrt(dx² + dy² + ε²) - ε`` with ε = 1e-6 m: differentiable at 0 and exactly 0 on a constant image.
    """
    dx = depth_m[:, :, :-1, 1:] - depth_m[:, :, :-1, :-1]
    dy = depth_m[:, :, 1:, :-1] - depth_m[:, :, :-1, :-1]
    return torch.sqrt(dx * dx + dy * dy + _GRAD_EPS**2) - _GRAD_EPS


def mgr_loss(
    depth_m: Tensor,
    obj_mask: Tensor,
    alpha_high: float = 1.0,
    alpha_decay: float = 0.1,
    valid: Tensor | None = None,
) -> Tensor:
    """Masked Geometric Retention loss ``Σ_p (α_high M_obj(p) + α_decay M_bg(p)) |∇D(p)| / |Ω|``.

    The sum runs over Ω = pixels with a forward difference (and ``valid`` at both ends when given);
    dividing by |Ω| keeps the weight independent of the resolution. ``M_bg = 1 - M_obj``.

    Args:
        depth_m: FloatTensor[B, 1, H, W] — the depth whose gradients are penalised (the prediction,
            or the prediction minus the ground truth; see ``DepthLossConfig.mgr_on``).
        obj_mask: Bool/FloatTensor[B, 1, H, W], 1 on transparent objects.
        alpha_high, alpha_decay: weights on object and background pixels.
        valid: optional Bool[B, 1, H, W]; pixels outside it do not count.
    """
    grad = gradient_magnitude(depth_m)
    m_obj = obj_mask.to(depth_m.dtype)[:, :, :-1, :-1]
    weight = alpha_high * m_obj + alpha_decay * (1.0 - m_obj)
    if valid is None:
        return (weight * grad).mean()
    v = valid.bool()
    v = (v[:, :, :-1, :-1] & v[:, :, :-1, 1:] & v[:, :, 1:, :-1]).to(depth_m.dtype)
    return (weight * grad * v).sum() / v.sum().clamp_min(1.0)


def depth_completion_loss(
    pred_m: Tensor, batch: Mapping[str, Tensor], cfg: DepthLossConfig | None = None
) -> tuple[Tensor, dict[str, float]]:
    """Total training loss and its terms.

    Args:
        pred_m: FloatTensor[B, 1, H, W] completed depth.
        batch: ``depth_gt_m`` FloatTensor[B, 1, H, W] (0 = no ground truth), ``obj_mask``
            Bool/FloatTensor[B, 1, H, W], ``K`` FloatTensor[B, 3, 3] at this resolution.
        cfg: loss weights.

    Returns:
        ``(loss, {"l1", "normal", "mgr", "total"})`` — the scalars as floats for logging.
    """
    cfg = cfg or DepthLossConfig()
    # float32 whatever autocast produced: the normal and gradient terms use eps far below float16's range
    pred_m = pred_m.float()
    gt = batch["depth_gt_m"].float()
    obj = batch["obj_mask"].to(pred_m.dtype)
    valid = gt > 0
    l1 = masked_l1(pred_m, gt, valid, weight=1.0 + (cfg.l1_object_weight - 1.0) * obj)
    if cfg.normal_weight:
        n_w = 1.0 + (cfg.normal_object_weight - 1.0) * obj if cfg.normal_object_weight != 1.0 else None
        normal = normal_cosine_loss(pred_m, gt, batch["K"], valid, weight=n_w)
    else:
        normal = pred_m.new_zeros(())
    if cfg.mgr_weight:
        if cfg.mgr_on == "error":
            mgr = mgr_loss(pred_m - gt, obj, cfg.mgr_alpha_high, cfg.mgr_alpha_decay, valid=valid)
        else:
            mgr = mgr_loss(pred_m, obj, cfg.mgr_alpha_high, cfg.mgr_alpha_decay)
    else:
        mgr = pred_m.new_zeros(())
    total = cfg.l1_weight * l1 + cfg.normal_weight * normal + cfg.mgr_weight * mgr
    terms = {"l1": float(l1.detach()), "normal": float(normal.detach()), "mgr": float(mgr.detach())}
    terms["total"] = float(total.detach())
    return total, terms
