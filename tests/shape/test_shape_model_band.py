"""RevolutionModel.segment_hits solves each ray's quadratic only on the frusta near the heights where it passes
within the largest radius of the axis: the same hits as solving it on every frustum (the computation before)."""

from __future__ import annotations

import numpy as np
import pytest

from transgrasp.shape import RevolutionModel


def _every_frustum(m: RevolutionModel, rays: np.ndarray) -> np.ndarray:
    """(N, K-1) the first hit of each ray with each frustum, every pair solved."""
    alpha, beta, g1, g2, d1, d2, _ = m._ray_coeffs(rays)
    h, r = m.heights_m, m.radii_m
    s = np.diff(r) / np.diff(h)
    A = alpha[:, None] * s[None, :]
    B = r[None, :-1] + s[None, :] * (beta - h[None, :-1])
    c2 = (g1**2 + g2**2)[:, None] - A**2
    c1 = 2 * ((g1 * d1 + g2 * d2)[:, None] - A * B)
    c0 = (d1**2 + d2**2) - B**2
    seg = np.full(c2.shape, np.inf)
    with np.errstate(invalid="ignore", divide="ignore"):
        disc = c1**2 - 4 * c2 * c0
        sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
        lin = np.abs(c2) < 1e-12
        for sign in (1.0, -1.0):
            t = np.where(lin, -c0 / c1, (-c1 + sign * sq) / (2 * c2))
            hh = alpha[:, None] * t + beta
            ok = (t > 0) & (hh >= h[None, :-1] - 1e-9) & (hh <= h[None, 1:] + 1e-9) & (A * t + B >= -1e-9)
            seg = np.where(ok & (t < seg), t, seg)
    return seg


def _random_model(rng: np.random.Generator) -> RevolutionModel:
    axis = rng.normal(size=3)
    if rng.random() < 0.3:
        axis = np.array([0.0, -np.cos(0.6), -np.sin(0.6)])  # a bench normal
    k = int(rng.integers(2, 60))
    heights = np.concatenate([[0.0], np.cumsum(rng.uniform(0.0005, 0.01, k - 1))])
    radii = rng.uniform(0.0, 0.05, k) * (rng.random(k) < 0.9)
    foot = np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(0.3, 0.8)])
    return RevolutionModel(axis=axis, foot=foot, heights_m=heights, radii_m=radii)


@pytest.mark.parametrize("seed", range(4))
def test_band_gives_the_hits_of_every_frustum(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(25):
        m = _random_model(rng)
        # rays through the model's image and around it, and a ray along the axis when it faces the camera
        uv = rng.uniform(-0.3, 0.3, (400, 2))
        rays = np.column_stack([uv, np.ones(len(uv))])
        aim = m.centre / m.centre[2]
        rays[:200, :2] = aim[:2] + rng.normal(scale=0.05, size=(200, 2))
        if m.axis[2] != 0:
            rays[0] = m.foot / m.foot[2]
        seg, _, _ = m.segment_hits(rays)
        ref = _every_frustum(m, rays)
        np.testing.assert_array_equal(seg, ref)
        assert np.isfinite(ref).any()  # the rays do meet the model


def test_a_ray_along_the_axis_meets_every_frustum_it_crosses() -> None:
    # the camera looks straight down the axis of a two-step solid: the ray through its centre runs along the axis
    m = RevolutionModel(axis=np.array([0.0, 0.0, -1.0]), foot=np.array([0.0, 0.0, 1.0]),
                        heights_m=np.array([0.0, 0.1, 0.2]), radii_m=np.array([0.02, 0.02, 0.0]))
    seg, bottom, _ = m.segment_hits(np.array([[0.0, 0.0, 1.0], [0.015, 0.0, 1.0]]))
    np.testing.assert_array_equal(seg, _every_frustum(m, np.array([[0.0, 0.0, 1.0], [0.015, 0.0, 1.0]])))
    # the off-axis ray meets the cone: r = 0.02 (0.2 - h) / 0.1 at radial distance 0.015 z ... its depth z solves
    # 0.015 z = 0.02 (0.2 - (1 - z)) / 0.1 -> 0.015 z = 0.2 z - 0.16 -> z = 0.16 / 0.185
    assert seg[1, 1] == pytest.approx(0.16 / 0.185, abs=1e-9)
    assert bottom[0] == pytest.approx(1.0, abs=1e-12)  # the on-axis ray leaves through the bottom disk at z = 1
