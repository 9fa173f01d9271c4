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
    # the fingers open to the width the collision gate checked, not to the full stroke
    opens = [c for c in res.plan.gripper_commands if c.action == "open"]
    assert opens and all(c.width_m == pytest.approx(g.width) for c in opens)
    assert g.width < 0.085  # narrower than the stroke: the test can tell the two apart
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
    cfg.refine.side_sweep.enabled = False  # (the side sweep's grasps are centred on the model's axis by construction)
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


def test_largest_depth_group_keeps_the_continuous_surface():
    from transgrasp.pipeline import largest_depth_group

    d = np.array([0.50, 0.51, 0.52, 0.90, 0.53, 0.91, 0.515])
    # sorted: .50 .51 .515 .52 .53 | gap .37 | .90 .91 -> five in the first group
    keep = largest_depth_group(d, gap_m=0.03)
    np.testing.assert_array_equal(keep, [True, True, True, False, True, False, True])
    np.testing.assert_array_equal(largest_depth_group(d, gap_m=1.0), np.ones(7, bool))
    assert largest_depth_group(np.zeros(0), 0.03).shape == (0,)


def _geometry(frame, inst, depth, **cfg):
    """The object frame from the per-pixel cloud (the one-view model is off: these tests are about the cloud)."""
    cfg.setdefault("object_model", "off")
    res = Pipeline(PipelineConfig(segmentation="given", depth="given", **cfg))(frame, instances=inst, depth_m=depth)
    return res.objects[0].geometry


def test_depth_behind_the_glass_is_dropped_from_the_object(scene):
    """Mask pixels that see 30 cm past the glass (a wall behind it) must not stretch the fitted vessel."""
    frame, inst, depth = scene
    m = inst.masks[0]
    ys, _ = np.nonzero(m)
    top = m & (np.arange(m.shape[0])[:, None] < np.percentile(ys, 40))  # a contiguous patch: its normals are defined
    seen_through = np.where(top, depth + 0.30, depth).astype(np.float32)
    clean = _geometry(frame, inst, depth)
    kept = _geometry(frame, inst, seen_through)
    unfiltered = _geometry(frame, inst, seen_through, depth_gap_m=0.0, below_table_m=0.0)
    assert kept.height == pytest.approx(clean.height, abs=0.02)
    assert kept.radius == pytest.approx(0.03, abs=0.006)
    assert np.linalg.norm(kept.centroid - clean.centroid) < 0.01
    # the same frame without the filter: the far pixels pull the fit off
    assert np.linalg.norm(unfiltered.centroid - clean.centroid) > 0.03 or abs(unfiltered.height - clean.height) > 0.05


def test_the_object_model_ignores_depth_seen_through_the_glass(scene):
    """With the one-view model (the default), returns 30 cm past the glass move neither its axis nor its size."""
    frame, inst, depth = scene
    m = inst.masks[0]
    ys, _ = np.nonzero(m)
    top = m & (np.arange(m.shape[0])[:, None] < np.percentile(ys, 40))
    seen_through = np.where(top, depth + 0.30, depth).astype(np.float32)
    cfg = PipelineConfig(segmentation="given", depth="model", depth_fallback="raw")
    # the model takes its evidence from the sensor's depth: put the corrupted depth in the frame itself
    geo = [
        Pipeline(cfg)(RGBDFrame(frame.rgb, d, frame.intrinsics), instances=inst).objects[0].geometry
        for d in (depth, seen_through)
    ]
    clean, through = geo
    assert clean.axis_method == through.axis_method == "model"
    assert np.linalg.norm(through.centroid - clean.centroid) < 0.002
    assert through.radius == pytest.approx(clean.radius, abs=0.001)


def test_points_below_the_table_are_dropped_from_the_object(scene):
    """Pixels whose depth puts them 5 cm under the table (the bench seen through the glass) are not the object."""
    frame, inst, depth = scene
    m = inst.masks[0]
    ys, _ = np.nonzero(m)
    K, T = frame.intrinsics, frame.T_base_cam
    n_cam, offset = T.rotation.T @ np.array([0.0, 0.0, 1.0]), T.translation[2]  # height(p) = n . p + offset
    v, u = np.mgrid[0 : m.shape[0], 0 : m.shape[1]].astype(np.float64)
    ray = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], -1)  # point = depth * ray
    under = (-0.05 - offset) / (ray @ n_cam)  # depth at which each ray is 5 cm below the table
    low = m & (v > np.percentile(ys, 85))
    corrupted = np.where(low, under, depth).astype(np.float32)
    pts = corrupted[low][:, None] * ray[low]
    np.testing.assert_allclose(pts @ n_cam + offset, -0.05, atol=1e-4)  # the construction is right
    clean = _geometry(frame, inst, depth)
    kept = _geometry(frame, inst, corrupted, depth_gap_m=0.0)
    unfiltered = _geometry(frame, inst, corrupted, depth_gap_m=0.0, below_table_m=0.0)
    assert kept.height == pytest.approx(clean.height, abs=0.02)
    assert np.linalg.norm(kept.centroid - clean.centroid) < 0.01
    assert np.linalg.norm(unfiltered.centroid - clean.centroid) > 0.03 or abs(unfiltered.height - clean.height) > 0.05


def test_a_named_target_is_the_only_object_grasp_checked(scene):
    frame, inst, depth = scene
    two = Instances(
        np.repeat(inst.boxes, 2, axis=0), np.ones(2), np.ones(2), np.repeat(inst.masks, 2, axis=0), inst.edge_map
    )
    res = _gt_pipeline()(frame, instances=two, depth_m=depth, target=1)
    assert res.status == "ok" and res.chosen_object == 1
    assert res.objects[0].geometry is not None and res.objects[0].scored is None
    assert res.objects[1].scored is not None
    both = _gt_pipeline()(frame, instances=two, depth_m=depth)
    assert all(o.scored is not None for o in both.objects)


class _RecordingSegmenter:
    """Stands in for a detector and records what the pipeline hands it."""

    def __init__(self, wants_depth: bool, instances: Instances):
        self.wants_depth = wants_depth
        self.instances = instances
        self.calls: list[tuple] = []

    def __call__(self, rgb, depth_m=None, K=None):
        self.calls.append((rgb, depth_m, K))
        return self.instances


@pytest.mark.parametrize("wants_depth", [False, True])
def test_an_rgbd_segmenter_gets_the_raw_depth_and_intrinsics(scene, wants_depth):
    frame, inst, depth = scene
    seg = _RecordingSegmenter(wants_depth, inst)
    Pipeline(PipelineConfig(depth="given"), segmenter=seg)(frame, depth_m=depth)
    (rgb, d, K), = seg.calls
    assert rgb is frame.rgb
    if wants_depth:
        assert d is frame.depth_m and K is frame.intrinsics  # the raw sensor depth, never the completed one
    else:
        assert d is None and K is None


@pytest.mark.parametrize(("agree", "picked"), [((5, 200), 1), ((200, 200), 0), ((5, 5), 0)])
def test_an_object_whose_place_no_return_confirms_is_picked_only_when_nothing_better_is_there(agree, picked):
    # object 0 has the better grasp (0.98 vs 0.90); when fewer than min_agree returns agree with its model and the
    # other's model is confirmed, the other is picked (the demo's 10 ml cylinder: modelled 69 mm behind the glass)
    from dataclasses import replace

    from transgrasp.core.grasp import Grasp
    from transgrasp.pipeline import ObjectResult
    from transgrasp.shape import RevolutionModel

    base = RevolutionModel(axis=np.array([0.0, -1.0, 0.0]), foot=np.array([0.0, 0.05, 0.5]),
                           heights_m=np.array([0.0, 0.1]), radii_m=np.array([0.03, 0.03]))
    objects = []
    for i, (n, s) in enumerate(zip(agree, (0.98, 0.90), strict=True)):
        o = ObjectResult(i, 1, 0.9, 1000, model=replace(base, n_agree=n),
                         choice=Grasp.from_pose(np.eye(3), np.zeros(3), width_m=0.07))
        o.best_final_score = (lambda s=s: s)  # type: ignore[method-assign]
        objects.append(o)
    assert Pipeline._pick_target(objects, None, [], min_agree=30) == picked
    assert Pipeline._pick_target(objects, None, []) == 0  # min_agree 0: the best grasp, as before
