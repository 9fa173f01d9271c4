"""Real-frame scores on hand-computed cases, and `transgrasp eval real` on two Tracebot frames."""

from __future__ import annotations

import json
import typing
from pathlib import Path

import numpy as np
import pytest

from transgrasp.cli import main
from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.grasp import Grasp
from transgrasp.datasets.real_sample import ObjectTruth
from transgrasp.evaluation.real import (
    angle_to_axis_deg,
    depth_scores,
    distance_to_line_m,
    fit_scores,
    grasp_scores,
    iou_matrix,
    match_masks,
    score_frame,
    summarize,
)

H, W = 40, 60


@pytest.fixture(scope="module")
def real_root() -> Path:
    """``shared/real`` beside the repository (CI keeps a copy of shared/ beside the clone)."""
    root = (Path(__file__).resolve().parents[2] / ".." / "shared" / "real").resolve()
    if not (root / "tracebot_d435" / "scenes").is_dir():
        pytest.fail(f"the shared real frames are missing: expected {root}/tracebot_d435 (shared/ beside the repo)")
    return root


def box(x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
    m = np.zeros((H, W), bool)
    m[y0:y1, x0:x1] = True
    return m


# ------------------------------------------------------------------ masks
def test_convention_iou_of_two_known_boxes():
    a, b = box(0, 0, 10, 10), box(5, 0, 15, 10)  # overlap 50 px, union 150 px
    np.testing.assert_allclose(iou_matrix(a[None], b[None]), [[1 / 3]])
    np.testing.assert_allclose(iou_matrix(np.stack([a, b]), a[None]), [[1.0], [1 / 3]])


def test_matching_fragments_and_false_positives():
    true = np.stack([box(0, 0, 20, 20), box(30, 0, 50, 20)])
    pred = np.stack([
        box(0, 0, 20, 18),      # object 0, IoU 0.9
        box(2, 18, 8, 20),      # inside object 0 and unmatched: a fragment
        box(30, 0, 40, 20),     # object 1, IoU 0.5
        box(0, 30, 10, 40),     # nowhere: a false positive
        box(15, 0, 25, 10),     # half in object 0 but mostly outside it: a false positive
    ])
    m = match_masks(pred, true)
    np.testing.assert_allclose(m.iou, [0.9, 0.5])
    assert m.true_to_pred.tolist() == [0, 2]
    assert m.fragments == [1] and m.false_positives == [3, 4]
    assert m.n_detected == 2
    d = m.to_dict()
    assert (d["n_true"], d["n_pred"], d["n_fragments"], d["n_false_positives"]) == (2, 5, 1, 2)
    none = match_masks(np.zeros((0, H, W), bool), true)
    assert none.iou.tolist() == [0.0, 0.0] and none.n_detected == 0


# ------------------------------------------------------------------ depth
def test_depth_scores_hand_computed():
    K = CameraIntrinsics(100.0, 100.0, W / 2, H / 2, W, H)
    gt = np.zeros((H, W), np.float32)
    mask = box(10, 10, 30, 30)
    gt[mask] = 0.5
    pred = np.zeros((H, W), np.float32)
    pred[10:30, 10:20] = 0.51  # half the mask 1 cm behind, the other half missing
    s = depth_scores(pred, gt, mask[None], K)
    assert s["coverage"] == pytest.approx(0.5)
    assert s["rmse_m"] == pytest.approx(0.01, abs=1e-6) and s["mae_m"] == pytest.approx(0.01, abs=1e-6)
    assert s["n_pixels"] == 200
    assert s["normal_median_deg"] == pytest.approx(0.0, abs=1e-3)  # both fronto-parallel planes
    empty = depth_scores(pred, gt, np.zeros((0, H, W), bool), K)
    assert empty["rmse_m"] is None and empty["n_pixels"] == 0


# --------------------------------------------------------------- geometry
def test_convention_grasp_against_a_known_axis():
    axis_point, axis = np.array([0.0, 0.0, 0.5]), np.array([0.0, -1.0, 0.0])  # upright in a level camera
    centre = np.array([0.005, 0.02, 0.5])
    assert distance_to_line_m(centre, axis_point, axis) == pytest.approx(0.005)
    along = grasp_scores(centre, [0, 1, 0], 0.06, axis_point, axis, 0.045)
    assert along["centre_to_axis_m"] == pytest.approx(0.005)
    assert along["closing_axis_angle_deg"] == pytest.approx(0.0, abs=1e-6)
    assert along["closing_axis_tilt_deg"] == pytest.approx(90.0)
    across = grasp_scores(centre, [1, 0, 0], 0.06, axis_point, axis, 0.045)
    assert across["closing_axis_angle_deg"] == pytest.approx(90.0)
    assert across["width_minus_diameter_m"] == pytest.approx(0.015)
    tilted = [np.cos(np.radians(80)), np.sin(np.radians(80)), 0]  # 10 deg from the axis, sign-free
    assert angle_to_axis_deg(tilted, axis) == pytest.approx(10.0)


def test_fit_scores_hand_computed():
    t = np.radians(10.0)
    fitted_axis = -np.array([np.sin(t), np.cos(t), 0.0])  # 10 deg off and pointing the other way
    s = fit_scores(fitted_axis, [0.0, 0.0, 0.52], 0.021, [0, 1, 0], [0.0, 0.0, 0.5], 0.0227)
    assert s["axis_angle_err_deg"] == pytest.approx(10.0)
    assert s["radius_err_m"] == pytest.approx(-0.0017)
    assert s["centroid_to_axis_m"] == pytest.approx(0.02)


def test_score_frame_associates_the_grasp_and_the_fit():
    K = CameraIntrinsics(100.0, 100.0, W / 2, H / 2, W, H)
    truth = ObjectTruth("vessel", axis_cam=np.array([0.0, -1.0, 0.0]), centre_cam=np.array([0.0, 0.0, 0.5]),
                        radius_m=0.02, height_m=0.1, radius_profile_m=np.array([[0.0, 0.025], [0.1, 0.015]]))
    true = box(20, 5, 40, 35)[None]
    pred = np.stack([box(0, 0, 5, 5), box(20, 5, 40, 33)])
    R = np.stack([[0, 0, 1], [1, 0, 0], [0, 1, 0]], axis=1).astype(float)  # approach +z, closing +x
    grasp = Grasp.from_pose(R, [0.0, -0.025, 0.503], width_m=0.05)  # 3 mm off the axis, 75 mm above the foot
    geom = type("G", (), {"axis": np.array([0.0, 1.0, 0.0]), "centroid": np.array([0.0, 0.0, 0.51]),
                          "radius": 0.019})()
    gt = np.where(true[0], 0.5, 0).astype(np.float32)
    s = score_frame(true_masks=true, pred_masks=pred, depth_pred_m=gt, depth_gt_m=gt, intrinsics=K,
                    truths=[truth], status="ok", grasp=grasp, grasp_pred_index=1, fitted=[None, geom])
    g = s["grasp"]
    assert g["associated_by"] == "matched mask" and g["true_object"] == 0
    assert g["centre_to_axis_m"] == pytest.approx(0.003)
    assert g["closing_axis_angle_deg"] == pytest.approx(90.0)
    # the profile at 75 mm above the foot: r = 0.025 - 0.01 * 0.75 = 0.0175
    assert g["true_diameter_m"] == pytest.approx(0.035)
    assert s["fits"] == [pytest.approx({"pred": 1, "true_object": 0, "axis_angle_err_deg": 0.0,
                                        "radius_err_m": -0.001, "centroid_to_axis_m": 0.01})]
    assert s["masks"]["n_false_positives"] == 1
    assert s["depth"]["rmse_m"] == 0.0
    refused = score_frame(true_masks=true, pred_masks=pred[:0], depth_pred_m=gt, depth_gt_m=None, intrinsics=K,
                          truths=[truth], status="refused", reasons=["no glassware detected in the frame"])
    assert refused["grasp"] is None and refused["depth"] is None and refused["masks"]["iou_per_true"] == [0.0]
    totals = summarize([{**s, "refusal_gates": {}}, {**refused, "refusal_gates": {"tilt": 3}}])
    assert totals["grasps_chosen"] == "1/2" and totals["n_refused"] == 1
    assert totals["refusal_gate_frames"] == {"tilt": 1}
    assert totals["masks"]["iou"]["n"] == 2 and totals["masks"]["n_detected"] == 1
    assert totals["grasp"]["centre_to_axis_m"]["median"] == pytest.approx(0.003)
    assert totals["depth"]["rmse_m"]["n"] == 1


# -------------------------------------------------------------------- CLI
def test_depth_source_choices_follow_the_pipeline_config():
    from transgrasp.commands.eval.real import DEPTH_SOURCES
    from transgrasp.pipeline import PipelineConfig

    assert list(DEPTH_SOURCES) == list(typing.get_args(typing.get_type_hints(PipelineConfig)["depth"]))
    assert "given" in DEPTH_SOURCES and "raw" in DEPTH_SOURCES


def test_cli_eval_real_on_two_tracebot_frames(real_root, tmp_path):
    out, sheet = tmp_path / "res" / "real.json", tmp_path / "sheet.png"
    rc = main(["eval", "real", "--data", str(real_root / "tracebot_d435"), "--masks", "given",
               "--depth-source", "given", "--limit", "2", "--out", str(out), "--sheet", str(sheet)])
    assert rc == 0
    doc = json.loads(out.read_text())
    assert [f["name"] for f in doc["frames"]] == ["tracebot_d435/001/000001", "tracebot_d435/001/000005"]
    assert doc["settings"]["masks"] == "given" and doc["settings"]["depth_source"] == "given"
    assert doc["config"]["segmentation"] == "given" and doc["config"]["depth"] == "given"
    assert "negarl/Transparent-Object-Pose-Refinement" in doc["source"]["citation"]
    assert doc["totals"]["n_frames"] == 2 and doc["totals"]["masks"]["iou"]["median"] == pytest.approx(1.0)
    for f in doc["frames"]:
        assert f["status"] in ("ok", "refused")
        assert f["depth"]["rmse_m"] == pytest.approx(0.0, abs=1e-6)  # the pipeline saw the true depth
        assert f["truth"][0]["radius_m"] == pytest.approx(0.0227, abs=0.001)
    import cv2

    img = cv2.imread(str(sheet))
    assert img is not None and img.shape[0] > 100 and img.shape[1] > 300


@pytest.mark.parametrize("kind", ["missing", "unknown"])
def test_cli_eval_real_bad_data_exits_2_with_one_line(tmp_path, capsys, kind):
    data = tmp_path / "nope" if kind == "missing" else tmp_path
    rc = main(["eval", "real", "--data", str(data), "--masks", "given", "--depth-source", "raw",
               "--out", str(tmp_path / "x.json")])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert ("not found" if kind == "missing" else "not a known real layout") in err
    assert not (tmp_path / "x.json").exists()


def test_cli_eval_real_records_a_pipeline_failure_and_goes_on(real_root, tmp_path, monkeypatch):
    from transgrasp.core.errors import InputError
    from transgrasp.pipeline import Pipeline

    def fail(self, frame, **kwargs):
        raise InputError("synthetic failure")

    monkeypatch.setattr(Pipeline, "__call__", fail)
    out = tmp_path / "real.json"
    rc = main(["eval", "real", "--data", str(real_root / "tracebot_d435"), "--masks", "given",
               "--depth-source", "raw", "--limit", "1", "--out", str(out)])
    assert rc == 0
    doc = json.loads(out.read_text())
    assert doc["frames"][0]["status"] == "error" and doc["frames"][0]["reasons"] == ["InputError: synthetic failure"]
    assert doc["totals"]["n_error"] == 1 and doc["totals"]["grasps_chosen"] == "0/1"
