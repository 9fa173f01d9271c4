"""Fitting a standing solid of revolution from one view: mask + support plane + camera (+ agreeing depth returns).

Why this works on glass
-----------------------
A vessel standing on a bench is a union of horizontal disks ``D(h)`` of radius ``r(h)`` centred on
its axis, and the bench plane is what the sensor sees best (1–2 mm off glass). With the plane and
the camera known, the silhouette alone fixes the object in metres:

* **Carving (the visual hull of one view).** A ray through a pixel *outside* the mask misses every
  disk, so at each height ``h`` the radius is below the distance from the axis of every outside ray
  where it crosses the plane at height ``h``. The crossings of a ray with the horizontal planes do not
  depend on where the vessel stands, so they are computed once; for a candidate foot position ``f``
  (2-D, on the plane) the profile is ``r(h) = min over outside rays |x_h(ray) − f|`` — the largest solid
  of revolution whose image stays inside the mask. Only the mask's boundary is needed (the midpoints
  between an inside and an outside pixel, where a rendered mask's true edge lies on average), and
  boundary next to another object's mask or the image border does not carve (the object may continue
  behind it) — unless that object stands behind this one: a group of other masks whose lowest row lies above the
  mask's lowest row has its foot farther along the bench and cannot hide it.
* **Where it stands.** The foot is found by maximising how much of the mask the carved model covers
  (minus what it covers outside), starting from the foot circle behind the mask's nearest bench
  crossing. Sideways this is sharp (the two contours balance); along the line of sight it is weaker.
* **Depth returns as evidence, not foundation.** Scaling the model about the camera centre keeps its
  silhouette; the returns that agree with the model within ``agree_m`` choose the scale. Returns on
  glass lie mostly *behind* the surface (the sensor sees through), so the scale is a low percentile of
  ``raw / model`` depth — the front of the agreeing set — and is bounded (the bench already fixes it to a
  few millimetres).
* **A hidden foot.** Where the mask's bottom edge lies against a nearer object (or the image border), the bench
  no longer fixes the distance: the foot comes from the lowest *visible* outline, whose rays meet the bench too far
  back, and the model comes out too far and too big. Returns on glass lie on or behind the surface, never in front
  of it, so such a model is brought toward the camera (scaled about it) until few returns lie in front of it — no
  nearer than its extension down to the bench stays hidden behind the occluder — and continued down to the bench.

References: the silhouette of a surface of revolution fixes its profile up to the pose (Wong,
Mendonça & Cipolla 2004; Colombo, Del Bimbo & Pernici 2005); here the support plane supplies the pose.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property
from typing import Literal, Protocol, TypeVar

import numpy as np
from scipy import ndimage

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.shape.model import NoModel, ObjectModel, Quality, RevolutionModel, orthonormal_pair

_M = TypeVar("_M", bound=ObjectModel)

__all__ = ["PlaneLike", "ShapeConfig", "Silhouette", "bridge_dips", "fit_object_model", "fit_standing_revolution",
           "prepare_silhouette", "scale_from_returns"]


class PlaneLike(Protocol):
    """A support plane ``height(p) = normal · p + offset_m`` in the camera frame (``TablePlane`` is one)."""

    @property
    def normal(self) -> np.ndarray: ...

    @property
    def offset_m(self) -> float: ...

    @property
    def frame(self) -> str: ...


@dataclass
class ShapeConfig:
    """One-view object model settings."""

    enabled: bool = True
    """Fit models at all (off: the pipeline uses the per-pixel depth only)."""
    try_lying: bool = True
    """Fit a lying model too (unless the standing one already explains the mask well) and keep the better one."""
    lying_iou_margin: float = 0.05
    """A lying model wins only with a silhouette IoU higher than the standing one's by this (vessels on a bench
    mostly stand)."""
    lying_sight_deg: float = 5.0
    """A lying model whose axis points within this of the line of sight (seen end-on, from the camera's side) is
    not taken: its silhouette is one a standing vessel makes too (one view cannot tell them apart), and vessels on a
    bench mostly stand. Measured on synthetic clutter (heldout_c, true masks): 10 of the 15 upright vessels the fit
    took for lying ones were lying along the line of sight (0-3°), their model depth 86-240 mm behind the glass;
    the 12 truly lying vessels it fitted lying lay 8-71° off it. 0: off."""
    height_step_m: float = 0.002
    """Spacing of the profile samples along the axis."""
    max_height_m: float = 0.45
    """Tallest vessel considered (the tallest catalogue cylinder is 0.36 m)."""
    min_height_m: float = 0.015
    """Shorter models are rejected (``too_small``)."""
    min_radius_m: float = 0.003
    """The profile ends where the carved radius drops below this (the top of the vessel)."""
    max_radius_m: float = 0.15
    """Radii above this are implausible for lab glassware (``implausible_size``)."""
    foot_band_m: float = 0.02
    """The foot circle's radius is the carved radius in this band above the bench."""
    min_mask_px: int = 100
    """Masks with fewer pixels get no model (``too_small``)."""
    occluder_px: int = 3
    """Mask boundary within this many pixels of another object's mask or the image border does not carve."""
    coverage_samples: int = 3000
    """Mask pixels (and as many around it) sampled to score a foot position."""
    search_step_m: float = 0.008
    """First step of the foot search (halved down to ``search_min_step_m``)."""
    search_min_step_m: float = 0.0005
    """Final resolution of the foot search."""
    use_depth: bool = True
    """Let agreeing depth returns set the scale along the line of sight."""
    agree_m: float = 0.010
    """A return within this of the model's depth agrees with it."""
    front_percentile: float = 20.0
    """Scale = this percentile of raw/model depth over the agreeing returns (the front of the set: returns on
    glass lie behind the surface)."""
    min_agree: int = 30
    """Fewer agreeing returns leave the scale at 1 (plane and silhouette only)."""
    bridge_m: float = 0.05
    """Dips and gaps in the carved profile shorter than this (along the axis) are bridged: a solid of revolution
    has no such waist, but a network's mask does where it misses a band of glass or bites into one side, and one
    bad row would otherwise cut the model's top off there. Longer narrowings (a flask's neck) stay. 0: off."""
    max_scale_change: float = 0.04
    """The returns may move the model by at most this fraction of its distance (±24 mm at 0.6 m)."""
    good_iou: float = 0.85
    """Model silhouette vs mask IoU at or above which the fit is ``good``."""
    fair_iou: float = 0.70
    """... ``fair`` at or above this, ``poor`` below."""
    min_iou: float = 0.50
    """Below this there is no model (``poor_fit``)."""
    fallback: Literal["box", "off"] = "box"
    """When no solid of revolution explains the mask to ``box_below_iou``, fit an upright box too
    (:func:`transgrasp.shape.box.fit_standing_box`: a square media bottle, a box) and keep it when it explains the
    mask to ``good_iou`` and by ``box_iou_margin`` better. ``off``: solids of revolution only."""
    box_below_iou: float = 0.97
    """The box is tried only below this solid-of-revolution IoU. A solid of revolution explains a rendered square
    bottle's silhouette to 0.86-0.95 (the box: 0.99+), a rendered cylinder to 0.96-0.99."""
    box_min_iou: float = 0.95
    """... and must itself explain the mask to at least this: a box explains a rendered square bottle to 0.99+, but
    a ragged network mask of a cylindrical container only to 0.88-0.91 — where it still beat the solid of
    revolution by 0.03-0.08 on 4 of the 26 Tracebot frames and moved the grasp 6-10 mm off the axis; labware is
    mostly round, so an uncertain box is not preferred."""
    box_iou_margin: float = 0.03
    """The box must beat the solid of revolution's IoU by this (a box explains a cylinder seen from low to 0.98,
    a solid of revolution the same cylinder to 0.99)."""
    rim_iou_tol: float = 0.005
    """A standing model's top is cut at the lowest height where a flat top explains the mask within this IoU of
    the carved hull (the hull's cone above a rim projects inside the rim)."""
    rim_max_blocked: float = 0.2
    """... but not where more than this share of the mask's upper outline (its top quarter along the axis in the image)
    lies next to a blocked pixel (a nearer object, the image border): that top is theirs, not the vessel's rim."""
    hidden_foot_free_percentile: float = 5.0
    """A standing model whose foot is hidden (its front on the bench falls behind another object's mask or past the
    image border) is not fixed along the line of sight by the bench: its foot comes from the lowest *visible*
    outline, whose rays meet the bench too far back, so the model comes out too far and too big. Depth returns on
    glass lie on or behind its surface, never in front: such a model is brought toward the camera (scaled about it,
    which keeps its silhouette, and extended down to the bench behind the occluder) until no more than this
    percentage of the returns on it lie in front of it by more than ``agree_m``. Measured on synthetic clutter
    (heldout_c, 15 samples, true masks, raw depth): of the 4 hidden-foot vessels it moved, 17-114 mm too far with
    39-88% of their returns in front, every foot came within 3 mm of the truth. 0: off."""
    hidden_foot_min_scale: float = 0.5
    """... by at most this factor of its distance (the nearest the silhouette alone allows is the occluder's top).
    A hidden-foot model the returns cannot place — too few of them on it (or no depth), or returns in front of it
    that it cannot come near enough to explain — is marked ``poor`` whatever its IoU: its distance is unchecked."""
    behind_free: bool = True
    """Other masks that stand behind the vessel (their connected group's lowest row above its own, where the bench's
    up points up the image) do not block its outline: the outline next to them is its own and carves. Right for
    distinct objects (the caller's masks); the consistency stage turns it off for the detector's masks, where a
    touching detection above may be a piece of the same vessel (on held-out synthetic clutter it cost the stage 3
    of 74 vessels and added 4 fragments)."""


def _boundary_midpoints(inside: np.ndarray, blocked: np.ndarray) -> np.ndarray:
    """(M, 2) ``(u, v)`` crop coordinates halfway between each inside pixel and its outside 4-neighbour
    (pairs whose outside pixel is ``blocked`` are left out)."""
    pts = []
    for axis in (0, 1):
        a = inside[:-1, :] if axis == 0 else inside[:, :-1]
        b = inside[1:, :] if axis == 0 else inside[:, 1:]
        ba = blocked[1:, :] if axis == 0 else blocked[:, 1:]
        bb = blocked[:-1, :] if axis == 0 else blocked[:, :-1]
        for sel in (a & ~b & ~ba, ~a & b & ~bb):
            r, c = np.nonzero(sel)
            if axis == 0:
                pts.append(np.column_stack([c.astype(float), r + 0.5]))
            else:
                pts.append(np.column_stack([c + 0.5, r.astype(float)]))
    return np.concatenate(pts) if pts else np.zeros((0, 2))


class _Crossings:
    """Where pixel rays cross the horizontal planes ``h = heights`` above the support, in plane coordinates.

    Plane coordinates: ``E @ p`` for a point ``p`` (E = two unit vectors in the plane); the camera stands
    above the origin. Rays that never come down to a height (looking up) cross it at infinity.
    """

    def __init__(self, uv: np.ndarray, K: CameraIntrinsics, up: np.ndarray, cam_height_m: float,
                 E: np.ndarray, heights: np.ndarray):
        rays = np.column_stack([(uv[:, 0] - K.cx) / K.fx, (uv[:, 1] - K.cy) / K.fy, np.ones(len(uv))])
        alpha = rays @ up  # height change per metre of depth (< 0: the ray goes down)
        down = alpha < -1e-9
        inv = np.where(down, 1.0 / np.where(down, alpha, -1.0), 0.0)
        # heights lie below the camera, so a descending ray reaches each at t > 0
        t = (np.asarray(heights, np.float32)[None, :] - np.float32(cam_height_m)) * inv.astype(np.float32)[:, None]
        ed = (rays @ E.T).astype(np.float32)  # (R, 2)
        # two contiguous float32 planes: the distance tests below are the fit's inner loop
        self.xa = t * ed[:, :1]  # (R, K)
        self.xb = t * ed[:, 1:]
        self.xa[~down] = 1e3
        self.xb[~down] = 1e3
        self._t, self._down = t, down

    @property
    def t(self) -> np.ndarray:
        """(R, K) depth of each crossing along its ray (inf where the ray never comes down to that height)."""
        return np.where(self._down[:, None], self._t, np.inf)

    def dist2(self, f: np.ndarray) -> np.ndarray:
        """(R, K) squared horizontal distance of each crossing from the axis at plane point ``f``."""
        a = self.xa - np.float32(f[0])
        b = self.xb - np.float32(f[1])
        a *= a  # in place: the same float32 operations as a * a + b * b, two temporaries fewer
        b *= b
        a += b
        return a

    def dist(self, f: np.ndarray) -> np.ndarray:
        """(R, K) horizontal distance of each crossing from the axis at plane point ``f``."""
        return np.sqrt(self.dist2(f))


def _front_vertex(
    x: np.ndarray, x_min: np.ndarray, direction: np.ndarray, side: np.ndarray, r_guess: float
) -> np.ndarray:
    """The front of the foot circle from the outline's bench crossings near the nearest one.

    The nearest single crossing is biased toward the camera by up to half a pixel (a mask's edge lies anywhere
    between two pixel centres, and a minimum picks the extreme); a parabola fitted to the crossings of the
    front arc (along-sight position against sideways position) averages that quantisation out.
    """
    along = (x - x_min) @ direction
    lat = (x - x_min) @ side
    sel = (np.abs(lat) <= 0.6 * r_guess) & (along <= 0.25 * r_guess)
    if sel.sum() < 6:
        return x_min
    A = np.column_stack([np.ones(sel.sum()), lat[sel], lat[sel] ** 2])
    coef, *_ = np.linalg.lstsq(A, along[sel], rcond=None)
    a, b, c = coef
    if c <= 1e-9:
        return x_min
    s_v = float(np.clip(-b / (2 * c), -0.6 * r_guess, 0.6 * r_guess))
    return x_min + (a + b * s_v + c * s_v**2) * direction + s_v * side


def bridge_dips(r: np.ndarray, n: int, comparable: float = 0.5) -> np.ndarray:
    """The profile with its dips narrower than ``n`` samples filled: each sample is raised to the lower of the
    highest values within ``n`` samples below and above it, when those two are comparable (the lower at least
    ``comparable`` x the higher: a body and its cap, not a body and the few millimetres of an outline's noise
    above its top). A ramp (the heel, the shoulder, the top closing to zero) stays as it is, since one side of
    it is lower; a gap between two like parts is bridged."""
    r = np.asarray(r, dtype=np.float64)
    if n < 1 or len(r) < 3:
        return r
    n = min(n, len(r) - 1)
    # windowed maxima over a zero-padded copy: pad[i : i + n] holds r[i - n : i], pad[i + n + 1 : i + 2n + 1]
    # holds r[i + 1 : i + n + 1] (the zeros stand for samples past either end, as the running maxima start at 0)
    pad = np.concatenate([np.zeros(n), r, np.zeros(n)])
    win = ndimage.maximum_filter1d(pad, n, origin=-(n // 2))  # win[j] = max(pad[j : j + n])
    below = np.maximum(win[: len(r)], 0.0)
    above = np.maximum(win[n + 1 : n + 1 + len(r)], 0.0)
    lo, hi = np.minimum(below, above), np.maximum(below, above)
    return np.where(lo >= comparable * hi, np.maximum(r, lo), r)


def _sample_rows(n: int, k: int, rng_seed: int = 0) -> np.ndarray:
    if n <= k:
        return np.arange(n)
    return np.sort(np.random.default_rng(rng_seed).choice(n, size=k, replace=False))


@dataclass
class Silhouette:
    """A mask prepared for carving: its crop, the blocked zone, the outline midpoints and sampled pixels."""

    inside: np.ndarray
    blocked: np.ndarray
    x0: int
    y0: int
    x1: int
    y1: int
    ring_uv: np.ndarray
    in_uv: np.ndarray
    out_uv: np.ndarray
    up: np.ndarray
    cam_h: float
    E: np.ndarray
    notes: list[str]
    width_px: float
    occluders: np.ndarray | None = None
    """(H, W) bool, the other objects' masks in the whole image that may stand in front of this one (None: none)."""

    @cached_property
    def _zone(self) -> np.ndarray:
        """``inside | blocked``, formed once (the fits test a few hundred axis points against it per mask)."""
        return self.inside | self.blocked

    def centre_inside(self, p: np.ndarray, K: CameraIntrinsics) -> np.ndarray:
        """(N,) whether points ``p`` (N, 3) project into the mask, a blocked pixel or past the image border."""
        z = p[:, 2]
        ok = z > 1e-3
        u = np.rint(K.fx * p[:, 0] / np.where(ok, z, 1) + K.cx).astype(int) - self.x0
        v = np.rint(K.fy * p[:, 1] / np.where(ok, z, 1) + K.cy).astype(int) - self.y0
        ok &= (u >= 0) & (u < self.inside.shape[1]) & (v >= 0) & (v < self.inside.shape[0])
        res = np.zeros(len(p), bool)
        res[ok] = self._zone[v[ok], u[ok]]
        out = ~ok & (z > 1e-3)  # outside the crop: only the image border can hide the object
        uu, vv = u[out] + self.x0, v[out] + self.y0
        res[out] = (uu < 0) | (uu >= K.width) | (vv < 0) | (vv >= K.height)
        return res


def _nearer_occluders(
    occluders: np.ndarray, rows: np.ndarray, cols: np.ndarray, K: CameraIntrinsics, up: np.ndarray, cfg: ShapeConfig
) -> np.ndarray:
    """``occluders`` without the objects that stand behind the mask's: where the bench's up points up the image at
    the mask, a connected group of other masks whose lowest row lies above the mask's lowest row (by more than
    ``occluder_px``) stands farther along the bench — its foot is higher in the image — and cannot hide any of the
    vessel, so the outline next to it is the vessel's own and carves. (A group that touches a nearer object is kept
    whole: its lowest row is the nearer one's.)"""
    cu = ((cols[0] + cols[-1]) / 2 - K.cx) / K.fx
    cv = ((rows[0] + rows[-1]) / 2 - K.cy) / K.fy
    du, dv = up[0] - cu * up[2], up[1] - cv * up[2]  # image direction of the bench's up at the mask (scaled)
    if not (dv < 0 and abs(dv) > 2 * abs(du)) or not occluders.any():
        return occluders
    labels, n = ndimage.label(occluders)
    if n == 0:
        return occluders
    out = occluders
    for k, box in enumerate(ndimage.find_objects(labels), start=1):
        if box is not None and box[0].stop - 1 < rows[-1] - cfg.occluder_px:  # its lowest row is above the mask's
            if out is occluders:
                out = occluders.copy()
            out[box] &= labels[box] != k
    return out


def prepare_silhouette(
    mask: np.ndarray,
    intrinsics: CameraIntrinsics,
    plane: PlaneLike,
    depth_m: np.ndarray | None,
    occluders: np.ndarray | None,
    cfg: ShapeConfig,
) -> Silhouette | NoModel:
    """Check the inputs and prepare ``mask`` for carving (shared by the standing and the lying fits)."""
    H, W = intrinsics.height, intrinsics.width
    mask = np.asarray(mask)
    if mask.shape != (H, W) or mask.dtype != bool:
        raise InputError(f"mask must be a ({H}, {W}) bool array for these intrinsics, got {mask.shape} {mask.dtype}")
    if occluders is not None and np.asarray(occluders).shape != (H, W):
        raise InputError(f"occluders must be ({H}, {W}), got {np.asarray(occluders).shape}")
    if depth_m is not None and np.asarray(depth_m).shape != (H, W):
        raise InputError(f"depth_m must be ({H}, {W}), got {np.asarray(depth_m).shape}")
    if getattr(plane, "frame", "cam") != "cam":
        raise InputError(f"the support plane must be in the camera frame 'cam', got {plane.frame!r}")
    up = np.asarray(plane.normal, dtype=np.float64)
    up = up / np.linalg.norm(up)
    cam_h = float(plane.offset_m)
    if cam_h <= 0.02:
        return NoModel("the camera is not above the support plane (check the plane's orientation)", "no_plane")
    n_px = int(mask.sum())
    if n_px < cfg.min_mask_px:
        return NoModel(f"the mask has {n_px} pixels (need {cfg.min_mask_px}) — too small to model", "too_small")

    # ---- crop with a margin; the blocked zone: other objects and the image border
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if occluders is not None:
        occluders = _nearer_occluders(np.asarray(occluders, bool), rows, cols, intrinsics, up, cfg) \
            if cfg.behind_free else np.asarray(occluders, bool)
    m = cfg.occluder_px + 2
    y0, y1 = max(rows[0] - m, 0), min(rows[-1] + m + 1, H)
    x0, x1 = max(cols[0] - m, 0), min(cols[-1] + m + 1, W)
    inside = ndimage.binary_fill_holes(mask[y0:y1, x0:x1])
    blocked = np.zeros_like(inside)
    b = cfg.occluder_px
    if occluders is not None:
        occ = np.asarray(occluders, bool)[y0:y1, x0:x1] & ~inside
        blocked |= ndimage.binary_dilation(occ, iterations=b) if b > 0 else occ
    border = np.zeros_like(inside)
    border[:, : max(b - x0, 0)] = True
    border[:, max(W - b - x0, 0):] = True
    border[: max(b - y0, 0), :] = True
    border[max(H - b - y0, 0):, :] = True
    blocked |= border
    notes: list[str] = []
    if blocked[ndimage.binary_dilation(inside) & ~inside].mean() > 0.25:
        notes.append("more than a quarter of the outline touches another object or the image border")

    offset = np.array([x0, y0], dtype=np.float64)
    ring_uv = _boundary_midpoints(inside, blocked) + offset
    if len(ring_uv) < 8:
        return NoModel("the mask has no free outline to carve (occluded or cut by the border all round)", "no_model")
    E = orthonormal_pair(up)
    iv, iu = np.nonzero(inside)
    ov, ou = np.nonzero(~inside & ~blocked)
    in_uv = np.column_stack([iu, iv]).astype(float) + offset
    out_uv = np.column_stack([ou, ov]).astype(float) + offset

    return Silhouette(inside=inside, blocked=blocked, x0=x0, y0=y0, x1=x1, y1=y1, ring_uv=ring_uv, in_uv=in_uv,
                      out_uv=out_uv, up=up, cam_h=cam_h, E=E, notes=notes, width_px=float(np.ptp(iu)) + 1,
                      occluders=None if occluders is None else np.asarray(occluders, bool))


def fit_standing_revolution(
    mask: np.ndarray,
    intrinsics: CameraIntrinsics,
    plane: PlaneLike,
    *,
    depth_m: np.ndarray | None = None,
    occluders: np.ndarray | None = None,
    cfg: ShapeConfig | None = None,
) -> RevolutionModel | NoModel:
    """The standing solid of revolution that explains ``mask`` on ``plane`` (see the module docstring).

    Args:
        mask: (H, W) bool modal mask of one object.
        intrinsics: the image's intrinsics.
        plane: the support plane in the camera frame (normal up, toward the camera side).
        depth_m: optional (H, W) float32 raw depth (0 = missing) whose agreeing returns set the scale.
        occluders: optional (H, W) bool: pixels of other objects (the mask may continue behind them; those that
            stand behind it, told by their lowest row, are not taken as hiding it).
        cfg: settings.

    Returns:
        :class:`RevolutionModel` (camera frame), or :class:`NoModel` with the reason.
    """
    cfg = cfg or ShapeConfig()
    sil = prepare_silhouette(mask, intrinsics, plane, depth_m, occluders, cfg)
    if isinstance(sil, NoModel):
        return sil
    return _fit_standing(sil, intrinsics, depth_m, cfg)


def _fit_standing(
    sil: Silhouette, intrinsics: CameraIntrinsics, depth_m: np.ndarray | None, cfg: ShapeConfig
) -> RevolutionModel | NoModel:
    """:func:`fit_standing_revolution` on a prepared mask (whose ``notes`` it appends to)."""
    inside, blocked = sil.inside, sil.blocked
    ring_uv, in_uv, out_uv, up, cam_h, E, notes = (sil.ring_uv, sil.in_uv, sil.out_uv, sil.up, sil.cam_h, sil.E,
                                                    sil.notes)
    top_h = min(cfg.max_height_m, cam_h - 0.01)
    iv, iu = np.nonzero(inside)
    ov, _ = np.nonzero(~inside & ~blocked)

    def centre_inside(f: np.ndarray, hs: np.ndarray) -> np.ndarray:
        """(K,) whether the axis point at each height projects into the mask (or a blocked pixel)."""
        return sil.centre_inside((-cam_h * up + E.T @ f)[None, :] + hs[:, None] * up[None, :], intrinsics)

    class _Stage:
        """Crossings of the outline and of sampled pixels at one height spacing (coarse search, fine profile)."""

        def __init__(self, step_m: float, top_m: float, n_ring: int, n_samples: int):
            self.heights = np.arange(0.0, top_m, step_m)
            assert cfg is not None
            self.bridge = round(cfg.bridge_m / step_m)
            self.ring = _Crossings(ring_uv[_sample_rows(len(ring_uv), n_ring, 0)], intrinsics, up, cam_h, E,
                                   self.heights)
            si = _sample_rows(len(in_uv), n_samples, 1)
            so = _sample_rows(len(out_uv), n_samples, 2)
            self.n_in, self.n_out = len(si), len(so)
            self.samp = _Crossings(np.concatenate([in_uv[si], out_uv[so]]), intrinsics, up, cam_h, E, self.heights)

        def carve(self, f: np.ndarray) -> np.ndarray:
            assert cfg is not None
            r = np.minimum(np.sqrt(self.ring.dist2(f).min(axis=0).astype(np.float64)), cfg.max_radius_m)
            # a disk whose centre is seen outside the mask is empty (the outline alone cannot tell: a disk
            # seen wholly outside the mask never crosses it)
            r = np.where(centre_inside(f, self.heights), r, 0.0)
            return bridge_dips(r, self.bridge)

        def covered(self, f: np.ndarray) -> np.ndarray:
            r = self.carve(f).astype(np.float32)
            return np.asarray((self.samp.dist2(f) <= (r * r)[None, :]).any(axis=1))

        def score(self, f: np.ndarray) -> float:
            c = self.covered(f)
            return float(c[: self.n_in].sum()) / max(self.n_in, 1) - float(c[self.n_in:].sum()) / max(self.n_in, 1)

    # ---- first guess: the foot circle behind the outline's nearest crossing of the bench
    probe = _Crossings(ring_uv, intrinsics, up, cam_h, E, np.zeros(1))
    x0_ring = np.column_stack([probe.xa[:, 0], probe.xb[:, 0]]).astype(np.float64)
    fin = np.isfinite(probe.t[:, 0])
    if not fin.any():
        return NoModel("no ray of the mask comes down to the support plane (the camera looks above it)", "no_plane")
    near = int(np.argmin(np.where(fin, np.hypot(x0_ring[:, 0], x0_ring[:, 1]), np.inf)))
    x_front = x0_ring[near]
    direction = x_front / max(np.linalg.norm(x_front), 1e-9)
    side = np.array([-direction[1], direction[0]])
    width_px = float(np.ptp(iu)) + 1
    r_guess = 0.5 * width_px * float(probe.t[near, 0]) / intrinsics.fx
    x_front = _front_vertex(x0_ring[fin], x_front, direction, side, r_guess)

    def foot_at(r_foot: float, s_side: float) -> np.ndarray:
        return x_front + r_foot * direction + s_side * side

    # the height range from a coarse carve at the first guess
    coarse = _Stage(3 * cfg.height_step_m, top_h, 400, 10)
    r_c = coarse.carve(foot_at(r_guess, 0.0))
    tall = np.flatnonzero(r_c >= cfg.min_radius_m)
    top_fine = min(top_h, (float(coarse.heights[tall[-1]]) if tall.size else 0.0) + 6 * cfg.height_step_m)
    stage = _Stage(cfg.height_step_m, max(top_fine, 4 * cfg.height_step_m), min(len(ring_uv), 600),
                   cfg.coverage_samples // 3)
    low_band = (stage.heights > 0) & (stage.heights <= cfg.foot_band_m)

    def best_side(r_foot: float, s0: float, half: float) -> float:
        """Sideways position maximising coverage (golden-section search on a bracket, then the best sample)."""
        lo, hi = s0 - half, s0 + half
        g = (np.sqrt(5) - 1) / 2
        a_, b_ = hi - g * (hi - lo), lo + g * (hi - lo)
        fa, fb = stage.score(foot_at(r_foot, a_)), stage.score(foot_at(r_foot, b_))
        while hi - lo > cfg.search_min_step_m:
            if fa >= fb:
                hi, b_, fb = b_, a_, fa
                a_ = hi - g * (hi - lo)
                fa = stage.score(foot_at(r_foot, a_))
            else:
                lo, a_, fa = a_, b_, fb
                b_ = lo + g * (hi - lo)
                fb = stage.score(foot_at(r_foot, b_))
        return (lo + hi) / 2

    def foot_gap(r_foot: float, s_side: float) -> float:
        """Carved radius just above the bench minus the assumed foot radius: 0 where the foot circle fits."""
        r = stage.carve(foot_at(r_foot, s_side))
        return float(r[low_band].max()) - r_foot if low_band.any() else 0.0

    r_foot, s_side = r_guess, 0.0
    for it in range(3):
        # the first search brackets the whole width; later ones refine around it (the foot moved only a little)
        s_side = best_side(r_foot, s_side, max(r_foot, 0.01) if it == 0 else 0.004)
        # secant steps on the foot-circle condition along the line of sight
        r_a, g_a = r_foot, foot_gap(r_foot, s_side)
        r_b = r_a + g_a if abs(g_a) > 1e-6 else r_a + 1e-3
        g_b = foot_gap(r_b, s_side)
        for _ in range(8):
            if abs(g_b - g_a) < 1e-9 or abs(g_b) < 2e-4:
                break
            r_a, g_a, r_b = r_b, g_b, r_b - g_b * (r_b - r_a) / (g_b - g_a)
            r_b = float(np.clip(r_b, cfg.min_radius_m, cfg.max_radius_m))
            g_b = foot_gap(r_b, s_side)
        r_foot = r_b
    f = foot_at(r_foot, s_side)
    if len(ring_uv) > 600:  # the final profile from the whole outline (the search used a subset of it)
        stage.ring = _Crossings(ring_uv, intrinsics, up, cam_h, E, stage.heights)
    carve = stage.carve
    heights = stage.heights
    is_in = np.arange(stage.n_in + stage.n_out) < stage.n_in

    # ---- the profile at the foot found, trimmed at the top, lightly smoothed
    r_carved = carve(f)
    r = ndimage.median_filter(r_carved, size=3, mode="nearest")
    low = np.flatnonzero(r < cfg.min_radius_m)
    low = low[low > 0]
    end = int(low[0]) if low.size else len(r)
    if end < 2:
        return NoModel("the carved profile is empty (the mask does not look like a vessel standing on the bench)",
                       "not_on_plane")
    heights_k, radii_k = heights[:end].copy(), r[:end].copy()
    d2 = stage.samp.dist2(f)  # (samples, heights), for the rim's cut and the silhouette IoU below alike
    rim = _rim_index(r[:end], d2[:, :end], is_in, len(iv), len(ov), cfg)
    foot = -cam_h * up + E.T @ f
    if rim is not None and _top_blocked(sil, intrinsics, foot) > cfg.rim_max_blocked:
        rim = None  # the top is behind another object or past the border: the mask's top is not the rim's
    if rim is not None:
        heights_k, radii_k = heights_k[: rim + 1], radii_k[: rim + 1]
        notes.append(f"flat top at {heights_k[-1] * 1e3:.0f} mm: the hull above it projects inside its rim")
    elif end < len(r):  # close the top where the radius ran out
        heights_k = np.append(heights_k, heights[end])
        radii_k = np.append(radii_k, 0.0)
    model = RevolutionModel(axis=up, foot=foot, heights_m=heights_k, radii_m=radii_k, pose="standing")
    if model.height_m < cfg.min_height_m:
        return NoModel(f"the model is {model.height_m * 1e3:.0f} mm tall (need {cfg.min_height_m * 1e3:.0f} mm)",
                       "too_small")
    if model.body_radius_m >= cfg.max_radius_m * 0.999:
        return NoModel(f"the model's radius reaches {cfg.max_radius_m * 1e3:.0f} mm — not a lab vessel",
                       "implausible_size")
    c = np.asarray((d2 <= (r_carved.astype(np.float32) ** 2)[None, :]).any(axis=1))  # stage.covered(f), once cast
    inter = float(c[is_in].sum()) / max(stage.n_in, 1) * len(iv)
    outside_cov = float(c[~is_in].sum()) / max(stage.n_out, 1) * len(ov)
    iou = inter / (len(iv) + outside_cov)

    # ---- a hidden foot does not fix the distance: the returns in front of the model bound it (see ShapeConfig)
    hidden = _foot_hidden(model, sil, intrinsics, cfg)
    unplaced = False
    if hidden:
        model, hidden_note, unplaced = _bring_forward(model, sil, depth_m, intrinsics, cfg)
        notes.append(hidden_note)
    # ---- the scale along the line of sight from the returns that agree with the model, then the top
    model, n_agree, residual, returns = scale_from_returns(model, sil, depth_m, intrinsics, cfg)
    if returns is not None:
        model, top_note = _choose_top(model, returns[0], returns[1], cfg, returns[2], at_rim=rim is not None)
        if top_note:
            notes.append(top_note)
    if hidden:
        model = _extend_to_bench(model, sil)
    quality: Quality = "good" if iou >= cfg.good_iou else ("fair" if iou >= cfg.fair_iou else "poor")
    if unplaced:  # its distance is neither fixed by the bench nor checked by the returns (ShapeConfig)
        quality = "poor"
    model = replace(model, iou=float(iou), n_agree=n_agree, residual_m=residual, quality=quality, placed=not unplaced,
                    notes=tuple(notes))
    if iou < cfg.min_iou:
        return NoModel(f"a standing solid of revolution explains only {100 * iou:.0f}% of the mask "
                       f"(need {100 * cfg.min_iou:.0f}%)", "poor_fit")
    return model


def _top_blocked(sil: Silhouette, K: CameraIntrinsics, foot: np.ndarray) -> float:
    """Share of the mask's upper outline (its top quarter along the axis as the image shows it) next to a blocked
    pixel (another object, the border zone): where it is high, the mask's top is that object's edge (or the
    frame's), not the vessel's rim."""
    inside = sil.inside
    edge = inside & ~ndimage.binary_erosion(inside)
    ev, eu = np.nonzero(edge)
    if len(ev) == 0:
        return 1.0
    ends = np.stack([foot, foot + 0.1 * sil.up])
    if (ends[:, 2] <= 1e-3).any():
        return 1.0
    uv = _project(ends, K)
    d = uv[1] - uv[0]
    n = float(np.linalg.norm(d))
    if n < 1e-9:  # the axis points at the camera: no image "up"
        return 0.0
    s_up = (eu * d[0] + ev * d[1]) / n
    top = s_up >= s_up.max() - 0.25 * (s_up.max() - s_up.min())
    near = ndimage.binary_dilation(sil.blocked, iterations=1)
    return float(near[ev[top], eu[top]].mean())


def _rim_index(
    r: np.ndarray, d2: np.ndarray, is_in: np.ndarray, n_in_px: int, n_out_px: int, cfg: ShapeConfig
) -> int | None:
    """The lowest profile index at which a flat top explains the mask as well as the carved hull, or None.

    Seen from above, the carve of a vessel's outline rises past its rim as a cone (the visual hull: every ray
    over the rim passes through it), and that cone projects inside the rim's own ellipse: cutting it off leaves
    the silhouette as it was. Lab glassware ends in a rim (open, or a flat cap), not in such a cone. ``d2`` is
    (samples, heights) squared distances of the sample pixels' crossings from the axis, ``is_in`` which samples
    lie in the mask; the hull cut at index k covers the samples some disk up to k covers.
    """
    if len(r) < 6:
        return None
    cov = d2 <= (r.astype(np.float32) ** 2)[None, :]
    hit = cov.any(axis=1)
    first = np.where(hit, cov.argmax(axis=1), len(r))
    n_in, n_out = int(is_in.sum()), int((~is_in).sum())
    # samples covered by the hull cut at each k: those whose first covering disk is at or below k
    inter = np.cumsum(np.bincount(first[is_in], minlength=len(r) + 1)[: len(r)]) / max(n_in, 1) * n_in_px
    out = np.cumsum(np.bincount(first[~is_in], minlength=len(r) + 1)[: len(r)]) / max(n_out, 1) * n_out_px
    iou = inter / (n_in_px + out)
    ok = np.flatnonzero(iou[2:] >= iou[-1] - cfg.rim_iou_tol) + 2
    k = int(ok[0]) if ok.size else len(r) - 1
    return k if k < len(r) - 2 else None


def _project(p: np.ndarray, K: CameraIntrinsics) -> np.ndarray:
    """(N, 2) pixel coordinates ``(u, v)`` of camera-frame points ``p`` (N, 3) in front of the camera."""
    z = np.maximum(p[:, 2], 1e-6)
    return np.column_stack([K.fx * p[:, 0] / z + K.cx, K.fy * p[:, 1] / z + K.cy])


def _hidden_px(sil: Silhouette, uv: np.ndarray, K: CameraIntrinsics, cfg: ShapeConfig,
               mask_too: bool = False) -> np.ndarray:
    """(N,) whether pixels ``uv`` (N, 2) lie behind another object (within ``occluder_px`` of its mask, in the
    whole image), past the image border, or (``mask_too``) in the mask."""
    u, v = np.rint(uv[:, 0]).astype(int), np.rint(uv[:, 1]).astype(int)
    res = (u < 0) | (u >= K.width) | (v < 0) | (v >= K.height)
    cu, cv = u - sil.x0, v - sil.y0
    in_crop = ~res & (cu >= 0) & (cu < sil.blocked.shape[1]) & (cv >= 0) & (cv < sil.blocked.shape[0])
    zone = sil._zone if mask_too else sil.blocked
    res[in_crop] = zone[cv[in_crop], cu[in_crop]]
    rest = np.flatnonzero(~res & ~in_crop)
    if rest.size and sil.occluders is not None:  # past the crop: the other masks, grown by occluder_px
        b = cfg.occluder_px
        du, dv = np.meshgrid(np.arange(-b, b + 1), np.arange(-b, b + 1))
        uu = np.clip(u[rest, None] + du.ravel()[None, :], 0, K.width - 1)
        vv = np.clip(v[rest, None] + dv.ravel()[None, :], 0, K.height - 1)
        res[rest] = sil.occluders[vv, uu].any(axis=1)
    return res


def _foot_arc(model: RevolutionModel, up: np.ndarray, radius_m: float, n: int = 9) -> np.ndarray | None:
    """(n, 3) points on the front of the circle of ``radius_m`` about the foot (within 60° of the camera's side),
    or None when the camera stands over the foot."""
    foot = model.foot
    toward = -(foot - (foot @ up) * up)
    if np.linalg.norm(toward) < 1e-6:
        return None
    toward /= np.linalg.norm(toward)
    side = np.cross(up, toward)
    th = np.radians(np.linspace(-60.0, 60.0, n))
    return foot + radius_m * (np.cos(th)[:, None] * toward + np.sin(th)[:, None] * side)


def _foot_hidden(model: RevolutionModel, sil: Silhouette, K: CameraIntrinsics, cfg: ShapeConfig) -> bool:
    """Whether the model's foot is not seen: most of the mask's bottom edge (the lowest pixel of each column) lies
    against another object or the image border, or just beyond the model's projected front arc on the bench (2 px
    out, away from the model) most pixels are another object's, past the border or still the mask's (the mask
    goes on below the model's foot)."""
    inside, blocked = sil.inside, sil.blocked
    cols = np.flatnonzero(inside.any(axis=0))
    if cols.size:
        low = inside.shape[0] - 1 - np.argmax(inside[::-1, cols], axis=0)  # the lowest mask pixel of each column
        below = np.zeros(cols.size, bool)
        for k in range(1, cfg.occluder_px + 2):
            rows = low + k
            ok = rows < inside.shape[0]
            below[ok] |= blocked[rows[ok], cols[ok]]
            below[~ok] |= sil.y0 + inside.shape[0] >= K.height  # the crop ends at the image border
        if below.mean() >= 0.5:
            return True
    band = model.heights_m <= cfg.foot_band_m
    r0 = float(model.radii_m[band].max()) if band.any() else float(model.radii_m[0])
    arc = _foot_arc(model, sil.up, r0)
    out = _foot_arc(model, sil.up, r0 + 0.01)
    if arc is None or out is None:
        return False
    uv, uv_out = _project(arc, K), _project(out, K)
    step = uv_out - uv
    step /= np.maximum(np.linalg.norm(step, axis=1, keepdims=True), 1e-9)
    return bool(_hidden_px(sil, uv + 2.0 * step, K, cfg, mask_too=True).mean() >= 0.5)


def _extend_to_bench(model: RevolutionModel, sil: Silhouette) -> RevolutionModel:
    """A standing model whose foot floats above the bench (scaled toward the camera) continued down to it with its
    bottom radius (the part hidden behind the occluder); unchanged otherwise."""
    lift = float(model.foot @ sil.up + sil.cam_h)  # the foot's height above the bench
    if lift <= 1e-4:
        return model
    return replace(model, foot=model.foot - lift * sil.up,
                   heights_m=np.concatenate([[0.0], model.heights_m + lift]),
                   radii_m=np.concatenate([[model.radii_m[0]], model.radii_m]))


def _nearest_hidden_scale(model: RevolutionModel, sil: Silhouette, K: CameraIntrinsics, cfg: ShapeConfig) -> float:
    """The smallest scale about the camera (down to ``hidden_foot_min_scale``, in 1% steps) at which the model's
    extension down to the bench still lies hidden (in the mask, behind another object or past the border)."""
    r0 = float(model.radii_m[0])
    th = np.radians(np.arange(0.0, 360.0, 15.0))
    E = orthonormal_pair(sil.up)
    ring = np.cos(th)[:, None] * E[0] + np.sin(th)[:, None] * E[1]
    best = 1.0
    for s in np.arange(0.99, cfg.hidden_foot_min_scale - 1e-9, -0.01):
        foot = s * model.foot
        lift = float(foot @ sil.up + sil.cam_h)
        hs = np.linspace(0.0, lift, 5)
        pts = (foot[None, None, :] - (lift - hs)[:, None, None] * sil.up[None, None, :]
               + s * r0 * ring[None, :, :]).reshape(-1, 3)
        if _hidden_px(sil, _project(pts, K), K, cfg, mask_too=True).mean() < 0.95:
            break
        best = float(s)
    return best


def _bring_forward(
    model: RevolutionModel, sil: Silhouette, depth_m: np.ndarray | None, K: CameraIntrinsics, cfg: ShapeConfig
) -> tuple[RevolutionModel, str, bool]:
    """A hidden-foot model scaled toward the camera until few returns lie in front of it (see
    ``ShapeConfig.hidden_foot_free_percentile``), the note saying so, and whether its distance stays unplaced: too
    few returns on it to check it, or returns in front of it that it cannot come near enough to explain."""
    base = "the foot is hidden (behind another object or past the image border)"
    if cfg.hidden_foot_free_percentile <= 0 or not cfg.use_depth or depth_m is None:
        return model, f"{base}: its distance rests on the lowest visible outline", True
    d = np.asarray(depth_m, dtype=np.float32)[sil.y0:sil.y1, sil.x0:sil.x1]
    # away from the outline: a pixel at an occluding edge may hold the occluder's depth
    core = ndimage.binary_erosion(sil.inside, iterations=2)
    vv, uu = np.nonzero(core & (d > 0) & np.isfinite(d))
    pick = _sample_rows(len(vv), 2000, 4)
    vv, uu = vv[pick], uu[pick]
    rays = np.column_stack([(uu + sil.x0 - K.cx) / K.fx, (vv + sil.y0 - K.cy) / K.fy, np.ones(len(uu))])
    t = model.depth_along(rays) if len(rays) else np.zeros(0)
    ok = np.isfinite(t)
    if ok.sum() < cfg.min_agree:
        return model, f"{base}: {int(ok.sum())} returns on it, too few to bound its distance", True
    raw = d[vv, uu].astype(np.float64)[ok]
    s_free = float(np.percentile((raw + cfg.agree_m) / t[ok], cfg.hidden_foot_free_percentile))
    if s_free >= 1.0:
        return model, f"{base}: the returns lie on or behind it", False
    s = max(s_free, _nearest_hidden_scale(model, sil, K, cfg), cfg.hidden_foot_min_scale)
    short = s - s_free > cfg.max_scale_change  # stopped short of where the returns ask it
    if s >= 1.0:
        return model, (f"{base}: the returns ask it {100 * (1 - s_free):.0f}% nearer, but nearer it would show below "
                       "the occluder"), short
    if short:
        return model.scaled_about_camera(s), (f"{base}: brought {100 * (1 - s):.0f}% nearer; the returns ask "
                                              f"{100 * (1 - s_free):.0f}%, but nearer it would show below the "
                                              "occluder"), True
    note = (f"{base}: brought {100 * (1 - s):.0f}% nearer, where no more than {cfg.hidden_foot_free_percentile:g}% "
            "of the returns lie in front of it")
    return model.scaled_about_camera(s), note, False


_Returns = tuple[np.ndarray, np.ndarray, "tuple[np.ndarray, ...] | None"]


def scale_from_returns(
    model: _M, sil: Silhouette, depth_m: np.ndarray | None, K: CameraIntrinsics, cfg: ShapeConfig
) -> tuple[_M, int, float, _Returns | None]:
    """Scale ``model`` about the camera by the front of the depth returns that agree with it.

    Returns ``(model, n_agree, residual_m, (raw (N,), rays (N, 3), hits) or None)``: the sampled returns for
    later hypothesis tests, and for a solid of revolution the returned model's
    :meth:`~transgrasp.shape.model.RevolutionModel.segment_hits` on their rays (else None): the cast that fixed
    the scale, scaled with the model, so the top hypotheses need no second one (a cast of 2000 rays is 4-18 ms,
    a tenth of a fit). One step, not iterated: the window around a moved model again holds returns in front
    of it, so iterating walks the model toward the camera.
    """
    if not cfg.use_depth or depth_m is None:
        return model, 0, float("nan"), None
    d = np.asarray(depth_m, dtype=np.float32)[sil.y0:sil.y1, sil.x0:sil.x1]
    vv, uu = np.nonzero(sil.inside & (d > 0) & np.isfinite(d))
    pick = _sample_rows(len(vv), 2000, 3)
    vv, uu = vv[pick], uu[pick]
    if len(vv) == 0:
        return model, 0, float("nan"), None
    raw = d[vv, uu].astype(np.float64)
    rays = np.column_stack([(uu + sil.x0 - K.cx) / K.fx, (vv + sil.y0 - K.cy) / K.fy, np.ones(len(uu))])
    if isinstance(model, RevolutionModel):  # the pieces' hits, kept for the top hypotheses (_choose_top)
        seg_t, t_bottom, t_top = model.segment_hits(rays)
        hits: tuple[np.ndarray, ...] | None = (seg_t, t_bottom, t_top)
        t_model = np.minimum(np.minimum(seg_t.min(axis=1), t_bottom), np.inf if model.open_top else t_top)
    else:
        hits = None
        t_model = model.depth_along(rays)
    ok = np.isfinite(t_model)
    agree = ok & (np.abs(raw - np.where(ok, t_model, 0)) <= cfg.agree_m)
    n_agree = int(agree.sum())
    residual = float("nan")
    if n_agree >= cfg.min_agree:
        s = float(np.percentile(raw[agree] / t_model[agree], cfg.front_percentile))
        scale = float(np.clip(s, 1 - cfg.max_scale_change, 1 + cfg.max_scale_change))
        if abs(s - 1) > cfg.max_scale_change:
            sil.notes.append(f"the agreeing returns asked for a {100 * (s - 1):+.1f}% scale; bounded to "
                             f"±{100 * cfg.max_scale_change:.0f}% (is the vessel standing on something?)")
        t_s = scale * t_model
        agree = np.isfinite(t_s) & (np.abs(raw - np.where(np.isfinite(t_s), t_s, 0)) <= cfg.agree_m)
        residual = float(np.median(np.abs(raw[agree] - t_s[agree]))) if agree.any() else float("nan")
        if scale != 1.0:
            model = model.scaled_about_camera(scale)  # type: ignore[assignment]
            # scaling about the camera scales every hit along its ray (to rounding: 1e-16 relative)
            hits = None if hits is None else tuple(scale * t for t in hits)
    return model, n_agree, residual, (raw, rays, hits)


def _choose_top(
    model: RevolutionModel, raw: np.ndarray, rays: np.ndarray, cfg: ShapeConfig,
    hits: tuple[np.ndarray, ...] | None = None,
    at_rim: bool = False,
) -> tuple[RevolutionModel, str | None]:
    """Closed or open top: which one the depth returns support.

    An open vessel shows its inside through the rim; a closed one (a cap, a lid, a glass upside down) its top.
    When the profile was already cut at its rim (``at_rim``, :func:`_rim_index`), the open vessel of that
    profile is the one alternative. Else (a top the flat-top cut could not place: the silhouette's top is
    occluded or cut by the border) the alternatives are the profile cut at heights near where its final
    descent starts, left open. Each is rendered on the sampled returns; the one with the most returns within
    ``agree_m`` wins, the closed solid keeping ties (it is the larger solid: the safe obstacle).
    """
    h, r = model.heights_m, model.radii_m
    if len(h) < 6 or r.max() <= 0:
        return model, None
    if at_rim:
        k0 = len(h) - 1
    else:
        # the top's final descent: the last height where the radius is still most of the body's
        body = model.body_radius_m
        high = np.flatnonzero(r >= 0.85 * body)
        if high.size == 0 or high[-1] >= len(h) - 2:
            return model, None  # no descent to explain (a straight cut-off top)
        k0 = int(high[-1])

    # one ray cast for every hypothesis (the one that fixed the scale, when given)
    seg_t, t_bottom, t_top = model.segment_hits(rays) if hits is None else hits

    def n_agree(t: np.ndarray) -> int:
        return int((np.isfinite(t) & (np.abs(raw - np.where(np.isfinite(t), t, 0)) <= cfg.agree_m)).sum())

    hull_n = n_agree(np.minimum(np.minimum(seg_t.min(axis=1), t_bottom), t_top))
    best, best_n = model, hull_n
    for k in ([k0] if at_rim else range(max(k0 - 2, 2), min(k0 + 4, len(h) - 1))):
        # open at height h[k]: the frusta below it and the bottom disk, no top disk
        n = n_agree(np.minimum(seg_t[:, :k].min(axis=1), t_bottom))
        if n > best_n:
            best = replace(model, heights_m=h[: k + 1].copy(), radii_m=r[: k + 1].copy(), open_top=True)
            best_n = n
    if best is model or best_n < max(cfg.min_agree, 1.1 * hull_n):
        return model, None
    return best, (f"open top at {best.height_m * 1e3:.0f} mm: {best_n} returns agree with the inside seen through "
                  f"the rim (closed hull: {hull_n})")


def fit_object_model(
    mask: np.ndarray,
    intrinsics: CameraIntrinsics,
    plane: PlaneLike,
    *,
    depth_m: np.ndarray | None = None,
    occluders: np.ndarray | None = None,
    cfg: ShapeConfig | None = None,
) -> ObjectModel | NoModel:
    """The best one-view model of ``mask``: standing or lying (``try_lying``), the one whose silhouette explains
    the mask better (lying by a margin). A tube lying with its axis toward the camera looks like a vessel standing
    there and is taken for one: a known limit of one view. When neither solid of revolution explains the mask to
    ``cfg.box_below_iou``, an upright box is tried (``cfg.fallback``) and kept if it explains the mask to
    ``good_iou`` and ``box_min_iou``, and by ``box_iou_margin`` better than the solid of revolution (or there is
    none)."""
    cfg = cfg or ShapeConfig()
    # the mask is prepared once for every model tried (each gets its own copy of the notes)
    sil = prepare_silhouette(mask, intrinsics, plane, depth_m, occluders, cfg)
    if isinstance(sil, NoModel):
        return sil if not cfg.try_lying else NoModel(f"standing: {sil.reason}; lying: {sil.reason}", sil.code)
    best = _fit_revolution(sil, intrinsics, depth_m, cfg)
    if cfg.fallback == "off" or (isinstance(best, RevolutionModel) and best.iou >= cfg.box_below_iou):
        return best
    if isinstance(best, NoModel) and best.code in ("too_small", "no_plane"):
        return best  # nothing a box would change
    from transgrasp.shape.box import _fit_box

    target = max(cfg.good_iou, cfg.box_min_iou,
                 best.iou + cfg.box_iou_margin if isinstance(best, RevolutionModel) else 0.0)
    box = _fit_box(_fresh(sil), intrinsics, depth_m, cfg, target)
    if isinstance(box, NoModel) or box.iou < max(cfg.good_iou, cfg.box_min_iou):
        return best
    if isinstance(best, RevolutionModel) and box.iou < best.iou + cfg.box_iou_margin:
        return best
    return box


def _sight_angle_deg(model: RevolutionModel, up: np.ndarray) -> float:
    """Angle (degrees, 0-90) between a lying model's axis and the line of sight to its centre, both along the bench
    (the camera is at the origin of the camera frame)."""
    sight = model.centre - (model.centre @ up) * up
    axis = model.axis - (model.axis @ up) * up
    n = float(np.linalg.norm(sight) * np.linalg.norm(axis))
    if n < 1e-12:  # seen from straight above, or an upright axis: no sight line along the bench to point along
        return 90.0
    return float(np.degrees(np.arccos(min(abs(float(sight @ axis)) / n, 1.0))))


def _fresh(sil: Silhouette) -> Silhouette:
    """``sil`` with its own copy of the notes (the fits append to them)."""
    return replace(sil, notes=list(sil.notes))


def _fit_revolution(
    sil: Silhouette, intrinsics: CameraIntrinsics, depth_m: np.ndarray | None, cfg: ShapeConfig
) -> RevolutionModel | NoModel:
    """The better of the standing and the lying solid of revolution (see :func:`fit_object_model`)."""
    from transgrasp.shape.lying import _fit_lying

    standing = _fit_standing(_fresh(sil), intrinsics, depth_m, cfg)
    if not cfg.try_lying or (
        isinstance(standing, RevolutionModel) and standing.iou >= cfg.good_iou + cfg.lying_iou_margin
    ):
        return standing  # a lying model would need an IoU beyond what is left: not worth fitting
    lying = _fit_lying(_fresh(sil), intrinsics, depth_m, cfg)
    if isinstance(lying, RevolutionModel) and _sight_angle_deg(lying, sil.up) < cfg.lying_sight_deg:
        lying = NoModel(f"the lying solid's axis points along the line of sight (within {cfg.lying_sight_deg:g}°): "
                        "one view cannot tell it from a standing vessel", "ambiguous_pose")
    if isinstance(lying, NoModel):
        if isinstance(standing, NoModel):
            return NoModel(f"standing: {standing.reason}; lying: {lying.reason}", standing.code)
        return standing
    if isinstance(standing, NoModel):
        return lying
    # vessels on a bench mostly stand: lying must explain the silhouette clearly better. (Counting agreeing returns
    # does not help here: on glass they are mostly seen through, and a low lying hypothesis meets whatever stands
    # behind — measured on synthetic clutter, it picked 2 upright vessels lying out of 20.)
    return lying if lying.iou > standing.iou + cfg.lying_iou_margin else standing
