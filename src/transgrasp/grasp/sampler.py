"""Antipodal 6-DoF parallel-jaw candidates on an object's point cloud (Dex-Net / GPD spirit).

The sampler is our stand-in for a pre-trained 6-DoF network (GraspNet-1Billion): it
proposes many collision-free, antipodal grasps and gives each a *task-agnostic* raw score
(antipodality + how much of the object sits between the pads). Like GraspNet's visual
confidence it has no notion of the vessel's axis or centre of mass, so on its own it does
not prefer upright, centred grasps — the failure mode the refiner corrects.

Procedure (vectorised over all rays/candidates):
1. draw ``n_seeds`` surface points ``p1`` with outward normals ``n1``;
2. per seed, closing directions ``d`` inside the friction cone around ``−n1``;
3. ray search along ``p1 + s d``, ``s ≤ stroke``: scipy ``cKDTree`` nearest-point queries at
   steps of ``ray_radius_m``; the opposite contact ``p2`` is the farthest hit whose outward
   normal lies inside the friction cone around ``d`` (the outer surface a closing pad meets first);
4. centre ``(p1 + p2)/2``, closing axis ``d``; sweep ``n_approaches`` approach directions
   around it (keeping those that come from the camera's side); push each to its contact
   depth: as deep as the palm allows, ``palm_margin_m`` short of the object's nearest
   point in the palm's footprint (fingertips ``depth = finger_length − that distance``);
5. reject width > stroke and grasps with fewer than ``min_points_between`` object points in
   the jaws, score the rest, and test collisions of fingers and palm with the scene cloud and the
   table plane in raw-score order until ``max_candidates`` collision-free ones are found. Stray
   sensor returns (a point with almost no other point near it, :func:`drop_isolated_points`) are
   not obstacles.

:func:`side_sweep_grasps` is the refiner's complement for upright vessels: a deterministic grid of side
grasps across the object's axis (every height, every approach direction, shallow tilts), which finds the
narrow free windows around a crowded vessel that random seeds rarely hit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from transgrasp.core.errors import FrameMismatchError, InputError
from transgrasp.core.grasp import GraspGroup
from transgrasp.geometry import ObjectGeometry, PointCloud, TablePlane, fit_object_frame
from transgrasp.geometry.fitting import MAX_COORDINATE_M
from transgrasp.grasp.contacts import JawContacts, jaw_contacts, revolution_contact_cloud
from transgrasp.grasp.gripper import GripperConfig, collision_scene, gripper_collides, local_planes

__all__ = [
    "AntipodalSampler",
    "SamplerConfig",
    "SideSweepConfig",
    "check_object_cloud",
    "check_object_geometry",
    "contact_depths",
    "drop_isolated_points",
    "sample_antipodal_grasps",
    "side_sweep_grasps",
    "side_sweep_poses",
    "side_sweep_raw",
    "voxel_downsample",
]


@dataclass
class SamplerConfig:
    """Antipodal sampler settings."""

    n_seeds: int = 256
    """Surface points drawn as first contacts."""
    n_closing_per_seed: int = 2
    """Closing directions per seed (the first is exactly −normal, the rest random inside the cone)."""
    n_approaches: int = 12
    """Approach directions swept around each closing axis (uniform in angle)."""
    depth_range_m: tuple[float, float] = (0.005, 0.04)
    """Allowed fingertip depth beyond the grasp centre (graspnetAPI ``depth``); see ``palm_margin_m``."""
    palm_margin_m: float = 0.005
    """Each candidate is pushed in until the palm is this far from the object (its contact depth)."""
    friction_mu: float = 0.5
    """Friction coefficient of the sampling cone (the scoring μ; the simulator uses 0.8 for rubber on glass)."""
    cone_fraction: float = 0.8
    """Closing directions are drawn within this fraction of the friction-cone half-angle."""
    ray_radius_m: float = 0.003
    """Ray search tube radius and step along the ray."""
    max_view_angle_deg: float = 90.0
    """Keep approaches within this angle of the camera ray to the grasp centre (90 = camera side)."""
    min_points_between: int = 5
    """Object points needed between the pads."""
    saturation_points: int = 60
    """Points between the pads at which the raw 'fill' term saturates at 1."""
    voxel_m: float = 0.003
    """Voxel size the object cloud is thinned to (0 = keep all)."""
    collision_voxel_m: float = 0.003
    """Voxel size of the scene cloud for collision tests (well below the 10 mm finger thickness)."""
    max_candidates: int = 1000
    """Keep at most this many candidates, highest raw score first."""
    max_evaluated: int = 3000
    """At most this many swept poses get contacts and a raw score (a seeded random subset beyond), bounding the cost."""
    table_clearance_m: float = 0.002
    """Box corners closer than this to the table collide."""
    isolated_radius_m: float = 0.006
    """Scene points with fewer than ``isolated_min_neighbours`` others within this radius are stray sensor returns
    and are not obstacles (:func:`drop_isolated_points`)."""
    isolated_min_neighbours: int = 2
    """See ``isolated_radius_m``; 0 keeps every scene point."""
    align_to_table: bool = True
    """With a table, start each approach sweep at straight down (the table's -normal made orthogonal to the closing
    axis), so the sweep holds the exact top-down and the exactly horizontal side approaches; off: an arbitrary
    phase per closing axis."""
    complete_by_symmetry: bool = True
    """With a surface-of-revolution ``geometry`` (``axis_method == "normals"``), sample on the visible points plus
    their 180° rotation about the axis with radial normals — the shape prior a learned 6-DoF network has of the
    unseen back. The raw score stays task-agnostic (it never looks at the axis or the centre of mass)."""
    seed: int = 0
    """Random seed; the same seed gives the same candidates."""
    gripper: GripperConfig = field(default_factory=GripperConfig)
    """The gripper whose geometry candidates must fit."""


def check_object_cloud(cloud: PointCloud, name: str = "object cloud", min_points: int = 10) -> None:
    """Raise a clear :class:`InputError` for an unusable object cloud."""
    if not isinstance(cloud, PointCloud):
        raise InputError(f"{name} must be a transgrasp.geometry.PointCloud, got {type(cloud).__name__}")
    if len(cloud) < min_points:
        raise InputError(
            f"{name} has {len(cloud)} points, need at least {min_points}; the object's depth is missing "
            "or its mask is empty — complete the depth or check the segmentation"
        )
    if cloud.normals is None:
        raise InputError(f"{name} has no normals; use cloud.with_knn_normals() (or transgrasp.geometry.knn_normals)")


def check_object_geometry(geometry: ObjectGeometry, name: str = "object geometry") -> None:
    """Raise a clear :class:`InputError` for an object frame the grasp stage cannot use (NaN, zero axis, far away)."""
    if not isinstance(geometry, ObjectGeometry):
        raise InputError(f"{name} must be a transgrasp.geometry.ObjectGeometry, got {type(geometry).__name__}")
    centroid = np.asarray(geometry.centroid, dtype=np.float64).reshape(-1)
    axis = np.asarray(geometry.axis, dtype=np.float64).reshape(-1)
    sizes = np.array([geometry.radius, geometry.height], dtype=np.float64)
    if centroid.shape != (3,) or not np.all(np.isfinite(centroid)) or np.abs(centroid).max() > MAX_COORDINATE_M:
        raise InputError(f"{name}: centroid must be a finite 3-vector in metres, got {geometry.centroid!r}")
    if axis.shape != (3,) or not np.all(np.isfinite(axis)) or abs(np.linalg.norm(axis) - 1.0) > 1e-3:
        raise InputError(f"{name}: axis must be a unit 3-vector, got {geometry.axis!r}; fit it with fit_object_frame")
    if not np.all(np.isfinite(sizes)) or np.any(sizes < 0) or np.any(sizes > MAX_COORDINATE_M):
        raise InputError(f"{name}: radius and height must be finite metres >= 0, got {sizes.tolist()}")


def voxel_downsample(
    points: np.ndarray, normals: np.ndarray | None, voxel_m: float
) -> tuple[np.ndarray, np.ndarray | None]:
    """One point per occupied voxel (the first in input order) — deterministic thinning."""
    if voxel_m <= 0 or len(points) == 0:
        return points, normals
    keys = np.floor(points / voxel_m).astype(np.int64)
    keys -= keys.min(axis=0)
    span = keys.max(axis=0) + 1
    # one int64 per voxel: a 1-D unique is several times faster than np.unique(axis=0) on rows
    flat = (keys[:, 0] * span[1] + keys[:, 1]) * span[2] + keys[:, 2]
    _, first = np.unique(flat, return_index=True)
    first = np.sort(first)
    return points[first], (None if normals is None else normals[first])


def drop_isolated_points(points: np.ndarray, radius_m: float, min_neighbours: int) -> np.ndarray:
    """(P', 3) ``points`` less the isolated ones: those with fewer than ``min_neighbours`` other points in the
    3 × 3 × 3 block of cubic cells of side ``radius_m`` around their own cell (every point within ``radius_m`` of a
    point is in its block, none farther than ``2 √3 radius_m``; a block, not a ball, keeps it to a few sorted
    look-ups).

    A depth sensor's stray returns around glass — flying pixels on a rim, the background seen through or past a
    vessel, the tail of the table's noise just above the clearance — come one at a time, centimetres from any
    other return, while every surface the gripper could hit (an opaque object, a glass neighbour's model, even a
    pipette a few pixels wide) is seen by many returns a few millimetres apart. Two stray returns in a palm's
    volume would otherwise veto a grasp. ``min_neighbours <= 0`` or ``radius_m <= 0`` keeps every point.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if min_neighbours <= 0 or radius_m <= 0 or len(pts) == 0:
        return pts
    keys = np.floor(pts / radius_m).astype(np.int64)
    keys -= keys.min(axis=0) - 1  # a free cell on every side: neighbour keys never wrap
    span = keys.max(axis=0) + 2
    flat = (keys[:, 0] * span[1] + keys[:, 1]) * span[2] + keys[:, 2]
    cells, inverse, per_cell = np.unique(flat, return_inverse=True, return_counts=True)
    around = per_cell.copy()  # the points of the 27-cell block, each point itself included
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                if dx == dy == dz == 0:
                    continue
                nb = cells + (dx * span[1] + dy) * span[2] + dz
                at = np.minimum(np.searchsorted(cells, nb), len(cells) - 1)
                around += np.where(cells[at] == nb, per_cell[at], 0)
    return pts[around[inverse.reshape(-1)] - 1 >= min_neighbours]


def _perpendicular_basis(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.where(np.abs(d[:, :1]) < 0.9, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    u = np.cross(d, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return u, np.cross(d, u)


def sample_antipodal_grasps(
    cloud: PointCloud,
    cfg: SamplerConfig | None = None,
    *,
    scene_points: np.ndarray | None = None,
    table: TablePlane | None = None,
    object_id: int = -1,
    geometry: ObjectGeometry | None = None,
) -> GraspGroup:
    """Antipodal candidates on one object, raw task-agnostic score in the score column.

    Args:
        cloud: the object's points and outward (camera-facing) unit normals, frame "cam".
        cfg: sampler settings (defaults if None).
        scene_points: (P, 3) the whole scene in the cloud's frame, for collisions (the object
            cloud alone when None).
        table: the support plane in the cloud's frame, or None.
        object_id: written to every candidate's ``object_id`` column.
        geometry: the object's fitted frame for ``cfg.complete_by_symmetry`` (fitted here when None).

    Returns:
        GraspGroup (frame of the cloud), sorted by raw score, at most ``cfg.max_candidates``;
        empty when nothing fits (the caller decides whether that is a refusal).
    """
    cfg = cfg or SamplerConfig()
    check_object_cloud(cloud)
    if table is not None and table.frame != cloud.frame:
        raise FrameMismatchError(f"table plane is in {table.frame!r} but the cloud is in {cloud.frame!r}")
    if cfg.n_seeds < 1 or cfg.n_closing_per_seed < 1 or cfg.n_approaches < 1:
        raise InputError("SamplerConfig n_seeds, n_closing_per_seed and n_approaches must be >= 1")
    if not 0 <= cfg.depth_range_m[0] <= cfg.depth_range_m[1]:
        raise InputError(f"SamplerConfig.depth_range_m must be (lo, hi) with 0 <= lo <= hi, got {cfg.depth_range_m}")
    g = cfg.gripper
    rng = np.random.default_rng(cfg.seed)
    assert cloud.normals is not None  # checked above; narrows the type
    pts, nrm = voxel_downsample(cloud.points, cloud.normals, cfg.voxel_m)
    assert nrm is not None
    nrm = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
    n_visible = len(pts)
    if geometry is not None:
        check_object_geometry(geometry)
    if geometry is not None and geometry.frame != cloud.frame:
        raise FrameMismatchError(f"geometry is in {geometry.frame!r} but the cloud is in {cloud.frame!r}")
    if cfg.complete_by_symmetry and geometry is None:
        try:
            geometry = fit_object_frame(cloud, up_hint=None if table is None else table.normal)
        except InputError:
            geometry = None  # too few points for a frame: sample on the visible points only
    if cfg.complete_by_symmetry and geometry is not None and geometry.axis_method == "normals":
        pts, nrm = revolution_contact_cloud(pts, np.asarray(geometry.centroid), np.asarray(geometry.axis))
    scene = pts if scene_points is None else np.asarray(scene_points, dtype=np.float64).reshape(-1, 3)
    if not np.all(np.isfinite(scene)):
        raise InputError("scene_points contain NaN/inf; drop invalid pixels before sampling")
    if np.abs(scene).max(initial=0.0) > MAX_COORDINATE_M:
        raise InputError(
            f"scene_points reach beyond {MAX_COORDINATE_M:g} m; they are metres (millimetres? divide by 1000)"
        )
    if scene_points is not None and len(pts) > n_visible:
        scene = np.concatenate([scene, pts[n_visible:]])
    if table is not None:  # the plane test covers the table; its points would only cost time
        scene = scene[table.height_of(scene) > cfg.table_clearance_m]
    scene, _ = voxel_downsample(scene, None, cfg.collision_voxel_m)
    # crop the scene to where a gripper around this object can reach (and a little more, for the stray-point test)
    reach = np.linalg.norm(pts.max(0) - pts.min(0)) / 2 + g.finger_length_m + g.palm_depth_m + g.palm_width_m / 2
    scene = scene[np.linalg.norm(scene - pts.mean(0), axis=1) < reach + cfg.isolated_radius_m]
    scene = drop_isolated_points(scene, cfg.isolated_radius_m, cfg.isolated_min_neighbours)
    scene = scene[np.linalg.norm(scene - pts.mean(0), axis=1) < reach]

    # 1-2: seeds and closing directions inside the cone around the inward normal
    seeds = rng.choice(len(pts), size=min(cfg.n_seeds, len(pts)), replace=False)
    p1 = np.repeat(pts[seeds], cfg.n_closing_per_seed, axis=0)
    inward = -np.repeat(nrm[seeds], cfg.n_closing_per_seed, axis=0)
    u, v = _perpendicular_basis(inward)
    tilt = rng.uniform(0.0, cfg.cone_fraction * np.arctan(cfg.friction_mu), len(p1))
    tilt[:: cfg.n_closing_per_seed] = 0.0
    phase = rng.uniform(0.0, 2 * np.pi, len(p1))
    d = np.cos(tilt)[:, None] * inward + np.sin(tilt)[:, None] * (
        np.cos(phase)[:, None] * u + np.sin(phase)[:, None] * v
    )
    d /= np.linalg.norm(d, axis=1, keepdims=True)

    # 3: ray search for the opposite contact
    tree = cKDTree(pts)
    steps = np.arange(cfg.ray_radius_m, g.stroke_m + 1e-9, cfg.ray_radius_m)
    samples = p1[:, None, :] + steps[None, :, None] * d[:, None, :]
    dist, idx = tree.query(samples.reshape(-1, 3), k=1, distance_upper_bound=cfg.ray_radius_m)
    dist = dist.reshape(len(p1), len(steps))
    idx = idx.reshape(len(p1), len(steps))
    hit = np.isfinite(dist)
    safe_idx = np.where(hit, idx, 0)
    # the far contact must be antipodal too: its outward normal within the friction cone of +d
    hit &= np.einsum("rsi,ri->rs", nrm[safe_idx], d) >= np.cos(np.arctan(cfg.friction_mu))
    has = hit.any(axis=1)
    last = len(steps) - 1 - np.argmax(hit[:, ::-1], axis=1)
    p2 = pts[safe_idx[np.arange(len(p1)), last]]
    span = np.einsum("ri,ri->r", p2 - p1, d)
    ray_ok = has & (span > 2 * cfg.ray_radius_m)
    p1, p2, d, span = p1[ray_ok], p2[ray_ok], d[ray_ok], span[ray_ok]
    widths = span + 2 * g.clearance_m
    ok_w = (widths <= g.stroke_m) & (widths >= g.min_width_m)
    p1, p2, d, widths = p1[ok_w], p2[ok_w], d[ok_w], widths[ok_w]
    if len(p1) == 0:
        return GraspGroup(frame=cloud.frame)

    # 4: approach sweep around each closing axis, depths
    centres = (p1 + p2) / 2
    u, v = _perpendicular_basis(d)
    if table is not None and cfg.align_to_table:
        # start the sweep at "straight down" (the table's -normal, made orthogonal to the closing axis): the sweep
        # then holds the exact top-down approach and, a quarter turn on, the exactly horizontal side approaches,
        # the two a lab vessel is best grasped by (an arbitrary phase leaves them up to half a step off)
        down = -table.normal[None, :] - (d @ -table.normal)[:, None] * d
        norm = np.linalg.norm(down, axis=1, keepdims=True)
        ok_down = norm[:, 0] > 1e-6
        u = np.where(ok_down[:, None], down / np.maximum(norm, 1e-12), u)
        v = np.where(ok_down[:, None], np.cross(d, u), v)
    phis = 2 * np.pi * np.arange(cfg.n_approaches) / cfg.n_approaches
    a = np.cos(phis)[None, :, None] * u[:, None, :] + np.sin(phis)[None, :, None] * v[:, None, :]  # (R, A, 3)
    a = a.reshape(-1, 3)
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    y = np.repeat(d, cfg.n_approaches, axis=0)
    c = np.repeat(centres, cfg.n_approaches, axis=0)
    w = np.repeat(widths, cfg.n_approaches)
    view = c / np.maximum(np.linalg.norm(c, axis=1, keepdims=True), 1e-9)
    fwd = np.einsum("ni,ni->n", a, view) >= np.cos(np.deg2rad(cfg.max_view_angle_deg)) - 1e-9
    a, y, c, w = a[fwd], y[fwd], c[fwd], w[fwd]
    if len(a) > cfg.max_evaluated:
        pick = np.sort(rng.choice(len(a), size=cfg.max_evaluated, replace=False))
        a, y, c, w = a[pick], y[pick], c[pick], w[pick]
    R = np.stack([a, y, np.cross(a, y)], axis=2)
    depths = contact_depths(pts, R, c, w, g, cfg.depth_range_m, cfg.palm_margin_m, table)

    # 5: contacts and raw score (object only), then collisions in raw-score order until enough are free
    con = jaw_contacts(pts, nrm, R, c, w, depths, g)
    good = con.valid & (con.n_between >= cfg.min_points_between)
    if not np.any(good):
        return GraspGroup(frame=cloud.frame)
    R, c, w, depths = R[good], c[good], w[good], depths[good]
    normals = con.normals[good]
    closing = R[:, :, 1]
    antipodality = np.clip(
        np.minimum(np.einsum("ni,ni->n", normals[:, 0], -closing), np.einsum("ni,ni->n", normals[:, 1], closing)), 0, 1
    )
    fill = np.clip(con.n_between[good] / cfg.saturation_points, 0.0, 1.0)
    raw = 0.5 * antipodality + 0.5 * fill
    order = np.argsort(-raw, kind="stable")
    free_parts: list[np.ndarray] = []
    n_free = 0
    prepared = collision_scene(scene, table, cfg.table_clearance_m)  # once for every batch
    # the first max_candidates free ones in raw-score order are the same whatever the batch (each grasp's test is its
    # own): large batches, few calls
    for start in range(0, len(order), _COLLISION_BATCH):
        batch = order[start: start + _COLLISION_BATCH]
        coll = gripper_collides(prepared, R[batch], c[batch], w[batch], depths[batch], g, table,
                                table_clearance_m=cfg.table_clearance_m,
                                margin_m=0.5 * np.sqrt(3) * cfg.collision_voxel_m)
        free_parts.append(batch[~coll])
        n_free += int((~coll).sum())
        if n_free >= cfg.max_candidates:
            break
    sel = np.concatenate(free_parts)[: cfg.max_candidates] if free_parts else np.zeros(0, dtype=np.int64)
    return GraspGroup.from_poses(
        R[sel], c[sel], widths_m=w[sel], scores=raw[sel], heights_m=g.finger_width_m, depths_m=depths[sel],
        object_ids=object_id, frame=cloud.frame, check=False,
    )


_COLLISION_BATCH = 1024
""":func:`sample_antipodal_grasps` tests collisions this many candidates at a time, in raw-score order, until
``max_candidates`` are free (the good candidates of an object rarely fill more than one batch)."""


def contact_depths(
    points: np.ndarray,
    rotations: np.ndarray,
    translations: np.ndarray,
    widths_m: np.ndarray,
    gripper: GripperConfig,
    depth_range_m: tuple[float, float],
    palm_margin_m: float,
    table: TablePlane | None = None,
    table_margin_m: float = 0.004,
) -> np.ndarray:
    """(N,) fingertip depth that brings the palm ``palm_margin_m`` short of the object.

    The object's farthest point toward the gripper (``−q_x``) inside the palm's footprint
    (``|q_y| ≤ palm_width/2``, ``|q_z| ≤ palm_height/2``) fixes how far the finger roots
    may come: ``depth = finger_length − extent − margin``. With a table, a downward approach
    also stops with the fingertips' lowest corner ``table_margin_m`` above the plane (a lying
    vessel grasped from above). Clipped to ``depth_range_m``.
    """
    n = rotations.shape[0]
    extent = np.zeros(n)
    pts_T = np.ascontiguousarray(np.asarray(points, dtype=np.float32).T)
    R32, t32 = rotations.astype(np.float32), translations.astype(np.float32)
    chunk = int(np.clip(2**17 // max(pts_T.shape[1], 1), 8, 256))
    for start in range(0, n if pts_T.shape[1] else 0, chunk):
        sl = slice(start, min(n, start + chunk))
        q = local_planes(pts_T, R32[sl], t32[sl])  # the float32 values of grasp_local_points, as planes
        foot = (np.abs(q[:, 1]) <= gripper.palm_width_m / 2) & (np.abs(q[:, 2]) <= gripper.palm_height_m / 2)
        # max(where(foot, -x, 0)) as -min(where(foot, x, 0)), without negating the plane (negation is exact; at
        # most the sign of a zero extent differs, and finger_length - (+-0) - margin is the same float)
        extent[sl] = np.maximum(-np.where(foot, q[:, 0], 0.0).min(axis=1), 0.0)
    depth = gripper.finger_length_m - extent - palm_margin_m
    if table is not None and n:
        up = table.normal
        down_rate = -(rotations[:, :, 0] @ up)  # height lost per metre of depth
        y_reach = np.abs(rotations[:, :, 1] @ up) * (np.asarray(widths_m) / 2 + gripper.finger_thickness_m)
        z_reach = np.abs(rotations[:, :, 2] @ up) * gripper.finger_width_m / 2
        room = table.height_of(translations) - y_reach - z_reach - table_margin_m
        limit = np.where(down_rate > 1e-6, room / np.maximum(down_rate, 1e-6), np.inf)
        depth = np.minimum(depth, limit)
    return np.clip(depth, depth_range_m[0], depth_range_m[1])


class AntipodalSampler:
    """Holds a :class:`SamplerConfig`; ``sampler(cloud, scene_points=..., table=...)`` samples."""

    def __init__(self, cfg: SamplerConfig | None = None) -> None:
        self.cfg = cfg or SamplerConfig()

    def __call__(
        self,
        cloud: PointCloud,
        *,
        scene_points: np.ndarray | None = None,
        table: TablePlane | None = None,
        object_id: int = -1,
        geometry: ObjectGeometry | None = None,
    ) -> GraspGroup:
        return sample_antipodal_grasps(cloud, self.cfg, scene_points=scene_points, table=table, object_id=object_id,
                                       geometry=geometry)


@dataclass
class SideSweepConfig:
    """A deterministic sweep of side grasps across an upright object's axis (see :func:`side_sweep_grasps`)."""

    enabled: bool = True
    """Propose the sweep's grasps (the refiner adds them to the candidates it is given; False: only those)."""
    height_step_m: float = 0.010
    """Spacing of the grasp heights along the axis (half a pad width), centred on the object frame's centroid."""
    azimuth_step_deg: float = 5.0
    """Spacing of the approach directions around the axis."""
    elevations_deg: tuple[float, ...] = (0.0, 10.0, 20.0)
    """Approach tilts from perpendicular to the axis (positive: coming from above); the antipodal sampler's
    approach sweep adds coarser tilts."""
    max_view_angle_deg: float = 90.0
    """Keep approaches within this angle of the camera ray to the grasp centre (90 = camera side)."""
    min_points_between: int = 5
    """Object points needed between the pads (as :class:`SamplerConfig`)."""
    saturation_points: int = 60
    """Points between the pads at which the raw 'fill' term saturates at 1 (as :class:`SamplerConfig`)."""
    depth_range_m: tuple[float, float] = (0.005, 0.04)
    """Allowed fingertip depth beyond the grasp centre (as :class:`SamplerConfig`)."""
    palm_margin_m: float = 0.005
    """The palm stops this far short of the object (as :class:`SamplerConfig`)."""


def side_sweep_poses(
    points: np.ndarray,
    geometry: ObjectGeometry,
    cfg: SideSweepConfig,
    gripper: GripperConfig,
    *,
    table: TablePlane | None = None,
    height_window_m: tuple[float, float] | None = None,
    with_depths: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The poses of :func:`side_sweep_grasps` before their pad contacts are judged: ``(R (N, 3, 3), centres (N, 3),
    widths (N,), depths (N,))`` in grid order, every pose centred and opened to fit the stroke and pushed to its
    contact depth (``with_depths=False``: NaN, for a caller that computes :func:`contact_depths` itself, with
    ``cfg.depth_range_m`` and ``cfg.palm_margin_m``, where it needs them). :func:`side_sweep_raw` on their
    :func:`jaw_contacts` gives which of them the sweep keeps and their raw score; the refiner defers both to the
    poses its ranking reaches."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    empty = (np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0))
    if not cfg.enabled or len(pts) < 2:
        return empty
    if cfg.height_step_m <= 0 or cfg.azimuth_step_deg <= 0:
        raise InputError("SideSweepConfig height_step_m and azimuth_step_deg must be > 0")
    g = gripper
    centroid = np.asarray(geometry.centroid, dtype=np.float64)
    axis = np.asarray(geometry.axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    up_ref = axis if table is None else np.asarray(table.normal, dtype=np.float64)
    if axis @ up_ref < 0:
        axis = -axis
    s = (pts - centroid) @ axis
    half_band = g.finger_width_m / 2
    k_lo = int(np.ceil((s.min() + half_band) / cfg.height_step_m - 1e-9))
    k_hi = int(np.floor((s.max() - half_band) / cfg.height_step_m + 1e-9))
    if k_hi < k_lo:
        return empty
    heights = cfg.height_step_m * np.arange(k_lo, k_hi + 1)
    if height_window_m is not None:
        heights = heights[(heights >= height_window_m[0] - 1e-9) & (heights <= height_window_m[1] + 1e-9)]
        if heights.size == 0:
            return empty
    # azimuth 0 faces the camera (at the frame's origin), so the sweep is the same whatever the object's basis
    toward_cam = -centroid - ((-centroid) @ axis) * axis
    if np.linalg.norm(toward_cam) < 1e-9:
        toward_cam = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 = toward_cam / np.linalg.norm(toward_cam)
    e2 = np.cross(axis, e1)
    phis = np.deg2rad(np.arange(0.0, 360.0 - 1e-9, cfg.azimuth_step_deg))
    elev = np.deg2rad(np.asarray(cfg.elevations_deg, dtype=np.float64).reshape(-1))
    hh, ee, pp = np.meshgrid(heights, elev, phis, indexing="ij")
    hh, ee, pp = hh.reshape(-1), ee.reshape(-1), pp.reshape(-1)
    radial = np.cos(pp)[:, None] * e1 + np.sin(pp)[:, None] * e2  # from the axis toward the gripper
    a = -np.cos(ee)[:, None] * radial - np.sin(ee)[:, None] * axis  # approach: toward the object (down when e > 0)
    y = np.cross(axis[None, :], radial)  # closing axis: horizontal, perpendicular to the approach
    z = np.cross(a, y)
    c = centroid + hh[:, None] * axis
    view = c / np.maximum(np.linalg.norm(c, axis=1, keepdims=True), 1e-9)
    fwd = np.einsum("ni,ni->n", a, view) >= np.cos(np.deg2rad(cfg.max_view_angle_deg)) - 1e-9
    R = np.stack([a, y, z], axis=2)[fwd]
    c = c[fwd]
    if len(R) == 0:
        return empty
    # The poses of one (height, tilt) group share their centre's height h and tilt e. Their z axis is
    # -cos(e) axis + sin(e) radial, so a point at axial offset s - h and distance rho from the axis has
    # |q_z| >= cos(e) |s - h| - |sin(e)| rho: only the points of a slab around h can lie in a group's pad band (or
    # palm footprint), and each step below looks at that slab alone. local_planes gives every point's coordinates
    # bit for bit whichever others share the call, so the result is that of the whole cloud.
    group = (np.arange(len(heights))[:, None, None] * len(elev) + np.arange(len(elev))[None, :, None]
             + np.zeros((1, 1, len(phis)), dtype=np.int64)).reshape(-1)[fwd]
    rho = float(np.linalg.norm((pts - centroid) - s[:, None] * axis, axis=1).max())
    slack = 1e-4  # metres, far above float32 rounding of the local coordinates

    def slabs(half_extent_m: float, groups: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """(pose indices, point indices) per group present in ``groups``: points that can have |q_z| <= half."""
        out = []
        for gi in np.unique(groups):
            h, e = heights[gi // len(elev)], elev[gi % len(elev)]
            poses = np.flatnonzero(groups == gi)
            if np.cos(e) < 0.1:  # near-vertical approaches: no useful slab
                out.append((poses, np.arange(len(pts))))
                continue
            half = (half_extent_m + abs(np.sin(e)) * rho) / np.cos(e) + slack
            out.append((poses, np.flatnonzero(np.abs(s - h) <= half)))
        return out

    # centre and width: the object's extreme points along the closing axis inside the pads' band
    pts_T = np.ascontiguousarray(pts.T.astype(np.float32))
    lo = np.full(len(R), np.inf)
    hi = np.full(len(R), -np.inf)
    R32, c32 = R.astype(np.float32), c.astype(np.float32)
    for poses, near in slabs(half_band, group):
        if near.size == 0:
            continue
        sub_T = np.ascontiguousarray(pts_T[:, near])
        chunk = int(np.clip(2**17 // near.size, 8, 256))
        for start in range(0, len(poses), chunk):
            sl = poses[start: start + chunk]
            q = local_planes(sub_T, R32[sl], c32[sl])
            band = (np.abs(q[:, 2]) <= half_band) & (np.abs(q[:, 0]) <= g.finger_length_m)
            lo[sl] = np.where(band, q[:, 1], np.inf).min(axis=1)
            hi[sl] = np.where(band, q[:, 1], -np.inf).max(axis=1)
    found = np.isfinite(lo) & np.isfinite(hi)
    R, c, lo, hi, group = R[found], c[found], lo[found], hi[found], group[found]
    c = c + ((lo + hi) / 2)[:, None] * R[:, :, 1]  # moves c across the axis only: the slabs still hold
    w = (hi - lo) + 2 * g.clearance_m
    fits = (w <= g.stroke_m) & (w >= g.min_width_m)
    R, c, w, group = R[fits], c[fits], w[fits], group[fits]
    if len(R) == 0:
        return empty
    depths = np.full(len(R), np.nan)
    # contact_depths looks at the palm's footprint, |q_z| <= palm_height / 2
    for poses, near in slabs(g.palm_height_m / 2, group) if with_depths else []:
        depths[poses] = contact_depths(pts[near], R[poses], c[poses], w[poses], g, cfg.depth_range_m,
                                       cfg.palm_margin_m, table)
    return R, c, w, depths


def side_sweep_raw(
    contacts: JawContacts, rotations: np.ndarray, cfg: SideSweepConfig
) -> tuple[np.ndarray, np.ndarray]:
    """``(keep, raw)`` of swept poses from their pad contacts (:func:`jaw_contacts` of the poses of
    :func:`side_sweep_poses` on the same cloud): ``keep`` (N,) bool — both pads touch the object with
    ``min_points_between`` points between them; ``raw`` (N,) the sampler's raw score (antipodality and fill),
    meaningful where ``keep``."""
    good = contacts.valid & (contacts.n_between >= cfg.min_points_between)
    closing = rotations[:, :, 1]
    normals_c = contacts.normals
    with np.errstate(invalid="ignore"):
        antipodality = np.clip(np.minimum(np.einsum("ni,ni->n", normals_c[:, 0], -closing),
                                          np.einsum("ni,ni->n", normals_c[:, 1], closing)), 0, 1)
    fill = np.clip(contacts.n_between / cfg.saturation_points, 0.0, 1.0)
    return good, 0.5 * antipodality + 0.5 * fill


def side_sweep_grasps(
    points: np.ndarray,
    normals: np.ndarray,
    geometry: ObjectGeometry,
    cfg: SideSweepConfig,
    gripper: GripperConfig,
    *,
    table: TablePlane | None = None,
    frame: str = "cam",
    object_id: int = -1,
    height_window_m: tuple[float, float] | None = None,
) -> GraspGroup:
    """Side grasps whose closing line crosses the object's axis, on a grid of heights × azimuths × tilts.

    Random antipodal seeds reach a crowded vessel's few free approach windows (a gap of 10–20° between two
    neighbours) only by chance, and the sampler's approach sweep steps 30° at a time; this grid covers every
    height of the object (``height_step_m``), every approach direction around it (``azimuth_step_deg``, camera
    side) and the shallow tilts (``elevations_deg``) a side grasp of an upright vessel is best made with. Each
    pose is centred between the object's extreme points along its closing axis inside the pads' band, opened to
    that span plus the clearance, pushed to its contact depth (:func:`contact_depths`) and kept when both pads
    touch the object with ``min_points_between`` points between them. The score column holds the sampler's
    task-agnostic raw score (antipodality and fill). Nothing is tested for collisions here: the refiner's gates
    do that for every candidate, approach path included.

    Args:
        points, normals: (P, 3) the object's contact cloud (its model surface, or the visible points with their
            completed back) and outward unit normals, in ``frame``.
        geometry: the object's frame (centroid, unit axis); the axis is turned to point up (toward the table's
            normal when a table is given).
        cfg: sweep settings; gripper: the gripper whose pads and stroke the grasps must fit.
        table: the support plane (same frame), for the depth limit of downward approaches.
        height_window_m: only heights (along the axis, from the centroid) in ``[lo, hi]``, e.g. where the
            refiner's centre-of-mass gate can pass them; None: the object's whole height.

    Returns:
        GraspGroup in ``frame`` (empty when ``cfg.enabled`` is False or nothing fits), in grid order.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    nrm = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    R, c, w, depths = side_sweep_poses(pts, geometry, cfg, gripper, table=table, height_window_m=height_window_m)
    if len(R) == 0:
        return GraspGroup(frame=frame)
    con = jaw_contacts(pts, nrm, R, c, w, depths, gripper)
    good, raw = side_sweep_raw(con, R, cfg)
    if not np.any(good):
        return GraspGroup(frame=frame)
    return GraspGroup.from_poses(
        R[good], c[good], widths_m=w[good], scores=raw[good], heights_m=gripper.finger_width_m,
        depths_m=depths[good], object_ids=object_id, frame=frame, check=False,
    )
