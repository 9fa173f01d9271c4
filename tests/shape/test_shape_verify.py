"""The consistency stage: each threshold on a constructed case just either side of it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from test_shape_revolution import K_D435, bench_view, standing

from transgrasp.core import RGBDFrame
from transgrasp.datasets import instances_from_masks
from transgrasp.pipeline import Pipeline, PipelineConfig
from transgrasp.shape import NoModel
from transgrasp.shape.verify import VerifyConfig, catalogue_ranges, check_model, same_object

CFG = VerifyConfig()


def bench_depth(plane, K=K_D435) -> np.ndarray:
    """Planar depth of the bench plane at every pixel (0 where a ray never meets it)."""
    v, u = np.mgrid[0:K.height, 0:K.width].astype(np.float64)
    rays = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], -1)
    denom = rays @ plane.normal
    with np.errstate(divide="ignore"):
        t = -plane.offset_m / denom
    return np.where((denom < 0) & np.isfinite(t), t, 0).astype(np.float32)


@pytest.fixture(scope="module")
def scene():
    up, plane, centre = bench_view(40.0, 0.45)
    model = standing(up, centre, [0.0, 0.12], [0.03, 0.03])
    depth, _ = model.render(K_D435)
    return model, depth > 0, depth, plane


def test_catalogue_ranges_span_the_labware():
    r_lo, r_hi, h_lo, h_hi = catalogue_ranges()
    assert 0.005 < r_lo < 0.01 and 0.04 < r_hi < 0.07  # test tube 13 mm ... 500 ml beaker
    assert 0.05 < h_lo < h_hi < 0.4


def test_iou_threshold_either_side(scene):
    model, mask, depth, _ = scene
    assert check_model(replace(model, iou=CFG.min_iou + 0.01), mask, depth, K_D435, CFG) is None
    code, _ = check_model(replace(model, iou=CFG.min_iou - 0.01), mask, depth, K_D435, CFG)
    assert code == "not_a_vessel_shape"


def test_size_thresholds_either_side(scene):
    model, mask, _, _ = scene
    _, r_hi, _, _ = catalogue_ranges()
    limit = r_hi * (1 + CFG.size_margin)
    for r, ok in ((0.99 * limit, True), (1.01 * limit, False)):
        m = replace(model, radii_m=np.full(2, r))
        res = check_model(m, mask, None, K_D435, CFG)
        assert (res is None) == ok, (r, res)
        if not ok:
            assert res[0] == "implausible_size"


def test_returns_in_front_threshold_either_side(scene):
    model, mask, depth, _ = scene
    rng = np.random.default_rng(0)
    for share, ok in ((CFG.max_front_share - 0.05, True), (CFG.max_front_share + 0.05, False)):
        front = mask & (rng.random(mask.shape) < share)
        # returns 5 cm in front where 'front', 2 cm behind (seen through) elsewhere
        raw = np.where(front, depth - 0.05, np.where(mask, depth + 0.02, 0)).astype(np.float32)
        res = check_model(model, mask, raw, K_D435, CFG)
        assert (res is None) == ok, (share, res)
        if not ok:
            assert res[0] == "not_on_bench"
    # returns behind the model (glass is seen through) never count against it
    assert check_model(model, mask, np.where(mask, depth + 0.2, 0).astype(np.float32), K_D435, CFG) is None


def test_no_model_reasons_map_to_codes(scene):
    _, mask, _, _ = scene
    assert check_model(NoModel("x", "poor_fit"), mask, None, K_D435, CFG)[0] == "not_a_vessel_shape"
    assert check_model(NoModel("x", "too_small"), mask, None, K_D435, CFG)[0] == "too_small"
    assert check_model(NoModel("rays miss the bench", "no_plane"), mask, None, K_D435, CFG)[0] == "not_on_bench"
    assert check_model(None, mask, None, K_D435, CFG) is None  # not modelled: nothing to check


def test_same_object_thresholds(scene):
    model, *_ = scene
    side = np.cross(model.axis, [0, 0, 1.0])
    side /= np.linalg.norm(side)
    near = CFG.merge_foot_m + 0.5 * model.max_radius_m
    assert same_object(model, replace(model, foot=model.foot + 0.95 * near * side), CFG)
    assert not same_object(model, replace(model, foot=model.foot + 1.05 * near * side), CFG)
    tilt = np.radians(CFG.merge_axis_deg + 1)
    tilted = np.cos(tilt) * model.axis + np.sin(tilt) * side
    assert not same_object(model, replace(model, axis=tilted), CFG)


def test_pipeline_merges_fragments_and_drops_the_impossible(scene):
    _, mask, _, plane = scene
    rows = np.flatnonzero(mask.any(axis=1))
    cut = rows[0] + (rows[-1] - rows[0]) // 2
    top, bottom = mask.copy(), mask.copy()
    top[cut:] = False
    bottom[:cut] = False
    blob = np.zeros_like(mask)  # a far-off 'detection' high in the image: 0.8 m wide on the bench out there
    blob[5:60, 650:1250] = True
    frame = RGBDFrame(np.full((*mask.shape, 3), 128, np.uint8), np.where(mask, 0, bench_depth(plane)), K_D435)
    cfg = PipelineConfig(segmentation="given", depth="model", depth_fallback="raw", plan=False,
                         verify=VerifyConfig(mode="on", repair=False))
    res = Pipeline(cfg)(frame, instances=instances_from_masks(np.stack([top, bottom, blob])), table=plane)
    assert len(res.instances) == 1
    assert (res.instances.masks[0] == mask).all()
    assert res.objects[0].members == [0, 1] and res.objects[0].amodal_mask is None
    # repaired: the merged mask becomes the union's model silhouette (the same outline, to the edge pixels)
    rep = Pipeline(replace(cfg, verify=VerifyConfig(mode="on", repair=True)))(
        frame, instances=instances_from_masks(np.stack([top, bottom, blob])), table=plane)
    m = rep.instances.masks[0]
    assert len(rep.instances) == 1 and (m & mask).sum() / (m | mask).sum() > 0.97
    assert rep.to_json()["objects"][0]["mask_source"] == "model"
    assert [r["code"] for r in res.rejected] and res.rejected[0]["code"] in (
        "implausible_size", "not_a_vessel_shape", "no_model", "not_on_bench")
    doc = res.to_json()
    assert doc["rejected"][0]["reason"]
    assert any("merged" in n for n in res.notes)
    # given masks are trusted by default: nothing merged or dropped
    res_given = Pipeline(replace(cfg, verify=VerifyConfig()))(frame, instances=instances_from_masks(
        np.stack([top, bottom, blob])), table=plane)
    assert len(res_given.instances) == 3 and res_given.rejected == []


def test_a_frame_with_nothing_modelable_refuses_with_the_reasons(scene):
    _, mask, _, plane = scene
    bar = np.zeros_like(mask)  # a thin bar high in the image with no depth: neither a model nor a cloud
    bar[20:26, 200:1000] = True
    frame = RGBDFrame(np.full((*mask.shape, 3), 128, np.uint8), np.where(bar, 0, bench_depth(plane)), K_D435)
    res = Pipeline(PipelineConfig(segmentation="given", depth="model", depth_fallback="raw", plan=False))(
        frame, instances=instances_from_masks(bar[None]), table=plane)
    assert res.status == "refused"
    obj = res.to_json()["objects"][0]
    assert obj["model"]["model"] is None and obj["model"]["reason"]
    assert obj["skipped"] and "depth" in obj["skipped"]


def test_bench_around_the_foot_threshold_either_side(scene):
    # a vessel's foot stands on the visible bench; one 'standing' beyond the bench's edge has floor around it
    model, mask, depth, plane = scene
    bench = bench_depth(plane)
    frame_depth = np.where(mask, depth, bench)
    plane_ab = (plane.normal, plane.offset_m)
    assert check_model(model, mask, frame_depth, K_D435, CFG, plane_ab, mask) is None
    rng = np.random.default_rng(1)
    for share, ok in ((CFG.min_bench_share + 0.1, True), (CFG.min_bench_share - 0.1, False)):
        floor = ~mask & (rng.random(mask.shape) > share)  # elsewhere the floor, 40 cm below the bench plane
        # no returns in the mask (glass the sensor loses): nothing is seen through to the bench under it, so
        # the ring around the foot decides
        d = np.where(mask, 0.0, np.where(floor, bench + 0.4, bench)).astype(np.float32)
        res = check_model(model, mask, d, K_D435, CFG, plane_ab, mask)
        assert (res is None) == ok, (share, res)
        if not ok:
            assert res[0] == "not_on_bench" and "foot" in res[1]


def test_the_pre_checks_distance_transform_is_scipys_exact_one() -> None:
    # the pre-check's ring around a mask comes from OpenCV's precise Euclidean transform (a third of scipy's time):
    # it must be scipy's distance_transform_edt to float32 rounding, blobs touching the border included
    from scipy import ndimage

    from transgrasp.core.io import cv2

    cv = cv2()
    rng = np.random.default_rng(11)
    for _ in range(6):
        m = np.zeros((90, 120), bool)
        for _ in range(3):
            v, u = rng.integers(0, 90), rng.integers(0, 120)
            m[max(v - 12, 0):v + 9, max(u - 7, 0):u + 15] = True
        m &= rng.random(m.shape) > 0.05
        want = ndimage.distance_transform_edt(~m)
        got = cv.distanceTransform((~m).astype(np.uint8), cv.DIST_L2, cv.DIST_MASK_PRECISE)
        np.testing.assert_allclose(got, want, atol=1e-4)
