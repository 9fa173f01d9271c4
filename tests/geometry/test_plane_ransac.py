"""The table plane from a cluttered background: RANSAC must ignore a wall and boxes that a least-squares fit can't."""

import numpy as np
import pytest

from transgrasp.core import InputError
from transgrasp.geometry import fit_plane_ransac


def _bench_with_wall(seed: int = 0) -> tuple[np.ndarray, np.ndarray, float]:
    """Points of a table (normal n, 0.6 m from the origin) plus a wall at 90 degrees and a box, in a camera frame."""
    rng = np.random.default_rng(seed)
    n = np.array([0.0, -np.cos(np.deg2rad(40)), -np.sin(np.deg2rad(40))])  # tilted as a camera looking down sees it
    e1 = np.array([1.0, 0.0, 0.0])
    e2 = np.cross(n, e1)
    c = -0.6 * n  # the point of the table nearest the camera
    table = c + rng.uniform(-0.4, 0.4, (6000, 1)) * e1 + rng.uniform(-0.4, 0.4, (6000, 1)) * e2
    table += rng.normal(0, 0.001, (6000, 1)) * n  # 1 mm sensor noise along the normal
    wall = c + 0.4 * e2 + rng.uniform(-0.4, 0.4, (3000, 1)) * e1 + rng.uniform(0.0, 0.4, (3000, 1)) * n
    box = c + rng.uniform(-0.05, 0.05, (1500, 3)) + 0.08 * n
    return np.vstack([table, wall, box]), n, 0.6


def test_ransac_finds_the_table_through_a_wall_and_a_box():
    pts, n_true, dist = _bench_with_wall()
    normal, offset, inliers = fit_plane_ransac(pts, seed=1)
    if normal @ n_true < 0:
        normal, offset = -normal, -offset
    assert np.degrees(np.arccos(min(1.0, normal @ n_true))) < 0.5
    # the camera (origin) is 0.6 m above: n . 0 + offset = 0.6
    assert offset == pytest.approx(dist, abs=0.002)
    assert inliers[:6000].mean() > 0.99 and inliers[6000:9000].mean() < 0.05
    # a plain least-squares plane through the same points is tilted by the wall (the reason RANSAC is used)
    mean = pts.mean(axis=0)
    lsq = np.linalg.svd(pts - mean)[2][2]
    assert np.degrees(np.arccos(abs(lsq @ n_true))) > 5.0


def test_up_hint_rejects_the_wall_even_when_it_dominates():
    pts, n_true, _ = _bench_with_wall()
    wall_heavy = np.vstack([pts[6000:9000]] * 3 + [pts[:6000:2]])  # 9000 wall points, 3000 table points
    normal, _, _ = fit_plane_ransac(wall_heavy, seed=0, up_hint=n_true)
    assert abs(normal @ n_true) > np.cos(np.deg2rad(1.0))
    free, _, _ = fit_plane_ransac(wall_heavy, seed=0)
    assert abs(free @ n_true) < np.cos(np.deg2rad(45.0))  # without the hint the wall wins


def test_same_seed_same_plane_and_bad_input():
    pts, _, _ = _bench_with_wall()
    a = fit_plane_ransac(pts, seed=3)
    b = fit_plane_ransac(pts, seed=3)
    np.testing.assert_array_equal(a[0], b[0])
    with pytest.raises(InputError, match="finite"):
        fit_plane_ransac(np.array([[0.0, 0.0, np.nan]] * 5))
    with pytest.raises(InputError, match=r"collinear|up direction"):
        fit_plane_ransac(np.c_[np.linspace(0, 1, 50), np.zeros(50), np.zeros(50)])
