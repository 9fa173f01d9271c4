"""Parallel-jaw gripper geometry and vectorised collision tests (against points and the table plane).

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
from scipy.spatial.distance import cdist

from transgrasp.core.errors import InputError
from transgrasp.geometry.plane import TablePlane

__all__ = [
    "CollisionScene",
    "GripperConfig",
    "chunked_crops",
    "collision_scene",
    "count_points_between_fingers",
    "f32_bound",
    "finger_boxes",
    "grasp_local_points",
    "gripper_collides",
    "gripper_collisions",
    "gripper_path_collides",
    "local_planes",
    "spatial_order",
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


def local_planes(points_T32: np.ndarray, rotations32: np.ndarray, translations32: np.ndarray) -> np.ndarray:
    """(C, 3, M) float32 gripper-local coordinates, one contiguous (C, M) plane per axis.

    ``points_T32`` is (3, M) float32, ``rotations32`` (C, 3, 3), ``translations32`` (C, 3). The values are those of
    :func:`grasp_local_points` bit for bit (the same BLAS product per point, transposed, and the same offsets; each
    point's and grasp's value independent of which others share the call — tested), so a caller may crop the points
    or regroup the grasps freely. The plane layout makes every later mask a contiguous pass.
    """
    offset = np.einsum("ci,cij->cj", translations32, rotations32)
    q: np.ndarray = np.matmul(rotations32.transpose(0, 2, 1), points_T32)
    q -= offset[:, :, None]
    return q


def spatial_order(centres: np.ndarray, leaf: int) -> np.ndarray:
    """A permutation of (N, 3) ``centres`` that keeps near ones together (the leaf order of a scipy cKDTree)."""
    if len(centres) <= leaf:
        return np.arange(len(centres))
    return np.asarray(cKDTree(centres, leafsize=max(1, leaf // 2)).indices, dtype=np.int64)


def chunked_crops(
    centres: np.ndarray, radii: np.ndarray, points: np.ndarray, chunk: int
) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Yield ``(grasps, near)`` index arrays: chunks of ``chunk`` grasps that lie close together (:func:`spatial_order`
    of ``centres``) and, ascending, the ``points`` inside the chunk's sphere.

    A chunk's sphere holds the sphere ``(centres[i], radii[i])`` of each of its grasps, so a caller whose grasp ``i``
    only sees points in its own sphere may test the chunk's grasps against ``near`` alone; compact chunks keep that
    crop close to each grasp's own neighbourhood.
    """
    n = len(centres)
    if n == 0:
        return
    order = spatial_order(centres, chunk)
    starts = np.arange(0, n, chunk)
    sizes = np.diff(np.append(starts, n))
    by_chunk = centres[order]
    mean = np.add.reduceat(by_chunk, starts, axis=0) / sizes[:, None]
    spread = np.linalg.norm(by_chunk - np.repeat(mean, sizes, axis=0), axis=1)
    reach = np.maximum.reduceat(radii[order] + spread, starts)
    for k, start in enumerate(starts):
        # one sphere per chunk: a dense distance test is cheaper here than cKDTree's list of Python ints per query
        near = cdist(mean[k: k + 1], points, "sqeuclidean")[0] <= reach[k] ** 2
        yield order[start: start + chunk], np.flatnonzero(near)


def f32_bound(threshold: float | np.ndarray, op: str) -> np.ndarray:
    """A float32 threshold ``b`` with ``(v op threshold) == (v op b)`` for every float32 ``v``.

    ``op`` is one of ``"<=", ">=", "<", ">"``, and ``v op threshold`` is meant as numpy evaluates it: a Python
    float is cast to float32 first (NEP 50), a float64 array or numpy scalar compares in float64. The float64
    case is exact too: ``v >= t`` holds exactly for ``v >=`` the smallest float32 not below ``t``. Comparing
    float32 planes with float32 thresholds skips numpy's cast of every value to float64.
    """
    if np.result_type(np.float32, threshold) == np.float32:
        return np.asarray(threshold, dtype=np.float32)
    t = np.asarray(threshold, dtype=np.float64)
    b = t.astype(np.float32)
    if op in (">=", "<"):  # smallest float32 >= t
        return np.where(b < t, np.nextafter(b, np.float32(np.inf)), b)
    if op in ("<=", ">"):  # largest float32 <= t
        return np.where(b > t, np.nextafter(b, np.float32(-np.inf)), b)
    raise ValueError(f"op must be one of <=, >=, <, >; got {op!r}")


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
    pts = _points_above(scene_points, table, table_clearance_m)
    if table is not None:
        hits_table = _table_hits(boxes, rotations, translations, table, table_clearance_m)
    if len(pts):
        tests = _box_tests(rotations, translations, np.asarray(widths_m, dtype=np.float64), d, boxes, gripper, margin_m)
        counts[:] = _box_point_counts(pts, np.ascontiguousarray(pts.T, dtype=np.float32), tests, np.arange(n))
    collides = (counts >= min_collision_points) | hits_table
    return collides, counts, hits_table


def gripper_collides(
    scene_points: np.ndarray | CollisionScene,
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
) -> np.ndarray:
    """(N,) bool: the ``collides`` of :func:`gripper_collisions` (same arguments), without the exact point counts.

    Identical to it, at a fraction of the cost when many grasps collide: every grasp is first tested against every
    ``_COARSE_STRIDE``-th scene point; only those with fewer than ``min_collision_points`` there get the table test,
    and only those still free are tested against the remaining points (counts only ever add up, so a grasp that
    reached the threshold on part of the cloud collides on all of it).

    ``scene_points`` may be a :func:`collision_scene` prepared once for the same ``table`` and ``table_clearance_m``
    (the result is the same; a caller testing many grasp batches against one scene saves its preparation).
    """
    n = _check_grasp_arrays(rotations, translations, widths_m)
    return _collides_any(scene_points, rotations, translations, widths_m, depths_m, gripper, table, np.arange(n), n,
                         table_clearance_m=table_clearance_m, min_collision_points=min_collision_points,
                         margin_m=margin_m)


def gripper_path_collides(
    scene_points: np.ndarray | CollisionScene,
    rotations: np.ndarray,
    translations: np.ndarray,
    widths_m: np.ndarray,
    depths_m: np.ndarray,
    gripper: GripperConfig,
    table: TablePlane | None = None,
    *,
    retreats_m: tuple[float, ...] = (0.0,),
    table_clearance_m: float = 0.002,
    min_collision_points: int = 2,
    margin_m: float = 0.0,
) -> np.ndarray:
    """(N,) bool: the grasp collides (:func:`gripper_collides`) at any of its poses retreated along its approach by
    ``retreats_m`` (translations ``t - r * approach``; 0 is the grasp itself).

    The same as OR-ing :func:`gripper_collides` over the retreats, in one pass: every (grasp, retreat) pose goes
    through the coarse points together, and a grasp found colliding at any pose drops out of the table test and the
    fine pass at all of them.
    """
    n = _check_grasp_arrays(rotations, translations, widths_m)
    k = len(retreats_m)
    if n == 0 or k == 0:
        return np.zeros(n, dtype=bool)
    approach = rotations[:, :, 0]
    t_all = np.concatenate([translations - r * approach for r in retreats_m])
    return _collides_any(scene_points, np.concatenate([rotations] * k), t_all, np.tile(np.asarray(widths_m), k),
                         np.tile(np.asarray(depths_m), k), gripper, table, np.tile(np.arange(n), k), n,
                         table_clearance_m=table_clearance_m, min_collision_points=min_collision_points,
                         margin_m=margin_m)


def _collides_any(
    scene_points: np.ndarray | CollisionScene,
    rotations: np.ndarray,
    translations: np.ndarray,
    widths_m: np.ndarray,
    depths_m: np.ndarray,
    gripper: GripperConfig,
    table: TablePlane | None,
    group: np.ndarray,
    n_groups: int,
    *,
    table_clearance_m: float,
    min_collision_points: int,
    margin_m: float,
) -> np.ndarray:
    """(n_groups,) bool: some pose of the group collides; pose ``i`` belongs to group ``group[i]``. The coarse pass,
    the table test and the fine pass of :func:`gripper_collides`, each on the poses of the groups still free."""
    n = len(rotations)
    hit = np.full(n_groups, min_collision_points <= 0)
    if n == 0:
        return hit
    scene = (scene_points if isinstance(scene_points, CollisionScene)
             else collision_scene(scene_points, table, table_clearance_m))
    if scene.table is not table or scene.table_clearance_m != table_clearance_m:
        raise InputError("the collision scene was prepared for another table or table clearance")
    d = np.asarray(depths_m, dtype=np.float64)
    w = np.asarray(widths_m, dtype=np.float64)
    boxes = finger_boxes(widths_m, d, gripper)
    tests = _box_tests(rotations, translations, w, d, boxes, gripper, margin_m) if scene.n_points else None
    counts = np.zeros(n, dtype=np.int64)
    for part in (scene.coarse, None, scene.fine):
        todo = np.flatnonzero(~hit[group])
        if todo.size == 0:
            break
        if part is None:
            if table is not None:
                coll = _table_hits(boxes[todo], rotations[todo], translations[todo], table, table_clearance_m)
                hit[group[todo[coll]]] = True
        elif len(part[0]):
            assert tests is not None
            counts[todo] += _box_point_counts(part[0], part[1], tests, todo)
            hit[group[todo[counts[todo] >= min_collision_points]]] = True
    return hit


@dataclass(frozen=True)
class CollisionScene:
    """A scene cloud prepared for :func:`gripper_collides` (see :func:`collision_scene`)."""

    table: TablePlane | None
    table_clearance_m: float
    n_points: int
    """Scene points above the table clearance."""
    coarse: tuple[np.ndarray, np.ndarray]
    """Every ``_COARSE_STRIDE``-th of them: (P, 3) float64 and its (3, P) float32 transpose."""
    fine: tuple[np.ndarray, np.ndarray]
    """The others, likewise."""


def collision_scene(
    scene_points: np.ndarray, table: TablePlane | None = None, table_clearance_m: float = 0.002
) -> CollisionScene:
    """``scene_points`` prepared once for many :func:`gripper_collides` calls with this ``table`` and
    ``table_clearance_m``: the points above the clearance, split into the coarse and the fine pass."""
    pts = _points_above(scene_points, table, table_clearance_m)
    coarse = np.zeros(len(pts), dtype=bool)
    coarse[::_COARSE_STRIDE] = True
    parts = [(p, np.ascontiguousarray(p.T, dtype=np.float32)) for p in (pts[coarse], pts[~coarse])]
    return CollisionScene(table, table_clearance_m, len(pts), parts[0], parts[1])


_COARSE_STRIDE = 8
""":func:`gripper_collides` tests every this-many-th scene point first."""


def _points_above(scene_points: np.ndarray, table: TablePlane | None, table_clearance_m: float) -> np.ndarray:
    """(P, 3) float64 scene points less those within ``table_clearance_m`` of the table (the plane test covers them)."""
    pts = np.asarray(scene_points, dtype=np.float64).reshape(-1, 3)
    return pts if table is None else pts[table.height_of(pts) > table_clearance_m]


def _table_hits(
    boxes: np.ndarray, rotations: np.ndarray, translations: np.ndarray, table: TablePlane, table_clearance_m: float
) -> np.ndarray:
    """(N,) bool: a corner of a finger or palm box lies lower than ``table_clearance_m`` above the table."""
    corners = _box_corners(boxes)  # (N, 3, 8, 3) local
    world = np.einsum("nij,nbkj->nbki", rotations, corners) + translations[:, None, None, :]
    return np.asarray((table.height_of(world) < table_clearance_m).any(axis=(1, 2)), dtype=bool)


_COLLISION_BLOCK = 2**17
"""About this many (grasp, scene point) pairs per dense block of the collision test (grasps per block: this / points,
at least 16), the grasps taken in :func:`spatial_order` so each block's sphere is tight."""


@dataclass(frozen=True)
class _BoxTests:
    """Per grasp: the bounding sphere of its (inflated) boxes, its float32 pose and the float32 thresholds of the box
    test (see :func:`_box_point_counts`); the scalar thresholds are shared."""

    mid: np.ndarray
    radius: np.ndarray
    R32: np.ndarray
    t32: np.ndarray
    f_x_lo: np.ndarray
    f_x_hi: np.ndarray
    f_y_lo: np.ndarray
    f_y_hi: np.ndarray
    p_x_hi: np.ndarray
    p_x_lo: np.ndarray
    f_z: np.ndarray
    p_y: np.ndarray
    p_z: np.ndarray


def _box_tests(
    rotations: np.ndarray,
    translations: np.ndarray,
    w: np.ndarray,
    d: np.ndarray,
    boxes: np.ndarray,
    g: GripperConfig,
    m: float,
) -> _BoxTests:
    """The :class:`_BoxTests` of N grasps (``m``: the boxes' inflation), computed once for every pass over the scene
    (each value is elementwise per grasp: a subset of grasps gets the values it would get alone)."""
    lo, hi = boxes[:, :, 0].min(axis=1) - m, boxes[:, :, 1].max(axis=1) + m  # (N, 3) local bounds of all boxes
    mid = np.einsum("cij,cj->ci", rotations, (lo + hi) / 2) + translations
    radius = np.linalg.norm((hi - lo) / 2, axis=1) + 1e-5
    root = d - g.finger_length_m
    half_w = w / 2
    # the thresholds of the box test as written (float64 per grasp, scalars as numpy promotes them), as exact
    # float32 bounds: x >= t  <=>  x >= b for float32 x (see f32_bound)
    return _BoxTests(
        mid=mid, radius=radius, R32=rotations.astype(np.float32), t32=translations.astype(np.float32),
        f_x_lo=f32_bound(root - m, ">="), f_x_hi=f32_bound(d + m, "<="),
        f_y_lo=f32_bound(half_w - m, ">="), f_y_hi=f32_bound(half_w + g.finger_thickness_m + m, "<="),
        p_x_hi=f32_bound(root, "<"), p_x_lo=f32_bound(root - g.palm_depth_m - m, ">="),
        f_z=f32_bound(g.finger_width_m / 2 + m, "<="),
        p_y=f32_bound(g.palm_width_m / 2 + m, "<="), p_z=f32_bound(g.palm_height_m / 2 + m, "<="),
    )


def _box_point_counts(pts: np.ndarray, pts_T: np.ndarray, tests: _BoxTests, sel: np.ndarray) -> np.ndarray:
    """(len(sel),) scene points inside the (inflated) finger or palm boxes of grasps ``sel``, exactly; ``pts`` (P, 3)
    float64 and ``pts_T`` its (3, P) float32 transpose.

    Only points inside a chunk's bounding sphere can be in its boxes: the grasps go in :func:`spatial_order` of their
    box centres, in chunks (``_COLLISION_BLOCK``), cropped to each chunk's sphere (:func:`chunked_crops`: the union of
    the grasps' spheres around their inflated boxes, plus 10 µm for float32 rounding), so each grasp is tested against
    little more than its own neighbourhood. The box test itself is the float32 one of :func:`grasp_local_points`,
    unchanged: a point counts the same whichever grasps share its chunk.
    """
    counts = np.zeros(len(sel), dtype=np.int64)
    chunk = int(np.clip(_COLLISION_BLOCK // max(len(pts), 1), 16, 256))
    f_z, p_y, p_z = tests.f_z, tests.p_y, tests.p_z
    for c, sub in chunked_crops(tests.mid[sel], tests.radius[sel], pts, chunk):
        if sub.size == 0:
            continue
        k = sel[c]
        q = local_planes(pts_T[:, sub], tests.R32[k], tests.t32[k])
        x = q[:, 0]
        ay, az = np.abs(q[:, 1], out=q[:, 1]), np.abs(q[:, 2], out=q[:, 2])
        inside = (x >= tests.f_x_lo[k, None]) & (x <= tests.f_x_hi[k, None]) & (az <= f_z)
        inside &= (ay >= tests.f_y_lo[k, None]) & (ay <= tests.f_y_hi[k, None])  # fingers
        palm = (x < tests.p_x_hi[k, None]) & (x >= tests.p_x_lo[k, None]) & (ay <= p_y)
        palm &= az <= p_z
        inside |= palm
        counts[c] = np.add.reduce(inside.view(np.uint8), axis=1, dtype=np.int64)  # faster than count_nonzero
    return counts


def _box_corners(boxes: np.ndarray) -> np.ndarray:
    """(N, B, 2, 3) lo/hi boxes -> (N, B, 8, 3) corners."""
    sel = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])  # (8, 3) lo/hi choice per axis
    return np.stack([boxes[:, :, sel[:, a], a] for a in range(3)], axis=-1)
