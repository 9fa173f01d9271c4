"""A solid of revolution lying on the support plane, fitted from one view.

A cylinder, test tube or bottle knocked over lies with its axis parallel to the bench, at the height of
its widest radius (it rests on it). Unknowns: the axis direction in the plane, its sideways position, its
height ``H`` and the profile ``r(s)`` along it. For one guess of the axis, each outline ray constrains the
radius where it passes closest to the axis line (``r(s_c) ≤`` that distance): carving by closest approach,
one number per ray, so a guess costs a few vector operations. The guess that covers most of the mask (minus
what it covers outside) wins; ``H`` follows as the widest carved radius (the vessel rests on the bench).
Depth returns that agree with the result then fix the scale along the line of sight, as for a standing
vessel (:func:`transgrasp.shape.fit.scale_from_returns`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.shape.fit import (
    PlaneLike,
    ShapeConfig,
    Silhouette,
    _sample_rows,
    prepare_silhouette,
    scale_from_returns,
)
from transgrasp.shape.model import NoModel, Quality, RevolutionModel

__all__ = ["fit_lying_revolution"]


def _rays(uv: np.ndarray, K: CameraIntrinsics) -> np.ndarray:
    return np.column_stack([(uv[:, 0] - K.cx) / K.fx, (uv[:, 1] - K.cy) / K.fy, np.ones(len(uv))])


class _Rays:
    """A fixed set of rays with the per-ray constants of :func:`_closest` computed once (the search calls it with
    the same rays ~50 times per fit): ``|ray|²`` and contiguous coordinate columns."""

    def __init__(self, rays: np.ndarray):
        self.rays = rays
        self.dd = np.einsum("ij,ij->i", rays, rays)
        self.x, self.y, self.z = (np.ascontiguousarray(rays[:, j]) for j in range(3))

    def __len__(self) -> int:
        return len(self.rays)


def _closest(rays: _Rays, p0: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Axial position ``s`` and distance of each ray's closest approach to the line ``p0 + s a`` (``a`` unit)."""
    b = rays.rays @ a
    dp = rays.rays @ p0
    ap = float(a @ p0)
    den = np.maximum(rays.dd - b * b, 1e-12)
    t = (dp - b * ap) / den
    t = np.maximum(t, 0.0)  # behind the camera is not on the ray
    s = t * b - ap
    # the offset t·ray − p0 − s·a per coordinate and its length: the same operations, in the same order, as
    # forming the (N, 3) offsets and np.linalg.norm(axis=1), without the (N, 3) temporaries
    qx = t * rays.x - p0[0] - s * a[0]
    qy = t * rays.y - p0[1] - s * a[1]
    qz = t * rays.z - p0[2] - s * a[2]
    qx *= qx
    qy *= qy
    qz *= qz
    qx += qy
    qx += qz
    return s, np.sqrt(qx, out=qx)


def fit_lying_revolution(
    mask: np.ndarray,
    intrinsics: CameraIntrinsics,
    plane: PlaneLike,
    *,
    depth_m: np.ndarray | None = None,
    occluders: np.ndarray | None = None,
    cfg: ShapeConfig | None = None,
) -> RevolutionModel | NoModel:
    """The lying solid of revolution that explains ``mask`` on ``plane`` (see the module docstring).

    Arguments as :func:`transgrasp.shape.fit_standing_revolution`; the model has ``pose="lying"``, its axis
    parallel to the plane, ``foot`` at one end of the profile.
    """
    cfg = cfg or ShapeConfig()
    sil = prepare_silhouette(mask, intrinsics, plane, depth_m, occluders, cfg)
    if isinstance(sil, NoModel):
        return sil
    return _fit_lying(sil, intrinsics, depth_m, cfg)


def _fit_lying(
    sil: Silhouette, intrinsics: CameraIntrinsics, depth_m: np.ndarray | None, cfg: ShapeConfig
) -> RevolutionModel | NoModel:
    """:func:`fit_lying_revolution` on a prepared mask (whose ``notes`` it appends to)."""
    up, cam_h, E = sil.up, sil.cam_h, sil.E
    ring = _Rays(_rays(sil.ring_uv, intrinsics))
    si = _sample_rows(len(sil.in_uv), cfg.coverage_samples // 2, 1)
    so = _sample_rows(len(sil.out_uv), cfg.coverage_samples // 2, 2)
    samp = _Rays(_rays(np.concatenate([sil.in_uv[si], sil.out_uv[so]]), intrinsics))
    n_in = len(si)
    step = cfg.height_step_m

    # ---- first guess: the mask's rays where they cross a plane at half the mask's width above the bench
    in_rays = _rays(sil.in_uv, intrinsics)
    alpha = in_rays @ up
    down = alpha < -1e-9
    if down.sum() < 10:
        return NoModel("the mask's rays do not come down to the support plane", "no_plane")
    t_bench = (0.0 - cam_h) / alpha[down]
    h0: float = 0.5 * sil.width_px * float(np.median(t_bench)) / intrinsics.fx * 0.5
    h0 = float(np.clip(h0, cfg.min_radius_m, min(cfg.max_radius_m, 0.8 * cam_h)))
    t0 = (h0 - cam_h) / alpha[down]
    xy = (t0[:, None] * in_rays[down]) @ E.T  # plane coordinates of the crossings
    centre = xy.mean(axis=0)
    _, _, vt = np.linalg.svd(xy - centre, full_matrices=False)
    phi0 = float(np.arctan2(vt[0, 1], vt[0, 0]))

    def axis_of(phi: float, c: float, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        d2 = np.array([np.cos(phi), np.sin(phi)])
        n2 = np.array([-d2[1], d2[0]])
        a = E.T @ d2
        p0 = -cam_h * up + E.T @ (centre + c * n2) + h * up
        return a, p0, n2

    # every guess's axis, profile and the samples' closest approaches, kept: the search and the steps after it come
    # back to the same guesses (the same numbers, computed once)
    seen: dict[tuple[float, float, float], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                                 np.ndarray]] = {}

    def evaluate(phi: float, c: float, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                                           np.ndarray, np.ndarray]:
        """Bins ``s`` and carved radii, the axis (direction, point) and the samples' closest approaches to it."""
        key = (phi, c, h)
        if key in seen:
            return seen[key]
        a, p0, _ = axis_of(phi, c, h)
        s_c, d_c = _closest(samp, p0, a)
        s_in = s_c[:n_in]
        # the extreme samples: what np.percentile(s_in, [0, 100]) gives, without its sort
        lo, hi = (float(s_in.min()), float(s_in.max())) if len(s_in) else (0.0, 0.0)
        # no vessel is longer than max_height_m: a longer span is cut (the size check rejects such a model)
        hi = min(hi, lo + cfg.max_height_m)
        bins = np.arange(lo - 2 * step, hi + 2 * step, step)
        s_r, d_r = _closest(ring, p0, a)
        k = np.clip(np.rint((s_r - bins[0]) / step).astype(int), 0, len(bins) - 1)
        r = np.full(len(bins), min(h, cfg.max_radius_m))  # it cannot reach below the bench
        np.minimum.at(r, k, d_r)
        inside_c = sil.centre_inside(p0[None, :] + bins[:, None] * a[None, :], intrinsics)
        r = np.where(inside_c, r, 0.0)
        seen[key] = bins, r, a, p0, s_c, d_c
        return seen[key]

    def profile(phi: float, c: float, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Bins ``s`` and carved radii, and the axis (direction, point)."""
        return evaluate(phi, c, h)[:4]

    def score(phi: float, c: float, h: float) -> float:
        bins, r, _, _, s_c, d_c = evaluate(phi, c, h)
        rc = np.interp(s_c, bins, r, left=0.0, right=0.0)
        cov = d_c <= rc
        return float(np.count_nonzero(cov[:n_in]) - np.count_nonzero(cov[n_in:])) / max(n_in, 1)

    phi, c, h = phi0, 0.0, h0
    best = score(phi, c, h)
    for _ in range(3):
        d_phi, step_c = np.radians(6.0), max(h, 0.005)
        while step_c >= cfg.search_min_step_m:
            improved = False
            for dp, dc in ((d_phi, 0.0), (-d_phi, 0.0), (0.0, step_c), (0.0, -step_c)):
                sc = score(phi + dp, c + dc, h)
                if sc > best + 1e-9:
                    phi, c, best, improved = phi + dp, c + dc, sc, True
            if not improved:
                d_phi, step_c = d_phi / 2, step_c / 2
        _, r, _, _ = profile(phi, c, h)
        h_new = float(np.clip(np.percentile(r[r > 0], 95) if (r > 0).any() else h, cfg.min_radius_m,
                              cfg.max_radius_m))
        if abs(h_new - h) < 2e-4:
            break
        # the vessel rests on its widest part: its axis sits that high
        h = h_new
        best = score(phi, c, h)
    bins, r, a, p0, s_c, d_c = evaluate(phi, c, h)
    s_all = s_c[:n_in]
    if len(s_all) and float(np.ptp(s_all)) > cfg.max_height_m:
        # the search worked on a span capped at the tallest vessel (to bound its cost): the mask is longer than that
        return NoModel(f"a lying solid along this mask would be {float(np.ptp(s_all)) * 1e3:.0f} mm long — not a "
                       "lab vessel", "implausible_size")
    keep = np.flatnonzero(r >= cfg.min_radius_m)
    if keep.size < 3:
        return NoModel("no lying solid of revolution fits the mask", "poor_fit")
    k0, k1 = int(keep[0]), int(keep[-1])
    s_k, r_k = bins[k0 : k1 + 1], r[k0 : k1 + 1]
    r_k = np.maximum(r_k, 0.0)
    model = RevolutionModel(axis=a, foot=p0 + s_k[0] * a, heights_m=s_k - s_k[0], radii_m=r_k, pose="lying")
    if model.height_m < cfg.min_height_m:
        return NoModel(f"the lying model is {model.height_m * 1e3:.0f} mm long (need {cfg.min_height_m * 1e3:.0f})",
                       "too_small")
    # IoU on the samples
    cov = d_c <= np.interp(s_c, bins, r, left=0.0, right=0.0)
    n_out_total, n_in_total = len(sil.out_uv), len(sil.in_uv)
    inter = cov[:n_in].mean() * n_in_total if n_in else 0.0
    extra = cov[n_in:].mean() * n_out_total if len(so) else 0.0
    iou = float(inter / (n_in_total + extra)) if n_in_total else 0.0
    model, n_agree, residual, _ = scale_from_returns(model, sil, depth_m, intrinsics, cfg)
    quality: Quality = "good" if iou >= cfg.good_iou else ("fair" if iou >= cfg.fair_iou else "poor")
    model = replace(model, iou=iou, n_agree=n_agree, residual_m=residual, quality=quality, notes=tuple(sil.notes))
    if iou < cfg.min_iou:
        return NoModel(f"a lying solid of revolution explains only {100 * iou:.0f}% of the mask "
                       f"(need {100 * cfg.min_iou:.0f}%)", "poor_fit")
    return model
