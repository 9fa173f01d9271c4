"""Parallel-jaw gripper geometry, the table plane, and vectorised collision tests.

Convention
----------
Grasps follow graspnetAPI (see :mod:`transgrasp.core.grasp`). A point ``p`` in the
scene frame has gripper-local coordinates ``q = Rᵀ (p − t)``: ``q_x`` along the
approach, ``q_y`` along the closing axis, ``q_z`` along the height axis; the origin is
the centre between the fingers. The fingertips sit at ``q_x = +depth``; each finger is a
box ``q_x ∈ [depth − finger_length, depth]``, ``|q_z| ≤ finger_width / 2`` and
``q_y ∈ ±[width/2, width/2 + finger_thickness]``; the palm (the gripper body) is the
box behind the finger roots, ``q_x ∈ [depth − finger_length − palm_depth, depth − finger_length]``.
The region that can hold the object ("between the fingers") is
``q_x ∈ [depth − finger_length, depth]``, ``|q_y| < width/2``, ``|q_z| ≤ finger_width/2``.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform

__all__ = [
    "GripperConfig",
    "TablePlane",
    "count_points_between_fingers",
    "finger_boxes",
    "grasp_local_points",
    "gripper_collisions",
]


@dataclass
class GripperConfig:
    """A CTAG2F90C-class adaptive parallel gripper (0–90 mm stroke), as boxes.

    Sizes are those of the Changingtek CTAG2F90C class with rubber pads; replace them
    with your own gripper's drawing dimensions (all metres).
    """

    stroke_m: float = 0.090
    """Maximum opening between the pads (the stroke); wider grasps are rejected."""
    min_width_m: float = 0.0
    """Smallest opening the fingers can close to."""
    finger_length_m: float = 0.060
    """Length of the finger (pad) along the approach, from the root to the tip."""
    finger_width_m: float = 0.020
    """Pad width along the grasp height axis (20 mm rubber pads)."""
    finger_thickness_m: float = 0.010
    """Finger thickness along the closing axis, outside the opening."""
    palm_depth_m: float = 0.090
    """Length of the gripper body behind the finger roots, along −approach."""
    palm_width_m: float = 0.150
    """Body width along the closing axis."""
    palm_height_m: float = 0.060
    """Body height along the grasp height axis."""
    clearance_m: float = 0.005
    """Opening added on each side of the object before closing (pre-grasp clearance)."""
    contact_patch_radius_m: float = 0.005
    """Radius of the rubber-on-glass contact patch, for soft-finger torsion in Q1."""

    def __post_init__(self) -> None:
        for name in ("stroke_m", "finger_length_m", "finger_width_m", "finger_thickness_m",
                     "palm_depth_m", "palm_width_m", "palm_height_m"):
            if not getattr(self, name) > 0:
                raise InputError(f"GripperConfig.{name} must be > 0, got {getattr(self, name)}")
        if self.clearance_m < 0 or self.contact_patch_radius_m < 0 or self.min_width_m < 0:
            raise InputError("GripperConfig clearance_m, contact_patch_radius_m and min_width_m must be >= 0")


@dataclass(frozen=True)
class TablePlane:
    """The support plane: ``height(p) = normal · p + offset_m`` (metres), > 0 above the table.

    ``normal`` is the unit "up" direction in ``frame`` (pointing from the table toward the
    camera side).
    """

    normal: np.ndarray
    offset_m: float
    frame: str = "cam"

    def __post_init__(self) -> None:
        n = np.asarray(self.normal, dtype=np.float64).reshape(-1)
        if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-9:
            raise InputError(f"table normal must be a finite non-zero 3-vector, got {self.normal!r}")
        if not np.isfinite(self.offset_m):
            raise InputError("table offset_m must be finite")
        scale = float(np.linalg.norm(n))
        object.__setattr__(self, "normal", n / scale)
        object.__setattr__(self, "offset_m", float(self.offset_m) / scale)

    @classmethod
    def from_base_height(cls, height_m: float, T_base_cam: RigidTransform) -> TablePlane:
        """Table at ``z_base = height_m`` (base z up), expressed in ``T_base_cam.from_frame``."""
        R = T_base_cam.rotation
        return cls(R[2, :].copy(), float(T_base_cam.translation[2] - height_m), T_base_cam.from_frame)

    @classmethod
    def fit(cls, points: np.ndarray, viewpoint: np.ndarray | None = None, frame: str = "cam") -> TablePlane:
        """Least-squares plane through (N, 3) table points; normal oriented toward ``viewpoint`` (default origin)."""
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 3 or not np.all(np.isfinite(pts)):
            raise InputError(f"table points must be a finite (N>=3, 3) array, got shape {pts.shape}")
        mean = pts.mean(axis=0)
        _, _, vt = np.linalg.svd(pts - mean, full_matrices=False)
        n = vt[2]
        view = np.zeros(3) if viewpoint is None else np.asarray(viewpoint, dtype=np.float64)
        if n @ (view - mean) < 0:
            n = -n
        return cls(n, float(-n @ mean), frame)

    def height_of(self, points: np.ndarray) -> np.ndarray:
        """Signed height (metres) of (..., 3) points above the plane."""
        return np.asarray(points) @ self.normal + self.offset_m

    def transformed(self, T: RigidTransform) -> TablePlane:
        """The same plane in ``T.to_frame``."""
        if T.from_frame != self.frame:
            raise InputError(f"{T.name} maps from {T.from_frame!r}, but the table plane is in {self.frame!r}")
        n = T.rotation @ self.normal
        point = T.apply((-self.offset_m * self.normal)[None])[0]
        return TablePlane(n, float(-n @ point), T.to_frame)


def grasp_local_points(
    points: np.ndarray, rotations: np.ndarray, translations: np.ndarray, chunk: int = 128, dtype: type = np.float32
) -> Iterator[tuple[slice, np.ndarray]]:
    """Yield ``(slice, q)`` with ``q`` (C, P, 3) = gripper-local coordinates ``Rᵀ(p − t)``, chunked over grasps.

    ``float32`` by default: masks need sub-millimetre, not nanometre, precision, and it halves the memory traffic.
    """
    pts: np.ndarray = np.asarray(points, dtype=dtype)
    n = rotations.shape[0]
    for start in range(0, n, chunk):
        sl = slice(start, min(n, start + chunk))
        R: np.ndarray = rotations[sl].astype(dtype)
        offset = np.einsum("ci,cij->cj", translations[sl].astype(dtype), R)
        yield sl, np.matmul(pts, R) - offset[:, None, :]


def finger_boxes(widths_m: np.ndarray, depths_m: np.ndarray, gripper: GripperConfig) -> np.ndarray:
    """Local axis-aligned boxes ``(N, 3 boxes [left, right, palm], 2 [lo, hi], 3 xyz)``, metres."""
    w = np.asarray(widths_m, dtype=np.float64)
    d = np.asarray(depths_m, dtype=np.float64)
    n = w.shape[0]
    g = gripper
    boxes = np.zeros((n, 3, 2, 3))
    root = d - g.finger_length_m
    half_fw = g.finger_width_m / 2
    for k, sign in ((0, -1.0), (1, 1.0)):
        inner = sign * w / 2
        outer = sign * (w / 2 + g.finger_thickness_m)
        boxes[:, k, 0] = np.stack([root, np.minimum(inner, outer), np.full(n, -half_fw)], axis=1)
        boxes[:, k, 1] = np.stack([d, np.maximum(inner, outer), np.full(n, half_fw)], axis=1)
    boxes[:, 2, 0] = np.stack(
        [root - g.palm_depth_m, np.full(n, -g.palm_width_m / 2), np.full(n, -g.palm_height_m / 2)], 1
    )
    boxes[:, 2, 1] = np.stack([root, np.full(n, g.palm_width_m / 2), np.full(n, g.palm_height_m / 2)], 1)
    return boxes


def _check_grasp_arrays(rotations: np.ndarray, translations: np.ndarray, widths_m: np.ndarray) -> int:
    n = rotations.shape[0]
    if rotations.shape != (n, 3, 3) or translations.shape != (n, 3) or np.shape(widths_m) != (n,):
        raise InputError(
            f"grasp arrays disagree: rotations {rotations.shape}, translations {translations.shape}, "
            f"widths {np.shape(widths_m)}; expected (N,3,3), (N,3), (N,)"
        )
    return n


def count_points_between_fingers(
    points: np.ndarray,
    rotations: np.ndarray,
    translations: np.ndarray,
    widths_m: np.ndarray,
    depths_m: np.ndarray,
    gripper: GripperConfig,
) -> np.ndarray:
    """(N,) number of ``points`` inside the closing region of each grasp (see module Convention)."""
    n = _check_grasp_arrays(rotations, translations, widths_m)
    out = np.zeros(n, dtype=np.int64)
    if n == 0 or len(points) == 0:
        return out
    d = np.asarray(depths_m, dtype=np.float64)
    for sl, q in grasp_local_points(points, rotations, translations):
        inside = (
            (q[..., 0] <= d[sl, None])
            & (q[..., 0] >= (d[sl] - gripper.finger_length_m)[:, None])
            & (np.abs(q[..., 1]) < (widths_m[sl] / 2)[:, None])
            & (np.abs(q[..., 2]) <= gripper.finger_width_m / 2)
        )
        out[sl] = inside.sum(axis=1)
    return out


def gripper_collisions(
    scene_points: np.ndarray,
    rotations: np.ndarray,
    translations: np.ndarray,
    widths_m: np.ndarray,
    depths_m: np.ndarray,
    gripper: GripperConfig,
    table: TablePlane | None = None,
    *,
    table_clearance_m: float = 0.002,
    min_collision_points: int = 2,
    margin_m: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Collision of fingers and palm with a scene cloud and the table plane.

    Args:
        scene_points: (P, 3) metres in the grasps' frame (table points may be included:
            points within ``table_clearance_m`` of the table are ignored when a table is given,
            since the plane test covers them).
        rotations, translations, widths_m, depths_m: (N, 3, 3), (N, 3), (N,), (N,) grasps.
        gripper: box sizes.
        table: support plane in the same frame, or None.
        table_clearance_m: a box corner lower than this above the table collides.
        min_collision_points: this many scene points inside a box count as a collision
            (1 would make single depth outliers veto grasps).
        margin_m: boxes are inflated by this much (use half a voxel diagonal for a thinned cloud, so
            a surface whose thinned points moved away is still caught).

    Returns:
        ``(collides (N,) bool, n_points_in_boxes (N,) int, hits_table (N,) bool)``.
    """
    n = _check_grasp_arrays(rotations, translations, widths_m)
    d = np.asarray(depths_m, dtype=np.float64)
    counts = np.zeros(n, dtype=np.int64)
    hits_table = np.zeros(n, dtype=bool)
    if n == 0:
        return hits_table.copy(), counts, hits_table
    boxes = finger_boxes(widths_m, d, gripper)
    pts = np.asarray(scene_points, dtype=np.float64).reshape(-1, 3)
    if table is not None:
        pts = pts[table.height_of(pts) > table_clearance_m]
        corners = _box_corners(boxes)  # (N, 3, 8, 3) local
        world = np.einsum("nij,nbkj->nbki", rotations, corners) + translations[:, None, None, :]
        hits_table = np.asarray((table.height_of(world) < table_clearance_m).any(axis=(1, 2)), dtype=bool)
    if len(pts):
        g = gripper
        w = np.asarray(widths_m, dtype=np.float64)
        # Only points inside the chunk's bounding sphere can be in its boxes: a KD-tree crops the
        # scene per chunk of grasps, so a whole-frame cloud costs little more than the object's.
        tree = cKDTree(pts)
        chunk = 128
        for start in range(0, n, chunk):
            sl = slice(start, min(n, start + chunk))
            lo, hi = boxes[sl, :, 0].min(axis=1), boxes[sl, :, 1].max(axis=1)  # (C, 3) local bounds of all boxes
            mid_local = (lo + hi) / 2
            radius = float(np.linalg.norm((hi - lo) / 2, axis=1).max())
            mid = np.einsum("cij,cj->ci", rotations[sl], mid_local) + translations[sl]
            centre = mid.mean(axis=0)
            reach = radius + float(np.linalg.norm(mid - centre, axis=1).max())
            sub_idx = np.asarray(tree.query_ball_point(centre, reach), dtype=np.int64)
            if sub_idx.size == 0:
                continue
            _, q = next(grasp_local_points(pts[sub_idx], rotations[sl], translations[sl], chunk=chunk))
            x, ay, az = q[..., 0], np.abs(q[..., 1]), np.abs(q[..., 2])
            root = (d[sl] - g.finger_length_m)[:, None]
            half_w = (w[sl] / 2)[:, None]
            m = margin_m
            fingers = (x >= root - m) & (x <= d[sl, None] + m) & (az <= g.finger_width_m / 2 + m)
            fingers &= (ay >= half_w - m) & (ay <= half_w + g.finger_thickness_m + m)
            palm = (x < root) & (x >= root - g.palm_depth_m - m) & (ay <= g.palm_width_m / 2 + m)
            palm &= az <= g.palm_height_m / 2 + m
            counts[sl] = (fingers | palm).sum(axis=1)
    collides = (counts >= min_collision_points) | hits_table
    return collides, counts, hits_table


def _box_corners(boxes: np.ndarray) -> np.ndarray:
    """(N, B, 2, 3) lo/hi boxes -> (N, B, 8, 3) corners."""
    sel = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])  # (8, 3) lo/hi choice per axis
    return np.stack([boxes[:, :, sel[:, a], a] for a in range(3)], axis=-1)
