"""The refiner's side sweep is lazy: its poses' pad contacts and raw score wait for the ranking to reach them, and the
pose grid looks only at the slab of the cloud each (height, tilt) can touch. Both must change nothing: checked
against the eager sweep (``side_sweep_grasps``) handed in as ordinary candidates, and against the whole-cloud
computation of the grid."""

from __future__ import annotations

import numpy as np
import pytest

from transgrasp.core.grasp import GraspGroup
from transgrasp.geometry import ObjectGeometry, PointCloud, TablePlane
from transgrasp.grasp import RefineConfig, score_grasps
from transgrasp.grasp.gripper import GripperConfig, local_planes
from transgrasp.grasp.sampler import (
    SideSweepConfig,
    contact_depths,
    side_sweep_grasps,
    side_sweep_poses,
    voxel_downsample,
)

# camera frame: x right, y down, z forward; table y = 0.10 (up = -y); a 70 mm wide, 120 mm tall vessel 0.55 m away
UP = np.array([0.0, -1.0, 0.0])
TABLE = TablePlane(UP, 0.10)
R_M, H_M = 0.035, 0.12
CENTRE = np.array([0.02, 0.10 - H_M / 2, 0.55])


def _front_half(seed: int, noise_m: float = 0.0007) -> tuple[PointCloud, ObjectGeometry]:
    """The camera-facing half of an upright cylinder (what a sensor sees) with a lost band: side poses there find
    too few points between the pads (or both pads on one spot) and are not candidates of the sweep."""
    rng = np.random.default_rng(seed)
    t = np.linspace(np.pi * 1.05, np.pi * 1.95, 40)  # around -z: toward the camera
    s = np.linspace(-H_M / 2, H_M / 2, 41)
    T, S = np.meshgrid(t, s)
    radial = np.stack([np.cos(T), np.zeros_like(T), np.sin(T)], -1).reshape(-1, 3)
    pts = CENTRE + S.reshape(-1, 1) * UP + R_M * radial + rng.normal(0.0, noise_m, (radial.shape[0], 3))
    # a band the sensor lost at 20 mm above the centre (a label, a reflection): three returns left in it
    lost = np.flatnonzero(np.abs(S.reshape(-1) - 0.02) < 0.012)
    keep = np.setdiff1d(np.arange(len(pts)), rng.choice(lost, len(lost) - 3, replace=False))
    pts, radial = pts[keep], radial[keep]
    geo = ObjectGeometry(centroid=CENTRE.copy(), axis=UP.copy(), radius=R_M, height=H_M,
                         extents=np.array([H_M, 2 * R_M, 2 * R_M]), axis_method="model")
    return PointCloud(pts, radial), geo


def _clutter(seed: int) -> np.ndarray:
    """A few opaque neighbours (dense boxes of points) around the vessel, so collisions cut the ranking."""
    rng = np.random.default_rng(seed + 100)
    out = []
    for _ in range(4):
        ang = rng.uniform(0, 2 * np.pi)
        foot = CENTRE - UP * (H_M / 2) + 0.17 * np.array([np.cos(ang), 0.0, np.sin(ang)])
        xs, hs, zs = np.meshgrid(np.arange(-0.012, 0.012, 0.003), np.arange(0.0, 0.15, 0.003),
                                 np.arange(-0.012, 0.012, 0.003))
        out.append(foot + np.column_stack([xs.ravel(), np.zeros(xs.size), zs.ravel()]) + hs.reshape(-1, 1) * UP)
    return np.concatenate(out)


def _given(seed: int) -> GraspGroup:
    """Generator-like candidates: side grasps around the centre at random heights, raw scores in (0, 1)."""
    rng = np.random.default_rng(seed + 200)
    R, t = [], []
    for _ in range(30):
        phi = rng.uniform(np.pi * 1.2, np.pi * 1.8)
        radial = np.array([np.cos(phi), 0.0, np.sin(phi)])
        a = -radial
        y = np.cross(UP, radial)
        R.append(np.stack([a, y, np.cross(a, y)], axis=1))
        t.append(CENTRE + rng.uniform(-0.03, 0.03) * UP)
    return GraspGroup.from_poses(np.array(R), np.array(t), widths_m=np.full(30, 2 * R_M + 0.01),
                                 scores=rng.uniform(0.1, 0.9, 30), depths_m=0.02)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_lazy_sweep_chooses_as_the_eager_sweep_handed_in(seed: int) -> None:
    cloud, geo = _front_half(seed)
    scene = np.concatenate([cloud.points, _clutter(seed)])
    given = _given(seed)
    cfg = RefineConfig(top_k=10)
    g = cfg.gripper
    # the eager reference: every swept pose's contacts judged up front (side_sweep_grasps), the kept ones handed in
    # as ordinary candidates after the given ones, the refiner's own sweep off, every candidate scored (no bound)
    # on the refiner's own contact cloud (voxel-downsampled), at the heights its centre-of-mass gate can pass
    pts, nrm = voxel_downsample(cloud.points, cloud.normals, cfg.voxel_m)
    assert nrm is not None
    lim = cfg.gates.max_centroid_offset_m
    eager = side_sweep_grasps(pts, nrm, geo, cfg.side_sweep, g, table=TABLE, height_window_m=(-lim, lim))
    poses = side_sweep_poses(pts, geo, cfg.side_sweep, g, table=TABLE, height_window_m=(-lim, lim))
    assert 0 < len(eager) < len(poses[0])  # the scene does drop swept poses
    both = GraspGroup(np.concatenate([given.array, eager.array]), frame=given.frame)
    ref_cfg = RefineConfig(top_k=None, side_sweep=SideSweepConfig(enabled=False))
    ref = score_grasps(both, cloud, geo, ref_cfg, scene_points=scene, table=TABLE)
    for top_k in (10, None):
        lazy = score_grasps(given, cloud, geo, RefineConfig(top_k=top_k), scene_points=scene, table=TABLE)
        assert len(ref.order) > 0 and len(lazy.order) > 0
        a, b = lazy.choose(), ref.choose()
        np.testing.assert_array_equal(a.rotation, b.rotation)  # type: ignore[union-attr]
        np.testing.assert_array_equal(a.translation, b.translation)  # type: ignore[union-attr]
        assert a.width == b.width and a.score == b.score  # type: ignore[union-attr]
        k = min(10, len(ref.order))
        np.testing.assert_array_equal(lazy.grasps.array[lazy.order[:k], 1:], ref.grasps.array[ref.order[:k], 1:])
        np.testing.assert_array_equal(lazy.components["final"][lazy.order[:k]], ref.components["final"][ref.order[:k]])
    # exhaustive: the very candidate list of the eager sweep, every component equal
    full = score_grasps(given, cloud, geo, RefineConfig(top_k=None), scene_points=scene, table=TABLE)
    np.testing.assert_array_equal(full.grasps.array, both.array)
    for name, v in ref.components.items():
        if name != "swept":
            np.testing.assert_array_equal(full.components[name], v, err_msg=name)
    for name, v in ref.failures.items():
        np.testing.assert_array_equal(full.failures[name], v, err_msg=name)
    # and the bound does skip work: some swept poses were never reached (their raw score not computed)
    fast = score_grasps(given, cloud, geo, cfg, scene_points=scene, table=TABLE)
    swept = fast.components["swept"] == 1
    assert np.isnan(fast.components["raw"][swept]).sum() > swept.sum() // 4
    # which is safe because the bound the ranking kept for a swept pose it never reached is at least the final
    # score that pose has once everything about it is computed (the exhaustive run, rows matched by pose)
    # (an unreached pose's score and depth columns hold 0: match on width, height, rotation, translation, id)
    pose = np.r_[1:3, 4:full.grasps.array.shape[1]]
    rows = {r.tobytes(): i for i, r in enumerate(full.grasps.array[:, pose])}
    unreached = np.flatnonzero(swept & np.isnan(fast.components["raw"]))
    assert np.all(fast.grasps.scores[unreached] == 0) and np.all(fast.grasps.depths[unreached] == 0)
    pairs = [(i, rows[fast.grasps.array[i, pose].tobytes()]) for i in unreached
             if fast.grasps.array[i, pose].tobytes() in rows]
    bound = fast.components["upper_bound"][[i for i, _ in pairs]]
    final = full.components["final"][[j for _, j in pairs]]
    scored = np.isfinite(final)
    assert scored.sum() > 20 and np.all(bound[scored] >= final[scored])


def test_sweep_poses_equal_the_whole_cloud_grid() -> None:
    """The slab crop per (height, tilt) gives bit for bit what every point of the cloud gives."""
    cloud, geo = _front_half(3, noise_m=0.002)
    g = GripperConfig()
    cfg = SideSweepConfig(elevations_deg=(0.0, 10.0, 20.0, 45.0), azimuth_step_deg=7.5)
    R, c, w, d = side_sweep_poses(cloud.points, geo, cfg, g, table=TABLE)
    assert len(R) > 100
    # the whole-cloud computation of the same poses: the uncentred centre is on the axis at the pose's height
    h = (c - CENTRE) @ UP
    c0 = CENTRE + h[:, None] * UP
    q = local_planes(np.ascontiguousarray(cloud.points.T.astype(np.float32)), R.astype(np.float32),
                     c0.astype(np.float32))
    band = (np.abs(q[:, 2]) <= g.finger_width_m / 2) & (np.abs(q[:, 0]) <= g.finger_length_m)
    lo = np.where(band, q[:, 1], np.inf).min(axis=1).astype(np.float64)
    hi = np.where(band, q[:, 1], -np.inf).max(axis=1).astype(np.float64)
    np.testing.assert_allclose(w, (hi - lo) + 2 * g.clearance_m, rtol=0, atol=1e-12)
    np.testing.assert_allclose(c, c0 + ((lo + hi) / 2)[:, None] * R[:, :, 1], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(d, contact_depths(cloud.points, R, c, w, g, cfg.depth_range_m, cfg.palm_margin_m,
                                                    TABLE))
    # the palm reaches the object at some poses (depths vary), so the crop for contact_depths is exercised
    assert len(np.unique(np.round(d, 6))) > 3
