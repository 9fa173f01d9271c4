"""A fallback one-view object model: an upright rectangular prism (a square media bottle, a box) on the bench.

Convention
----------
Camera frame "cam", metres, as :mod:`transgrasp.shape.model`. The model is the solid
``{foot + a·e_w + b·e_l + h·axis : |a| ≤ width/2, |b| ≤ length/2, 0 ≤ h ≤ height}`` where ``axis`` is the
bench normal (up), ``foot`` the centre of the footprint on the bench, and ``e_w, e_l`` the footprint's edge
directions: ``e_w = cos(yaw)·E[0] + sin(yaw)·E[1]``, ``e_l = axis × e_w`` with ``E = orthonormal_pair(axis)``.
Rendering intersects each pixel ray ``t · ((u − cx)/fx, (v − cy)/fy, 1)`` with the three slabs exactly.

Fitting from one view (:func:`fit_standing_box`)
------------------------------------------------
A prism is convex, so its silhouette is the convex hull of its eight projected corners, and the lowest
boundary of the silhouette is the image of its visible bottom edges: their rays meet the bench at one or two
edges of the footprint. A yaw search over ``[0°, 90°)`` picks the direction in which those bench points lie
closest to the two near sides of their bounding rectangle (an "L", or a line when one face is seen face-on);
that rectangle is the footprint, with the hidden extent taken equal to the visible one (a square footprint)
when the second leg is too short to measure. A coordinate search over yaw, footprint centre, sides and
height, then a simplex polish, maximise the silhouette IoU against the mask. With the footprint assumed
square, depth returns on the model's top face that lie on one plane parallel to the bench fix the top's
height, and the silhouette's far top edge then the hidden side. Depth returns that agree with the model fix
the scale along the line of sight, as for a solid of revolution (:func:`transgrasp.shape.fit.scale_from_returns`).

Limits: one view sees at most two sides of the footprint; with one seen face-on and no returns on the top
(glass is mostly seen through) the depth of the prism is assumed (square). The model is a closed box: a
bottle's neck and cap are left out of it (their pixels lower the IoU).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from scipy import ndimage
from scipy.optimize import minimize

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.io import cv2 as _cv2
from transgrasp.geometry.fitting import ObjectGeometry
from transgrasp.shape.fit import PlaneLike, ShapeConfig, Silhouette, prepare_silhouette, scale_from_returns
from transgrasp.shape.model import NoModel, ObjectModel, Quality, orthonormal_pair

__all__ = ["BoxModel", "fit_standing_box"]

_SIGNS = np.array([[sx, sy, sz] for sx in (-0.5, 0.5) for sy in (-0.5, 0.5) for sz in (0.0, 1.0)])


@dataclass(frozen=True)
class BoxModel(ObjectModel):
    """An upright rectangular prism standing on the support plane, in the camera frame.

    Attributes:
        axis: (3,) unit bench normal, pointing up.
        foot: (3,) metres: the centre of the footprint (on the bench).
        yaw_rad: direction of the ``width`` edges: ``e_w = cos(yaw) E[0] + sin(yaw) E[1]``
            (``E = orthonormal_pair(axis)``).
        size_m: (3,) metres: width (along ``e_w``), length (along ``axis × e_w``), height.
        pose: always ``"standing"``.
        frame: frame of every vector (``"cam"``).
        iou, scale, n_agree, residual_m, quality, notes: the fit record (see
            :class:`transgrasp.shape.model.ObjectModel`).
        square: the footprint's hidden extent was assumed equal to the seen one.
    """

    axis: np.ndarray
    foot: np.ndarray
    yaw_rad: float
    size_m: np.ndarray
    pose: Literal["standing", "lying"] = "standing"
    frame: str = "cam"
    iou: float = float("nan")
    scale: float = 1.0
    n_agree: int = 0
    residual_m: float = float("nan")
    quality: Quality = "good"
    placed: bool = True
    square: bool = False
    notes: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        s = np.asarray(self.size_m, dtype=np.float64).reshape(-1)
        self._set_pose(self.axis, self.foot)
        if s.shape != (3,) or not np.isfinite(s).all() or np.any(s <= 0):
            raise InputError(f"BoxModel size_m must be 3 positive numbers (width, length, height), got {s}")
        if not np.isfinite(self.yaw_rad):
            raise InputError("BoxModel yaw_rad must be finite")
        object.__setattr__(self, "size_m", s)
        object.__setattr__(self, "yaw_rad", float(self.yaw_rad))

    # ------------------------------------------------------------ summaries
    @property
    def edges(self) -> np.ndarray:
        """(2, 3) unit footprint edge directions ``e_w`` (along the width) and ``e_l`` (along the length)."""
        E = orthonormal_pair(self.axis)
        ew = np.cos(self.yaw_rad) * E[0] + np.sin(self.yaw_rad) * E[1]
        return np.stack([ew, np.cross(self.axis, ew)])

    @property
    def width_m(self) -> float:
        """Footprint side along ``e_w``."""
        return float(self.size_m[0])

    @property
    def length_m(self) -> float:
        """Footprint side along ``e_l``."""
        return float(self.size_m[1])

    @property
    def height_m(self) -> float:
        """Height above the bench."""
        return float(self.size_m[2])

    @property
    def heights_m(self) -> np.ndarray:
        """``[0, height]``: the axial span, as :attr:`RevolutionModel.heights_m` gives it."""
        return np.array([0.0, self.height_m])

    @property
    def max_radius_m(self) -> float:
        """Half the footprint's diagonal (the farthest the solid reaches from its axis)."""
        return float(0.5 * np.hypot(self.size_m[0], self.size_m[1]))

    @property
    def body_radius_m(self) -> float:
        """Half the shorter footprint side (a gripper closes across it)."""
        return float(0.5 * min(self.size_m[0], self.size_m[1]))

    @property
    def centre(self) -> np.ndarray:
        """(3,) the axis point at mid-height (the prism's centroid)."""
        return self.foot + 0.5 * self.height_m * self.axis

    def corners(self) -> np.ndarray:
        """(8, 3) the prism's corners."""
        R = np.stack([*self.edges, self.axis])  # rows: e_w, e_l, axis
        return self.foot + (_SIGNS * self.size_m) @ R

    def volume_m3(self) -> float:
        """Width × length × height."""
        return float(np.prod(self.size_m))

    def volume_centroid(self) -> np.ndarray:
        """(3,) the centroid of the solid: its mid-height on the axis."""
        return self.centre

    def scaled_about_camera(self, s: float) -> BoxModel:
        """The model scaled by ``s`` about the camera centre: same silhouette, every depth times ``s``."""
        return replace(self, foot=self.foot * s, size_m=self.size_m * s, scale=self.scale * s)

    def to_geometry(self) -> ObjectGeometry:
        """The object frame the grasp refiner uses: axis (the bench normal), centroid, half the shorter side as
        the radius, height; the cross axes are the footprint's edge directions."""
        return ObjectGeometry(
            centroid=self.centre, axis=self.axis.copy(), radius=self.body_radius_m, height=self.height_m,
            extents=np.array([self.height_m, self.width_m, self.length_m]), frame=self.frame, axis_method="model",
            circle_rms_m=float("nan"), n_points=0, cross_axes=self.edges,
        )

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready record of the model and its fit."""
        return {
            "model": "box",
            "pose": self.pose,
            "frame": self.frame,
            "axis": self.axis.tolist(),
            "foot_m": self.foot.tolist(),
            "centre_m": self.centre.tolist(),
            "yaw_deg": float(np.degrees(self.yaw_rad)),
            "edges": self.edges.tolist(),
            "width_m": self.width_m,
            "length_m": self.length_m,
            "height_m": self.height_m,
            "body_radius_m": self.body_radius_m,
            "max_radius_m": self.max_radius_m,
            "volume_ml": self.volume_m3() * 1e6,
            "square": self.square,
            "iou": self.iou,
            "scale": self.scale,
            "n_agree": self.n_agree,
            "residual_m": None if not np.isfinite(self.residual_m) else self.residual_m,
            "quality": self.quality,
            "placed": self.placed,
            "notes": list(self.notes),
        }

    # ------------------------------------------------------------ geometry
    def surface(self, step_m: float = 0.002) -> tuple[np.ndarray, np.ndarray]:
        """Points on all six faces (the unseen back and the bottom included) and their outward unit normals.

        Returns ``(points (N, 3), normals (N, 3))`` in ``frame``, about ``step_m`` apart (edges included).
        """
        if step_m <= 0:
            raise InputError(f"step_m must be positive, got {step_m}")
        R = np.stack([*self.edges, self.axis])
        lo = np.array([-0.5 * self.size_m[0], -0.5 * self.size_m[1], 0.0])
        hi = np.array([0.5 * self.size_m[0], 0.5 * self.size_m[1], self.size_m[2]])
        pts, nrm = [], []
        for k in range(3):
            i, j = [m for m in range(3) if m != k]
            gi = np.linspace(lo[i], hi[i], max(int(np.ceil((hi[i] - lo[i]) / step_m)) + 1, 2))
            gj = np.linspace(lo[j], hi[j], max(int(np.ceil((hi[j] - lo[j]) / step_m)) + 1, 2))
            A, B = np.meshgrid(gi, gj, indexing="ij")
            for sign, val in ((-1.0, lo[k]), (1.0, hi[k])):
                q = np.zeros((A.size, 3))
                q[:, i], q[:, j], q[:, k] = A.ravel(), B.ravel(), val
                pts.append(self.foot + q @ R)
                nrm.append(np.tile(sign * R[k], (A.size, 1)))
        return np.concatenate(pts), np.concatenate(nrm)

    def intersect(self, rays: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest hit of rays ``t · rays[i]`` (rays with z = 1, so ``t`` is planar depth) with the prism.

        Returns ``(t (N,), normals (N, 3))``: ``t = inf`` and NaN normals where a ray misses.
        """
        rays = np.asarray(rays, dtype=np.float64).reshape(-1, 3)
        R = np.stack([*self.edges, self.axis])
        d = rays @ R.T  # ray direction in box coordinates
        o = -(R @ self.foot)  # the camera centre in box coordinates
        lo = np.array([-0.5 * self.size_m[0], -0.5 * self.size_m[1], 0.0])
        hi = np.array([0.5 * self.size_m[0], 0.5 * self.size_m[1], self.size_m[2]])
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / d
            t1 = (lo[None, :] - o[None, :]) * inv
            t2 = (hi[None, :] - o[None, :]) * inv
        # rays parallel to a slab: inside it for all t, or never
        par = np.abs(d) < 1e-15
        inside = (o >= lo) & (o <= hi)
        t_lo = np.where(par, np.where(inside[None, :], -np.inf, np.inf), np.minimum(t1, t2))
        t_hi = np.where(par, np.where(inside[None, :], np.inf, -np.inf), np.maximum(t1, t2))
        k = np.argmax(t_lo, axis=1)
        t_near = t_lo[np.arange(len(rays)), k]
        t_far = t_hi.min(axis=1)
        hit = (t_near <= t_far) & (t_near > 0)
        t = np.where(hit, t_near, np.inf)
        normals = np.full((len(rays), 3), np.nan)
        if hit.any():
            kk = k[hit]
            sign = -np.sign(d[hit, kk])
            normals[hit] = sign[:, None] * R[kk]
        return t, normals


# ------------------------------------------------------------------------ fitting
class _GridCount:
    """How many of a fixed set of integer pixel positions lie inside a convex polygon, counted row by row.

    A convex polygon meets each pixel row in one interval, whose ends follow from its edges' half-planes; the
    points in it are the difference of two entries of the row's cumulative count. The same count as testing every
    point against every edge (what this replaced: 0.3-1 ms per candidate on a 1280x720 mask; 60-90 µs now, on a
    loaded machine),
    except for points within float rounding (~1e-6 px) of an edge.
    """

    def __init__(self, uv: np.ndarray):
        uv = np.asarray(uv).reshape(-1, 2)
        self.n = len(uv)
        if not self.n:
            return
        u, v = np.rint(uv[:, 0]).astype(np.int64), np.rint(uv[:, 1]).astype(np.int64)
        self.u0, self.u1, v0 = int(u.min()), int(u.max()), int(v.min())
        counts = np.zeros((int(v.max()) - v0 + 1, self.u1 - self.u0 + 2), np.int64)
        np.add.at(counts, (v - v0, u - self.u0 + 1), 1)
        self.cum = np.cumsum(counts, axis=1)  # cum[r, j]: points of row r in columns u0 .. u0 + j - 1
        self.rows = np.arange(v0, v0 + counts.shape[0], dtype=np.float64)
        self.r_idx = np.arange(counts.shape[0])

    def count(self, eq: np.ndarray) -> int:
        """Points ``p`` with ``eq[:, :2] @ p + eq[:, 2] <= 0`` for every row of ``eq`` (the polygon's half-planes)."""
        if not self.n:
            return 0
        a = eq[:, 0]
        pos, neg = a > 0, a < 0
        rows = self.rows[:, None]
        # per row, a·u <= rhs = -(v·b + c) for every edge: an upper end from the edges with a > 0, a lower one from
        # a < 0 (each computed only for its own edges: no divisions by zero, no (rows, edges) copies)
        if pos.any():
            e = eq[pos]
            hi = np.minimum((-(rows * e[:, 1] + e[:, 2]) / e[:, 0]).min(axis=1), self.u1)
        else:
            hi = np.full(len(self.rows), self.u1)
        if neg.any():
            e = eq[neg]
            lo = np.maximum((-(rows * e[:, 1] + e[:, 2]) / e[:, 0]).max(axis=1), self.u0)
        else:
            lo = np.full(len(self.rows), self.u0)
        flat = ~(pos | neg)
        ok = hi >= lo
        if flat.any():
            e = eq[flat]
            ok &= (-(rows * e[:, 1] + e[:, 2]) >= 0).all(axis=1)
        if not ok.any():
            return 0
        r = self.r_idx[ok]
        j_lo = np.ceil(lo[ok]).astype(np.int64) - self.u0
        j_hi = np.floor(hi[ok]).astype(np.int64) - self.u0 + 1
        n = self.cum[r, np.maximum(j_hi, 0)] - self.cum[r, np.maximum(j_lo, 0)]
        return int(np.maximum(n, 0).sum())


def _hull(uv: np.ndarray) -> tuple[np.ndarray, float] | None:
    """The convex hull of points ``uv`` (N, 2) as ``(half-planes (k, 3): n·p + c <= 0 inside, |n| = 1; area)``, or
    None when it is degenerate (no area).

    OpenCV picks the hull's vertices (2 µs for a prism's 8 corners; Qhull took 70 µs, most of a candidate's
    score); the edges and the area are computed from the vertices in float64.
    """
    idx = _cv2().convexHull(uv.astype(np.float32), returnPoints=False)
    if idx is None or len(idx) < 3:
        return None
    i = idx[:, 0]
    px, py = uv[i, 0], uv[i, 1]
    nxt = np.append(np.arange(1, len(i)), 0)
    qx, qy = px[nxt], py[nxt]  # each vertex's successor
    area2 = float(np.dot(px, qy) - np.dot(qx, py))  # twice the signed area (shoelace)
    if abs(area2) < 1e-9:
        return None
    sign = 1.0 if area2 > 0 else -1.0  # outward normals for either orientation
    nx, ny = sign * (qy - py), sign * (px - qx)
    length = np.hypot(nx, ny)
    keep = length > 1e-12  # repeated vertices make no edge
    if not keep.all():
        nx, ny, px, py, length = nx[keep], ny[keep], px[keep], py[keep], length[keep]
    eq = np.empty((len(nx), 3))
    eq[:, 0] = nx / length
    eq[:, 1] = ny / length
    eq[:, 2] = -(eq[:, 0] * px + eq[:, 1] * py)
    return eq, 0.5 * abs(area2)


class _Scorer:
    """Silhouette IoU of candidate prisms against a prepared mask (convex hull of the projected corners).

    The mask's pixels (every ``stride``-th, counted ``stride`` times) are tested against the hull's edges; the
    model's area is the hull's, less what of it falls on blocked pixels (another object, the image border).
    With ``band`` > 0 only the mask's pixels within ``band`` of its outline are tested, the core counted as
    covered (true of every candidate near the fit: the final searches move the outline by a few pixels).
    """

    def __init__(self, sil: Silhouette, K: CameraIntrinsics, stride: int = 1, band: int = 0):
        self.K = K
        self.stride = max(int(stride), 1)
        uv = sil.in_uv
        self.n_core = 0
        if band > 0:
            core = ndimage.binary_erosion(sil.inside, iterations=band)
            self.n_core = int(core.sum())
            iv, iu = np.nonzero(sil.inside & ~core)
            uv = np.column_stack([iu + sil.x0, iv + sil.y0]).astype(float)
        self.inside = _GridCount(uv[:: self.stride])
        self.n_in = len(sil.in_uv)
        bv, bu = np.nonzero(sil.blocked)
        self.blocked = _GridCount(np.column_stack([bu + sil.x0, bv + sil.y0])[:: self.stride])

    def iou(self, corners: np.ndarray) -> float:
        """The IoU of the prism with ``corners`` (8, 3) against the mask (0 when it is not in front of the camera)."""
        z = corners[:, 2]
        if np.any(z <= 1e-3):
            return 0.0
        uv = np.column_stack([self.K.fx * corners[:, 0] / z + self.K.cx, self.K.fy * corners[:, 1] / z + self.K.cy])
        hull = _hull(uv)
        if hull is None:
            return 0.0
        eq, area_px = hull
        inter = min(self.n_core + float(self.inside.count(eq) * self.stride), float(self.n_in))
        area = area_px - (float(self.blocked.count(eq) * self.stride) if self.blocked.n else 0.0)  # in pixels
        union = self.n_in + max(area - inter, 0.0)
        return inter / union if union > 0 else 0.0


def _bottom_points(sil: Silhouette, K: CameraIntrinsics) -> np.ndarray:
    """(M, 2) plane coordinates where the rays of the silhouette's lowest boundary meet the bench.

    Per column, the midpoint below the lowest inside pixel (columns whose pixel below is blocked are left out:
    there the object may continue behind something).
    """
    inside, blocked = sil.inside, sil.blocked
    has = inside.any(axis=0)
    cols = np.flatnonzero(has)
    low = inside.shape[0] - 1 - np.argmax(inside[::-1, cols], axis=0)
    below = np.minimum(low + 1, inside.shape[0] - 1)
    ok = ~blocked[below, cols] & (low + 1 < inside.shape[0])
    cols, low = cols[ok], low[ok]
    u = cols + sil.x0
    v = low + 0.5 + sil.y0
    rays = np.column_stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones(len(u))])
    alpha = rays @ sil.up
    down = alpha < -1e-9
    t = -sil.cam_h / alpha[down]
    return (t[:, None] * rays[down]) @ sil.E.T


def _l_fit(xy: np.ndarray, yaw: float, keep: float = 0.8) -> tuple[float, np.ndarray, np.ndarray]:
    """``(residual, lo (2,), hi (2,))`` for the bench points in the frame turned by ``yaw``: how far they lie
    from the two sides of their bounding rectangle that face the camera (at the origin) — the mean over the
    ``keep`` share nearest to them — and the bounding rectangle of the inliers.

    The share left out, and the outliers dropped from the rectangle, are the columns at either end of the mask
    where its lowest pixel lies on a vertical edge leaning outward (above the bench: its ray meets the bench
    behind the corner).
    """
    c, s = np.cos(yaw), np.sin(yaw)
    q = xy @ np.array([[c, -s], [s, c]])  # columns: along e_w, along e_l
    lo, hi = np.percentile(q, [5, 95], axis=0)  # one partition for both (the same order statistics)
    near = np.where(lo > 0, lo, np.where(hi < 0, hi, np.nan))  # the near side's coordinate per direction
    dist = np.full((len(q), 2), np.inf)
    for k in range(2):
        if np.isfinite(near[k]):
            dist[:, k] = np.abs(q[:, k] - near[k])
    d = np.min(dist, axis=1)
    n_keep = max(int(keep * len(d)), 1)
    res = float(np.mean(np.sort(d)[:n_keep]))
    inl = d <= max(0.001, 3 * float(np.median(d)))
    if inl.sum() < 3:
        inl = np.ones(len(q), bool)
    return res, q[inl].min(axis=0), q[inl].max(axis=0)


def _l_residuals(xy: np.ndarray, yaws: np.ndarray, keep: float = 0.8) -> np.ndarray:
    """(Y,) the residual of :func:`_l_fit` for each of ``yaws`` at once (the yaw search's grid)."""
    c, s = np.cos(yaws), np.sin(yaws)
    q1 = xy[:, 0][None, :] * c[:, None] + xy[:, 1][None, :] * s[:, None]  # (Y, M) along e_w
    q2 = -xy[:, 0][None, :] * s[:, None] + xy[:, 1][None, :] * c[:, None]  # along e_l
    d = np.full(q1.shape, np.inf)
    for q in (q1, q2):
        lo, hi = np.percentile(q, 5, axis=1), np.percentile(q, 95, axis=1)
        near = np.where(lo > 0, lo, np.where(hi < 0, hi, np.nan))
        dist = np.abs(q - near[:, None])
        d = np.minimum(d, np.where(np.isfinite(near)[:, None], dist, np.inf))
    n_keep = max(int(keep * xy.shape[0]), 1)
    return np.asarray(np.mean(np.partition(d, n_keep - 1, axis=1)[:, :n_keep], axis=1))


def _model_of(p: np.ndarray, sil: Silhouette) -> BoxModel:
    """The prism of search parameters ``p = (yaw, c_w, c_l, width, length, height)`` (centre in the yaw's frame
    of the silhouette's plane coordinates), its yaw brought into ``[0°, 90°)`` (a quarter turn swaps the sides)."""
    c, s = np.cos(p[0]), np.sin(p[0])
    xy_c = p[1] * np.array([c, s]) + p[2] * np.array([-s, c])
    turns = int(np.floor(p[0] / (np.pi / 2)))
    w, length = (p[3], p[4]) if turns % 2 == 0 else (p[4], p[3])
    return BoxModel(axis=sil.up, foot=-sil.cam_h * sil.up + sil.E.T @ xy_c, yaw_rad=float(np.mod(p[0], np.pi / 2)),
                    size_m=np.array([w, length, p[5]]))


def _top_from_returns(
    p: np.ndarray, sil: Silhouette, depth_m: np.ndarray, K: CameraIntrinsics, cfg: ShapeConfig
) -> float | None:
    """The height of the top face from the depth returns where the prism ``p`` shows its top, or None.

    Returns there that lie on one plane parallel to the bench (at least ``min_agree`` of them, spread — median
    absolute deviation — within 2 mm) give its height; glass seen through returns the bench behind instead, and
    scattered heights leave the top to the silhouette.
    """
    box = _model_of(p, sil)
    d = np.asarray(depth_m, dtype=np.float32)[sil.y0:sil.y1, sil.x0:sil.x1]
    vv, uu = np.nonzero(sil.inside & (d > 0) & np.isfinite(d))
    if len(vv) < cfg.min_agree:
        return None
    rays = np.column_stack([(uu + sil.x0 - K.cx) / K.fx, (vv + sil.y0 - K.cy) / K.fy, np.ones(len(uu))])
    t, n = box.intersect(rays)
    top = np.isfinite(t) & (np.nan_to_num(n) @ sil.up > 0.99)
    if top.sum() < cfg.min_agree:
        return None
    h = (d[vv[top], uu[top]].astype(np.float64)[:, None] * rays[top]) @ sil.up + sil.cam_h
    med = float(np.median(h))
    if float(np.median(np.abs(h - med))) > 0.002 or med < cfg.min_height_m:
        return None
    return med


def fit_standing_box(
    mask: np.ndarray,
    intrinsics: CameraIntrinsics,
    plane: PlaneLike,
    *,
    depth_m: np.ndarray | None = None,
    occluders: np.ndarray | None = None,
    cfg: ShapeConfig | None = None,
    target_iou: float | None = None,
) -> BoxModel | NoModel:
    """The upright rectangular prism that explains ``mask`` on ``plane`` (see the module docstring).

    Arguments as :func:`transgrasp.shape.fit_standing_revolution`; ``target_iou``: give up (``poor_fit``) after the
    coarse search when the box's IoU is more than 0.02 below this (what it would have to beat to be kept).

    Returns:
        :class:`BoxModel` (camera frame), or :class:`NoModel` with the reason.
    """
    cfg = cfg or ShapeConfig()
    sil = prepare_silhouette(mask, intrinsics, plane, depth_m, occluders, cfg)
    if isinstance(sil, NoModel):
        return sil
    return _fit_box(sil, intrinsics, depth_m, cfg, target_iou)


def _fit_box(
    sil: Silhouette, intrinsics: CameraIntrinsics, depth_m: np.ndarray | None, cfg: ShapeConfig,
    target_iou: float | None,
) -> BoxModel | NoModel:
    """:func:`fit_standing_box` on a prepared mask (whose ``notes`` it appends to)."""
    up, cam_h, E = sil.up, sil.cam_h, sil.E
    xy = _bottom_points(sil, intrinsics)
    if len(xy) < 6:
        return NoModel("the mask's lowest outline does not come down to the support plane", "no_plane")
    # ---- the footprint's yaw from the bench points of the visible bottom edges ("L" or line)
    yaws = np.radians(np.arange(0.0, 90.0, 1.0))
    yaw = float(yaws[int(np.argmin(_l_residuals(xy, yaws)))])
    l_fits: dict[float, tuple[float, np.ndarray, np.ndarray]] = {}  # each yaw's fit once (the refinement revisits)

    def l_fit(y: float) -> tuple[float, np.ndarray, np.ndarray]:
        if y not in l_fits:
            l_fits[y] = _l_fit(xy, y)
        return l_fits[y]

    for step in (0.5, 0.25, 0.1):  # refine between the grid's samples
        cand = [yaw - np.radians(step), yaw, yaw + np.radians(step)]
        yaw = min(cand, key=lambda y: l_fit(y)[0])
    _, lo, hi = l_fit(yaw)
    lo, hi = lo.copy(), hi.copy()  # edited below
    ext = hi - lo
    # a leg shorter than a quarter of the other (or than 4 mm) is not measured: the footprint is taken square,
    # extending away from the camera
    short = ext < np.maximum(0.25 * ext.max(), 0.004)
    square = bool(short.any())
    kshort, far_sign = 0, 1.0
    if square:
        kshort = int(np.argmin(ext))
        far_sign = 1.0 if lo[kshort] > 0 else -1.0
        near = lo[kshort] if far_sign > 0 else hi[kshort]
        ext[kshort] = ext[1 - kshort]
        lo[kshort] = near if far_sign > 0 else near - ext[kshort]
        hi[kshort] = lo[kshort] + ext[kshort]
    centre_q = 0.5 * (lo + hi)
    if 0.5 * float(np.hypot(*ext)) > cfg.max_radius_m:
        return NoModel(f"the footprint under this mask would be {ext[0] * 1e3:.0f} x {ext[1] * 1e3:.0f} mm — not a "
                       "lab vessel", "implausible_size")

    # e_l = up x e_w, with up x E[0] = E[1] and up x E[1] = -E[0] (E, up right-handed): no cross product per call
    base = -cam_h * up

    def corners(p: np.ndarray) -> np.ndarray:
        yw, c1, c2, w, length, h = p
        c, s = np.cos(yw), np.sin(yw)
        ew = c * E[0] + s * E[1]
        el = c * E[1] - s * E[0]
        foot = base + (c1 * c - c2 * s) * E[0] + (c1 * s + c2 * c) * E[1]
        R = np.stack([ew, el, up])
        return foot + (_SIGNS * np.array([w, length, h])) @ R

    n_px = len(sil.in_uv)
    coarse = _Scorer(sil, intrinsics, stride=max(n_px // 4000, 1))
    top_h = min(cfg.max_height_m, cam_h - 0.01)
    # ---- the height: the best IoU over a coarse ladder, then the joint search
    p = np.array([yaw, centre_q[0], centre_q[1], max(ext[0], 0.004), max(ext[1], 0.004), 0.0])
    hs = np.arange(cfg.min_height_m, top_h, 0.005)
    if not len(hs):
        return NoModel("the camera is too close to the support plane to model a box", "no_plane")
    scores = []
    for h in hs[::2]:  # every 10 mm, then the two between the best and its neighbours
        p[5] = h
        scores.append(coarse.iou(corners(p)))
    k = 2 * int(np.argmax(scores))
    for kk in (k - 1, k + 1):
        if 0 <= kk < len(hs):
            p[5] = hs[kk]
            scores.append(coarse.iou(corners(p)))
    ladder = [hs[kk] for kk in range(0, len(hs), 2)] + [hs[kk] for kk in (k - 1, k + 1) if 0 <= kk < len(hs)]
    p[5] = float(ladder[int(np.argmax(scores))])
    if target_iou is not None and max(scores) < target_iou - 0.08:
        # the start explains a rendered box to 0.97+, a solid of revolution's mask to 0.65-0.78: not worth a search
        return NoModel(f"an upright box explains only about {100 * max(scores):.0f}% of the mask (another model "
                       f"explains {100 * target_iou:.0f}%)", "poor_fit")
    # coordinate search: steps halved down to the resolution, on a subsample of the mask down to 1 mm, then on every
    # pixel; moves (in units of the step): yaw, centre, each side grown at one end (the other end kept; both sides
    # alike when square), height
    moves = [np.eye(6)[0], np.eye(6)[1], np.eye(6)[2], np.eye(6)[5]]
    for side in (3, 4):
        for end in (0.5, -0.5):
            mv = np.zeros(6)
            mv[side], mv[side - 2] = 1.0, end
            moves.append(mv)
    best = 0.0
    fine = _Scorer(sil, intrinsics)
    for scorer, s0, s_end in ((coarse, 0.004, 0.001), (fine, 0.001, cfg.search_min_step_m)):
        step = s0
        best = scorer.iou(corners(p))
        budget = 800  # evaluations per stage (a good start converges in a few hundred)
        while step >= s_end and budget > 0:
            improved = False
            for mv in moves:
                for sgn in (1.0, -1.0):
                    q = p + sgn * step * mv * np.array([np.radians(4.0) / 0.004, 1, 1, 1, 1, 1])
                    if square:  # the sides stay equal: the other one follows the side moved
                        q[3] = q[4] = q[3] if mv[3] else q[4]
                    if q[3] <= 0.002 or q[4] <= 0.002 or not (cfg.min_height_m * 0.5 < q[5] < top_h):
                        continue
                    sc = scorer.iou(corners(q))
                    budget -= 1
                    if sc > best + 1e-9:
                        p, best, improved = q, sc, True
            if not improved:
                step /= 2
        if scorer is coarse and target_iou is not None and best < target_iou - 0.02:
            return NoModel(f"an upright box explains only about {100 * best:.0f}% of the mask (another model "
                           f"explains {100 * target_iou:.0f}%)", "poor_fit")
    # a simplex polish: the coordinate moves stall where two parameters must move together (the footprint's centre
    # along the line of sight with its sides, the height with the far side)
    unit = np.array([np.radians(0.5), 5e-4, 5e-4, 5e-4, 5e-4, 5e-4])

    def cost(x: np.ndarray) -> float:
        q = p0 + x * unit
        if square:
            q[4] = q[3]
        if q[3] <= 0.002 or q[4] <= 0.002 or not (cfg.min_height_m * 0.5 < q[5] < top_h):
            return 1.0
        return -band.iou(corners(q))

    # on the outline's band (the simplex stays within a millimetre or two of the fit), kept only if the exact IoU
    # improves
    band = _Scorer(sil, intrinsics, band=8)
    p0 = p.copy()
    opt = minimize(cost, np.zeros(6), method="Nelder-Mead",
                   options={"initial_simplex": np.vstack([np.zeros(6), 2 * np.eye(6)]), "maxfev": 120,
                            "xatol": 0.2, "fatol": 1e-5})
    q = p0 + opt.x * unit
    if square:
        q[4] = q[3]
    exact = fine.iou(corners(q)) if q[3] > 0.002 and q[4] > 0.002 and cfg.min_height_m * 0.5 < q[5] < top_h else 0.0
    if exact > best:
        p, best = q, exact
    notes = list(sil.notes)
    if square and cfg.use_depth and depth_m is not None:
        # returns on the top face fix its height; the silhouette's far top edge then gives the hidden side
        h_top = _top_from_returns(p, sil, depth_m, intrinsics, cfg)
        if h_top is not None and abs(h_top - p[5]) > 0.002:
            q = p.copy()
            q[5] = h_top
            i_side, i_c = 3 + kshort, 1 + kshort
            seen = q[3 + (1 - kshort)]
            best_q, best_sc = q.copy(), fine.iou(corners(q))
            for length in np.arange(0.5 * seen, 3.0 * seen, 0.001):
                r = q.copy()
                r[i_side] = length
                r[i_c] = q[i_c] + far_sign * (length - q[i_side]) / 2  # the near side stays
                sc = fine.iou(corners(r))
                if sc > best_sc:
                    best_q, best_sc = r, sc
            if best_sc >= best - 0.005:
                notes.append(f"returns on the top face put it at {h_top * 1e3:.0f} mm: the hidden side is "
                             f"{best_q[i_side] * 1e3:.0f} mm (not assumed square)")
                p, best, square = best_q, best_sc, False
    model = replace(_model_of(p, sil), square=square)
    if square:
        notes.append("one face seen: the footprint's depth is assumed equal to its width (square)")
    if model.height_m < cfg.min_height_m:
        return NoModel(f"the box model is {model.height_m * 1e3:.0f} mm tall (need {cfg.min_height_m * 1e3:.0f} mm)",
                       "too_small")
    if model.max_radius_m > cfg.max_radius_m:
        return NoModel(f"the box model reaches {model.max_radius_m * 1e3:.0f} mm from its axis — not a lab vessel",
                       "implausible_size")
    model, n_agree, residual, _ = scale_from_returns(model, sil, depth_m, intrinsics, cfg)
    quality: Quality = "good" if best >= cfg.good_iou else ("fair" if best >= cfg.fair_iou else "poor")
    model = replace(model, iou=float(best), n_agree=n_agree, residual_m=residual, quality=quality,
                    notes=tuple(notes + [n for n in sil.notes if n not in notes]))
    if best < cfg.min_iou:
        return NoModel(f"an upright box explains only {100 * best:.0f}% of the mask "
                       f"(need {100 * cfg.min_iou:.0f}%)", "poor_fit")
    return model
