"""Physically consistent detections: each mask checked against its one-view object model.

A learned detector trained on synthetic scenes calls chairs, people, window frames and bench edges
"glass" now and then. A vessel on a bench must obey what a chair never does: it stands (or lies) on the
bench plane, a solid of revolution reproduces its silhouette, its size is one a lab stocks, and the sensor's
returns in its mask lie on it or *behind* it (glass is seen through), not in front of it. Each check names
its reason when it fails:

* ``no_model`` / ``not_a_vessel_shape`` — no standing or lying solid of revolution explains the mask
  (silhouette IoU below ``min_iou``);
* ``implausible_size`` — radius or height outside the catalogue's range (with a margin);
* ``not_on_bench`` — the returns in the mask lie mostly in front of the model: something nearer than a
  vessel standing on the bench fills those pixels (an opaque object in front of the bench, or one that
  does not stand on it at all).

Fragments — two detections whose models stand at the same place (feet closer than ``merge_foot_m``, axes
within ``merge_axis_deg``) — are merged into one instance, and the merged mask is modelled again.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.shape.model import NoModel, RevolutionModel

__all__ = ["VerifyConfig", "catalogue_ranges", "check_model", "same_object"]


@lru_cache(maxsize=1)
def catalogue_ranges() -> tuple[float, float, float, float]:
    """``(min radius, max radius, min height, max height)`` in metres over the labware catalogue's vessels."""
    from transgrasp.labware.catalogue import catalogue, make_vessel

    radii, heights = [], []
    for name in catalogue():
        v = make_vessel(name)
        z = np.linspace(0.0, v.height_m, 50)
        r = np.asarray(v.outer_radius_at(z))
        radii.append(float(r.max()))
        heights.append(float(v.height_m))
    return min(radii), max(radii), min(heights), max(heights)


@dataclass
class VerifyConfig:
    """Consistency checks of detections against their object models."""

    mode: str = "auto"
    """'auto': check the detector's masks, trust masks the caller gives; 'on': check every mask; 'off'."""
    min_iou: float = 0.70
    """A model must explain at least this share of the mask (silhouette IoU) to keep the detection."""
    size_margin: float = 0.5
    """Sizes from the catalogue's smallest x (1 - margin) to its largest x (1 + margin) are plausible."""
    front_m: float = 0.03
    """A return this much nearer than the model is something in front of it (glass returns lie behind)."""
    max_front_share: float = 0.4
    """More than this share of the mask's returns in front of the model: ``not_on_bench``."""
    min_returns: int = 30
    """The front test needs at least this many returns in the mask (glass often has fewer: then it passes)."""
    bench_ring_m: float = 0.015
    """The bench is looked for this far outside the model's footprint (where it stands) ..."""
    bench_tol_m: float = 0.02
    """... a return there within this of the plane is the bench ..."""
    min_bench_share: float = 0.5
    """... and at least this share of the valid returns around the footprint must be (else ``not_on_bench``)."""
    min_bench_samples: int = 8
    """The footprint test needs this many valid returns around the foot (fewer: it passes)."""
    merge_foot_m: float = 0.015
    """Two models whose feet (standing) or axis centres (lying) are closer than this are one object ..."""
    merge_axis_deg: float = 10.0
    """... when their axes also agree within this angle."""


def bench_around_foot(
    model: RevolutionModel, depth_m: np.ndarray, intrinsics: CameraIntrinsics, plane_normal: np.ndarray,
    plane_offset_m: float, occupied: np.ndarray | None, cfg: VerifyConfig,
) -> tuple[int, float]:
    """``(n, share)``: valid returns just outside the model's footprint, and the share of them on the bench plane.

    A vessel stands on the bench, so the bench is seen around its foot (where no other object covers it). A
    detection of a chair or a person beyond the bench's edge is modelled on the plane extended past the edge:
    around its "foot" the sensor sees the floor or the wall behind instead.
    """
    up = np.asarray(plane_normal, np.float64)
    up = up / np.linalg.norm(up)
    pts, _ = model.surface(step_m=0.003)
    h = pts @ up + plane_offset_m
    low = pts[h <= h.min() + 0.004]
    # horizontal outward direction from the axis line at each footprint point
    rel = low - model.foot
    radial = rel - np.outer(rel @ model.axis, model.axis)
    radial -= np.outer(radial @ up, up)
    n = np.linalg.norm(radial, axis=1, keepdims=True)
    ok = n[:, 0] > 1e-6
    ground = low[ok] - np.outer(low[ok] @ up + plane_offset_m, up) + cfg.bench_ring_m * radial[ok] / n[ok]
    ground = ground[ground[:, 2] > 1e-3]
    if len(ground) == 0:
        return 0, 1.0
    u = np.rint(intrinsics.fx * ground[:, 0] / ground[:, 2] + intrinsics.cx).astype(int)
    v = np.rint(intrinsics.fy * ground[:, 1] / ground[:, 2] + intrinsics.cy).astype(int)
    inside = (u >= 0) & (u < intrinsics.width) & (v >= 0) & (v < intrinsics.height)
    u, v, z = u[inside], v[inside], ground[inside, 2]
    if occupied is not None and len(u):
        free = ~occupied[v, u]
        u, v, z = u[free], v[free], z[free]
    raw = depth_m[v, u] if len(u) else np.zeros(0)
    valid = raw > 0
    if valid.sum() == 0:
        return 0, 1.0
    on_bench = np.abs(raw[valid] - z[valid]) <= cfg.bench_tol_m
    return int(valid.sum()), float(on_bench.mean())


def check_model(
    model: RevolutionModel | NoModel | None,
    mask: np.ndarray,
    depth_m: np.ndarray | None,
    intrinsics: CameraIntrinsics,
    cfg: VerifyConfig,
    plane: tuple[np.ndarray, float] | None = None,
    occupied: np.ndarray | None = None,
) -> tuple[str, str] | None:
    """``(code, reason)`` why the detection is not a vessel on the bench, or None when it passes every check."""
    if model is None:
        return None  # not modelled (models off): nothing to check
    if isinstance(model, NoModel):
        # (with no bench found at all the stage does not run; here 'no_plane' means the mask's rays never come
        # down to the bench: something above it, a window or a lamp)
        code = {"poor_fit": "not_a_vessel_shape", "not_on_plane": "not_a_vessel_shape",
                "no_plane": "not_on_bench"}.get(model.code, model.code)
        return code, model.reason
    if model.iou < cfg.min_iou:
        return "not_a_vessel_shape", (f"the best solid of revolution explains {100 * model.iou:.0f}% of the mask "
                                      f"(need {100 * cfg.min_iou:.0f}%)")
    r_lo, r_hi, h_lo, h_hi = catalogue_ranges()
    m = cfg.size_margin
    r, h = model.body_radius_m, model.height_m
    if not (r_lo * (1 - m) <= r <= r_hi * (1 + m)) or not (h_lo * (1 - m) <= h <= h_hi * (1 + m)):
        return "implausible_size", (f"radius {r * 1e3:.0f} mm, height {h * 1e3:.0f} mm: outside the lab's "
                                    f"{r_lo * 1e3 * (1 - m):.0f}-{r_hi * 1e3 * (1 + m):.0f} mm and "
                                    f"{h_lo * 1e3 * (1 - m):.0f}-{h_hi * 1e3 * (1 + m):.0f} mm")
    if depth_m is not None:
        vv, uu = np.nonzero(mask & (depth_m > 0))
        if len(vv) >= cfg.min_returns:
            step = max(1, len(vv) // 1500)
            vv, uu = vv[::step], uu[::step]
            rays = np.column_stack([(uu - intrinsics.cx) / intrinsics.fx, (vv - intrinsics.cy) / intrinsics.fy,
                                    np.ones(len(uu))])
            t, _ = model.intersect(rays)
            hit = np.isfinite(t)
            if hit.sum() >= cfg.min_returns:
                front = float((depth_m[vv[hit], uu[hit]] < t[hit] - cfg.front_m).mean())
                if front > cfg.max_front_share:
                    return "not_on_bench", (f"{100 * front:.0f}% of the returns in the mask lie more than "
                                            f"{cfg.front_m * 1e3:.0f} mm in front of a vessel standing on the bench")
        if plane is not None:
            n, share = bench_around_foot(model, depth_m, intrinsics, plane[0], plane[1], occupied, cfg)
            if n >= cfg.min_bench_samples and share < cfg.min_bench_share:
                return "not_on_bench", (f"around its foot only {100 * share:.0f}% of {n} returns lie on the bench "
                                        f"plane (need {100 * cfg.min_bench_share:.0f}%): it stands beyond the bench")
    return None


def same_object(a: RevolutionModel, b: RevolutionModel, cfg: VerifyConfig) -> bool:
    """Whether two models describe one object (a fragmented detection)."""
    if a.pose != b.pose:
        return False
    cos = abs(float(a.axis @ b.axis))
    if np.degrees(np.arccos(min(cos, 1.0))) > cfg.merge_axis_deg:
        return False
    if a.pose == "standing":
        return float(np.linalg.norm(a.foot - b.foot)) < cfg.merge_foot_m + 0.5 * min(a.max_radius_m, b.max_radius_m)
    d = a.centre - b.centre
    d = d - (d @ a.axis) * a.axis  # lying: the axis lines coincide
    return float(np.linalg.norm(d)) < cfg.merge_foot_m
