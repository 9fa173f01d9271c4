"""The cropped, chunked collision / contact / depth code against plain dense references written here.

Each reference evaluates every (grasp, point) pair with the float32 local coordinates of
``grasp_local_points`` and no cropping; the fast code must give the same counts, contacts and depths
bit for bit, on seeded random scenes with many grasps (several chunks) around and away from the object.
"""

from __future__ import annotations

import numpy as np
import pytest

from transgrasp.core.transform import quat_to_matrix
from transgrasp.grasp.analytic import cylinder_scene
from transgrasp.grasp.contacts import dense_row_sums, jaw_contacts, revolution_contact_cloud
from transgrasp.grasp.gripper import (
    GripperConfig,
    f32_bound,
    finger_boxes,
    grasp_local_points,
    gripper_collides,
    gripper_collisions,
    local_planes,
)
from transgrasp.grasp.sampler import contact_depths


def _random_grasps(rng: np.random.Generator, centre: np.ndarray, n: int, spread_m: float) -> tuple[np.ndarray, ...]:
    q = rng.normal(size=(n, 4))
    R = np.stack([quat_to_matrix(v / np.linalg.norm(v)) for v in q])
    t = centre + rng.normal(0.0, spread_m, (n, 3))
    w = rng.uniform(0.02, 0.09, n)
    d = rng.uniform(0.005, 0.04, n)
    return R, t, w, d


@pytest.fixture(scope="module")
def scene():
    sc = cylinder_scene(radius_m=0.035, height_m=0.12, n_theta=40, n_axial=36, noise_m=0.0005, seed=3)
    rng = np.random.default_rng(11)
    clutter = sc.centre + rng.normal(0.0, 0.08, (1500, 3))  # neighbours and outliers all around
    scene_pts = np.concatenate([sc.scene_points, clutter])
    R, t, w, d = _random_grasps(rng, sc.centre, 700, 0.04)
    far = _random_grasps(rng, sc.centre + np.array([1.0, 0.0, 0.0]), 20, 0.01)  # nothing near these
    R, t, w, d = (np.concatenate([a, b]) for a, b in zip((R, t, w, d), far, strict=True))
    return sc, scene_pts, R, t, w, d


def _dense_collision_counts(pts, R, t, w, d, g: GripperConfig, m: float) -> np.ndarray:
    """Points in the fingers or palm of each grasp, every point against every grasp (the test as specified)."""
    out = np.zeros(len(R), dtype=np.int64)
    for sl, q in grasp_local_points(pts, R, t, chunk=64):
        x, ay, az = q[..., 0], np.abs(q[..., 1]), np.abs(q[..., 2])
        root = (d[sl] - g.finger_length_m)[:, None]
        half_w = (w[sl] / 2)[:, None]
        fingers = (x >= root - m) & (x <= d[sl, None] + m) & (az <= g.finger_width_m / 2 + m)
        fingers &= (ay >= half_w - m) & (ay <= half_w + g.finger_thickness_m + m)
        palm = (x < root) & (x >= root - g.palm_depth_m - m) & (ay <= g.palm_width_m / 2 + m)
        palm &= az <= g.palm_height_m / 2 + m
        out[sl] = (fingers | palm).sum(axis=1)
    return out


@pytest.mark.parametrize("margin", [0.0, 0.5 * np.sqrt(3) * 0.003])  # a Python float and a numpy float64
def test_collisions_equal_dense_reference(scene, margin) -> None:
    sc, scene_pts, R, t, w, d = scene
    g = GripperConfig()
    coll, counts, hits = gripper_collisions(scene_pts, R, t, w, d, g, sc.table, margin_m=margin)
    above = scene_pts[sc.table.height_of(scene_pts) > 0.002]
    ref = _dense_collision_counts(above, R, t, w, d, g, margin)
    assert ref.sum() > 1000 and (ref == 0).sum() > 20 and hits.any() and not hits.all()  # a non-trivial scene
    np.testing.assert_array_equal(counts, ref)
    np.testing.assert_array_equal(coll, (ref >= 2) | hits)
    for k in (1, 2, 5):
        fast = gripper_collides(scene_pts, R, t, w, d, g, sc.table, margin_m=margin, min_collision_points=k)
        np.testing.assert_array_equal(fast, (ref >= k) | hits)
    no_table = gripper_collides(scene_pts, R, t, w, d, g, None, margin_m=margin)
    np.testing.assert_array_equal(no_table, _dense_collision_counts(scene_pts, R, t, w, d, g, margin) >= 2)


def test_point_in_the_inflated_palm_corner_counts() -> None:
    """The crop sphere must hold the margin-inflated boxes, not just the boxes."""
    g = GripperConfig()
    m = 0.003
    R, t, w, d = np.eye(3)[None], np.zeros((1, 3)), np.array([0.05]), np.array([0.02])
    palm = finger_boxes(w, d, g)[0, 2]
    corner = np.array([palm[0, 0] - 0.9 * m, palm[1, 1] + 0.9 * m, palm[1, 2] + 0.9 * m])  # just inside
    pts = np.stack([corner, corner + np.array([0.0, 0.0, 2 * m])])  # the second is outside
    _, counts, _ = gripper_collisions(pts, R, t, w, d, g, margin_m=m)
    assert counts.tolist() == [1]


def _dense_jaw_contacts(pts, nrm, R, t, w, d, g: GripperConfig, patch_tol_m: float = 0.001,
                        min_separation_m: float = 0.002):
    """Pad contacts as specified in contacts.py, with dense (grasp, point) masks and sums."""
    n = len(R)
    out_p = np.full((n, 2, 3), np.nan)
    out_n = np.full((n, 2, 3), np.nan)
    n_between = np.zeros(n, dtype=np.int64)
    d32, w32 = d.astype(np.float32), w.astype(np.float32)
    pts32, nrm32 = pts.astype(np.float32), nrm.astype(np.float32)
    best = np.full((n, 2), -np.inf, dtype=np.float32)
    for sl, q in grasp_local_points(pts32, R, t, chunk=50):
        x, y = q[..., 0], q[..., 1]
        foot = (x <= d32[sl, None]) & (x >= (d32[sl] - g.finger_length_m)[:, None])
        foot &= (np.abs(q[..., 2]) <= np.float32(g.finger_width_m / 2)) & (np.abs(y) < (w32[sl] / 2)[:, None])
        n_between[sl] = foot.sum(axis=1)
        facing = np.sign(np.einsum("pi,ci->cp", nrm32, R[sl, :, 1].astype(np.float32)))
        facing[facing == 0] = 1.0
        for side, key, sign in ((0, -y, -1.0), (1, y, 1.0)):
            masked = np.where(foot, key, -np.inf)
            top = masked.max(axis=1)
            best[sl, side] = top
            patch = (masked >= (top - patch_tol_m)[:, None]).astype(np.float32)
            cnt = np.maximum(patch.sum(axis=1, keepdims=True), 1.0)
            pos = np.stack([(patch * pts32[:, k]).sum(axis=1) for k in range(3)], axis=1) / cnt
            signed = patch * (sign * facing)
            nsum = np.stack([(signed * nrm32[:, k]).sum(axis=1) for k in range(3)], axis=1)
            norm = np.linalg.norm(nsum, axis=1, keepdims=True)
            ok = np.isfinite(top) & (norm[:, 0] > 1e-6)
            out_p[sl, side] = np.where(ok[:, None], pos, np.nan)
            out_n[sl, side] = np.where(ok[:, None], nsum / np.maximum(norm, 1e-12), np.nan)
    valid = np.isfinite(out_p).all(axis=2).all(axis=1) & ((best[:, 0] + best[:, 1]) > min_separation_m)
    return out_p, out_n, valid, n_between


@pytest.mark.parametrize("revolution", [False, True])
def test_jaw_contacts_equal_dense_reference(scene, revolution) -> None:
    sc, _, R, t, w, d = scene
    pts, nrm = sc.cloud.points, sc.cloud.normals
    assert nrm is not None
    if revolution:  # the sampler's and refiner's completed cloud: twice the points, radial normals
        pts, nrm = revolution_contact_cloud(pts, sc.centre, sc.axis)
    g = GripperConfig()
    con = jaw_contacts(pts, nrm, R, t, w, d, g)
    ref_p, ref_n, ref_valid, ref_between = _dense_jaw_contacts(pts, nrm, R, t, w, d, g)
    assert ref_valid.sum() > 50 and (~ref_valid).sum() > 50  # both kinds present
    np.testing.assert_array_equal(con.n_between, ref_between)
    np.testing.assert_array_equal(con.valid, ref_valid)
    np.testing.assert_array_equal(con.points, ref_p)  # NaN where not found, bit for bit elsewhere
    np.testing.assert_array_equal(con.normals, ref_n)


def test_contact_depths_equal_dense_reference(scene) -> None:
    sc, _, R, t, w, _ = scene
    g = GripperConfig()
    pts = sc.cloud.points
    depth = contact_depths(pts, R, t, w, g, (0.005, 0.04), 0.005, sc.table)
    extent = np.zeros(len(R))
    for sl, q in grasp_local_points(pts, R, t):
        foot = (np.abs(q[..., 1]) <= g.palm_width_m / 2) & (np.abs(q[..., 2]) <= g.palm_height_m / 2)
        extent[sl] = np.maximum(np.where(foot, -q[..., 0], 0.0).max(axis=1), 0.0)
    ref = g.finger_length_m - extent - 0.005
    up = sc.table.normal
    down_rate = -(R[:, :, 0] @ up)
    y_reach = np.abs(R[:, :, 1] @ up) * (w / 2 + g.finger_thickness_m)
    room = sc.table.height_of(t) - y_reach - np.abs(R[:, :, 2] @ up) * g.finger_width_m / 2 - 0.004
    ref = np.minimum(ref, np.where(down_rate > 1e-6, room / np.maximum(down_rate, 1e-6), np.inf))
    ref = np.clip(ref, 0.005, 0.04)
    assert np.unique(ref).size > 100
    np.testing.assert_array_equal(depth, ref)


def test_local_planes_are_grasp_local_points_bit_for_bit() -> None:
    rng = np.random.default_rng(5)
    pts = rng.normal(0.0, 0.3, (900, 3)) + np.array([0.1, -0.2, 0.7])
    R, t, _, _ = _random_grasps(rng, np.array([0.0, 0.0, 0.6]), 90, 0.2)
    ref = np.concatenate([q for _, q in grasp_local_points(pts, R, t, chunk=32)])  # (N, P, 3)
    pts_T = np.ascontiguousarray(pts.T, dtype=np.float32)
    R32, t32 = R.astype(np.float32), t.astype(np.float32)
    np.testing.assert_array_equal(local_planes(pts_T, R32, t32), ref.transpose(0, 2, 1))
    rows = rng.permutation(90)[:17]  # any subset of grasps, any crop of points: the same values
    cols = np.sort(rng.choice(900, 123, replace=False))
    np.testing.assert_array_equal(local_planes(pts_T[:, cols], R32[rows], t32[rows]),
                                  ref[rows][:, cols].transpose(0, 2, 1))


def test_f32_bound_is_exact_under_numpy_promotion() -> None:
    rng = np.random.default_rng(8)
    t = rng.uniform(-0.2, 0.2, 400)  # float64 thresholds, most not float32-representable
    t[:50] = t[:50].astype(np.float32)  # some that are
    near = t.astype(np.float32)
    v = np.concatenate([near, np.nextafter(near, np.float32(1)), np.nextafter(near, np.float32(-1)),
                        rng.uniform(-0.2, 0.2, 400).astype(np.float32)]).reshape(4, -1)  # around each threshold
    for op, f in (("<=", np.less_equal), (">=", np.greater_equal), ("<", np.less), (">", np.greater)):
        b = f32_bound(t, op)
        assert b.dtype == np.float32
        np.testing.assert_array_equal(f(v, b), f(v, t))  # numpy compares float32 with float64 in float64
        for scalar in (0.1, np.float64(0.1)):  # a Python float is cast to float32 first, a numpy float64 is not
            np.testing.assert_array_equal(f(v, f32_bound(scalar, op)), f(v, scalar))
    x = np.float32(0.1)
    assert (x <= f32_bound(0.1, "<=")) and not (x <= f32_bound(np.float64(0.1), "<="))


@pytest.mark.parametrize("n_cols", [1, 5, 8, 9, 64, 127, 128, 129, 300, 1001, 4099, 9000, 20011])
def test_dense_row_sums_equal_numpy_sum(n_cols: int) -> None:
    rng = np.random.default_rng(n_cols)
    n_rows, ch = 40, 2
    dense = np.zeros((ch, n_rows, n_cols), dtype=np.float32)
    for r in range(n_rows):
        k = n_cols if r == 0 else min(n_cols, int(rng.integers(0, 60)))  # one full row, some empty ones
        cols = rng.choice(n_cols, k, replace=False)
        dense[:, r, cols] = rng.normal(0.3, 1.0, (ch, k)).astype(np.float32)
    rows, cols = np.nonzero(dense[0])
    got = dense_row_sums(rows, cols, dense[:, rows, cols].T, n_rows, n_cols)
    np.testing.assert_array_equal(got, dense.sum(axis=2).T)


def test_dense_row_sums_in_batches_equal_numpy_sum(monkeypatch) -> None:
    from transgrasp.grasp import contacts

    monkeypatch.setattr(contacts, "_ROW_SUM_BATCH", 37)  # many batches, cut at row boundaries
    rng = np.random.default_rng(2)
    dense = np.where(rng.random((1, 30, 700)) < 0.05, rng.normal(size=(1, 30, 700)), 0.0).astype(np.float32)
    rows, cols = np.nonzero(dense[0])
    got = dense_row_sums(rows, cols, dense[:, rows, cols].T, 30, 700)
    np.testing.assert_array_equal(got, dense.sum(axis=2).T)
