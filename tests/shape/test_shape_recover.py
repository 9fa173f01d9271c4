"""Recovery of vessels the detector missed, from the raw depth: proposals, the glass evidence and the stage.

Frames are constructed: a D435 pitched 40 degrees down, 0.45 m above a bench, a cylinder standing on it; "glass"
returns a seeded 60% of its silhouette on its front surface and loses the rest, "opaque" returns all of it, the
bench loses a seeded 3% of its pixels (speckle).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from test_shape_consistency import fitter
from test_shape_revolution import K_D435, bench_view, standing
from test_shape_verify import bench_depth

from transgrasp.core import RGBDFrame
from transgrasp.core.instances import Instances
from transgrasp.pipeline import Pipeline, PipelineConfig
from transgrasp.shape import RevolutionModel
from transgrasp.shape.consistency import run_consistency
from transgrasp.shape.recover import (
    bench_missing_share,
    bench_noise,
    glass_evidence,
    height_above_plane,
    propose_from_depth,
)
from transgrasp.shape.verify import VerifyConfig, catalogue_ranges

CFG = VerifyConfig()
R, H = 0.03, 0.12


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


@pytest.fixture(scope="module")
def world():
    up, plane, centre = bench_view(40.0, 0.45)
    model = standing(up, centre, [0.0, H], [R, R])
    front, _ = model.render(K_D435)
    sil = front > 0
    bench = bench_depth(plane)
    rng = np.random.default_rng(11)
    speckle = rng.random(sil.shape) < 0.03
    keep = rng.random(sil.shape) < 0.6
    bench_seen = np.where(speckle, 0, bench).astype(np.float32)
    glass = np.where(sil, np.where(keep, front, 0), bench_seen).astype(np.float32)
    opaque = np.where(sil, front, bench_seen).astype(np.float32)
    return {"up": up, "plane": plane, "centre": centre, "model": model, "front": front, "sil": sil,
            "bench": bench, "glass": glass, "opaque": opaque}


def plane_of(w):
    return np.asarray(w["plane"].normal), float(w["plane"].offset_m)


def test_height_above_plane_matches_the_back_projected_points(world):
    n, o = plane_of(world)
    h = height_above_plane(world["glass"], K_D435, n, o)
    d = world["glass"]
    v, u = 400, 700
    assert d[v, u] > 0 and not world["sil"][v, u]  # a bench pixel
    assert abs(h[v, u]) < 1e-5
    vv, uu = np.nonzero(world["sil"] & (d > 0))
    rays = np.column_stack([(uu - K_D435.cx) / K_D435.fx, (vv - K_D435.cy) / K_D435.fy, np.ones(len(uu))])
    p = rays * d[vv, uu, None]
    np.testing.assert_allclose(h[vv, uu], p @ n + o, atol=2e-6)
    assert h[vv, uu].min() > 0 and h[vv, uu].max() <= H + 1e-4  # on the cylinder: between the bench and its top
    assert np.isnan(h[d <= 0]).all()


def test_bench_noise_recovers_a_linear_law(world):
    rng = np.random.default_rng(2)
    z = rng.uniform(0.4, 1.2, 200000).astype(np.float32)
    a = 0.004  # 4 mm at 1 m
    h = (rng.normal(0, 1, z.size) * a * z).astype(np.float32)
    assert bench_noise(z, h) == pytest.approx(a, rel=0.05)
    assert bench_noise(z[:50], h[:50]) == 0.0  # too few returns to say
    # a stereo depth error c z^2 along the rays of a bench at offset o moves its points c z^2 o / z = c o z off it
    n, o = plane_of(world)
    bench = world["bench"]
    c = 0.002
    noisy = np.where(bench > 0, bench + rng.normal(0, 1, bench.shape) * c * bench * bench, 0).astype(np.float32)
    assert bench_noise(noisy, height_above_plane(noisy, K_D435, n, o)) == pytest.approx(c * o, rel=0.05)


def test_height_above_plane_is_the_whole_frame_formula_bit_for_bit(world):
    # computed a block of rows at a time: the same float32 numbers as the whole-frame expression, float64 depth too
    n, o = plane_of(world)
    d = world["glass"]
    H, W = d.shape
    nn = n / np.linalg.norm(n)
    per_metre = ((np.arange(H) - K_D435.cy) / K_D435.fy * nn[1])[:, None] \
        + ((np.arange(W) - K_D435.cx) / K_D435.fx * nn[0])[None, :] + nn[2]
    for depth in (d, d.astype(np.float64)):
        want = np.where(depth > 0, depth * per_metre.astype(np.float32) + np.float32(o), np.nan).astype(np.float32)
        got = height_above_plane(depth, K_D435, n, o)
        assert got.dtype == np.float32 and got.shape == d.shape
        np.testing.assert_array_equal(got, want)


def test_bench_noise_is_the_mad_of_every_step_th_near_return():
    # the estimate by its definition, on whole arrays at once: the returns within the band of the plane in raster
    # order, every (count // 50000)-th of them, the MAD of height over depth (NaN and missing returns left out)
    rng = np.random.default_rng(4)
    for n in (150, 70001, 333333):
        z = rng.uniform(0.3, 1.5, n).astype(np.float32)
        h = (rng.normal(0, 0.01, n) * z).astype(np.float32)
        z[rng.random(n) < 0.1] = 0
        h[z == 0] = np.nan
        h[rng.random(n) < 0.05] = np.inf
        near = np.isfinite(h) & (np.abs(h) < 0.03) & (z > 0)
        step = max(1, int(near.sum()) // 50000)
        zz, rr = z[near][::step].astype(np.float64), h[near][::step].astype(np.float64)
        want = 1.4826 * np.median(np.abs(rr - np.median(rr)) / zz)
        assert bench_noise(z, h) == want
        assert bench_noise(z.reshape(-1, 1), h.reshape(-1, 1)) == want  # any shape: raster order


def test_proposal_covers_the_silhouette_down_to_its_foot(world):
    n, o = plane_of(world)
    props = propose_from_depth(world["glass"], K_D435, n, o, None, CFG)
    assert len(props) == 1
    p = props[0]
    assert iou(p.mask, world["sil"]) > 0.9
    assert p.missing_share == pytest.approx(0.4, abs=0.05)
    # the returns of the lowest centimetre are not in the region (they lie within min_height of the bench); their
    # footprint on the bench is: the proposal reaches the silhouette's lowest row, the region's returns do not
    rows_sil = np.flatnonzero(world["sil"].any(axis=1))
    rows_prop = np.flatnonzero(p.mask.any(axis=1))
    h = height_above_plane(world["opaque"], K_D435, n, o)
    rows_above = np.flatnonzero((world["sil"] & (h > CFG.recover_min_height_m)).any(axis=1))
    assert rows_above[-1] < rows_sil[-1] - 5
    assert rows_prop[-1] >= rows_sil[-1] - 1


def test_covered_regions_and_the_bench_alone_give_no_proposal(world):
    n, o = plane_of(world)
    assert propose_from_depth(world["glass"], K_D435, n, o, world["sil"], CFG) == []
    bench = np.where(world["sil"], world["bench"], world["glass"]).astype(np.float32)
    assert propose_from_depth(bench, K_D435, n, o, None, CFG) == []


def test_proposal_size_threshold_either_side(world):
    # a region narrower than the smallest catalogue vessel (with the margin) is sensor noise
    n, o = plane_of(world)
    r_lo = catalogue_ranges()[0] * (1 - CFG.size_margin)
    for radius, found in ((r_lo * 1.25, True), (r_lo * 0.8, False)):
        m = standing(world["up"], world["centre"], [0.0, H], [radius, radius])
        front, _ = m.render(K_D435)
        d = np.where(front > 0, front, world["bench"]).astype(np.float32)
        assert (len(propose_from_depth(d, K_D435, n, o, None, CFG)) == 1) == found, radius


def test_proposal_height_cut_follows_the_bench_noise(world):
    # a low wide tub 20 mm high (100 mm across: its top disk spans enough rows to pass the size rule): proposed on
    # a quiet bench; not when the bench's own noise (sigma = a z^2, estimated from the frame) makes 20 mm usual
    n, o = plane_of(world)
    tub = standing(world["up"], world["centre"], [0.0, 0.02], [0.05, 0.05])
    front, _ = tub.render(K_D435)
    bench = world["bench"]
    quiet = np.where(front > 0, front, bench).astype(np.float32)
    assert len(propose_from_depth(quiet, K_D435, n, o, None, CFG)) == 1
    rng = np.random.default_rng(5)
    z_typ = float(np.median(front[front > 0]))
    # depth noise c z^2 along the rays: height noise c o z on the bench (see bench_noise); make the cut at the tub's
    # depth 25 mm
    c = 0.025 / CFG.recover_noise_k / (o * z_typ)
    noisy_bench = np.where(bench > 0, bench + rng.normal(0, 1, bench.shape) * c * bench * bench, 0)
    noisy = np.where(front > 0, front, noisy_bench).astype(np.float32)
    h = height_above_plane(noisy, K_D435, n, o)
    assert CFG.recover_noise_k * bench_noise(noisy, h) * z_typ > 0.02  # the cut is now above the tub
    assert propose_from_depth(noisy, K_D435, n, o, None, CFG) == []


def test_glass_evidence_missing_seen_through_and_the_bench_baseline(world):
    n, o = plane_of(world)
    model = world["model"]
    plane = (n, o)
    g = glass_evidence(model, world["glass"], K_D435, CFG, plane=plane)
    assert g.missing == pytest.approx(0.4, abs=0.03) and g.behind == 0.0 and g.n == int(g.n) > 1000
    assert g.bench_missing == pytest.approx(0.03, abs=0.01)
    assert g.excess_missing == pytest.approx(g.missing - g.bench_missing) and g.is_glass(CFG)
    op = glass_evidence(model, world["opaque"], K_D435, CFG, plane=plane)
    assert op.missing == 0.0 and op.behind == 0.0 and op.excess_missing < 0 and not op.is_glass(CFG)
    # seen through: every ray through the silhouette returns from the bench behind the cylinder
    through = np.where(world["sil"], world["bench"], world["opaque"]).astype(np.float32)
    st = glass_evidence(model, through, K_D435, CFG, plane=plane)
    # by hand: a ray leaves through the bottom disk (no return beyond it) where it meets the bench inside the
    # footprint; beyond the back where it meets the bench outside it (a little more than 5 mm outside)
    vv, uu = np.nonzero(world["sil"])
    rays = np.column_stack([(uu - K_D435.cx) / K_D435.fx, (vv - K_D435.cy) / K_D435.fy, np.ones(len(uu))])
    p = rays * world["bench"][vv, uu, None]
    rel = p - world["centre"]
    radial = np.linalg.norm(rel - np.outer(rel @ world["up"], world["up"]), axis=1)
    assert st.missing == 0.0 and st.behind == pytest.approx(float((radial > R).mean()), abs=0.03)
    # seen through is glass only where it dominates (either side of the threshold)
    on = replace(CFG, recover_see_through=True)
    assert st.is_glass(replace(on, recover_min_see_through=st.behind - 0.02))
    assert not st.is_glass(replace(on, recover_min_see_through=st.behind + 0.02))
    assert not st.is_glass(replace(CFG, recover_min_see_through=st.behind - 0.02))  # off by default
    # the baseline: how often the bench at that depth loses a return (3% drawn), objects excluded
    share = bench_missing_share(world["glass"], K_D435, plane, float(np.median(world["front"][world["sil"]])),
                                world["sil"], CFG)
    assert share == pytest.approx(0.03, abs=0.01)


def test_stage_recovers_a_missed_glass_vessel_and_not_an_opaque_one(world):
    n, o = plane_of(world)
    empty = np.zeros((0, *world["sil"].shape), bool)
    none = np.zeros(0)
    for name, kept_n in (("glass", 1), ("opaque", 0)):
        d = world[name]
        kept, rejected, notes = run_consistency(empty, none, none.astype(int), fitter(world["plane"], d), d,
                                                K_D435, (n, o), CFG)
        assert len(kept) == kept_n, name
        assert rejected == []  # proposals are not detections: nothing to reject
        assert any(s.startswith("recovery:") for s in notes)
        if kept_n:
            k = kept[0]
            assert k.source == "depth" and k.members == [] and k.score == 0.0
            assert isinstance(k.model, RevolutionModel)
            assert k.model.body_radius_m == pytest.approx(R, abs=0.003)
            assert np.linalg.norm(k.model.foot - world["centre"]) < 0.006 + R
    kept, _, _ = run_consistency(empty, none, none.astype(int), fitter(world["plane"], world["glass"]),
                                 world["glass"], K_D435, (n, o), replace(CFG, recover=False))
    assert kept == []


def test_stage_glass_share_threshold_either_side(world):
    n, o = plane_of(world)
    d = world["glass"]
    g = glass_evidence(world["model"], d, K_D435, CFG, plane=(n, o))
    empty = np.zeros((0, *world["sil"].shape), bool)
    none = np.zeros(0)
    for thr, kept_n in ((g.excess_missing - 0.05, 1), (g.excess_missing + 0.05, 0)):
        kept, _, _ = run_consistency(empty, none, none.astype(int), fitter(world["plane"], d), d, K_D435, (n, o),
                                     replace(CFG, recover_min_glass_share=thr))
        assert len(kept) == kept_n, thr


class _NothingSegmenter:
    """A detector that finds nothing (the case recovery is for)."""

    def __call__(self, rgb):
        return Instances.empty(*rgb.shape[:2])


def test_pipeline_reports_a_recovered_vessel_and_grasps_it(world):
    frame = RGBDFrame(np.full((*world["sil"].shape, 3), 128, np.uint8), world["glass"], K_D435)
    cfg = PipelineConfig(depth="model", depth_fallback="raw", plan=False)
    res = Pipeline(cfg, segmenter=_NothingSegmenter())(frame, table=world["plane"])
    assert len(res.instances) == 1 and res.objects[0].source == "depth"
    obj = res.to_json()["objects"][0]
    assert obj["mask_source"] == "depth" and obj["detections"] == []
    assert res.status == "ok" and res.chosen_object == 0
    off = Pipeline(replace(cfg, verify=VerifyConfig(recover=False)), segmenter=_NothingSegmenter())(
        frame, table=world["plane"])
    assert len(off.instances) == 0 and off.status == "refused"


def test_hull_fill_row_by_row_matches_the_facet_test():
    # the scan-line fill against qhull's own half-planes on every pixel (an independent method)
    from scipy.spatial import ConvexHull

    from transgrasp.shape.recover import _hull_mask

    rng = np.random.default_rng(0)
    for i in range(80):
        # sparse draws, and dense ones (more pixels than 4 a row: the hull is taken of each row's extremes)
        n = int(rng.integers(3, 200)) if i < 50 else int(rng.integers(600, 6000))
        vv, uu = rng.integers(0, 120, n), rng.integers(0, 160, n)
        if i >= 65:  # a dense disk-like blob, not filling its box
            keep = (vv - 60) ** 2 + (uu - 80) ** 2 < 50**2
            vv, uu = vv[keep], uu[keep]
        m = _hull_mask(vv, uu, (130, 170))
        if m is None:  # collinear draws
            continue
        assert m[vv, uu].all()
        eq = ConvexHull(np.column_stack([uu, vv]).astype(float)).equations
        gv, gu = np.mgrid[0:130, 0:170]
        dist = np.column_stack([gu.ravel(), gv.ravel()]) @ eq[:, :2].T + eq[:, 2]
        inner = (dist <= -1.0).all(axis=1).reshape(m.shape)  # a pixel clearly inside is filled ...
        outer = (dist <= 1.0).all(axis=1).reshape(m.shape)  # ... and nothing clearly outside is
        assert m[inner].all() and not m[~outer].any()
    assert _hull_mask(np.array([5, 6, 7]), np.array([5, 6, 7]), (20, 20)) is None  # a line has no hull


def test_closing_and_regions_match_ndimage_filters_and_labels():
    # the OpenCV closing and labelling against scipy's max/min filters and 4-connected labels (an independent
    # implementation): even and odd windows, regions touching the image's borders
    from scipy import ndimage

    from transgrasp.shape.recover import _close_and_label

    def canonical(labels, n):
        # number regions by their first pixel in raster order, so two labellings of the same partition agree
        first = {}
        for lab in labels.ravel():
            if lab and lab not in first:
                first[lab] = len(first) + 1
        assert len(first) == n
        lut = np.zeros(labels.max() + 1, int)
        for lab, new in first.items():
            lut[lab] = new
        return lut[labels]

    rng = np.random.default_rng(3)
    for _ in range(60):
        shape = tuple(int(x) for x in rng.integers(8, 90, 2))
        above = rng.random(shape) < rng.uniform(0.01, 0.3)
        k = int(rng.integers(1, 16))
        labels, n = _close_and_label(above, k)
        closed = ndimage.minimum_filter(ndimage.maximum_filter(above.astype(np.uint8), size=k), size=k) > 0
        ref, n_ref = ndimage.label(closed)
        assert n == n_ref
        np.testing.assert_array_equal(labels > 0, closed)
        np.testing.assert_array_equal(canonical(labels, n), canonical(ref, n_ref))


def _glass_evidence_by_render(model, depth_m, K, cfg, mask, occupied, plane, noise_a):
    """The glass evidence as first written: the model rendered on the mask's box, its silhouette's rays cast again
    for where they leave the solid, the bench's missing share with a full-frame maximum filter (a reference)."""
    from scipy import ndimage

    from transgrasp.shape.recover import GlassEvidence

    box = model.project_bbox(K)
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    box = (max(box[0], cols[0]), max(box[1], rows[0]), min(box[2], cols[-1] + 1), min(box[3], rows[-1] + 1))
    z_model, _ = model.render(K, bbox=box)
    sil = (z_model > 0) & mask
    inset = int(np.ceil(cfg.recover_inset_m * K.fx / max(float(np.median(z_model[sil])), 0.1)))
    inner = ndimage.binary_erosion(sil, iterations=inset)
    if inner.sum() >= 20:
        sil = inner
    raw = depth_m[sil]
    vv, uu = np.nonzero(sil)
    rays = np.column_stack([(uu - K.cx) / K.fx, (vv - K.cy) / K.fy, np.ones(len(uu))])
    hits = np.column_stack(model.segment_hits(rays))
    back = np.where(np.isfinite(hits), hits, -np.inf).max(axis=1)
    back = np.where(np.isfinite(back), back, z_model[sil])
    up = plane[0] / np.linalg.norm(plane[0])
    h = (rays @ up) * raw + plane[1]
    cut = np.maximum(cfg.recover_min_height_m, cfg.recover_noise_k * noise_a * raw)
    behind = (raw > 0) & (raw > back + cfg.recover_see_through_m) & (np.abs(h) <= cut)
    # the bench's share, its exclusion grown by a full-frame filter
    z_at = float(np.median(z_model[sil]))
    H, W = depth_m.shape
    step = max(1, int(np.sqrt(H * W / 60000)))
    gv, gu = (a.ravel() for a in np.mgrid[0:H:step, 0:W:step])
    down = (gu - K.cx) / K.fx * up[0] + (gv - K.cy) / K.fy * up[1] + up[2]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(down < -1e-9, -plane[1] / down, np.inf)
    k = max(1, int(np.ceil(cfg.recover_gap_m * K.fx / max(z_at, 0.1))))
    grown = ndimage.maximum_filter((occupied | sil).astype(np.uint8), size=2 * k + 1) > 0
    sel = (np.abs(t - z_at) <= 0.1) & ~grown[gv, gu]
    d = depth_m[gv[sel], gu[sel]]
    on = (d <= 0) | (np.abs(d - t[sel]) <= cfg.bench_tol_m)
    base = float((d[on] <= 0).mean()) if on.sum() >= 50 else 0.0
    return GlassEvidence(int(sil.sum()), float((raw <= 0).mean()), float(behind.mean()), base)


def test_glass_evidence_casts_once_what_the_render_and_a_second_cast_give(world):
    # the box-only single cast against the render-based reference, number for number: a proposal-like mask (the
    # silhouette grown, its top cut off), another object occupying the bench beside it, glass and seen-through
    from scipy import ndimage

    n, o = plane_of(world)
    sil = world["sil"]
    mask = ndimage.binary_dilation(sil, iterations=6)
    rows = np.flatnonzero(mask.any(axis=1))
    mask[: rows[0] + 15] = False
    occupied = np.zeros_like(sil)
    occupied[rows[0]: rows[0] + 60, 50:120] = True
    through = np.where(sil, world["bench"], world["opaque"]).astype(np.float32)
    for depth in (world["glass"], through):
        got = glass_evidence(world["model"], depth, K_D435, CFG, mask=mask, occupied=occupied, plane=(n, o),
                             noise_a=0.004)
        want = _glass_evidence_by_render(world["model"], depth, K_D435, CFG, mask, occupied, (n, o), 0.004)
        assert got == want and got.n > 1000 and got.bench_missing > 0
    assert got.behind > 0.3  # the seen-through frame: its rays end on the bench behind
