"""Fitted one-view object models: their common interface (:class:`ObjectModel`) and a solid of revolution
standing (or lying) on the support plane (the upright box is :class:`transgrasp.shape.box.BoxModel`).

Convention
----------
Camera frame "cam" (OpenCV: x right, y down, z forward), metres. The model is the solid
``{foot + h·axis + ρ·u : 0 ≤ h ≤ H, u ⟂ axis, |u| = 1, 0 ≤ ρ ≤ r(h)}`` with ``r`` linear
between the profile samples ``(heights_m[k], radii_m[k])`` (a stack of conical frusta, closed
by the disks at both ends). ``axis`` is the unit "up" direction (away from the bench),
``foot`` the axis point at ``h = 0`` (on the bench for a standing vessel).

Rendering casts the ray of every pixel centre ``(u, v)`` (integer coordinates), written as
``t · ((u − cx)/fx, (v − cy)/fy, 1)`` so that the ray parameter ``t`` *is* the planar depth z,
and intersects it with each frustum exactly (a quadratic in ``t``); the nearest hit gives the
depth and the analytic outward normal.

>>> import numpy as np
>>> from transgrasp.core.camera import CameraIntrinsics
>>> m = RevolutionModel(axis=np.array([0.0, -1.0, 0.0]), foot=np.array([0.0, 0.05, 0.5]),
...                     heights_m=np.array([0.0, 0.1]), radii_m=np.array([0.03, 0.03]))
>>> K = CameraIntrinsics(fx=500.0, fy=500.0, cx=50.0, cy=50.0, width=101, height=101)
>>> depth, _ = m.render(K)
>>> round(float(depth[50, 50]), 4)   # the front of a 30 mm cylinder whose axis is 0.5 m away
0.47
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.geometry.fitting import ObjectGeometry

__all__ = ["NoModel", "ObjectModel", "RevolutionModel", "orthonormal_pair", "pixel_rays"]

Quality = Literal["good", "fair", "poor"]


def pixel_rays(u: np.ndarray, v: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """(N, 3) rays with z = 1 through pixel centres ``(u, v)`` (so a ray's ``t`` is planar depth)."""
    u = np.asarray(u, dtype=np.float64).reshape(-1)
    v = np.asarray(v, dtype=np.float64).reshape(-1)
    return np.column_stack([(u - intrinsics.cx) / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy, np.ones(len(u))])


def orthonormal_pair(axis: np.ndarray) -> np.ndarray:
    """(2, 3) unit vectors orthogonal to ``axis`` and to each other (a right-handed ``e1, e2, axis``)."""
    a = np.asarray(axis, dtype=np.float64)
    helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    e1 = np.cross(helper, a)
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(a, e1)])


@dataclass(frozen=True)
class NoModel:
    """No object model could be fitted; ``reason`` says why (one line, names what is missing)."""

    reason: str
    code: str = "no_model"
    """Machine-readable reason: ``no_model``, ``no_plane``, ``not_on_plane``, ``poor_fit``, ``too_small``, ..."""

    def to_dict(self) -> dict[str, Any]:
        return {"model": None, "code": self.code, "reason": self.reason}


class ObjectModel(ABC):
    """What every one-view object model offers the pipeline, the consistency stage and the grasp path.

    A closed solid standing (or lying) on the support plane, in the camera frame: its ray cast (:meth:`intersect`,
    from which :meth:`render`, :meth:`observed` and :meth:`project_bbox` follow), its whole surface with outward
    normals, the object frame for the grasp refiner, its fit record, and the sizes the plausibility checks use
    (``height_m`` along ``axis`` from ``foot``; ``body_radius_m`` and ``max_radius_m`` across it).
    Implementations: :class:`RevolutionModel`, :class:`transgrasp.shape.box.BoxModel`.
    """

    axis: np.ndarray
    """(3,) unit "up" direction of the model (the bench normal for a standing one)."""
    foot: np.ndarray
    """(3,) metres: the axis point at height 0 (on the bench for a standing model)."""
    pose: Literal["standing", "lying"]
    frame: str
    iou: float
    """Silhouette of the model vs the mask it was fitted to."""
    scale: float
    """Factor the depth returns applied to the silhouette-and-plane model (about the camera centre)."""
    n_agree: int
    """Depth returns that agreed with the model and fixed ``scale``."""
    residual_m: float
    """Median |raw − model| depth over those returns (NaN without any)."""
    quality: Quality
    """``good`` / ``fair`` / ``poor`` (see :class:`transgrasp.shape.ShapeConfig`)."""
    placed: bool
    """False when nothing fixes the model's distance along the line of sight: its foot is hidden (so the bench does
    not place it) and too few returns lie on it to bound it (quality ``poor``). The pipeline writes no depth for
    such a model (the fallback fills its mask: its place may be off by decimetres) and offers no grasp on it
    (``PipelineConfig.refuse_unplaced``)."""
    notes: tuple[str, ...]
    """What the fit noticed."""

    def _set_pose(self, axis: np.ndarray, foot: np.ndarray) -> None:
        """Check ``axis`` and ``foot`` (finite 3-vectors, a non-zero axis) and store them, the axis made unit (for
        the frozen dataclasses' ``__post_init__``); errors name the model's class."""
        name = type(self).__name__
        a = np.asarray(axis, dtype=np.float64).reshape(-1)
        f = np.asarray(foot, dtype=np.float64).reshape(-1)
        if a.shape != (3,) or f.shape != (3,) or not (np.isfinite(a).all() and np.isfinite(f).all()):
            raise InputError(f"{name} axis and foot must be finite 3-vectors")
        if np.linalg.norm(a) < 1e-9:
            raise InputError(f"{name} axis must be non-zero")
        object.__setattr__(self, "axis", a / np.linalg.norm(a))
        object.__setattr__(self, "foot", f)

    @property
    @abstractmethod
    def height_m(self) -> float:
        """Extent along ``axis`` from ``foot``."""

    @property
    @abstractmethod
    def max_radius_m(self) -> float:
        """The largest distance of the solid from its axis."""

    @property
    @abstractmethod
    def body_radius_m(self) -> float:
        """The typical half-width across the axis (what the catalogue's radius range is checked against)."""

    @property
    @abstractmethod
    def centre(self) -> np.ndarray:
        """(3,) the axis point at mid-height."""

    @abstractmethod
    def volume_m3(self) -> float:
        """Volume of the solid."""

    @abstractmethod
    def volume_centroid(self) -> np.ndarray:
        """(3,) the centroid of the solid."""

    @abstractmethod
    def scaled_about_camera(self, s: float) -> ObjectModel:
        """The model scaled by ``s`` about the camera centre: same silhouette, every depth times ``s``."""

    @abstractmethod
    def to_geometry(self) -> ObjectGeometry:
        """The object frame the grasp refiner uses."""

    @abstractmethod
    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready record of the model and its fit."""

    @abstractmethod
    def surface(self, step_m: float = 0.002) -> tuple[np.ndarray, np.ndarray]:
        """``(points (N, 3), outward unit normals (N, 3))`` on the whole closed surface, about ``step_m`` apart."""

    @abstractmethod
    def intersect(self, rays: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest hit of rays ``t · rays[i]`` (z = 1, so ``t`` is planar depth): ``(t (N,), normals (N, 3))``,
        ``t = inf`` and NaN normals where a ray misses."""

    def depth_along(self, rays: np.ndarray) -> np.ndarray:
        """(N,) the ``t`` of :meth:`intersect` alone (no normals): ``inf`` where a ray misses."""
        return self.intersect(rays)[0]

    def observed(self, points: np.ndarray, tol_m: float = 0.003) -> np.ndarray:
        """(M,) bool: which surface points the camera sees (the ray to each meets the model there first).

        The seen side is what the data constrain — the silhouette at the contour, the agreeing returns on the
        front; the back is inferred (from the symmetry, or the box's assumed footprint).
        """
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        z = p[:, 2]
        ok = z > 1e-6
        rays = np.where(ok[:, None], p / np.where(ok, z, 1.0)[:, None], 0.0)
        rays[:, 2] = 1.0
        t = self.depth_along(rays)
        return ok & np.isfinite(t) & (np.abs(t - z) <= tol_m)

    def project_bbox(self, intrinsics: CameraIntrinsics, margin_px: int = 2) -> tuple[int, int, int, int] | None:
        """``(x0, y0, x1, y1)`` (exclusive ends) of the model's image, clipped to the image; None if not in view."""
        pts, _ = self.surface(step_m=max(self.max_radius_m / 4, 0.002))
        if np.any(pts[:, 2] <= 1e-3):
            x0, y0, x1, y1 = 0, 0, intrinsics.width, intrinsics.height
        else:
            u = intrinsics.fx * pts[:, 0] / pts[:, 2] + intrinsics.cx
            v = intrinsics.fy * pts[:, 1] / pts[:, 2] + intrinsics.cy
            x0 = max(int(np.floor(u.min())) - margin_px, 0)
            y0 = max(int(np.floor(v.min())) - margin_px, 0)
            x1 = min(int(np.ceil(u.max())) + margin_px + 1, intrinsics.width)
            y1 = min(int(np.ceil(v.max())) + margin_px + 1, intrinsics.height)
        if x1 <= x0 or y1 <= y0:
            return None
        return x0, y0, x1, y1

    def render(
        self, intrinsics: CameraIntrinsics, bbox: tuple[int, int, int, int] | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Depth (H, W) float32 metres (0 = not the model) and unit normals (H, W, 3) float32 (NaN off the model).

        Only the pixels of ``bbox`` (default: the model's projected box) are cast.
        """
        H, W = intrinsics.height, intrinsics.width
        depth = np.zeros((H, W), np.float32)
        normals = np.full((H, W, 3), np.nan, np.float32)
        box = bbox if bbox is not None else self.project_bbox(intrinsics)
        if box is None:
            return depth, normals
        x0, y0, x1, y1 = box
        v, u = np.mgrid[y0:y1, x0:x1]
        t, n = self.intersect(pixel_rays(u, v, intrinsics))
        hit = np.isfinite(t)
        d = np.where(hit, t, 0.0).reshape(y1 - y0, x1 - x0)
        depth[y0:y1, x0:x1] = d.astype(np.float32)
        normals[y0:y1, x0:x1] = n.reshape(y1 - y0, x1 - x0, 3).astype(np.float32)
        return depth, normals

    def render_depth(self, intrinsics: CameraIntrinsics, bbox: tuple[int, int, int, int] | None = None) -> np.ndarray:
        """The depth of :meth:`render` alone (no normals: the depth completion and the mask repair use none)."""
        depth = np.zeros((intrinsics.height, intrinsics.width), np.float32)
        box = bbox if bbox is not None else self.project_bbox(intrinsics)
        if box is None:
            return depth
        x0, y0, x1, y1 = box
        v, u = np.mgrid[y0:y1, x0:x1]
        t = self.depth_along(pixel_rays(u, v, intrinsics))
        depth[y0:y1, x0:x1] = np.where(np.isfinite(t), t, 0.0).reshape(y1 - y0, x1 - x0).astype(np.float32)
        return depth


@dataclass(frozen=True)
class RevolutionModel(ObjectModel):
    """A solid of revolution in the camera frame.

    Attributes:
        axis: (3,) unit symmetry axis, pointing up (away from the support).
        foot: (3,) metres: the axis point at ``h = 0``.
        heights_m: (K,) ascending heights along the axis, first 0.
        radii_m: (K,) non-negative radii at those heights (linear in between).
        pose: ``"standing"`` (axis along the bench normal) or ``"lying"``.
        open_top: no disk at the top: the inside shows through the rim (thin walls).
        frame: frame of every vector (``"cam"``).
        iou, scale, n_agree, residual_m, quality, notes: the fit record (see :class:`ObjectModel`; the notes e.g.
            that carving was disabled along an occluded side).
    """

    axis: np.ndarray
    foot: np.ndarray
    heights_m: np.ndarray
    radii_m: np.ndarray
    pose: Literal["standing", "lying"] = "standing"
    open_top: bool = False
    """An open vessel: no disk closes the top, so rays through the rim see the inside (wall and floor)."""
    frame: str = "cam"
    iou: float = float("nan")
    scale: float = 1.0
    n_agree: int = 0
    residual_m: float = float("nan")
    quality: Quality = "good"
    placed: bool = True
    notes: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        h = np.asarray(self.heights_m, dtype=np.float64).reshape(-1)
        r = np.asarray(self.radii_m, dtype=np.float64).reshape(-1)
        self._set_pose(self.axis, self.foot)
        if h.shape != r.shape or h.size < 2:
            raise InputError(f"RevolutionModel needs >= 2 profile samples of equal length, got {h.shape}, {r.shape}")
        if not (np.isfinite(h).all() and np.isfinite(r).all()) or np.any(np.diff(h) <= 0) or np.any(r < 0):
            raise InputError("RevolutionModel heights must increase and radii must be finite and >= 0")
        object.__setattr__(self, "heights_m", h)
        object.__setattr__(self, "radii_m", r)

    # ------------------------------------------------------------ summaries
    @property
    def height_m(self) -> float:
        return float(self.heights_m[-1] - self.heights_m[0])

    @property
    def max_radius_m(self) -> float:
        return float(self.radii_m.max())

    @property
    def body_radius_m(self) -> float:
        """The radius of the vessel's body: the median radius over the middle 60% of its height."""
        h = self.heights_m
        mid = (h >= h[0] + 0.2 * self.height_m) & (h <= h[0] + 0.8 * self.height_m)
        return float(np.median(self.radii_m[mid])) if mid.any() else self.max_radius_m

    @property
    def centre(self) -> np.ndarray:
        """(3,) the axis point at mid-height."""
        return self.foot + self.axis * (self.heights_m[0] + self.heights_m[-1]) / 2

    def radius_at(self, h_m: np.ndarray | float) -> np.ndarray:
        """Radius at heights ``h_m`` (0 outside the profile)."""
        h = np.asarray(h_m, dtype=np.float64)
        r = np.interp(h, self.heights_m, self.radii_m)
        return np.where((h < self.heights_m[0]) | (h > self.heights_m[-1]), 0.0, r)

    def volume_m3(self) -> float:
        """Volume of the frustum stack (exact for the piecewise-linear profile)."""
        h, r = self.heights_m, self.radii_m
        dh = np.diff(h)
        return float(np.sum(np.pi * dh / 3 * (r[:-1] ** 2 + r[:-1] * r[1:] + r[1:] ** 2)))

    def scaled_about_camera(self, s: float) -> RevolutionModel:
        """The model scaled by ``s`` about the camera centre: same silhouette, every depth times ``s``."""
        return replace(self, foot=self.foot * s, heights_m=self.heights_m * s, radii_m=self.radii_m * s,
                       scale=self.scale * s)

    def volume_centroid(self) -> np.ndarray:
        """(3,) the centroid of the solid (its centre of mass if it were uniform), on the axis.

        Below mid-height for a wide foot or a narrow neck; and, unlike the mid-height, hardly moved by the
        visual hull's cone over an unseen top (it holds little volume).
        """
        h, r = self.heights_m, self.radii_m
        dh = np.diff(h)
        a, b = r[:-1], r[1:]
        vol = np.pi * dh / 3 * (a * a + a * b + b * b)
        if vol.sum() <= 0:
            return self.centre
        # centroid height of each frustum above its base: dh (a² + 2ab + 3b²) / (4 (a² + ab + b²))
        zc = h[:-1] + dh * (a * a + 2 * a * b + 3 * b * b) / np.maximum(4 * (a * a + a * b + b * b), 1e-18)
        return self.foot + self.axis * float((vol * zc).sum() / vol.sum())

    def to_geometry(self) -> ObjectGeometry:
        """The object frame the grasp refiner uses: axis, centroid (mid-height on the axis, as
        :func:`transgrasp.geometry.fit_object_frame` defines it), body radius, height."""
        E = orthonormal_pair(self.axis)
        d = 2 * self.max_radius_m
        return ObjectGeometry(
            centroid=self.centre, axis=self.axis.copy(), radius=self.body_radius_m, height=self.height_m,
            extents=np.array([self.height_m, d, d]), frame=self.frame, axis_method="model",
            circle_rms_m=float("nan"), n_points=0, cross_axes=E,
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "model": "revolution",
            "pose": self.pose,
            "open_top": self.open_top,
            "frame": self.frame,
            "axis": self.axis.tolist(),
            "foot_m": self.foot.tolist(),
            "centre_m": self.centre.tolist(),
            "volume_centroid_m": self.volume_centroid().tolist(),
            "height_m": self.height_m,
            "body_radius_m": self.body_radius_m,
            "max_radius_m": self.max_radius_m,
            "volume_ml": self.volume_m3() * 1e6,
            "iou": self.iou,
            "scale": self.scale,
            "n_agree": self.n_agree,
            "residual_m": None if not np.isfinite(self.residual_m) else self.residual_m,
            "quality": self.quality,
            "placed": self.placed,
            "profile": {"heights_m": self.heights_m.round(5).tolist(), "radii_m": self.radii_m.round(5).tolist()},
            "notes": list(self.notes),
        }

    # ------------------------------------------------------------ geometry
    def surface(self, step_m: float = 0.002) -> tuple[np.ndarray, np.ndarray]:
        """Points on the whole closed surface (wall all around, both end disks) and their outward unit normals.

        Returns ``(points (N, 3), normals (N, 3))`` in ``frame``, about ``step_m`` apart.
        """
        if step_m <= 0:
            raise InputError(f"step_m must be positive, got {step_m}")
        E = orthonormal_pair(self.axis)
        h0, h1 = self.heights_m[0], self.heights_m[-1]
        hs = np.linspace(h0, h1, max(int(np.ceil((h1 - h0) / step_m)) + 1, 2))
        rs = np.interp(hs, self.heights_m, self.radii_m)
        slope = np.gradient(self.radii_m, self.heights_m)
        ss = np.interp(hs, self.heights_m, slope)
        pts, nrm = [], []
        for h, r, s in zip(hs, rs, ss):
            if r < 1e-4:
                continue
            n_t = max(int(np.ceil(2 * np.pi * r / step_m)), 8)
            th = 2 * np.pi * np.arange(n_t) / n_t
            u = np.cos(th)[:, None] * E[0] + np.sin(th)[:, None] * E[1]
            pts.append(self.foot + h * self.axis + r * u)
            n = u - s * self.axis
            nrm.append(n / np.linalg.norm(n, axis=1, keepdims=True))
        ends = ((h0, self.radii_m[0], -1.0),) if self.open_top else ((h0, self.radii_m[0], -1.0),
                                                                      (h1, self.radii_m[-1], 1.0))
        for h, r, sign in ends:
            if r < step_m:
                continue
            rings = np.arange(step_m, r, step_m)
            for rr in np.concatenate([[0.0], rings]):
                n_t = 1 if rr == 0 else max(int(np.ceil(2 * np.pi * rr / step_m)), 6)
                th = 2 * np.pi * np.arange(n_t) / n_t
                u = np.cos(th)[:, None] * E[0] + np.sin(th)[:, None] * E[1]
                pts.append(self.foot + h * self.axis + rr * u)
                nrm.append(np.tile(sign * self.axis, (n_t, 1)))
        return np.concatenate(pts), np.concatenate(nrm)

    def _ray_coeffs(self, rays: np.ndarray) -> tuple[Any, ...]:
        E = orthonormal_pair(self.axis)
        alpha = rays @ self.axis
        beta = -float(self.axis @ self.foot)
        g1, g2 = rays @ E[0], rays @ E[1]
        d1, d2 = -float(E[0] @ self.foot), -float(E[1] @ self.foot)
        return alpha, beta, g1, g2, d1, d2, E

    def _segment_band(
        self, alpha: np.ndarray, beta: float, g1: np.ndarray, g2: np.ndarray, d1: float, d2: float
    ) -> tuple[np.ndarray, int]:
        """``(k0 (N,), W)``: the frusta ``k0 .. k0 + W - 1`` hold every one a ray can meet — those over the heights
        where it passes within the largest radius (plus 10 µm) of the axis; all of them where it runs along it."""
        n_seg = len(self.heights_m) - 1
        r_max = float(self.radii_m.max()) + 1e-5
        a = g1**2 + g2**2  # distance² from the axis along the ray: a t² + b t + c
        b = 2 * (g1 * d1 + g2 * d2)
        c = d1**2 + d2**2 - r_max**2
        with np.errstate(invalid="ignore", divide="ignore"):
            disc = b * b - 4 * a * c
            sq = np.sqrt(np.maximum(disc, 0.0))
            t1, t2 = (-b - sq) / (2 * a), (-b + sq) / (2 * a)
            ha, hb = alpha * t1 + beta, alpha * t2 + beta
        lo = np.minimum(ha, hb) - 1e-5
        hi = np.maximum(ha, hb) + 1e-5
        along = ~(a > 1e-12) | ~np.isfinite(lo) | ~np.isfinite(hi)  # a ray (nearly) along the axis: every frustum
        first = np.clip(np.searchsorted(self.heights_m, lo, side="right") - 1, 0, n_seg - 1)
        last = np.clip(np.searchsorted(self.heights_m, hi, side="left") - 1, 0, n_seg - 1)
        first = np.where(along, 0, first)
        last = np.where(along, n_seg - 1, np.maximum(last, first))
        miss = (disc < 0) & ~along  # never within the largest radius: its band is empty (kept one wide)
        last = np.where(miss, first, last)
        return first, int((last - first).max()) + 1 if len(first) else 1

    def segment_hits(self, rays: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Where rays ``t · rays[i]`` (z = 1) first meet each frustum and each end disk.

        Returns ``(t_segments (N, K-1), t_bottom (N,), t_top (N,))``, ``inf`` where a ray misses that piece.
        """
        k0, kk, band, real, t_bottom, t_top, _ = self._band_hits(np.asarray(rays, dtype=np.float64).reshape(-1, 3))
        seg = np.full((len(k0), len(self.heights_m) - 1), np.inf)
        seg[np.nonzero(real)[0], kk[real]] = band[real]
        return seg, t_bottom, t_top

    def _band_hits(self, rays: np.ndarray) -> tuple[Any, ...]:
        """:meth:`segment_hits` on each ray's band of frusta: ``(k0 (N,), kk (N, W) the frustum of each column,
        band (N, W) hit depths, real (N, W) the columns that are frusta (not padding), t_bottom, t_top, the ray
        coefficients)``."""
        coeffs = self._ray_coeffs(rays)
        alpha, beta, g1, g2, d1, d2, _ = coeffs
        h, r = self.heights_m, self.radii_m
        n_seg = len(h) - 1
        # each ray meets the wall only where it passes within the largest radius of the axis: a band of heights, so
        # of frusta (k0 .. k0 + W - 1 per ray); the quadratic is solved there alone, with the same arithmetic
        k0, width = self._segment_band(alpha, beta, g1, g2, d1, d2)
        kk = np.minimum(k0[:, None] + np.arange(width)[None, :], n_seg - 1)  # (N, W) frustum of each column
        h_lo, h_hi, r_lo = h[:-1][kk], h[1:][kk], r[:-1][kk]
        s = (np.diff(r) / np.diff(h))[kk]  # slope of each frustum
        A = alpha[:, None] * s  # r(h(t)) = A t + B
        B = r_lo + s * (beta - h_lo)
        c2 = (g1**2 + g2**2)[:, None] - A**2
        c1 = 2 * ((g1 * d1 + g2 * d2)[:, None] - A * B)
        c0 = (d1**2 + d2**2) - B**2
        band = np.full(c2.shape, np.inf)
        with np.errstate(invalid="ignore", divide="ignore"):
            disc = c1**2 - 4 * c2 * c0
            sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
            lin = np.abs(c2) < 1e-12
            for sign in (1.0, -1.0):  # the far root first, so the near one overwrites it where both are valid
                t = np.where(lin, -c0 / c1, (-c1 + sign * sq) / (2 * c2))
                hh = alpha[:, None] * t + beta
                ok = (t > 0) & (hh >= h_lo - 1e-9) & (hh <= h_hi + 1e-9) & (A * t + B >= -1e-9)
                band = np.where(ok & (t < band), t, band)
            real = k0[:, None] + np.arange(width)[None, :] < n_seg  # columns past the last frustum are padding
            caps = []
            for hk, rk in ((h[0], r[0]), (h[-1], r[-1])):
                t = (hk - beta) / alpha
                rho2 = (g1 * t + d1) ** 2 + (g2 * t + d2) ** 2
                caps.append(np.where(np.isfinite(t) & (t > 0) & (rho2 <= rk**2), t, np.inf))
        return k0, kk, band, real, caps[0], caps[1], coeffs

    def depth_along(self, rays: np.ndarray) -> np.ndarray:
        """(N,) the ``t`` of :meth:`intersect` alone: the nearest hit over each ray's band and the end disks."""
        _, _, band, real, t_bottom, t_top, _ = self._band_hits(np.asarray(rays, dtype=np.float64).reshape(-1, 3))
        best = np.minimum(np.where(real, band, np.inf).min(axis=1), t_bottom)
        return best if self.open_top else np.minimum(best, t_top)

    def intersect(self, rays: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest hit of rays ``t · rays[i]`` (rays with z = 1, so ``t`` is planar depth).

        Returns ``(t (N,), normals (N, 3))``: ``t = inf`` and NaN normals where a ray misses.
        """
        rays = np.asarray(rays, dtype=np.float64).reshape(-1, 3)
        # the nearest frustum hit from each ray's band alone: the (N, K-1) table of segment_hits holds inf outside
        # the band, and its first minimum is the band's first minimum (the band's columns run in frustum order)
        k0, _, band, real, t_bottom, t_top, coeffs = self._band_hits(rays)
        if self.open_top:
            t_top = np.full_like(t_top, np.inf)
        n = len(rays)
        band = np.where(real, band, np.inf)
        j = np.argmin(band, axis=1)
        best = band[np.arange(n), j]
        seg = np.where(np.isfinite(best), k0 + j, -1)
        for t_cap, code in ((t_bottom, -2), (t_top, -3)):
            better = t_cap < best
            best = np.where(better, t_cap, best)
            seg = np.where(better, code, seg)
        _, _, g1, g2, d1, d2, E = coeffs
        s = np.diff(self.radii_m) / np.diff(self.heights_m)
        normals = np.full((n, 3), np.nan)
        hit = np.isfinite(best)
        if hit.any():
            t = best[hit]
            x = g1[hit] * t + d1
            y = g2[hit] * t + d2
            rho = np.maximum(np.hypot(x, y), 1e-12)
            kk = seg[hit]
            sk = np.where(kk >= 0, s[np.clip(kk, 0, len(s) - 1)], 0.0)
            nn = (x / rho)[:, None] * E[0] + (y / rho)[:, None] * E[1] - sk[:, None] * self.axis
            nn /= np.linalg.norm(nn, axis=1, keepdims=True)
            nn[kk == -2] = -self.axis
            nn[kk == -3] = self.axis
            normals[hit] = nn
        return best, normals
