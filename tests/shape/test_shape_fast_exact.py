"""The fits' rewritten inner computations against the straightforward formulas they replaced (bit for bit)."""

from __future__ import annotations

import numpy as np
import pytest

from transgrasp.shape.lying import _closest, _Rays


def _closest_reference(rays: np.ndarray, p0: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The closest approach of each ray ``t·ray`` to the line ``p0 + s·a``, as first written (N×3 temporaries)."""
    dd = np.einsum("ij,ij->i", rays, rays)
    b = rays @ a
    dp = rays @ p0
    ap = float(a @ p0)
    den = np.maximum(dd - b * b, 1e-12)
    t = np.maximum((dp - b * ap) / den, 0.0)
    s = t * b - ap
    q = t[:, None] * rays - p0[None, :] - s[:, None] * a[None, :]
    return s, np.linalg.norm(q, axis=1)


@pytest.mark.parametrize("seed", range(20))
def test_closest_matches_reference_bitwise(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 3000))
    rays = np.column_stack([rng.uniform(-0.6, 0.6, (n, 2)), np.ones(n)])
    a = rng.normal(size=3)
    a /= np.linalg.norm(a)
    p0 = rng.normal(size=3) * 0.2 + np.array([0.0, 0.1, 0.6])
    s, d = _closest(_Rays(rays), p0, a)
    s_ref, d_ref = _closest_reference(rays, p0, a)
    np.testing.assert_array_equal(s, s_ref)
    np.testing.assert_array_equal(d, d_ref)
    # a prefix of the rays gives the prefix of the answers (the lying fit takes the mask's samples as a prefix)
    k = int(rng.integers(1, n + 1))
    s_k, d_k = _closest_reference(rays[:k], p0, a)
    np.testing.assert_array_equal(s[:k], s_k)
    np.testing.assert_array_equal(d[:k], d_k)


def test_closest_geometry() -> None:
    # a ray along z and the line x = 0.1 (parallel to y) at depth 1: closest at distance 0.1, s = 0 at p0
    rays = np.array([[0.0, 0.0, 1.0], [0.0, 0.5, 1.0]])
    s, d = _closest(_Rays(rays), np.array([0.1, 0.0, 1.0]), np.array([0.0, 1.0, 0.0]))
    assert s[0] == pytest.approx(0.0, abs=1e-12)
    assert d[0] == pytest.approx(0.1)
    # the second ray passes through (0, 0.5, 1): 0.1 from the line, at s = 0.5
    assert s[1] == pytest.approx(0.5)
    assert d[1] == pytest.approx(0.1)


def test_silhouette_zone_is_inside_or_blocked() -> None:
    from transgrasp.core.camera import CameraIntrinsics
    from transgrasp.shape.fit import ShapeConfig, Silhouette, prepare_silhouette

    K = CameraIntrinsics(fx=500.0, fy=500.0, cx=160.0, cy=120.0, width=320, height=240)

    class Plane:
        normal = np.array([0.0, -0.8, -0.6])
        offset_m = 0.5
        frame = "cam"

    mask = np.zeros((240, 320), bool)
    mask[100:180, 140:170] = True
    occ = np.zeros_like(mask)
    occ[150:200, 168:200] = True
    sil = prepare_silhouette(mask, K, Plane(), None, occ, ShapeConfig())
    assert isinstance(sil, Silhouette)
    np.testing.assert_array_equal(sil._zone, sil.inside | sil.blocked)
    assert sil.blocked.any() and not sil.inside.all()


def _count_reference(grid, eq: np.ndarray) -> int:
    """:meth:`_GridCount.count` as first written: the (rows, edges) right-hand sides, split by the edges' sign."""
    a, b, c = eq[:, 0], eq[:, 1], eq[:, 2]
    rhs = -(grid.rows[:, None] * b + c)
    pos, neg = a > 0, a < 0
    hi = np.minimum((rhs[:, pos] / a[pos]).min(axis=1), grid.u1) if pos.any() else np.full(len(rhs), grid.u1)
    lo = np.maximum((rhs[:, neg] / a[neg]).max(axis=1), grid.u0) if neg.any() else np.full(len(rhs), grid.u0)
    flat = ~(pos | neg)
    ok = hi >= lo
    if flat.any():
        ok &= (rhs[:, flat] >= 0).all(axis=1)
    if not ok.any():
        return 0
    r = grid.r_idx[ok]
    j_lo = np.ceil(lo[ok]).astype(np.int64) - grid.u0
    j_hi = np.floor(hi[ok]).astype(np.int64) - grid.u0 + 1
    return int(np.maximum(grid.cum[r, np.maximum(j_hi, 0)] - grid.cum[r, np.maximum(j_lo, 0)], 0).sum())


@pytest.mark.parametrize("seed", range(10))
def test_grid_count_matches_reference(seed: int) -> None:
    from transgrasp.shape.box import _GridCount, _hull

    rng = np.random.default_rng(seed)
    uv = rng.integers(0, 200, (3000, 2)).astype(float)
    grid = _GridCount(uv)
    for _ in range(30):
        pts = rng.uniform(-20, 220, (8, 2))
        if rng.random() < 0.3:  # an axis-aligned rectangle: edges with a == 0 and b == 0 exactly
            x0, y0 = rng.uniform(0, 150, 2)
            pts = np.array([[x0, y0], [x0 + 40, y0], [x0 + 40, y0 + 30], [x0, y0 + 30]])
        hull = _hull(pts)
        if hull is None:
            continue
        eq = hull[0]
        assert grid.count(eq) == _count_reference(grid, eq)


def test_l_fit_percentiles_in_one_call() -> None:
    rng = np.random.default_rng(3)
    q = rng.normal(size=(500, 2))
    lo, hi = np.percentile(q, [5, 95], axis=0)
    np.testing.assert_array_equal(lo, np.percentile(q, 5, axis=0))
    np.testing.assert_array_equal(hi, np.percentile(q, 95, axis=0))


def _intersect_reference(model, rays: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """RevolutionModel.intersect as first written: the nearest hit from the full (N, K-1) table of segment_hits."""
    from transgrasp.shape.model import orthonormal_pair

    seg_t, t_bottom, t_top = model.segment_hits(rays)
    if model.open_top:
        t_top = np.full_like(t_top, np.inf)
    n = len(rays)
    k = np.argmin(seg_t, axis=1)
    best = seg_t[np.arange(n), k]
    seg = np.where(np.isfinite(best), k, -1)
    for t_cap, code in ((t_bottom, -2), (t_top, -3)):
        better = t_cap < best
        best = np.where(better, t_cap, best)
        seg = np.where(better, code, seg)
    E = orthonormal_pair(model.axis)
    g1, g2 = rays @ E[0], rays @ E[1]
    d1, d2 = -float(E[0] @ model.foot), -float(E[1] @ model.foot)
    s = np.diff(model.radii_m) / np.diff(model.heights_m)
    normals = np.full((n, 3), np.nan)
    hit = np.isfinite(best)
    t = best[hit]
    x, y = g1[hit] * t + d1, g2[hit] * t + d2
    rho = np.maximum(np.hypot(x, y), 1e-12)
    kk = seg[hit]
    sk = np.where(kk >= 0, s[np.clip(kk, 0, len(s) - 1)], 0.0)
    nn = (x / rho)[:, None] * E[0] + (y / rho)[:, None] * E[1] - sk[:, None] * model.axis
    nn /= np.linalg.norm(nn, axis=1, keepdims=True)
    nn[kk == -2] = -model.axis
    nn[kk == -3] = model.axis
    normals[hit] = nn
    return best, normals


@pytest.mark.parametrize("seed", range(12))
def test_intersect_from_the_band_matches_the_full_table_bitwise(seed: int) -> None:
    from transgrasp.shape.model import RevolutionModel

    rng = np.random.default_rng(100 + seed)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    foot = np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(0.3, 0.8)])
    k = int(rng.integers(2, 80))
    heights = np.concatenate([[0.0], np.cumsum(rng.uniform(0.001, 0.01, k - 1))])
    radii = np.full(k, 0.03) if seed % 3 == 0 else rng.uniform(0.0, 0.05, k)  # plain cylinders and ragged profiles
    model = RevolutionModel(axis=axis, foot=foot, heights_m=heights, radii_m=radii, open_top=bool(seed % 2))
    centre = foot + 0.5 * heights[-1] * axis
    rays = np.column_stack([centre[:2] / centre[2] + rng.uniform(-0.15, 0.15, (3000, 2)), np.ones(3000)])
    t, normals = model.intersect(rays)
    t_ref, n_ref = _intersect_reference(model, rays)
    assert np.isfinite(t).sum() > 50  # the rays do meet the solid
    np.testing.assert_array_equal(t, t_ref)
    np.testing.assert_array_equal(normals, n_ref)
    np.testing.assert_array_equal(model.depth_along(rays), t_ref)  # the depth-only path: the same t


def test_render_depth_is_renders_depth() -> None:
    from transgrasp.core.camera import CameraIntrinsics
    from transgrasp.shape.model import RevolutionModel

    K = CameraIntrinsics(600.0, 600.0, 160.0, 120.0, 320, 240)
    for axis, open_top in (([0.0, -0.8, -0.6], False), ([1.0, 0.0, 0.0], True)):
        a = np.asarray(axis) / np.linalg.norm(axis)
        model = RevolutionModel(axis=a, foot=np.array([0.0, 0.05, 0.5]), heights_m=np.array([0.0, 0.04, 0.1]),
                                radii_m=np.array([0.03, 0.03, 0.015]), open_top=open_top)
        depth, _ = model.render(K)
        assert (depth > 0).sum() > 500
        np.testing.assert_array_equal(model.render_depth(K), depth)
        box = (100, 50, 200, 150)
        np.testing.assert_array_equal(model.render_depth(K, bbox=box), model.render(K, box)[0])
