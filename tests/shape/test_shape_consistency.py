"""The consistency stage on constructed frames: the mask-only pre-check (each threshold either side), duplicates,
repair by the model silhouette (modal, threshold either side) and re-modelling once a false neighbour is dropped."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from test_shape_revolution import K_D435, bench_view, standing
from test_shape_verify import bench_depth

from transgrasp.shape import RevolutionModel, ShapeConfig, fit_object_model
from transgrasp.shape.consistency import run_consistency
from transgrasp.shape.verify import VerifyConfig, catalogue_ranges, mask_extent, precheck_mask

CFG = VerifyConfig(repair=True)  # (repair is off by default: see the README; these tests are about it)
R, H = 0.03, 0.12


@pytest.fixture(scope="module")
def view():
    up, plane, centre = bench_view(40.0, 0.45)
    model = standing(up, centre, [0.0, H], [R, R])
    depth, _ = model.render(K_D435)
    return up, plane, centre, model, depth


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


def fitter(plane, depth):
    def fit(mask, occupied):
        others = occupied & ~mask
        return fit_object_model(mask, K_D435, plane, depth_m=depth, occluders=others if others.any() else None,
                                cfg=ShapeConfig())
    return fit


def test_mask_extent_bounds_the_vessel_from_below_and_finds_its_front_foot(view):
    up, plane, centre, _, depth = view
    ext = mask_extent(depth > 0, K_D435, plane.normal, plane.offset_m)
    assert ext is not None
    # the foot is on the bench, a radius in front of the axis (toward the camera's foot), within a pixel's size
    assert abs(float(ext.foot @ up + plane.offset_m)) < 1e-3
    cam_foot = -plane.offset_m * up
    toward = (cam_foot - centre) - ((cam_foot - centre) @ up) * up
    toward /= np.linalg.norm(toward)
    front = centre + R * toward
    # along the line of sight within a pixel's size; sideways anywhere on the flat front of the foot circle
    assert abs(float((ext.foot - front) @ toward)) < 1.5e-3
    assert np.linalg.norm(ext.foot - front) < R / 4
    # across, measured in the plane through the front of the foot: a little smaller than the vessel, never
    # larger (hand estimate: the outline lies about a radius behind that plane at ~0.6 m, so ~5% smaller)
    assert 0.85 * 2 * R <= ext.width_m <= 2 * R * 1.01
    # up: where the rays over the rim leave the cylinder of that width behind the foot, close to the height
    # (the plane through the foot would see them 2 R tan(40 deg) = 50 mm higher)
    # (the width's under-estimate puts that cylinder a little nearer: up to ~10% higher)
    assert 0.9 * H <= ext.height_m <= H * 1.12


def test_precheck_passes_a_vessel_on_the_bench(view):
    _, plane, _, _, depth = view
    mask = depth > 0
    frame = np.where(mask, depth, bench_depth(plane)).astype(np.float32)
    assert precheck_mask(mask, frame, K_D435, plane.normal, plane.offset_m, mask, CFG) is None
    assert precheck_mask(mask, None, K_D435, plane.normal, plane.offset_m, None, CFG) is None


def test_precheck_size_threshold_either_side(view):
    up, plane, centre, _, _ = view
    mask = standing(up, centre, [0.0, 0.25], [0.01, 0.01]).render(K_D435)[0] > 0  # a thin tall rod
    ext = mask_extent(mask, K_D435, plane.normal, plane.offset_m)
    _, r_hi, _, h_hi = catalogue_ranges()
    # the tall limit is h_hi (1 + margin) slack: put it just above and just below this mask's measured height
    exact = ext.height_m / (h_hi * (1 + CFG.size_margin))
    assert ext.width_m < 2 * r_hi * (1 + CFG.size_margin) * exact * 0.98  # (so only the tall rule can fire)
    for slack, ok in ((exact * 1.02, True), (exact * 0.98, False)):
        res = precheck_mask(mask, None, K_D435, plane.normal, plane.offset_m, None, replace(CFG, precheck_slack=slack))
        assert (res is None) == ok, (slack, res)
        if not ok:
            assert res[0] == "implausible_size" and "mm up" in res[1]


def test_precheck_wide_and_tall_is_neither_standing_nor_lying(view):
    up, plane, centre, _, _ = view
    _, r_hi, _, h_hi = catalogue_ranges()
    wide = 2 * r_hi * (1 + CFG.size_margin) * CFG.precheck_slack
    # a lying tube: long across, low -> allowed; a block as wide as it is tall beyond the widest vessel -> dropped
    lying_like = standing(up, centre, [0.0, 0.05], [0.7 * wide, 0.7 * wide])  # 1.4 x wide across, 50 mm up
    block = standing(up, centre, [0.0, 1.15 * wide], [0.7 * wide, 0.7 * wide])
    m_low, m_block = lying_like.render(K_D435)[0] > 0, block.render(K_D435)[0] > 0
    e_low = mask_extent(m_low, K_D435, plane.normal, plane.offset_m)
    e_block = mask_extent(m_block, K_D435, plane.normal, plane.offset_m)
    assert e_low.width_m > wide > e_low.height_m and e_block.width_m > wide and e_block.height_m > wide
    assert e_block.height_m < h_hi * (1 + CFG.size_margin) * CFG.precheck_slack  # only the combined rule fires
    assert precheck_mask(m_low, None, K_D435, plane.normal, plane.offset_m, None, CFG) is None
    res = precheck_mask(m_block, None, K_D435, plane.normal, plane.offset_m, None, CFG)
    assert res is not None and res[0] == "implausible_size"


def test_precheck_bench_share_threshold_either_side(view):
    _, plane, _, _, depth = view
    mask = depth > 0
    bench = bench_depth(plane)
    rng = np.random.default_rng(3)
    draw = rng.random(mask.shape)
    for share, ok in ((CFG.precheck_bench_share + 0.08, True), (CFG.precheck_bench_share - 0.08, False)):
        # around the mask the bench is seen with probability `share`, else the floor 40 cm below it
        d = np.where(mask, depth, np.where(draw > share, bench + 0.4, bench)).astype(np.float32)
        res = precheck_mask(mask, d, K_D435, plane.normal, plane.offset_m, mask, CFG)
        assert (res is None) == ok, (share, res)
        if not ok:
            assert res[0] == "not_on_bench" and "around" in res[1]


def test_precheck_bare_bench_threshold_either_side(view):
    """A mask whose raw depth is the bench itself (a reflection on it) is dropped; a share of lost returns above
    min_trace_share inside it, or returns off the plane, is the trace of a vessel and passes."""
    _, plane, _, _, depth = view
    mask = depth > 0
    bench = bench_depth(plane)
    lost = np.random.default_rng(5).random(mask.shape)
    for share, ok in ((CFG.min_trace_share + 0.015, True), (CFG.min_trace_share - 0.015, False)):
        d = np.where(mask & (lost < share), 0.0, bench).astype(np.float32)
        res = precheck_mask(mask, d, K_D435, plane.normal, plane.offset_m, mask, CFG)
        assert (res is None) == ok, (share, res)
        if not ok:
            assert res[0] == "bare_bench" and "returns the bench plane itself" in res[1]
    # returns 2x the tolerance above the plane (a glass's stereo membrane) are a trace; within it they are the bench
    rays_z = np.where(bench > 0, bench, 1.0)
    for lift, ok in ((2 * CFG.bare_bench_tol_m, True), (0.5 * CFG.bare_bench_tol_m, False)):
        # a point lifted by `lift` along the normal, seen along the same ray: depth scaled by (offset - lift)/offset
        d = np.where(mask, rays_z * (plane.offset_m - lift) / plane.offset_m, bench).astype(np.float32)
        res = precheck_mask(mask, d, K_D435, plane.normal, plane.offset_m, mask, CFG)
        assert (res is None) == ok, (lift, res)


def test_precheck_drops_a_mask_above_the_horizon():
    _, plane, _ = bench_view(8.0, 0.45)  # pitched 8 degrees down: the top rows look above the horizon
    mask = np.zeros((K_D435.height, K_D435.width), bool)
    mask[10:60, 500:700] = True
    res = precheck_mask(mask, None, K_D435, plane.normal, plane.offset_m, None, CFG)
    assert res is not None and res[0] == "not_on_bench" and "above the bench" in res[1]


def test_duplicate_keeps_the_confident_well_explained_one_and_repairs_it(view):
    _, plane, _, _, depth = view
    true = depth > 0
    rows = np.flatnonzero(true.any(axis=1))
    cols = np.flatnonzero(true.any(axis=0))
    ragged = true.copy()  # a network-like mask: bled 4 px into the background on one side, stray pixels beside
    mid = (rows[0] + rows[-1]) // 2
    ragged[mid - 40:mid + 40, cols[-1] + 1:cols[-1] + 5] = True
    ragged[mid:mid + 5, cols[0] - 12:cols[0] - 8] = True
    stray = ragged.copy()  # the same object with a stripe of background above it, detected less confidently
    stray[max(rows[0] - 60, 0):rows[0], cols[0] + 10:cols[0] + 25] = True
    frame = np.where(true, depth, bench_depth(plane)).astype(np.float32)
    plane_ab = (plane.normal, plane.offset_m)
    kept, rejected, notes = run_consistency(np.stack([ragged, stray]), np.array([0.9, 0.5]), np.array([1, 1]),
                                            fitter(plane, frame), frame, K_D435, plane_ab, CFG)
    assert len(kept) == 1 and rejected == [] and kept[0].members == [0, 1]
    assert any("merged" in n for n in notes)
    d = kept[0]
    assert d.repaired and d.amodal is not None
    assert iou(d.mask, true) > iou(ragged, true) and iou(d.mask, true) > 0.95
    # repair off: the network's mask stays
    kept_off, _, _ = run_consistency(np.stack([ragged, stray]), np.array([0.9, 0.5]), np.array([1, 1]),
                                     fitter(plane, frame), frame, K_D435, plane_ab, replace(CFG, repair=False))
    assert not kept_off[0].repaired and (kept_off[0].mask == ragged).all()


def test_repair_threshold_either_side(view):
    _, plane, _, _, depth = view
    true = depth > 0
    frame = np.where(true, depth, bench_depth(plane)).astype(np.float32)
    ragged = true.copy()
    rows = np.flatnonzero(true.any(axis=1))
    ragged[rows[0]:rows[0] + 30] = False  # the top missing: the model explains less of the union
    fit = fitter(plane, frame)
    model = fit(ragged, ragged)
    assert isinstance(model, RevolutionModel)
    for thr, repaired in ((model.iou - 0.01, True), (model.iou + 0.01, False)):
        cfg = replace(CFG, repair_min_iou=thr)
        kept, _, _ = run_consistency(ragged[None], np.array([0.9]), np.array([1]), fit, frame, K_D435,
                                     (plane.normal, plane.offset_m), cfg)
        assert kept[0].repaired == repaired


def test_repaired_masks_stay_modal(view):
    up, plane, centre, back, _ = view
    side = np.cross(up, [0, 0, 1.0])
    side /= np.linalg.norm(side)
    toward = -(centre - (centre @ up) * up)
    toward /= np.linalg.norm(toward)
    front = standing(up, centre + 0.09 * toward + 0.04 * side, [0.0, 0.10], [0.025, 0.025])
    d_back, d_front = back.render(K_D435)[0], front.render(K_D435)[0]
    m_front = d_front > 0
    m_back = (d_back > 0) & ~m_front
    assert (d_back > 0).sum() - m_back.sum() > 300  # really occluded
    depth = np.where(m_front, d_front, np.where(m_back, d_back, bench_depth(plane))).astype(np.float32)
    kept, rejected, _ = run_consistency(np.stack([m_back, m_front]), np.array([0.9, 0.9]), np.array([1, 1]),
                                        fitter(plane, depth), depth, K_D435, (plane.normal, plane.offset_m), CFG)
    assert len(kept) == 2 and rejected == []
    assert all(d.repaired for d in kept)
    assert not (kept[0].mask & kept[1].mask).any()  # modal masks do not overlap
    assert iou(kept[0].mask, m_back) > 0.9 and iou(kept[1].mask, m_front) > 0.95
    assert kept[0].amodal.sum() > kept[0].mask.sum() + 300  # the amodal silhouette runs on behind the front one


def test_a_dropped_neighbour_no_longer_shields_the_outline(view):
    _, plane, _, _, depth = view
    true = depth > 0
    cols = np.flatnonzero(true.any(axis=0))
    rows = np.flatnonzero(true.any(axis=1))
    wall = np.zeros_like(true)  # a false 'detection' touching the vessel's right side, far too large to be one
    wall[max(rows[0] - 200, 0):rows[-1] - 10, cols[-1] + 1:min(cols[-1] + 500, K_D435.width)] = True
    frame = np.where(true, depth, bench_depth(plane)).astype(np.float32)
    kept, rejected, _ = run_consistency(np.stack([true, wall]), np.array([0.9, 0.9]), np.array([1, 1]),
                                        fitter(plane, frame), frame, K_D435, (plane.normal, plane.offset_m), CFG)
    assert len(kept) == 1 and len(rejected) == 1
    # modelled with the wall as an occluder the right side would not carve; re-modelled without it, it does
    shielded = fitter(plane, frame)(true, true | wall)
    assert isinstance(shielded, RevolutionModel) and isinstance(kept[0].model, RevolutionModel)
    assert abs(kept[0].model.radius_at(0.06) - R) < 1.5e-3
    assert abs(kept[0].model.radius_at(0.06) - R) <= abs(shielded.radius_at(0.06) - R)


def test_what_the_precheck_drops_is_no_occluder_in_any_fit(view):
    """A detection the mask-only pre-check drops hides nothing: the vessel beside it is modelled once, with the
    dropped mask's pixels free (its own pixels, shared with the dropped one, stay its own)."""
    _, plane, _, _, depth = view
    true = depth > 0
    cols = np.flatnonzero(true.any(axis=0))
    rows = np.flatnonzero(true.any(axis=1))
    wall = np.zeros_like(true)  # far too large for a vessel, overlapping the vessel's right edge by 3 columns
    wall[max(rows[0] - 200, 0):rows[-1] - 10, cols[-1] - 2:min(cols[-1] + 500, K_D435.width)] = True
    frame = np.where(true, depth, bench_depth(plane)).astype(np.float32)
    calls = []

    def fit(mask, occupied):
        calls.append(occupied.copy())
        return fitter(plane, frame)(mask, occupied)

    kept, rejected, _ = run_consistency(np.stack([true, wall]), np.array([0.9, 0.9]), np.array([1, 1]), fit, frame,
                                        K_D435, (plane.normal, plane.offset_m), CFG)
    assert [r["stage"] for r in rejected] == ["precheck"] and len(kept) == 1
    assert len(calls) == 1  # no first fit against the wall and a second one without it
    assert np.array_equal(calls[0], true)
    assert abs(kept[0].model.radius_at(0.06) - R) < 1.5e-3


def test_bridge_dips_fills_short_dips_and_keeps_ramps_and_necks():
    from transgrasp.shape.fit import bridge_dips

    ramp = np.array([0.0, 0.01, 0.02, 0.03, 0.03, 0.03, 0.02, 0.0, 0.0])  # heel up, top down to nothing
    np.testing.assert_array_equal(bridge_dips(ramp, 3), ramp)
    dip = np.array([0.03, 0.03, 0.01, 0.0, 0.02, 0.03, 0.03])  # a 3-sample waist: raised to the lower rim
    np.testing.assert_allclose(bridge_dips(dip, 3), [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03])
    uneven = np.array([0.03, 0.0, 0.02, 0.02])  # the lower side decides: min(0.03, 0.02)
    np.testing.assert_allclose(bridge_dips(uneven, 2), [0.03, 0.02, 0.02, 0.02])
    neck = np.r_[np.full(5, 0.04), np.full(6, 0.01), np.full(2, 0.012)]  # a flask: a neck longer than the window
    np.testing.assert_array_equal(bridge_dips(neck, 3), neck)
    np.testing.assert_array_equal(bridge_dips(dip, 0), dip)


def test_a_band_the_mask_misses_does_not_cut_the_model(view):
    _, plane, _, _, depth = view
    true = depth > 0
    rows = np.flatnonzero(true.any(axis=1))
    gapped = true.copy()  # a network mask that misses a band of glass 8 px high across the middle (~ 5 mm)
    mid = (rows[0] + rows[-1]) // 2
    gapped[mid:mid + 8] = False
    frame = np.where(true, depth, bench_depth(plane)).astype(np.float32)
    fixed = fit_object_model(gapped, K_D435, plane, depth_m=frame, cfg=ShapeConfig())
    cut = fit_object_model(gapped, K_D435, plane, depth_m=frame, cfg=ShapeConfig(bridge_m=0.0))
    whole = fit_object_model(true, K_D435, plane, depth_m=frame, cfg=ShapeConfig())
    assert isinstance(fixed, RevolutionModel) and isinstance(whole, RevolutionModel)
    assert abs(fixed.height_m - whole.height_m) < 3e-3  # as tall as the model of the whole mask
    assert abs(fixed.radius_at(0.5 * H) - R) < 1.5e-3  # bridged to the radius around the band
    assert not isinstance(cut, RevolutionModel) or cut.height_m < 0.75 * H  # without the bridge: the top is lost


def test_bridge_dips_leaves_a_gap_to_mere_noise_above_the_top():
    from transgrasp.shape.fit import bridge_dips

    body_then_noise = np.array([0.03, 0.03, 0.03, 0.0, 0.0, 0.004, 0.004])  # 4 mm of outline noise past the top
    np.testing.assert_array_equal(bridge_dips(body_then_noise, 3), body_then_noise)
    body_then_cap = np.array([0.03, 0.03, 0.03, 0.0, 0.0, 0.02, 0.02])  # a cap two thirds as wide: bridged
    np.testing.assert_allclose(bridge_dips(body_then_cap, 3), [0.03, 0.03, 0.03, 0.02, 0.02, 0.02, 0.02])


def test_seen_through_the_bench_threshold_either_side(view):
    # glass seen through ends on the bench it stands on; past the bench's edge the sensor sees the floor instead
    from transgrasp.shape.verify import check_model, seen_through_bench

    _, plane, _, model, depth = view
    mask = depth > 0
    bench = bench_depth(plane)
    plane_ab = (plane.normal, plane.offset_m)
    see_through = np.where(mask, bench, bench).astype(np.float32)  # every return in the mask on the bench behind
    n, share = seen_through_bench(model, mask, see_through, K_D435, plane.normal, plane.offset_m, CFG)
    assert n > CFG.min_returns and share == 0.0
    assert check_model(model, mask, see_through, K_D435, CFG, plane_ab, mask) is None
    rng = np.random.default_rng(5)
    draw = rng.random(mask.shape)
    for below, ok in ((CFG.max_below_share - 0.1, True), (CFG.max_below_share + 0.1, False)):
        d = np.where(mask & (draw < below), bench + 0.4, bench).astype(np.float32)  # floor 40 cm under the plane
        n, share = seen_through_bench(model, mask, d, K_D435, plane.normal, plane.offset_m, CFG)
        assert abs(share - below) < 0.05
        res = check_model(model, mask, d, K_D435, CFG, plane_ab, mask)
        assert (res is None) == ok, (below, res)
        if not ok:
            assert res[0] == "not_on_bench" and "no bench under it" in res[1]


def test_rejected_detections_name_their_inputs(view):
    _, plane, _, _, depth = view
    true = depth > 0
    sky = np.zeros_like(true)
    sky[5:40, 100:1200] = True  # far too wide to be a vessel where it meets the bench
    frame = np.where(true, depth, bench_depth(plane)).astype(np.float32)
    kept, rejected, _ = run_consistency(np.stack([sky, true]), np.array([0.9, 0.8]), np.array([1, 1]),
                                        fitter(plane, frame), frame, K_D435, (plane.normal, plane.offset_m), CFG)
    assert [d.members for d in kept] == [[1]]
    assert len(rejected) == 1 and rejected[0]["detections"] == [0] and rejected[0]["stage"] == "precheck"


def test_the_bench_seen_through_outranks_a_hidden_ring(view):
    # a vessel in clutter: the ring around its foot is covered by an unreported neighbour (not on the bench
    # plane), but the returns seen through it end on the bench under it -> kept; with no returns in the mask
    # the ring decides -> dropped
    from transgrasp.shape.verify import check_model

    _, plane, _, model, depth = view
    mask = depth > 0
    bench = bench_depth(plane)
    plane_ab = (plane.normal, plane.offset_m)
    crowded = np.where(mask, bench, bench - 0.05).astype(np.float32)  # all around: something 5 cm nearer
    assert check_model(model, mask, crowded, K_D435, CFG, plane_ab, mask) is None
    blind = np.where(mask, 0.0, bench - 0.05).astype(np.float32)
    res = check_model(model, mask, blind, K_D435, CFG, plane_ab, mask)
    assert res is not None and res[0] == "not_on_bench" and "foot" in res[1]


def test_two_touching_vessels_stay_two(view):
    up, plane, centre, left, _ = view
    side = np.cross(up, [0, 0, 1.0])
    side /= np.linalg.norm(side)
    right = standing(up, centre + (R + 0.022) * side, [0.0, 0.09], [0.021, 0.021])  # touching in the image
    d_l, d_r = left.render(K_D435)[0], right.render(K_D435)[0]
    m_l = (d_l > 0) & ~((d_r > 0) & (d_r < d_l))
    m_r = (d_r > 0) & ~((d_l > 0) & (d_l < d_r))
    assert (ndimage_grow(m_l) & m_r).any()  # they touch
    depth = np.where(m_l, d_l, np.where(m_r, d_r, bench_depth(plane))).astype(np.float32)
    kept, rejected, notes = run_consistency(np.stack([m_l, m_r]), np.array([0.9, 0.9]), np.array([1, 1]),
                                            fitter(plane, depth), depth, K_D435, (plane.normal, plane.offset_m), CFG)
    assert [d.members for d in kept] == [[0], [1]] and rejected == []
    assert not any("merged" in n for n in notes)


def ndimage_grow(mask: np.ndarray) -> np.ndarray:
    from scipy import ndimage

    return ndimage.binary_dilation(mask, iterations=3)


def test_grow_on_the_box_equals_a_full_frame_dilation():
    from scipy import ndimage

    from transgrasp.shape.consistency import _grow

    rng = np.random.default_rng(2)
    for _ in range(5):
        m = np.zeros((60, 80), bool)
        v, u = rng.integers(0, 60), rng.integers(0, 80)  # also at the border
        m[max(v - 5, 0):v + 5, max(u - 7, 0):u + 3] = True
        m &= rng.random(m.shape) > 0.2
        np.testing.assert_array_equal(_grow(m, 3), ndimage.binary_dilation(m, iterations=3))
    assert not _grow(np.zeros((5, 5), bool), 2).any()


def test_precheck_seen_through_threshold_either_side(view):
    # the mask-only version: returns in the mask whose rays meet the plane where the object would stand
    _, plane, _, _, depth = view
    mask = depth > 0
    bench = bench_depth(plane)
    draw = np.random.default_rng(6).random(mask.shape)
    for below, ok in ((CFG.precheck_below_share - 0.1, True), (CFG.precheck_below_share + 0.1, False)):
        # inside the mask: seen through to the bench, or (share `below`) to a floor 40 cm under the plane;
        # around it the bench, so only the seen-through test can fire
        d = np.where(mask & (draw < below), bench + 0.4, bench).astype(np.float32)
        res = precheck_mask(mask, d, K_D435, plane.normal, plane.offset_m, mask, CFG)
        assert (res is None) == ok, (below, res)
        if not ok:
            assert res[0] == "not_on_bench" and "no bench there" in res[1]


@pytest.mark.parametrize(("union_iou", "merged"), [(0.85, False), (0.92, True)])
def test_pieces_whose_models_coincide_merge_only_when_the_union_is_explained_as_well(view, union_iou, merged):
    # two touching pieces whose models stand at the same place (same foot and axis): before, such a pair was
    # merged whatever the union's fit; a union one vessel explains worse than the better piece (0.85 < 0.90)
    # holds a neighbour's pixels, and stays two detections (the weaker piece then fails on its own)
    up, plane, centre, _, _ = view
    a = np.zeros((K_D435.height, K_D435.width), bool)
    a[300:400, 600:650] = True
    b = np.zeros_like(a)
    b[300:400, 650:680] = True
    base = standing(up, centre, [0.0, H], [R, R])
    ious = {a.tobytes(): 0.90, b.tobytes(): 0.60, (a | b).tobytes(): union_iou}

    def fit(mask, occupied):  # hand-made models: the test is about the merge rule, not the fit
        return replace(base, iou=ious[mask.tobytes()])

    cfg = replace(CFG, recover=False, repair=False)
    kept, rejected, _ = run_consistency(np.stack([a, b]), np.array([0.9, 0.8]), np.array([1, 1]), fit, None,
                                        K_D435, (plane.normal, plane.offset_m), cfg)
    if merged:
        assert [d.members for d in kept] == [[0, 1]] and rejected == []
        assert (kept[0].mask == (a | b)).all()
    else:
        assert [d.members for d in kept] == [[0]] and (kept[0].mask == a).all()
        assert [r["detections"] for r in rejected] == [[1]] and rejected[0]["code"] == "not_a_vessel_shape"
