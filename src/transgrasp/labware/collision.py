"""Convex collision pieces of a revolved glass wall, for MuJoCo.

MuJoCo collides convex geoms only (a mesh geom is replaced by its convex hull), so a
hollow vessel is given as a ring of convex pieces around its wall plus a base.

Construction: the wall's meridional section between the outer polyline and its
exact-thickness inner offset is cut into bands of consecutive segments (merged while
both polylines stay within ``tol_m`` of a straight chord); each band's quadrilateral
``(outer_k, outer_j, inner_j, inner_k)`` is swept over ``sectors`` equal angular sectors.
Vertices are pushed out radially by ``1/cos(pi/sectors)`` so the sector's flat faces are
tangent to the true surfaces at the sector's mid-angle: the wall keeps its exact
thickness there, the outer surface is the circumscribed polygon (corners stand out by
``r (1/cos(pi/S) - 1)``, 0.3 mm on a 25 mm radius at S = 20), and no piece enters the
cavity (a merged band's inner chord is moved outward past the polyline it replaces).
Vertical straight bands become MuJoCo boxes; a flat bottom (and a foot) becomes one
prism. In sector-local coordinates ``(x', y')`` a piece is the prism ``Q x R`` cut by
the wedge ``|y'| <= x' tan(pi/S)``: an intersection of convex sets, hence convex.

Convention
----------
Object frame ("obj"): origin at the centre of the outer bottom, +z up, metres.
``T_obj_piece`` maps a box's own frame (centred, axes along its half-sizes) to "obj".
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import ConvexHull

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform

__all__ = ["CollisionPiece", "wall_pieces"]


@dataclass(frozen=True)
class CollisionPiece:
    """One convex collision piece in the vessel's object frame.

    Attributes:
        name: unique within the vessel, e.g. ``"wall_b2_s07"``, ``"base"``.
        kind: ``"box"`` (use ``half_sizes_m`` and ``T_obj_piece``) or ``"mesh"`` (use ``vertices_m``;
            MuJoCo takes their convex hull).
        vertices_m: (K, 3) vertices in "obj", metres (a box's 8 corners for boxes).
        half_sizes_m: (3,) box half extents in the box's own frame, or None for meshes.
        T_obj_piece: pose of the box frame in "obj"; identity for meshes.
    """

    name: str
    kind: str
    vertices_m: np.ndarray
    half_sizes_m: np.ndarray | None = None
    T_obj_piece: RigidTransform = field(default_factory=lambda: RigidTransform.identity("obj"))

    def __post_init__(self) -> None:
        if self.kind not in ("box", "mesh"):
            raise InputError(f"collision piece kind must be 'box' or 'mesh', got {self.kind!r}")
        verts = np.array(self.vertices_m, dtype=np.float64)
        if verts.ndim != 2 or verts.shape[1] != 3 or len(verts) < 4:
            raise InputError(f"collision piece vertices_m must be (K>=4, 3) metres, got shape {verts.shape}")
        verts.setflags(write=False)  # pieces are cached and shared
        object.__setattr__(self, "vertices_m", verts)
        if self.half_sizes_m is not None:
            h = np.array(self.half_sizes_m, dtype=np.float64)
            h.setflags(write=False)
            object.__setattr__(self, "half_sizes_m", h)

    def halfspaces(self) -> np.ndarray:
        """(F, 4) outward facet planes ``[n, d]`` with ``n·p + d <= 0`` inside (scipy qhull)."""
        return np.asarray(ConvexHull(self.vertices_m).equations)

    def contains(self, points_m: np.ndarray, margin_m: float = 0.0) -> np.ndarray:
        """(N,) bool: points (N, 3) in "obj" lying inside the piece by more than ``margin_m``."""
        eq = self.halfspaces()
        p = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
        return np.all(p @ eq[:, :3].T + eq[:, 3] < -margin_m, axis=1)

    def volume_m3(self) -> float:
        return float(ConvexHull(self.vertices_m).volume)


def _chord_deviation(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Signed distance of ``points`` (M, 2) from line a->b, positive to the left."""
    d = b - a
    d = d / np.linalg.norm(d)
    rel = points - a
    return d[0] * rel[:, 1] - d[1] * rel[:, 0]


def _is_convex_quad(q: np.ndarray) -> bool:
    e = np.roll(q, -1, axis=0) - q
    cross = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
    return bool(np.all(cross > -1e-12) or np.all(cross < 1e-12))


def _bands(outer: np.ndarray, inner: np.ndarray, tol_m: float, no_merge_above_z: float = np.inf) -> list[np.ndarray]:
    """Greedy merge of consecutive wall segments into convex quads (4, 2) ordered outer_k, outer_j, inner_j, inner_k."""
    n = len(outer)
    quads: list[np.ndarray] = []
    k = 0
    while k < n - 1:
        j = k + 1
        axis_flat = outer[k, 0] == 0.0 and abs(outer[k + 1, 1] - outer[k, 1]) < 1e-12
        while not axis_flat and j + 1 < n:
            cand = j + 1
            if outer[j, 1] >= no_merge_above_z - 1e-12:
                break
            mid_o = outer[k + 1 : cand]
            mid_i = inner[k + 1 : cand]
            dev_o = np.abs(_chord_deviation(mid_o, outer[k], outer[cand]))
            dev_i = np.abs(_chord_deviation(mid_i, inner[k], inner[cand]))
            quad = np.array([outer[k], outer[cand], inner[cand], inner[k]])
            if dev_o.max() > tol_m or dev_i.max() > tol_m or not _is_convex_quad(quad):
                break
            j = cand
        q = np.array([outer[k], outer[j], inner[j], inner[k]], dtype=np.float64)
        if j > k + 1:
            # Inner chord: the cavity is left of the inner polyline; move the chord right (into the
            # glass) past every replaced vertex. Outer chord: move it right (outward) to cover the glass.
            for (ia, ib), poly in (((3, 2), inner), ((0, 1), outer)):
                a, b = q[ia].copy(), q[ib].copy()
                dev = _chord_deviation(poly[k + 1 : j], a, b)
                shift = max(0.0, float(-dev.min()))
                if shift > 0.0:
                    d = (b - a) / np.linalg.norm(b - a)
                    right = np.array([d[1], -d[0]])
                    q[ia] = a + right * shift
                    q[ib] = b + right * shift
        quads.append(q)
        k = j
    return quads


def _sector_dirs(sectors: int) -> tuple[np.ndarray, np.ndarray]:
    theta = 2.0 * np.pi * np.arange(sectors + 1) / sectors
    return np.cos(theta), np.sin(theta)


def _ring(r: float, z: float, sectors: int, scale: float) -> np.ndarray:
    c, s = _sector_dirs(sectors)
    return np.stack([r * scale * c[:-1], r * scale * s[:-1], np.full(sectors, z)], axis=1)


def wall_pieces(
    outer: np.ndarray,
    inner: np.ndarray,
    foot: tuple[float, float] | None,
    *,
    sectors: int = 20,
    tol_m: float = 3e-4,
    push_max: Callable[[float, float, np.ndarray], np.ndarray] | None = None,
    push_from_z: float = np.inf,
) -> list[CollisionPiece]:
    """Convex pieces covering the glass between ``outer`` and ``inner`` (and a foot disc).

    Args:
        outer: (N, 2) outer wall chain ``(r, z)``, glass on its left.
        inner: (N, 2) its exact-thickness offset, vertex i paired with outer vertex i.
        foot: ``(radius_m, height_m)`` of a solid disc from z = 0 under the chain, or None.
        sectors: angular sectors (>= 8).
        tol_m: how far a merged band's chord may depart from the polylines (metres).
        push_max: ``(theta_a, theta_b, z (M,)) -> (M,)`` largest outward displacement of the wall
            (a beaker's lip) over a sector at heights z; both faces of a piece move out by it, so the
            piece keeps its thickness and stays out of the displaced cavity.
        push_from_z: height above which the wall may be displaced (bands are not merged there).

    Returns:
        pieces in the object frame (see :class:`CollisionPiece`).
    """
    if not isinstance(sectors, (int, np.integer)) or sectors < 8:
        raise InputError(f"sectors must be an integer >= 8, got {sectors!r}")
    if not np.isfinite(tol_m) or tol_m <= 0.0:
        raise InputError(f"tol_m must be a positive length in metres, got {tol_m!r}")
    half = np.pi / sectors
    scale = 1.0 / np.cos(half)
    c, s = _sector_dirs(sectors)
    pieces: list[CollisionPiece] = []
    if foot is not None:
        rf, hf = foot
        verts = np.vstack([_ring(rf, 0.0, sectors, scale), _ring(rf, hf, sectors, scale)])
        pieces.append(CollisionPiece("foot", "mesh", verts))
    theta = 2.0 * np.pi * np.arange(sectors + 1) / sectors
    for b, q in enumerate(_bands(outer, inner, tol_m, push_from_z)):
        (ro0, zo0), (ro1, zo1), (ri1, zi1), (ri0, zi0) = q
        if ro0 == 0.0 and ri0 == 0.0 and abs(zo1 - zo0) < 1e-12:
            verts = np.vstack([_ring(ro1, zo0, sectors, scale), _ring(ri1, zi1, sectors, scale)])
            pieces.append(CollisionPiece("base" if foot is None else "tube_base", "mesh", verts))
            continue
        vertical = abs(ro1 - ro0) < 1e-12 and abs(ri1 - ri0) < 1e-12
        level = abs(zo0 - zi0) < tol_m and abs(zo1 - zi1) < tol_m
        signs = np.array([[i, j, kk] for i in (-1, 1) for j in (-1, 1) for kk in (-1, 1)], dtype=np.float64)
        for k in range(sectors):
            name = f"wall_b{b}_s{k:02d}"
            push = np.zeros(4) if push_max is None else push_max(theta[k], theta[k + 1], q[:, 1])
            if vertical and level and not np.any(push > 0.0):
                z_lo, z_hi = min(zo0, zi0), min(zo1, zi1)
                half_sizes = np.array([(ro0 - ri0) / 2.0, ro0 * np.tan(half), (z_hi - z_lo) / 2.0])
                th_mid = 0.5 * (theta[k] + theta[k + 1])
                rm = (ro0 + ri0) / 2.0
                T = RigidTransform.from_axis_angle(
                    [0.0, 0.0, 1.0],
                    th_mid,
                    translation=[rm * np.cos(th_mid), rm * np.sin(th_mid), (z_lo + z_hi) / 2.0],
                    from_frame=name,
                    to_frame="obj",
                )
                corners = T.apply(signs * half_sizes, frame=T.from_frame)
                pieces.append(CollisionPiece(name, "box", corners, half_sizes, T))
                continue
            qp = q.copy()
            qp[:, 0] += push
            pts = [
                (r * scale * ca, r * scale * sa, z) for ca, sa in ((c[k], s[k]), (c[k + 1], s[k + 1])) for r, z in qp
            ]
            verts = np.unique(np.round(np.array(pts), 12), axis=0)
            pieces.append(CollisionPiece(name, "mesh", verts))
    return pieces
