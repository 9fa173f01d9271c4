"""Physically consistent detections: each mask checked against its one-view object model.

A learned detector trained on synthetic scenes calls chairs, people, window frames and bench edges
"glass" now and then. A vessel on a bench must obey what a chair never does: it stands (or lies) on the
bench plane, a solid of revolution reproduces its silhouette, its size is one a lab stocks, and the sensor's
returns in its mask lie on it or *behind* it (glass is seen through), not in front of it. Each check names
its reason when it fails:

* ``no_model`` / ``not_a_vessel_shape`` — no standing or lying solid of revolution explains the mask
  (silhouette IoU below ``min_iou``);
* ``implausible_size`` — radius or height outside the catalogue's range (with a margin);
* ``not_on_bench`` — the returns in the mask lie mostly in front of the model (something nearer than a
  vessel standing on the bench fills those pixels); or the returns that should end on the bench *under* it,
  seen through it, lie beyond the bench plane (a chair or a person past the bench's edge, modelled on the
  plane extended: the sensor sees the floor there); or, when too little is seen through it, the bench is not
  seen around its foot.

:func:`precheck_mask` runs looser versions of the size and bench tests on the mask alone, before any fit.
Fragments and duplicates — two detections whose models stand at the same place (feet closer than
``merge_foot_m``, axes within ``merge_axis_deg``) — are merged by :mod:`transgrasp.shape.consistency`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.io import cv2 as _cv2
from transgrasp.shape.model import NoModel, ObjectModel, orthonormal_pair

__all__ = ["MaskExtent", "VerifyConfig", "catalogue_ranges", "check_model", "mask_extent", "precheck_mask",
           "same_object"]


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
    """... and at least this share of the valid returns around the footprint must be (else ``not_on_bench``). This
    ring test decides only when too few returns are seen through the object to the bench under it (see
    ``max_below_share``)."""
    min_bench_samples: int = 8
    """The footprint test needs this many valid returns around the foot (fewer: it passes)."""
    max_below_share: float = 0.5
    """A ray through the mask that meets the bench plane under the model (within its footprint) meets the bench
    the model stands or lies on: a return beyond that point sees *through* the bench. When more than this share
    of those returns lie more than ``bench_tol_m`` beyond the plane, there is no bench under it
    (``not_on_bench``: a chair or a person past the bench's edge, modelled on the plane extended)."""
    merge_foot_m: float = 0.015
    """Two models whose feet (standing) or axis centres (lying) are closer than this are one object ..."""
    merge_axis_deg: float = 10.0
    """... when their axes also agree within this angle."""
    duplicate_overlap: float = 0.5
    """Two detections of one object (same model) whose masks share more than this fraction of the smaller are
    duplicates, not fragments: the one its model explains better is kept (no union: it would add the other's
    stray pixels)."""
    precheck: bool = True
    """Test each detection on its mask alone (where it meets the bench, how large it is there, whether the
    bench is seen around its foot) before any model is fitted: what fails is dropped for the price of a few
    milliseconds."""
    precheck_slack: float = 1.5
    """The mask-only size test allows this much more than the model's (its measure is rougher), so that it only
    drops what the model tests would drop too."""
    precheck_below_share: float = 0.8
    """The mask-only version of ``max_below_share`` (looser: its footprint is the mask's extent, not a model's)."""
    precheck_bench_share: float = 0.2
    """The mask-only bench test drops a detection when at most this share of the returns around where it meets
    the bench lie on the bench (its ring also holds neighbours the model's footprint ring leaves out, so it
    is set well below ``min_bench_share``; off-bench detections show 0-10%)."""
    bare_bench_tol_m: float = 0.01
    """A return within this of the bench plane is the bare bench (for ``min_trace_share``) ..."""
    min_trace_share: float = 0.03
    """... and a detection leaves a trace in the raw depth on at least this share of its mask (3 px inside its
    outline): a lost return, or one off the bench plane. A vessel always does (glass loses returns, bends them, or
    a stereo sensor spans its opening; opaque walls return themselves): on Tracebot 001 its true masks show 90-93%,
    ClearGrasp's glass 52%, held-out synthetic clutter 7.5% and up. Below it the mask shows the bare bench
    (``bare_bench``): a reflection, a shadow or a print on it (ClearGrasp's glass reflected on the floor: 0%)."""
    repair: bool = False
    """Replace a kept detection's mask by its model's silhouette (the physical outline; the pixels a nearer kept
    object covers are taken out, so the mask stays modal) when the model explains the mask well."""
    repair_min_iou: float = 0.75
    """... at least this well (silhouette IoU); below it the network's mask is kept."""
    recover: bool = True
    """Propose vessels the detector missed from the raw depth (:mod:`transgrasp.shape.recover`: compact regions
    of returns above the bench that no kept detection covers), each modelled and verified like a detection and
    kept only when the sensor saw its silhouette as glass (``recover_min_glass_share``)."""
    recover_min_height_m: float = 0.01
    """A return this far above the bench plane belongs to something standing on it (the bench's own returns lie
    within a few mm)."""
    recover_noise_k: float = 4.0
    """... and more than this many times the bench's own height noise at that depth (estimated on each frame as
    ``a z``, :func:`transgrasp.shape.recover.bench_noise`)."""
    recover_gap_m: float = 0.01
    """Returns of one object closer than this (at their depth) form one region: a glass wall leaves holes between
    its returns."""
    recover_max: int = 4
    """At most this many proposals per frame (largest first): each costs a model fit."""
    recover_see_through_m: float = 0.005
    """A return this far behind a proposal's model surface was seen through it."""
    recover_inset_m: float = 0.003
    """The glass evidence is judged this far inside the model's silhouette (at its depth), where a model a pixel
    off does not see the bench past an opaque object."""
    recover_min_glass_share: float = 0.10
    """A proposal is kept when its model's silhouette (``recover_inset_m`` inside it) lost at least this much more
    of its returns than the bench at that depth does (measured: opaque proposals on 30 synthetic clutter frames and
    the Kinect desk 0.08 at most; Tracebot containers 0.15-0.40; the detector ignores opaque things on purpose)."""
    recover_see_through: bool = False
    """Also keep a proposal when most of it returns the bench beyond the model's back (``recover_min_see_through``):
    glass seen through, as a D415 sees the ClearGrasp glass (0.75). Off by default: on the Kinect desk a wall
    rising from the bench's back edge, modelled lying in front of it, showed 0.46-0.5 (its foot returns lie
    within the bench's noise), and a model a little off an opaque object finds such returns too."""
    recover_min_see_through: float = 0.6
    """See ``recover_see_through``."""


@dataclass(frozen=True)
class MaskExtent:
    """Where a mask meets the bench and how large it is there, from the mask, the plane and the camera alone.

    ``foot`` (3,) is the nearest point where a ray through the mask meets the bench (a standing vessel's front
    foot); ``width_m`` is the mask's extent across, measured in the vertical plane through the foot that faces
    the camera (a vessel's outline lies about a radius behind it: a little smaller than the vessel);
    ``height_m`` is the highest point at which a ray of the mask leaves the upright cylinder of that width
    standing behind the foot (the vessel's height for a standing one; less than its length for a lying one).
    """

    foot: np.ndarray
    width_m: float
    height_m: float


def mask_extent(
    mask: np.ndarray, intrinsics: CameraIntrinsics, plane_normal: np.ndarray, plane_offset_m: float,
    max_samples: int = 2000,
) -> MaskExtent | None:
    """The mask's :class:`MaskExtent`, or None when no ray through it comes down to the bench plane."""
    box = _box(mask)
    if box is None:
        return None
    vv, uu = np.nonzero(mask[box[0]:box[1], box[2]:box[3]])
    return _extent(vv + box[0], uu + box[2], intrinsics, plane_normal, plane_offset_m, max_samples)


def _box(mask: np.ndarray) -> tuple[int, int, int, int] | None:
    """``(v0, v1, u0, u1)`` the mask's bounding box (end exclusive), None when empty: crops before the per-pixel
    work (a full-frame ``nonzero`` at 1280x720 costs more than the rest of the pre-check)."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if len(rows) == 0:
        return None
    return int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1


@dataclass(frozen=True)
class _PlaneRays:
    """Pixels, their rays (z = 1) and where each meets the bench plane (``t``: planar depth, inf where it never
    comes down to it)."""

    vv: np.ndarray
    uu: np.ndarray
    rays: np.ndarray
    up: np.ndarray
    hits: np.ndarray
    t: np.ndarray


def _plane_rays(
    vv: np.ndarray, uu: np.ndarray, intrinsics: CameraIntrinsics, plane_normal: np.ndarray, plane_offset_m: float,
    max_samples: int | None = None,
) -> _PlaneRays:
    if max_samples is not None:
        step = max(1, len(vv) // max_samples)
        vv, uu = vv[::step], uu[::step]
    rays = np.column_stack([(uu - intrinsics.cx) / intrinsics.fx, (vv - intrinsics.cy) / intrinsics.fy,
                            np.ones(len(uu))])
    up = np.asarray(plane_normal, np.float64)
    up = up / np.linalg.norm(up)
    down = rays @ up
    hits = down < -1e-9  # the ray comes down to the plane in front of the camera
    t = np.where(hits, -plane_offset_m / np.where(hits, down, -1.0), np.inf)
    return _PlaneRays(vv, uu, rays, up, hits, t)


def _extent(
    vv: np.ndarray, uu: np.ndarray, intrinsics: CameraIntrinsics, plane_normal: np.ndarray, plane_offset_m: float,
    max_samples: int,
) -> MaskExtent | None:
    pr = _plane_rays(vv, uu, intrinsics, plane_normal, plane_offset_m, max_samples)
    rays, up, hits, t = pr.rays, pr.up, pr.hits, pr.t
    if not hits.any():
        return None
    foot = t.min() * rays[int(np.argmin(t))]
    # the horizontal direction from the camera's foot on the bench to the object's foot; the plane through the
    # foot with that normal faces the camera
    w = _facing(foot, up, plane_offset_m)
    if not w.any():  # looking straight down at it: any horizontal direction faces the camera
        w = orthonormal_pair(up)[0]
    across = np.cross(up, w)
    toward = rays @ w
    ok = toward > 1e-9
    if not ok.any():
        return None
    p = rays[ok] * ((foot @ w) / toward[ok])[:, None] - foot
    lateral = p @ across
    width = float(lateral.max() - lateral.min())
    # the height: where each ray leaves the upright cylinder of radius width / 2 standing behind the foot (a ray
    # seen over the top of a vessel meets it there at the latest; a camera looking down sees its rays higher
    # in front of that, so the plane through the foot would over-estimate by up to 2 r tan(depression))
    rho = 0.5 * width
    axis_foot = foot + rho * w
    hr = rays - np.outer(rays @ up, up)  # horizontal part of each ray (per metre of depth)
    ha = axis_foot - (axis_foot @ up) * up
    a = np.einsum("ij,ij->i", hr, hr)
    b = -2.0 * (hr @ ha)
    c = float(ha @ ha) - rho * rho
    disc = b * b - 4 * a * c
    t_exit = np.where(disc >= 0, (-b + np.sqrt(np.maximum(disc, 0.0))) / (2 * a), -b / (2 * a))
    height = t_exit * (rays @ up) + plane_offset_m
    return MaskExtent(foot, width, float(max(height.max(), 0.0)))


def precheck_mask(
    mask: np.ndarray, depth_m: np.ndarray | None, intrinsics: CameraIntrinsics, plane_normal: np.ndarray,
    plane_offset_m: float, occupied: np.ndarray | None, cfg: VerifyConfig,
) -> tuple[str, str] | None:
    """``(code, reason)`` when the mask alone shows that no vessel on the bench made it, else None.

    A few milliseconds instead of a model fit. The size test is looser than the model's (by
    ``cfg.precheck_slack``); the bench tests drop only when almost nothing around where the mask meets the bench
    is bench (``precheck_bench_share``), or when most returns seen through the mask where it would stand lie
    beyond the bench (``precheck_below_share``). On Tracebot 001 it drops 98 of the detector's 110 false
    detections and none of the 26 true masks; on held-out synthetic clutter 1 of 170 true masks:

    * ``not_on_bench``: no ray through the mask comes down to the bench (a window, a lamp); the bench is not
      seen around where the mask meets it, or not seen *through* it there (the sensor sees the floor beyond the
      bench's edge);
    * ``implausible_size``: taller than the tallest catalogue vessel, or wider *and* taller than the widest one
      (neither standing nor lying fits), with the margins;
    * ``bare_bench``: the raw depth inside the mask is the bench plane itself, with (almost) no return lost or
      off it (``min_trace_share``): nothing stands there.
    """
    up = np.asarray(plane_normal, np.float64)
    up = up / np.linalg.norm(up)
    box = _box(mask)
    if box is None:
        return "not_a_vessel_shape", "the mask is empty"
    crop = mask[box[0]:box[1], box[2]:box[3]]
    vv, uu = np.nonzero(crop)
    ext = _extent(vv + box[0], uu + box[2], intrinsics, up, plane_offset_m, 2000)
    if ext is None:
        return "not_on_bench", "no ray through the mask comes down to the bench plane: it is above the bench"
    _, r_hi, _, h_hi = catalogue_ranges()
    grow = (1 + cfg.size_margin) * cfg.precheck_slack
    wide, tall = 2 * r_hi * grow, h_hi * grow
    if ext.height_m > tall or ext.width_m > max(wide, tall) or (ext.width_m > wide and ext.height_m > wide):
        return "implausible_size", (f"the mask spans {ext.width_m * 1e3:.0f} mm across and {ext.height_m * 1e3:.0f} "
                                    f"mm up where it meets the bench: no lab vessel standing or lying is that large")
    if depth_m is None:
        return None
    # the bench around the foot: pixels just outside the mask whose rays meet the bench near where the mask does
    z = float(ext.foot[2])
    ring_px = max(2, int(np.ceil(cfg.bench_ring_m * intrinsics.fx / max(z, 1e-3))))
    pad = ring_px + 3
    v0, v1 = max(0, box[0] - pad), min(mask.shape[0], box[1] + pad)
    u0, u1 = max(0, box[2] - pad), min(mask.shape[1], box[3] + pad)
    sub = mask[v0:v1, u0:u1]
    # one pass, where repeated dilation by ~20 px costs ~50 ms; OpenCV's exact (DIST_MASK_PRECISE) Euclidean transform
    # gives scipy's distance_transform_edt to float32 rounding in a third of its time (the pre-check's largest cost)
    cv = _cv2()
    gap = cv.distanceTransform((~sub).astype(np.uint8), cv.DIST_L2, cv.DIST_MASK_PRECISE)
    ring = (gap > 2) & (gap <= ring_px + 2)
    if occupied is not None:
        ring &= ~occupied[v0:v1, u0:u1]
    rv, ru = np.nonzero(ring)
    pr = _plane_rays(rv + v0, ru + u0, intrinsics, up, plane_offset_m)
    rv, ru, t = pr.vv[pr.hits], pr.uu[pr.hits], pr.t[pr.hits]
    ground = pr.rays[pr.hits] * t[:, None]
    centre = ext.foot + 0.5 * ext.width_m * _facing(ext.foot, up, plane_offset_m)
    reach = 0.5 * ext.width_m + 2 * cfg.bench_ring_m
    close = np.linalg.norm(ground - centre, axis=1) <= reach
    raw = depth_m[rv[close], ru[close]]
    valid = raw > 0
    n = int(valid.sum())
    if n >= cfg.min_bench_samples:
        share = float((np.abs(raw[valid] - t[close][valid]) <= cfg.bench_tol_m).mean())
        if share <= cfg.precheck_bench_share:
            return "not_on_bench", (f"where the mask meets the bench plane only {100 * share:.0f}% of {n} returns "
                                    "around it lie on the bench: it stands beyond the bench")
    trace = trace_share(crop, box[0], box[2], depth_m, intrinsics, up, plane_offset_m, cfg)
    if trace < cfg.min_trace_share:
        return "bare_bench", (f"{100 * (1 - trace):.0f}% of the mask returns the bench plane itself (within "
                              f"{cfg.bare_bench_tol_m * 1e3:.0f} mm) and the rest leaves no trace of an object: "
                              "nothing stands there (a reflection, a shadow or a print on the bench)")
    # seen through the mask itself: rays that meet the plane where the object would stand must end on the bench
    mv, mu = np.nonzero(crop & (depth_m[box[0]:box[1], box[2]:box[3]] > 0))
    pm = _plane_rays(mv + box[0], mu + box[2], intrinsics, up, plane_offset_m, 3000)
    under = pm.hits & (np.linalg.norm(pm.rays * np.where(pm.hits, pm.t, 0.0)[:, None] - centre, axis=1) <= reach)
    n_under = int(under.sum())
    if n_under >= cfg.min_returns:
        beyond = float((depth_m[pm.vv[under], pm.uu[under]] > pm.t[under] + cfg.bench_tol_m).mean())
        if beyond > cfg.precheck_below_share:
            return "not_on_bench", (f"{100 * beyond:.0f}% of {n_under} returns in the mask that should end on the "
                                    "bench where it would stand lie beyond the bench plane: there is no bench there")
    return None


def trace_share(
    crop: np.ndarray, v0: int, u0: int, depth_m: np.ndarray, intrinsics: CameraIntrinsics, up: np.ndarray,
    plane_offset_m: float, cfg: VerifyConfig,
) -> float:
    """The share of a mask's pixels (``crop``, placed at row ``v0``, column ``u0``; 3 px inside its outline, where
    an edge pixel may see the bench past the object) whose raw return is lost or lies off the bench plane by more
    than ``bare_bench_tol_m``: what a vessel standing there leaves in the depth (see ``min_trace_share``)."""
    cv = _cv2()
    inner = cv.erode(crop.astype(np.uint8), np.ones((7, 7), np.uint8), borderType=cv.BORDER_CONSTANT,
                     borderValue=0) > 0
    if inner.sum() < 50:
        inner = crop
    iv, iu = np.nonzero(inner)
    if len(iv) == 0:
        return 1.0
    d_in = depth_m[iv + v0, iu + u0]
    rays = np.column_stack([(iu + u0 - intrinsics.cx) / intrinsics.fx, (iv + v0 - intrinsics.cy) / intrinsics.fy,
                            np.ones(len(iu))])
    bare = (d_in > 0) & (np.abs((rays @ up) * d_in + plane_offset_m) <= cfg.bare_bench_tol_m)
    return 1.0 - float(bare.mean())


def _facing(foot: np.ndarray, up: np.ndarray, plane_offset_m: float) -> np.ndarray:
    """Unit horizontal direction from the camera's foot on the bench to ``foot`` (away from the camera)."""
    w = foot + plane_offset_m * up
    w = w - (w @ up) * up
    n = float(np.linalg.norm(w))
    return w / n if n > 1e-6 else np.zeros(3)


def bench_around_foot(
    model: ObjectModel, depth_m: np.ndarray, intrinsics: CameraIntrinsics, plane_normal: np.ndarray,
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


def seen_through_bench(
    model: ObjectModel, mask: np.ndarray, depth_m: np.ndarray, intrinsics: CameraIntrinsics,
    plane_normal: np.ndarray, plane_offset_m: float, cfg: VerifyConfig, max_samples: int = 3000,
) -> tuple[int, float]:
    """``(n, share)``: valid returns in the mask whose rays meet the bench plane under the model (within its
    footprint, the ring ``bench_ring_m`` included), and the share of them lying beyond the plane by more than
    ``bench_tol_m``. Glass seen through ends on the bench it stands on; a detection of something past the
    bench's edge sees the floor there."""
    box = _box(mask)
    if box is None:
        return 0, 0.0
    vv, uu = np.nonzero(mask[box[0]:box[1], box[2]:box[3]] & (depth_m[box[0]:box[1], box[2]:box[3]] > 0))
    pr = _plane_rays(vv + box[0], uu + box[2], intrinsics, plane_normal, plane_offset_m, max_samples)
    vv, uu, hits, t = pr.vv, pr.uu, pr.hits, pr.t
    ground = pr.rays * np.where(hits, t, 0.0)[:, None]
    # distance from the model's axis segment (standing: the foot point; lying: the line along the bench)
    rel = ground - model.foot
    along = np.clip(rel @ model.axis, 0.0, model.height_m)
    dist = np.linalg.norm(rel - np.outer(along, model.axis), axis=1)
    under = hits & (dist <= model.max_radius_m + cfg.bench_ring_m)
    n = int(under.sum())
    if n == 0:
        return 0, 0.0
    beyond = depth_m[vv[under], uu[under]] > t[under] + cfg.bench_tol_m
    return n, float(beyond.mean())


def check_model(
    model: ObjectModel | NoModel | None,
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
            t = model.depth_along(rays)
            hit = np.isfinite(t)
            if hit.sum() >= cfg.min_returns:
                front = float((depth_m[vv[hit], uu[hit]] < t[hit] - cfg.front_m).mean())
                if front > cfg.max_front_share:
                    return "not_on_bench", (f"{100 * front:.0f}% of the returns in the mask lie more than "
                                            f"{cfg.front_m * 1e3:.0f} mm in front of a vessel standing on the bench")
        if plane is not None:
            n_under, below = seen_through_bench(model, mask, depth_m, intrinsics, plane[0], plane[1], cfg)
            if n_under >= cfg.min_returns:
                # seen through the object itself, the bench under it is the better witness: neighbours the
                # detector does not report (opaque things, missed vessels) hide the ring around its foot
                if below > cfg.max_below_share:
                    return "not_on_bench", (f"{100 * below:.0f}% of {n_under} returns that should end on the bench "
                                            "under it lie beyond the bench plane: there is no bench under it")
                return None
            n, share = bench_around_foot(model, depth_m, intrinsics, plane[0], plane[1], occupied, cfg)
            if n >= cfg.min_bench_samples and share < cfg.min_bench_share:
                return "not_on_bench", (f"around its foot only {100 * share:.0f}% of {n} returns lie on the bench "
                                        f"plane (need {100 * cfg.min_bench_share:.0f}%): it stands beyond the bench")
    return None


def same_object(a: ObjectModel, b: ObjectModel, cfg: VerifyConfig) -> bool:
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
