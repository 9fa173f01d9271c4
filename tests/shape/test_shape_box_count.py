"""The box scorer's row-interval count of pixels inside a convex polygon, against testing every pixel."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from transgrasp.shape.box import _GridCount, _hull


def _brute(uv: np.ndarray, eq: np.ndarray) -> int:
    return int(np.count_nonzero((uv @ eq[:, :2].T + eq[:, 2]).max(axis=1) <= 0))


@pytest.mark.parametrize("seed", range(4))
def test_count_matches_every_point_tested_against_every_edge(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(60):
        v, u = np.nonzero(rng.random((50, 70)) < 0.4)
        uv = np.column_stack([u + 300, v + 120]).astype(float)  # a crop somewhere in a large image
        grid = _GridCount(uv)
        # polygons inside, across and partly outside the points' extent; vertices off the pixel grid
        pts = rng.uniform([280, 100], [390, 190], (int(rng.integers(3, 9)), 2)) + 0.3183
        eq = ConvexHull(pts).equations
        assert grid.count(eq) == _brute(uv, eq)


def test_count_of_a_hand_made_square_and_of_empty_sets() -> None:
    # pixels (u, v) for u, v in 0..9; the square 2.5 <= u <= 6.2, 3.1 <= v <= 4.9 holds u 3..6, v 4: 4 pixels
    vv, uu = np.mgrid[0:10, 0:10]
    grid = _GridCount(np.column_stack([uu.ravel(), vv.ravel()]).astype(float))
    eq = ConvexHull(np.array([[2.5, 3.1], [6.2, 3.1], [6.2, 4.9], [2.5, 4.9]])).equations
    assert grid.count(eq) == 4
    # a square outside every row and column holds none
    far = ConvexHull(np.array([[20.0, 20.0], [25.0, 20.0], [25.0, 25.0], [20.0, 25.0]])).equations
    assert grid.count(far) == 0
    assert _GridCount(np.zeros((0, 2))).count(eq) == 0


@pytest.mark.parametrize("seed", range(3))
def test_hull_half_planes_and_area_match_qhull(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(40):
        pts = rng.uniform(-50, 900, (8, 2))
        eq, area = _hull(pts)
        ref = ConvexHull(pts)
        assert area == pytest.approx(ref.volume, rel=1e-12)
        # the same polygon: the same half-planes, in any order
        assert len(eq) == len(ref.equations)
        for row in ref.equations:
            assert np.min(np.abs(eq - row).max(axis=1)) < 1e-9
        # every input point inside or on it, a point just past an edge outside
        assert (pts @ eq[:, :2].T + eq[:, 2]).max() < 1e-9
        a, b = ref.simplices[0]  # the edge of equations[0]
        mid = 0.5 * (pts[a] + pts[b]) + 1e-3 * ref.equations[0, :2]
        assert (eq[:, :2] @ mid + eq[:, 2]).max() > 0


def test_hull_of_collinear_points_is_degenerate() -> None:
    line = np.column_stack([np.linspace(0, 10, 8), 2 * np.linspace(0, 10, 8) + 1])
    assert _hull(line) is None
