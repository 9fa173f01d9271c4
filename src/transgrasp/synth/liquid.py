"""Liquid at rest in a vessel of any orientation: interior ∩ the half-space below a level plane.

A liquid at rest has a horizontal free surface, so in a vessel's object frame it is the part
of the cavity below the plane ``x · up_obj = s``, where ``up_obj`` is the world's +z seen from
the object (``R_world_obj^T e_z``) and ``s`` is chosen so the part holds the liquid's volume.
Upright, this is :meth:`transgrasp.labware.Vessel.liquid_mesh`; lying or tilted it is not a
solid of revolution any more, so it is cut from the watertight cavity mesh here.

Convention
----------
Object frame as in :mod:`transgrasp.labware.vessel` (metres). A plane is ``(up_obj, s)``:
unit normal pointing up and offset, the points with ``x · up_obj = s``.
"""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.optimize import brentq
from trimesh.intersections import slice_faces_plane

from transgrasp.core.errors import InputError

__all__ = ["level_below", "liquid_below_plane", "spill_level", "tilted_liquid_mesh", "volume_below"]


def _unit(up_obj: np.ndarray) -> np.ndarray:
    up = np.asarray(up_obj, dtype=np.float64).reshape(3)
    n = float(np.linalg.norm(up))
    if not np.isfinite(n) or n < 1e-9:
        raise InputError(f"up direction must be a non-zero 3-vector, got {up_obj!r}")
    return up / n


def _cut(interior: trimesh.Trimesh, up: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of ``interior`` below the plane (split at it), open along the cut."""
    v, f = slice_faces_plane(np.asarray(interior.vertices, dtype=np.float64), np.asarray(interior.faces),
                             plane_normal=-up, plane_origin=up * s)[:2]
    return np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64)


def volume_below(interior: trimesh.Trimesh, up_obj: np.ndarray, s: float) -> float:
    """Volume (m³) of the watertight ``interior`` below the plane ``(up_obj, s)``.

    Divergence theorem about a point ``o`` of the plane: the (missing) cap adds nothing, as
    ``(x - o) · n = 0`` on it, so the open cut surface alone gives the volume.
    """
    up = _unit(up_obj)
    v, f = _cut(interior, up, s)
    if len(f) == 0:
        return 0.0
    a, b, c = (v[f[:, k]] - up * s for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def level_below(interior: trimesh.Trimesh, up_obj: np.ndarray, volume_m3: float) -> float:
    """Plane offset ``s`` whose part of ``interior`` below holds ``volume_m3`` (0 < volume < interior volume)."""
    up = _unit(up_obj)
    total = float(interior.volume)
    if not 0.0 < volume_m3 < total:
        raise InputError(f"liquid volume must be in (0, {total:.3e}) m³ (the interior's), got {volume_m3!r}")
    heights = np.asarray(interior.vertices, dtype=np.float64) @ up
    lo, hi = float(heights.min()), float(heights.max())
    return float(brentq(lambda s: volume_below(interior, up, s) - volume_m3, lo, hi, xtol=1e-9))


def _boundary_loop(faces: np.ndarray) -> np.ndarray:
    """The single closed loop of edges used by one face each, as vertex indices in face orientation."""
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    key = np.sort(edges, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    boundary = edges[counts[inverse.ravel()] == 1]
    nxt = {int(a): int(b) for a, b in boundary}
    if len(nxt) != len(boundary):
        raise InputError("internal: the cut is not a simple loop (interior mesh not watertight or not manifold)")
    start = int(boundary[0, 0])
    loop = [start]
    while True:
        j = nxt[loop[-1]]
        if j == start:
            break
        loop.append(j)
        if len(loop) > len(boundary):
            raise InputError("internal: the cut has more than one loop; expected one cross-section")
    if len(loop) != len(boundary):
        raise InputError("internal: the cut has more than one loop; expected one cross-section")
    return np.asarray(loop, dtype=np.int64)


def _ear_clip(pts: np.ndarray) -> np.ndarray:
    """Triangulate a simple counter-clockwise polygon (n, 2) by ear clipping, (n - 2, 3) indices.

    Hand-written because trimesh's capping needs shapely, which the project does not depend on.
    Only reflex vertices can lie inside a candidate ear, so only they are tested.
    """
    idx = list(range(len(pts)))

    def cross(o: int, a: int, b: int) -> float:
        return float((pts[a, 0] - pts[o, 0]) * (pts[b, 1] - pts[o, 1])
                     - (pts[a, 1] - pts[o, 1]) * (pts[b, 0] - pts[o, 0]))

    tris: list[tuple[int, int, int]] = []
    guard = 0
    while len(idx) > 3:
        n = len(idx)
        reflex = [idx[k] for k in range(n) if cross(idx[k - 1], idx[k], idx[(k + 1) % n]) <= 0]
        clipped = False
        for k in range(n):
            a, b, c = idx[k - 1], idx[k], idx[(k + 1) % n]
            if cross(a, b, c) <= 1e-18:
                continue
            if any(r not in (a, b, c) and cross(a, b, r) >= 0 and cross(b, c, r) >= 0 and cross(c, a, r) >= 0
                   for r in reflex):
                continue
            tris.append((a, b, c))
            del idx[k]
            clipped = True
            break
        if not clipped:  # only degenerate (collinear) corners left: drop the flattest one
            k = int(np.argmin([abs(cross(idx[k - 1], idx[k], idx[(k + 1) % n])) for k in range(n)]))
            tris.append((idx[k - 1], idx[k], idx[(k + 1) % n]))
            del idx[k]
        guard += 1
        if guard > 4 * len(pts):
            raise InputError("internal: ear clipping did not terminate; the cross-section is not a simple polygon")
    tris.append((idx[0], idx[1], idx[2]))
    return np.asarray(tris, dtype=np.int64)


def liquid_below_plane(interior: trimesh.Trimesh, up_obj: np.ndarray, s: float) -> trimesh.Trimesh:
    """Watertight liquid: ``interior`` below the plane ``(up_obj, s)`` with its flat top (normals out)."""
    up = _unit(up_obj)
    v, f = _cut(interior, up, s)
    body = trimesh.Trimesh(v, f, process=True)  # merges the vertices the cut duplicated
    if len(body.faces) == 0:
        return body
    v, f = np.asarray(body.vertices), np.asarray(body.faces)
    loop = _boundary_loop(f)
    # in-plane basis (e1, e2, up) right-handed: counter-clockwise in (e1, e2) seen from above = normal up
    e1 = np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(up, e1)
    pts = np.stack([v[loop] @ e1, v[loop] @ e2], axis=1)
    area2 = float(np.sum(pts[:, 0] * np.roll(pts[:, 1], -1) - np.roll(pts[:, 0], -1) * pts[:, 1]))
    if area2 < 0:  # the body's boundary runs clockwise seen from above; the cap closes it the other way
        loop, pts = loop[::-1], pts[::-1]
    cap = loop[_ear_clip(pts)]
    out = trimesh.Trimesh(v, np.concatenate([f, cap]), process=True)
    if not out.is_watertight:
        raise InputError("internal: capped liquid mesh is not watertight")
    if out.volume < 0:
        out.invert()
    return out


def tilted_liquid_mesh(interior: trimesh.Trimesh, up_obj: np.ndarray, volume_m3: float
                       ) -> tuple[trimesh.Trimesh, float]:
    """The liquid of ``volume_m3`` at rest in ``interior`` with the world's up ``up_obj``: mesh and plane offset.

    Args:
        interior: watertight cavity in the object frame (e.g. ``Vessel.cavity_mesh()``).
        up_obj: (3,) world +z in the object frame.
        volume_m3: liquid volume, below the interior's volume.

    Returns:
        The watertight liquid mesh (object frame; its top face lies in the plane, normal ``up_obj``)
        and ``s``, the plane's offset along ``up_obj``.
    """
    s = level_below(interior, up_obj, volume_m3)
    return liquid_below_plane(interior, up_obj, s), s


def spill_level(rim_centre_obj: np.ndarray, axis_obj: np.ndarray, mouth_radius_m: float, up_obj: np.ndarray
                ) -> float:
    """Highest plane offset ``s`` at which an open vessel does not spill: the lowest point of its mouth.

    The mouth is the circle of ``mouth_radius_m`` about ``rim_centre_obj`` in the plane normal to
    ``axis_obj``; its lowest point along ``up_obj`` is ``c · up - r |up projected on the mouth plane|``.
    """
    up = _unit(up_obj)
    axis = _unit(axis_obj)
    tangential = up - (up @ axis) * axis
    return float(np.asarray(rim_centre_obj, dtype=np.float64) @ up - mouth_radius_m * np.linalg.norm(tangential))
