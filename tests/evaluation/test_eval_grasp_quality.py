"""Grasp-quality metrics by hand, and `transgrasp eval grasp` on a tiny ray-cast dataset."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from transgrasp.cli import main
from transgrasp.core.errors import InputError
from transgrasp.evaluation.grasp_quality import (
    approach_error,
    compare_top1,
    frame_error,
    height_offset,
    ideal_mode,
    paired_p_value,
)

UP = np.array([0.0, -1.0, 0.0])  # camera frame, y down


def test_approach_and_frame_errors_by_hand() -> None:
    axis = UP
    a30 = np.array([0.0, np.sin(np.radians(30)), np.cos(np.radians(30))])  # 30° downward from horizontal
    np.testing.assert_allclose(np.degrees(approach_error(np.array([[0, 0, 1.0], a30]), axis, UP)), [0.0, 30.0])
    assert ideal_mode(axis, UP) == "side" and ideal_mode(np.array([1.0, 0, 0]), UP) == "top"
    # top-down ideal for a lying object: approach straight down (+y in the camera frame) is 0°
    np.testing.assert_allclose(approach_error(np.array([[0, 1.0, 0]]), np.array([1.0, 0, 0]), UP), [0.0], atol=1e-12)
    # frame error: a side grasp rolled 20° about its approach tilts the height axis by 20°
    t = np.radians(20)
    a = np.array([0, 0, 1.0])
    c = np.array([np.cos(t), np.sin(t), 0.0])
    R = np.stack([a, c, np.cross(a, c)], axis=1)[None]
    np.testing.assert_allclose(np.degrees(frame_error(R, axis, UP)), [20.0], atol=1e-9)
    # top-down ideal frame on a lying object: exact ideal -> 0
    a = np.array([0, 1.0, 0])
    c = np.array([0, 0, 1.0])
    R = np.stack([a, c, np.cross(a, c)], axis=1)[None]
    np.testing.assert_allclose(frame_error(R, np.array([1.0, 0, 0]), UP), [0.0], atol=1e-7)
    np.testing.assert_allclose(height_offset(np.array([[0.01, -0.03, 0.5]]), np.array([0, 0, 0.5]), UP), [0.03])


def test_compare_top1_and_paired_tests() -> None:
    rng = np.random.default_rng(0)
    raw = rng.normal(20, 5, 30)
    ref = raw - 15 + rng.normal(0, 1, 30)
    out = compare_top1(raw, raw, ref, ref)
    assert out["raw"]["n"] == 30 and out["refined"]["angle_err_deg"]["mean"] == pytest.approx(ref.mean())
    assert out["raw"]["angle_err_deg"]["std"] == pytest.approx(raw.std())
    assert out["p_angle"] < 1e-4 and out["p_offset"] < 1e-4
    assert paired_p_value(raw, raw) == 1.0
    assert paired_p_value(raw[:1], ref[:1]) is None
    assert paired_p_value(raw, ref, "ttest") < 1e-4
    with pytest.raises(InputError):
        paired_p_value(raw, ref[:5])


def _raycast_cylinder_sample(x0: float, y0: float, radius: float, height: float, size=(160, 120), f=200.0):
    """Depth of an open upright tube on the table z = 0 (world z up), by ray casting."""
    W, H = size
    s, c = np.sin(np.radians(30)), np.cos(np.radians(30))
    R = np.stack([[1.0, 0, 0], [0, -s, -c], [0, c, -s]], axis=1)  # columns: cam x, y (down), z (forward)
    o = np.array([0.0, -0.5, 0.3])
    u, v = np.meshgrid(np.arange(W), np.arange(H))
    d_cam = np.stack([(u - W / 2) / f, (v - H / 2) / f, np.ones_like(u, dtype=float)], -1)
    d = d_cam @ R.T
    t_table = np.where(d[..., 2] < 0, -o[2] / np.minimum(d[..., 2], -1e-9), np.inf)
    ox, oy = o[0] - x0, o[1] - y0
    a = d[..., 0] ** 2 + d[..., 1] ** 2
    b = 2 * (ox * d[..., 0] + oy * d[..., 1])
    cc = ox**2 + oy**2 - radius**2
    disc = b**2 - 4 * a * cc
    t_side = np.where(disc >= 0, (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a), np.inf)
    z_side = o[2] + t_side * d[..., 2]
    t_side = np.where((t_side > 0) & (z_side >= 0) & (z_side <= height), t_side, np.inf)
    # open tube (a beaker without its rim): through the opening the ray meets the inner back wall
    t_far = np.where(disc >= 0, (-b + np.sqrt(np.maximum(disc, 0))) / (2 * a), np.inf)
    z_far = o[2] + t_far * d[..., 2]
    z_near = o[2] + np.where(disc >= 0, (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a), np.inf) * d[..., 2]
    t_top = np.where((z_near > height) & (z_far >= 0) & (z_far <= height), t_far, np.inf)
    t_obj = np.minimum(t_side, t_top)
    depth = np.minimum(t_obj, t_table).astype(np.float32)
    depth[~np.isfinite(depth)] = 0
    ids = (t_obj < t_table).astype(np.uint16)
    T_world_cam = np.eye(4)
    T_world_cam[:3, :3] = R
    T_world_cam[:3, 3] = o
    T_world_obj = np.eye(4)
    T_world_obj[:3, 3] = [x0, y0, 0.0]
    meta = {
        "intrinsics": {"fx": f, "fy": f, "cx": W / 2, "cy": H / 2, "width": W, "height": H},
        "T_world_cam": T_world_cam.tolist(),
        "objects": [{"id": 1, "type": "beaker", "catalogue_name": "tube_test", "transparent": True, "upright": True,
                     "T_world_obj": T_world_obj.tolist(),
                     "dims": {"radius_m": radius, "height_m": height}, "com_obj": [0, 0, height / 2]}],
    }
    return depth, ids, meta


def test_eval_grasp_cli_on_raycast_dataset(tmp_path: Path) -> None:
    from transgrasp.datasets.synthetic import build_coco, write_annotations, write_sample

    root = tmp_path / "data"
    for i, (x0, y0) in enumerate([(0.0, 0.0), (0.04, 0.02), (-0.03, -0.02)]):
        depth, ids, meta = _raycast_cylinder_sample(x0, y0, 0.03, 0.10)
        write_sample(root, f"s{i}", rgb=np.zeros((*depth.shape, 3), np.uint8), depth_raw_m=depth, depth_gt_m=depth,
                     normals_gt=np.full((*depth.shape, 3), np.nan, np.float32), instance_ids=ids, meta=meta)
    write_annotations(root, build_coco(root))
    out = tmp_path / "grasp.json"
    assert main(["eval", "grasp", "--data", str(root), "--out", str(out), "--depth", "gt"]) == 0
    res = json.loads(out.read_text())
    assert res["n_objects"] == 3 and res["raw"]["n"] + res["n_refused"] == 3
    assert set(res) >= {"raw", "refined", "p_angle", "p_offset"}
    assert set(res["raw"]["angle_err_deg"]) == {"mean", "std"}
    # one row per object, with its one-view model: standing on the table where the tube stands
    assert len(res["objects"]) == 3
    for row, (x0, y0) in zip(res["objects"], [(0.0, 0.0), (0.04, 0.02), (-0.03, -0.02)], strict=True):
        assert row["name"] == "tube_test"
        model = row["model"]
        assert model["kind"] == "revolution" and model["pose"] == "standing"
        _, _, meta = _raycast_cylinder_sample(x0, y0, 0.03, 0.10)
        T_world_cam = np.asarray(meta["T_world_cam"])
        foot_world = T_world_cam[:3, :3] @ np.asarray(model["foot_m"]) + T_world_cam[:3, 3]
        assert np.linalg.norm(foot_world - [x0, y0, 0.0]) < 5e-3
    if res["refined"]["n"]:
        assert res["refined"]["angle_err_deg"]["mean"] < res["raw"]["angle_err_deg"]["mean"]
        assert res["refined"]["offset_mm"]["mean"] < 15.0
