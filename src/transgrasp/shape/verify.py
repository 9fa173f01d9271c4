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
    merge_foot_m: float = 0.015
    """Two models whose feet (standing) or axis centres (lying) are closer than this are one object ..."""
    merge_axis_deg: float = 10.0
    """... when their axes also agree within this angle."""


def check_model(
    model: RevolutionModel | NoModel | None,
    mask: np.ndarray,
    depth_m: np.ndarray | None,
    intrinsics: CameraIntrinsics,
    cfg: VerifyConfig,
) -> tuple[str, str] | None:
    """``(code, reason)`` why the detection is not a vessel on the bench, or None when it passes every check."""
    if model is None:
        return None  # not modelled (models off): nothing to check
    if isinstance(model, NoModel):
        code = "not_a_vessel_shape" if model.code in ("poor_fit", "not_on_plane") else model.code
        if code == "no_plane":
            return None  # without a bench nothing can be checked: keep the detection, it is graded as it is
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
