import numpy as np
import pytest
from pipeline_scene import OBJECT_XY, cylinder_frame

from transgrasp.core import InputError, Instances, RGBDFrame
from transgrasp.pipeline import Pipeline, PipelineConfig


@pytest.fixture(scope="module")
def scene():
    return cylinder_frame()


def _gt_pipeline(depth="given"):
    return Pipeline(PipelineConfig(segmentation="given", depth=depth))


def test_upright_cylinder_gets_a_centred_side_grasp_and_a_plan(scene):
    frame, inst, depth = scene
    res = _gt_pipeline()(frame, instances=inst, depth_m=depth)
    assert res.status == "ok", res.reasons
    g = res.chosen
    # back in the base frame (cylinder axis = +z through OBJECT_XY, centre at z = 0.05)
    T_base_grasp = frame.T_base_cam @ g.pose()
    approach_base = T_base_grasp.rotation[:, 0]
    assert abs(approach_base[2]) < np.sin(np.deg2rad(20))  # a side grasp: approach nearly horizontal
    centre = T_base_grasp.translation
    assert np.hypot(centre[0] - OBJECT_XY[0], centre[1] - OBJECT_XY[1]) < 0.015  # through the axis
    assert abs(centre[2] - 0.05) < 0.03  # near the centroid height
    assert res.plan is not None and res.plan.duration_s > 3.0
    assert set(res.timings_s) >= {"segmentation", "depth", "geometry", "candidates", "refine", "plan", "total"}
    doc = res.to_json()
    assert doc["status"] == "ok" and doc["chosen"]["object_index"] == 0
    assert doc["objects"][0]["radius_m"] == pytest.approx(0.03, abs=0.004)


def test_no_depth_is_refused_with_reason(scene):
    frame, inst, _ = scene
    empty = RGBDFrame(frame.rgb, np.zeros(frame.shape, np.float32), frame.intrinsics)
    res = _gt_pipeline(depth="raw")(empty, instances=inst)
    assert res.status == "refused"
    assert any("no valid pixel" in r for r in res.reasons)


def test_no_objects_is_refused_with_reason(scene):
    frame, _, depth = scene
    res = _gt_pipeline()(frame, instances=Instances.empty(*frame.shape), depth_m=depth)
    assert res.status == "refused" and res.reasons == ["no glassware detected in the frame"]
    assert res.to_json()["chosen"] is None


def test_all_candidates_gated_gives_refusal_counts(scene):
    frame, inst, depth = scene
    cfg = PipelineConfig(segmentation="given", depth="given")
    cfg.refine.gates.max_centroid_offset_m = 1e-5  # no sampled grasp is centred to 10 micrometres
    res = Pipeline(cfg)(frame, instances=inst, depth_m=depth)
    assert res.status == "refused"
    assert res.refusal is not None and res.refusal.reasons.get("centroid_offset", 0) > 0
    assert "safety gates" in res.reasons[0]


def test_missing_stage_inputs_raise(scene):
    frame, inst, _ = scene
    with pytest.raises(InputError, match="depth_m="):
        _gt_pipeline()(frame, instances=inst)
    with pytest.raises(InputError, match="needs a segmenter"):
        Pipeline(PipelineConfig(segmentation="network", depth="raw"))


def test_shipped_networks_run_at_any_resolution():
    """1280x720 in (not the networks' own size): every image output comes back at 1280x720."""
    from transgrasp.assets import DEPTH_LITE, DET_LITE, shipped

    assert shipped(DET_LITE) and shipped(DEPTH_LITE), "the package must ship det_lite and depth_lite weights"
    from transgrasp.core.io import cv2

    small, _, _ = cylinder_frame(size=(320, 180))  # 16:9, upsampled (cheaper than ray casting 1280x720)
    rgb = cv2().resize(small.rgb, (1280, 720), interpolation=cv2().INTER_LINEAR)
    depth = cv2().resize(small.depth_m, (1280, 720), interpolation=cv2().INTER_NEAREST)
    frame = RGBDFrame(rgb, depth, small.intrinsics.scaled(1280, 720), T_base_cam=small.T_base_cam)
    res = Pipeline.from_pretrained()(frame)
    assert res.depth_completed_m.shape == (720, 1280)
    assert res.instances.masks.shape[1:] == (720, 1280) and res.edge_map.shape == (720, 1280)
    assert res.status in ("ok", "refused")
    assert res.status == "ok" or res.reasons  # a refusal always says why
    assert {"segmentation", "depth", "total"} <= set(res.timings_s)
