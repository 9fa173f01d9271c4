"""Point clouds and object frames of (mostly) solids of revolution.

One-sided views and the centroid
--------------------------------
A camera sees only the front of a vessel. The mean of the visible points is
biased toward the camera: for a cylinder of radius R seen as a half circle the
mean lies ``2R/π ≈ 0.64 R`` in front of the axis (and a glass beaker is R = 25–45
mm, so the raw mean is off by 16–29 mm — more than a grasp can tolerate). We
correct it: find the axis direction from the normals (for a surface of revolution
every wall normal meets the axis, so the axis is the direction most orthogonal to
them), project points and normals onto the plane orthogonal to the axis, where every
wall normal line passes through the axis (true for cylinders, cones and bottle
shoulders alike, unlike a circle fit) — their least-squares meeting point is the axis
line — and place the centroid on that line at the middle of the axial extent.
When the cloud does not look like a wall of revolution (flat box faces, a few
points, normal lines that do not meet) we fall back to plain PCA and say so in
``ObjectGeometry.axis_method``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from transgrasp.core.errors import FrameMismatchError, InputError
from transgrasp.core.transform import RigidTransform
from transgrasp.geometry.normals import knn_normals

__all__ = [
    "MAX_COORDINATE_M",
    "ObjectGeometry",
    "PointCloud",
    "axis_from_normals",
    "axis_line_from_normals",
    "fit_circle",
    "fit_object_frame",
    "fit_plane_ransac",
    "pca_frame",
]


#: Clouds are metres in a camera, robot or world frame; a coordinate beyond this is a unit or frame error
#: (millimetres as metres) and would overflow the fits and voxel grids downstream.
MAX_COORDINATE_M = 1000.0


@dataclass(frozen=True)
class PointCloud:
    """Points (and optional normals) in a named frame.

    Attributes:
        points: (N, 3) float64, metres, finite.
        normals: (N, 3) float64 unit vectors, or None.
        frame: coordinate frame of both, e.g. ``"cam"``.
    """

    points: np.ndarray
    normals: np.ndarray | None = None
    frame: str = "cam"

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise InputError(f"points must be (N, 3), got {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise InputError(
                f"points contain {int((~np.isfinite(pts)).any(axis=1).sum())} NaN/inf rows; drop them first"
            )
        reach = float(np.abs(pts).max(initial=0.0))
        if reach > MAX_COORDINATE_M:
            raise InputError(
                f"points reach {reach:.3g} m, beyond {MAX_COORDINATE_M:g} m: clouds are in metres "
                "(millimetres? divide by 1000)"
            )
        object.__setattr__(self, "points", pts)
        if self.normals is not None:
            n = np.asarray(self.normals, dtype=np.float64)
            if n.shape != pts.shape:
                raise InputError(f"normals must match points {pts.shape}, got {n.shape}")
            if not np.all(np.isfinite(n)):
                raise InputError("normals contain NaN/inf; drop those points or recompute normals")
            norms = np.linalg.norm(n, axis=1)
            if np.any(np.abs(norms - 1.0) > 1e-3):
                raise InputError("normals must be unit vectors")
            object.__setattr__(self, "normals", n)

    def __len__(self) -> int:
        return int(self.points.shape[0])

    def with_knn_normals(self, k: int = 16, viewpoint: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> PointCloud:
        return PointCloud(self.points, knn_normals(self.points, k=k, viewpoint=viewpoint), self.frame)

    def transformed(self, T: RigidTransform) -> PointCloud:
        if T.from_frame != self.frame:
            raise FrameMismatchError(f"{T.name} maps from {T.from_frame!r}, but the cloud is in {self.frame!r}")
        normals = None if self.normals is None else T.apply_vectors(self.normals)
        return PointCloud(T.apply(self.points), normals, T.to_frame)


@dataclass(frozen=True)
class ObjectGeometry:
    """Object frame estimated from a (one-sided) cloud.

    Attributes:
        centroid: (3,) metres: geometric centre (on the axis, mid-height for revolution fits).
        axis: (3,) unit principal axis ``v_main`` (the symmetry axis for vessels), pointing "up"
            (toward ``up_hint`` when given).
        radius: metres: outer radius where seen (90th percentile of wall distances to the axis, revolution
            fit) or half the larger cross extent (PCA).
        height: metres: extent along the axis.
        extents: (3,) metres: extent along axis and two orthogonal cross directions.
        frame: frame of all vectors.
        axis_method: ``"normals"`` (revolution fit to the cloud's normals), ``"model"`` (a one-view object model
            from :mod:`transgrasp.shape`) or ``"pca"`` (fallback).
        circle_rms_m: RMS distance of the axis to the wall normal lines in the cross plane (NaN for PCA).
        n_points: points used.
    """

    centroid: np.ndarray
    axis: np.ndarray
    radius: float
    height: float
    extents: np.ndarray
    frame: str = "cam"
    axis_method: Literal["normals", "model", "pca"] = "pca"
    circle_rms_m: float = float("nan")
    n_points: int = 0
    cross_axes: np.ndarray = field(default_factory=lambda: np.eye(3)[1:])

    def to_dict(self) -> dict[str, object]:
        return {
            "frame": self.frame,
            "centroid_m": self.centroid.tolist(),
            "axis": self.axis.tolist(),
            "radius_m": float(self.radius),
            "height_m": float(self.height),
            "extents_m": self.extents.tolist(),
            "axis_method": self.axis_method,
            "circle_rms_m": None if not np.isfinite(self.circle_rms_m) else float(self.circle_rms_m),
            "n_points": int(self.n_points),
        }


def fit_plane_ransac(
    points: np.ndarray,
    *,
    threshold_m: float = 0.005,
    iterations: int = 200,
    seed: int = 0,
    up_hint: np.ndarray | None = None,
    max_tilt_deg: float = 30.0,
    max_points: int = 4000,
) -> tuple[np.ndarray, float, np.ndarray]:
    """The dominant plane of a cloud: RANSAC on 3-point hypotheses, then least squares on its inliers.

    A least-squares plane through "everything that is not an object" is pulled off by a back wall,
    distractors and flying pixels; the plane with the most points within ``threshold_m`` is the
    table. (Hand-written because neither scipy nor OpenCV offers a 3-D plane RANSAC, and a plane
    needs 20 lines of numpy, not a new dependency.)

    Args:
        points: (N, 3) metres, N >= 3, finite.
        threshold_m: inlier distance.
        iterations: hypotheses (seeded, vectorised).
        seed: RNG seed (the same cloud and seed give the same plane).
        up_hint: optional (3,) direction the plane normal should be near (e.g. the robot base's up in
            the camera frame); hypotheses tilted more than ``max_tilt_deg`` from it are discarded, so a
            wall is never taken for the table.
        max_points: hypotheses are scored on at most this many points (random subset).

    Returns:
        ``(normal (3,) unit, offset_m, inliers (N,) bool)`` with ``normal · p + offset_m = 0`` on the
        plane; the normal's sign is the caller's to choose.

    Raises:
        InputError: too few or non-finite points, or no hypothesis satisfied ``up_hint``.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 3 or not np.all(np.isfinite(pts)):
        raise InputError(f"plane points must be a finite (N>=3, 3) array, got shape {pts.shape}")
    if threshold_m <= 0 or iterations < 1:
        raise InputError(f"threshold_m must be > 0 and iterations >= 1, got {threshold_m}, {iterations}")
    rng = np.random.default_rng(seed)
    sub = pts if len(pts) <= max_points else pts[rng.choice(len(pts), max_points, replace=False)]
    tri = sub[rng.integers(0, len(sub), size=(iterations, 3))]  # (I, 3 points, 3)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1)
    ok = norm > 1e-12
    if up_hint is not None:
        up = np.asarray(up_hint, dtype=np.float64).reshape(3)
        up = up / np.linalg.norm(up)
        ok &= np.abs(n @ up) >= np.cos(np.deg2rad(max_tilt_deg)) * norm
    if not ok.any():
        raise InputError(
            "no plane hypothesis fits: the points are collinear or none is within "
            f"{max_tilt_deg} degrees of the given up direction"
        )
    n = n[ok] / norm[ok, None]
    d = -np.einsum("ij,ij->i", n, tri[ok, 0])
    counts = (np.abs(sub @ n.T + d) < threshold_m).sum(axis=0)
    best = int(np.argmax(counts))
    inliers = np.abs(pts @ n[best] + d[best]) < threshold_m
    centred = pts[inliers]  # gathered once: at 1280x720 the table has ~600k inliers, ~20 ms a gather
    mean = centred.mean(axis=0)
    centred -= mean
    # the 3x3 scatter matrix's eigenvectors = the SVD's right singular vectors, without an (N, 3) SVD
    _, vecs = np.linalg.eigh(centred.T @ centred)
    vt = vecs[:, ::-1].T
    normal = vt[2] if vt[2] @ n[best] >= 0 else -vt[2]
    return normal, float(-normal @ mean), inliers


def pca_frame(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(mean (3,), axes (3, 3) rows by decreasing variance, variances (3,))``."""
    pts = np.asarray(points, dtype=np.float64)
    mean = pts.mean(axis=0)
    cov = np.cov((pts - mean).T)
    vals, vecs = np.linalg.eigh(cov)
    order = np.argsort(vals)[::-1]
    return mean, vecs[:, order].T, vals[order]


def axis_from_normals(
    normals: np.ndarray,
    cap_cos: float = np.cos(np.deg2rad(30.0)),
    initial_axis: np.ndarray | None = None,
    iterations: int = 4,
    wall_sin: float = np.sin(np.deg2rad(40.0)),
) -> tuple[np.ndarray, float, float]:
    """Direction most orthogonal to a set of normals: smallest eigenvector of ``Σ n nᵀ``.

    Normals within 30° of the current estimate are "cap" normals (rims, bottoms, lids,
    the inside bottom of an open vessel seen from above): they are parallel to the axis
    and would tilt the estimate, so each pass drops them and solves again. With
    ``initial_axis`` (e.g. the table normal for upright vessels) the first pass already
    drops them; without it the first estimate uses every normal. Later passes keep only
    "wall" normals, within ``asin(wall_sin)`` (40°: conical and shoulder walls count) of
    orthogonal to the estimate, so the blended normals at a rim do not tilt the axis.

    Returns:
        ``(axis (3,), planarity, spread)``: planarity = smallest / middle eigenvalue
        (≈ 0 for a clean wall of revolution, ≈ 1 for normals with no common orthogonal);
        spread = middle / largest eigenvalue (≈ 0 when all normals are parallel, as on a
        flat face, where the "axis" is not determined).
    """
    all_n = np.asarray(normals, dtype=np.float64)
    n = all_n
    axis = None if initial_axis is None else np.asarray(initial_axis, dtype=np.float64) / np.linalg.norm(initial_axis)
    planarity, spread = 1.0, 0.0
    for it in range(iterations):
        if axis is not None:
            limit = cap_cos if it == 0 else wall_sin
            keep = np.abs(all_n @ axis) < limit
            if keep.sum() >= 10:
                n = all_n[keep]
        vals, vecs = np.linalg.eigh(n.T @ n)
        new_axis = vecs[:, 0]
        planarity = float(vals[0] / max(vals[1], 1e-12))
        spread = float(vals[1] / max(vals[2], 1e-12))
        converged = axis is not None and abs(float(new_axis @ axis)) > np.cos(np.deg2rad(0.5))
        axis = new_axis
        if converged:
            break
    assert axis is not None  # the loop runs at least once
    return axis, planarity, spread


def fit_circle(xy: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Algebraic (Kåsa) least-squares circle fit to (N, 2) points -> ``(centre, radius, rms)``."""
    xy = np.asarray(xy, dtype=np.float64)
    A = np.column_stack([2 * xy[:, 0], 2 * xy[:, 1], np.ones(len(xy))])
    b = (xy**2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    centre = sol[:2]
    r2 = sol[2] + centre @ centre
    radius = float(np.sqrt(max(r2, 0.0)))
    rms = float(np.sqrt(np.mean((np.linalg.norm(xy - centre, axis=1) - radius) ** 2)))
    return centre, radius, rms


def axis_line_from_normals(
    xy: np.ndarray, normals_xy: np.ndarray, min_tilt_sin: float = 0.5
) -> tuple[np.ndarray, float, float]:
    """Where the axis of revolution pierces the cross plane, from the wall normals.

    On any surface of revolution — cylinder, cone, bottle shoulder — every wall normal line
    meets the axis; projected onto the plane orthogonal to the axis, the normal lines of the
    points ``xy`` (N, 2) all pass through the axis point ``c``. ``c`` is the least-squares
    meeting point of those lines (linear: the perpendicular distance of ``c`` to each line).
    Normals within 30° of the axis (``|n_xy| < min_tilt_sin``: caps, rims) carry no direction
    and are skipped. Unlike a circle fit this holds when the radius changes along the axis.

    Returns:
        ``(c (2,), radius, rms)``: radius = 90th percentile of the wall points' distance to ``c``
        (the body's outer radius where the camera sees it), rms = RMS distance of ``c`` to the
        normal lines (≈ 0 for a clean surface of revolution); ``(nan, nan, nan)`` when the lines
        do not determine a point (e.g. all normals parallel, as on a flat face).
    """
    length = np.linalg.norm(normals_xy, axis=1)
    use = length > min_tilt_sin
    nan = (np.full(2, np.nan), float("nan"), float("nan"))
    if use.sum() < 10:
        return nan
    u = normals_xy[use] / length[use, None]
    perp = np.column_stack([-u[:, 1], u[:, 0]])
    b = np.einsum("ij,ij->i", perp, xy[use])
    sing = np.linalg.svd(perp, compute_uv=False)
    if sing[-1] < 0.05 * sing[0]:
        return nan
    c, *_ = np.linalg.lstsq(perp, b, rcond=None)
    rms = float(np.sqrt(np.mean((perp @ c - b) ** 2)))
    radius = float(np.percentile(np.linalg.norm(xy[use] - c, axis=1), 90))
    return c, radius, rms


def _orthonormal_pair(axis: np.ndarray) -> np.ndarray:
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    return np.stack([e1, e2])


def fit_object_frame(
    points: np.ndarray | PointCloud,
    normals: np.ndarray | None = None,
    *,
    frame: str = "cam",
    up_hint: np.ndarray | None = None,
    min_points: int = 30,
    max_planarity: float = 0.25,
    max_circle_rms_ratio: float = 0.15,
    min_normal_spread: float = 0.05,
) -> ObjectGeometry:
    """Centroid, principal axis, radius and height of an object from its visible points.

    Args:
        points: (N, 3) metres or a :class:`PointCloud` (its normals and frame are used).
        normals: (N, 3) unit normals toward the camera; estimated by k-NN when missing.
        frame: frame of the points (ignored for a PointCloud, which carries its own).
        up_hint: (3,) direction the axis should point along (e.g. the table normal in
            this frame); without it the axis is oriented toward −y (image up), which is
            "up" for a camera looking down at a bench.
        min_points: fewer points raise (an object this small in the image cannot be
            grasped safely).
        max_planarity, max_circle_rms_ratio, min_normal_spread: thresholds of the
            revolution fit (see :func:`axis_from_normals`); beyond them PCA is used.

    Raises:
        InputError: too few points, NaN points, mismatched normals.
    """
    if isinstance(points, PointCloud):
        cloud = points
    else:
        cloud = PointCloud(points, normals, frame)
    pts = cloud.points
    min_points = max(min_points, 3)  # a frame needs a spread: one point has no covariance
    if len(pts) < min_points:
        raise InputError(
            f"object cloud has {len(pts)} points, need at least {min_points}; "
            "the object is too small or its depth is missing — complete the depth first"
        )
    n = cloud.normals if cloud.normals is not None else knn_normals(pts, k=min(16, len(pts))).astype(np.float64)
    up = np.array([0.0, -1.0, 0.0]) if up_hint is None else np.asarray(up_hint, dtype=np.float64)
    if up.shape != (3,) or not np.all(np.isfinite(up)) or np.linalg.norm(up) < 1e-9:
        raise InputError(f"up_hint must be a non-zero 3-vector, got {up_hint!r}")
    up = up / np.linalg.norm(up)

    axis, planarity, spread = axis_from_normals(n, initial_axis=None if up_hint is None else up)
    method: Literal["normals", "pca"] = "normals"
    if axis @ up < 0:
        axis = -axis
    # Candidate axes of revolution, judged by how well the wall normal lines meet them: the
    # normals' estimate, and — when the caller knows "up" (the table normal) — the upright
    # axis itself, which is the right answer for standing vessels whose normals alone are
    # ambiguous (a spherical flask bulb has no "most orthogonal" direction).
    candidates = [(axis, planarity <= max_planarity)]
    if up_hint is not None:
        candidates.append((up, True))
    best: tuple[float, np.ndarray, np.ndarray, np.ndarray, float, float] | None = None
    for cand, plausible in candidates:
        cross_c = _orthonormal_pair(cand)
        xy_c = pts @ cross_c.T
        c2, r, e = axis_line_from_normals(xy_c, n @ cross_c.T)
        if not plausible or not np.isfinite(r) or r <= 0:
            continue
        score = e / r
        if best is None or score < best[0]:
            best = (score, cand, cross_c, c2, r, e)
    # a visible arc of ~25 degrees or more spreads the normals enough to define the axis
    if best is not None and spread >= min_normal_spread and best[0] <= max_circle_rms_ratio:
        _, axis, cross, centre2, radius, rms = best
        along = pts @ axis
        xy = pts @ cross.T
    else:
        method = "pca"
        _mean, axes, _ = pca_frame(pts)
        axis = axes[0]  # the paper's PCA principal axis: direction of largest spread
        if axis @ up < 0:
            axis = -axis
        cross = _orthonormal_pair(axis)
        along = pts @ axis
        xy = pts @ cross.T
        centre2 = xy.mean(axis=0)
        spans = xy.max(axis=0) - xy.min(axis=0)
        radius = float(spans.max() / 2.0)
        rms = float("nan")
    lo, hi = float(along.min()), float(along.max())
    centroid = axis * (lo + hi) / 2.0 + cross.T @ centre2
    # cross extents measured along the two cross directions of the point spread
    xy_c = xy - centre2
    _, cross_axes2, _ = pca_frame(np.column_stack([xy_c, np.zeros(len(xy_c))]))
    cross_dirs = cross_axes2[:2, :2] @ cross
    ext_cross = [float(np.ptp(pts @ d)) for d in cross_dirs]
    if method == "normals":
        ext_cross = [max(e, 2 * radius) for e in ext_cross]
    return ObjectGeometry(
        centroid=centroid,
        axis=axis,
        radius=float(radius),
        height=hi - lo,
        extents=np.array([hi - lo, *ext_cross]),
        frame=cloud.frame,
        axis_method=method,
        circle_rms_m=rms,
        n_points=len(pts),
        cross_axes=cross_dirs,
    )
