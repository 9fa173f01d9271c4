"""Surface normals: image-space (from a depth image) and k-NN (from a point set).

Convention
----------
Normals are unit vectors in the camera frame (OpenCV: x right, y down, z forward),
oriented *toward the camera*: ``n · p < 0`` for a surface point ``p``. A
fronto-parallel plane therefore has normal ``(0, 0, -1)``.

Image-space normals (:func:`normals_from_depth`, and the loss's
:func:`transgrasp.depth.losses.normals_from_depth_t`, which follows the same rule):

* ``n = dP/dv × dP/du`` normalised, with ``P`` the back-projected points. For positive
  depth this cross product always faces the camera, so no flip is needed.
* Along each image axis the derivative uses the pixel's two 4-neighbours. A neighbour
  counts when it has depth (> 0), lies inside the image and is within
  :data:`MAX_DEPTH_JUMP_M` of the pixel in depth (farther is across an occlusion edge).
  Both count: central difference ``(P[+1] - P[-1]) / 2``; one counts: the one-sided
  difference toward it; neither: the normal is *undefined*.
* Undefined (also missing depth itself, and a zero-length cross product) is NaN in
  numpy and ``valid = False`` in torch — never a normal straddling a depth jump.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.frame import RGBDFrame
from transgrasp.geometry.projection import backproject

__all__ = ["MAX_DEPTH_JUMP_M", "knn_normals", "normals_from_depth", "orient_toward"]

#: A 4-neighbour farther than this in depth is across an occlusion edge: a glass wall is a few mm, and the bench
#: or the wall behind an object at 0.5 m lies centimetres beyond it.
MAX_DEPTH_JUMP_M = 0.02


def orient_toward(normals: np.ndarray, points: np.ndarray, viewpoint: np.ndarray) -> np.ndarray:
    """Flip each normal so it points from its point toward ``viewpoint`` (3,)."""
    to_view = np.asarray(viewpoint, dtype=np.float64)[None] - points
    flip = np.einsum("ij,ij->i", normals, to_view) < 0
    out = normals.copy()
    out[flip] *= -1.0
    return out


def _pick_difference(fwd: np.ndarray, bwd: np.ndarray, max_jump_m: float) -> np.ndarray:
    """Per pixel, the one-sided difference with the smaller depth step (robust at edges)."""
    fwd_ok = np.isfinite(fwd).all(axis=-1) & (np.abs(fwd[..., 2]) <= max_jump_m)
    bwd_ok = np.isfinite(bwd).all(axis=-1) & (np.abs(bwd[..., 2]) <= max_jump_m)
    both = fwd_ok & bwd_ok
    out = np.full(fwd.shape, np.nan)
    central = 0.5 * (fwd + bwd)
    out[both] = central[both]
    only_f = fwd_ok & ~bwd_ok
    only_b = bwd_ok & ~fwd_ok
    out[only_f] = fwd[only_f]
    out[only_b] = bwd[only_b]
    return out


def normals_from_depth(
    depth_m: np.ndarray | RGBDFrame,
    intrinsics: CameraIntrinsics | None = None,
    max_depth_jump_m: float = MAX_DEPTH_JUMP_M,
) -> np.ndarray:
    """Per-pixel normals from a depth image by differences of back-projected points.

    Central differences where both neighbours are valid and within
    ``max_depth_jump_m`` in depth, one-sided differences at depth edges (so a
    normal never straddles an occlusion boundary), NaN where neither side works
    (the module's Convention block).

    Args:
        depth_m: (H, W) float32 metres, 0 = missing; or an RGBDFrame (its checked depth is trusted).
        intrinsics: intrinsics of the depth image; omitted for a frame.
        max_depth_jump_m: a neighbour farther than this in depth is across an edge.

    Returns:
        (H, W, 3) float32 unit normals toward the camera; NaN where undefined.
    """
    if max_depth_jump_m <= 0:
        raise InputError(f"max_depth_jump_m must be positive, got {max_depth_jump_m}")
    P = backproject(depth_m, intrinsics, organized=True).astype(np.float64)
    H, W, _ = P.shape
    pad = np.full((H + 2, W + 2, 3), np.nan)
    pad[1:-1, 1:-1] = P
    du = _pick_difference(pad[1:-1, 2:] - P, P - pad[1:-1, :-2], max_depth_jump_m)
    dv = _pick_difference(pad[2:, 1:-1] - P, P - pad[:-2, 1:-1], max_depth_jump_m)
    n = np.cross(du, dv)
    norm = np.linalg.norm(n, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        n = n / norm
    bad = ~np.isfinite(n).all(axis=-1) | (norm[..., 0] < 1e-15)
    # toward the camera at the origin: n . p < 0
    flip = np.einsum("hwc,hwc->hw", np.nan_to_num(n), np.nan_to_num(P)) > 0
    n[flip] *= -1.0
    n[bad] = np.nan
    return n.astype(np.float32)


def knn_normals(
    points: np.ndarray, k: int = 16, viewpoint: np.ndarray | tuple[float, float, float] = (0.0, 0.0, 0.0)
) -> np.ndarray:
    """Normals of a point set by PCA over each point's ``k`` nearest neighbours.

    The normal is the eigenvector of the neighbourhood covariance with the smallest
    eigenvalue (scipy ``cKDTree`` for the neighbours, batched ``eigh``), flipped to
    face ``viewpoint`` (the camera centre, in the points' frame).

    Args:
        points: (N, 3) finite, metres; N > k.
        k: neighbours per point (including the point itself).
        viewpoint: (3,) the position normals should face.

    Returns:
        (N, 3) float32 unit normals.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise InputError(f"points must be (N, 3), got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise InputError(
            f"points contain {int((~np.isfinite(pts)).any(axis=1).sum())} rows with NaN/inf; drop them first"
        )
    if k < 3:
        raise InputError(f"k must be >= 3 to fit a plane, got {k}")
    if pts.shape[0] < k:
        raise InputError(f"need at least k={k} points for k-NN normals, got {pts.shape[0]}")
    tree = cKDTree(pts)
    _, idx = tree.query(pts, k=k)
    nb = pts[idx]  # (N, k, 3)
    centred = nb - nb.mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", centred, centred) / k
    _, vecs = np.linalg.eigh(cov)
    normals = vecs[:, :, 0]
    normals = orient_toward(normals, pts, np.asarray(viewpoint, dtype=np.float64))
    return normals.astype(np.float32)
