"""`transgrasp grasp` on dataset-layout folders (ClearGrasp real, GraspNet-1Billion)."""

import json

import numpy as np
import pytest
import yaml
from pipeline_scene import cylinder_frame
from scipy.io import savemat

from transgrasp.cli import main
from transgrasp.core import io as tio
from transgrasp.geometry import project


@pytest.fixture(scope="module")
def scene():
    return cylinder_frame(size=(320, 240))


def _ids_png(path, mask):
    tio.cv2().imwrite(str(path), mask.astype(np.uint16))


def _check_outputs(out, mask, intrinsics):
    doc = json.loads((out / "result.json").read_text())
    assert doc["status"] == "ok", doc["reasons"]
    assert set(doc) >= {"status", "reasons", "chosen", "grasps", "objects", "timings_s", "depth_scale"}
    assert {"segmentation", "depth", "geometry", "candidates", "refine", "total"} <= set(doc["timings_s"])
    grasps = np.load(out / "grasps.npy")
    assert grasps.ndim == 2 and grasps.shape[1] == 17 and len(grasps) >= 1
    # graspnetAPI layout, best first: the first row is the chosen grasp
    np.testing.assert_allclose(grasps[0, 13:16], np.asarray(doc["chosen"]["T_cam_grasp"])[:3, 3])
    # every reported grasp centre projects onto the object's mask
    centres = np.array([np.asarray(g["T_cam_grasp"])[:3, 3] for g in doc["grasps"]])
    uv = np.round(project(centres, intrinsics)).astype(int)
    assert mask[uv[:, 1], uv[:, 0]].all()
    ids = tio.cv2().imread(str(out / "instances.png"), -1)
    assert ids.dtype == np.uint16 and set(np.unique(ids)) == {0, 1}
    depth = tio.read_depth_png(out / "depth_completed.png", depth_scale=doc["depth_scale"])
    assert depth.shape == mask.shape
    assert (out / "report.png").stat().st_size > 10_000 and (out / "report.html").is_file()
    return doc


def test_cleargrasp_real_layout(tmp_path, scene):
    frame, inst, depth = scene
    d = tmp_path / "cleargrasp"
    d.mkdir()
    raw = depth.copy()
    raw[inst.masks[0] & (np.arange(depth.shape[0])[:, None] % 3 == 0)] = 0  # stripes of missing glass depth
    tio.write_rgb(d / "000000000-transparent-rgb-img.jpg", frame.rgb)
    tio.write_depth_exr(d / "000000000-transparent-depth-img.exr", raw)
    K = frame.intrinsics
    (d / "camera_intrinsics.yaml").write_text(yaml.safe_dump({"fx": K.fx, "fy": K.fy, "cx": K.cx, "cy": K.cy}))
    _ids_png(d / "000000000-mask.png", inst.masks[0])
    out = tmp_path / "out"
    code = main(
        [
            "grasp",
            "--rgb",
            str(d / "000000000-transparent-rgb-img.jpg"),
            "--depth",
            str(d / "000000000-transparent-depth-img.exr"),
            "--intrinsics",
            str(d / "camera_intrinsics.yaml"),
            "--masks",
            str(d / "000000000-mask.png"),
            "--depth-source",
            "raw",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    _check_outputs(out, inst.masks[0], K)


def test_graspnet_layout_with_base_pose(tmp_path, scene):
    frame, inst, depth = scene
    d = tmp_path / "graspnet"
    d.mkdir()
    tio.write_rgb(d / "color.png", frame.rgb)
    # depth in units of 1/4000 m with factor_depth 4000: the scale must come from meta.mat
    tio.cv2().imwrite(str(d / "depth.png"), np.round(depth * 4000).astype(np.uint16))
    savemat(d / "meta.mat", {"intrinsic_matrix": frame.intrinsics.K, "factor_depth": np.array([[4000.0]])})
    np.savetxt(d / "T_base_cam.txt", frame.T_base_cam.matrix)
    _ids_png(d / "label.png", inst.masks[0])
    out = tmp_path / "out"
    code = main(
        [
            "grasp",
            "--rgb",
            str(d / "color.png"),
            "--depth",
            str(d / "depth.png"),
            "--intrinsics",
            str(d / "meta.mat"),
            "--masks",
            str(d / "label.png"),
            "--depth-source",
            "raw",
            "--T-base-cam",
            str(d / "T_base_cam.txt"),
            "--out",
            str(out),
        ]
    )
    assert code == 0
    K = frame.intrinsics
    doc = _check_outputs(out, inst.masks[0], K)
    assert doc["plan"]["segments"][0]["name"] == "pre_grasp"
    assert any("factor_depth" in n for n in doc["notes"])
    # the objects' geometry is in metres: a 30 mm cylinder, not 120 mm (which a 1000 scale would give)
    assert doc["objects"][0]["radius_m"] == pytest.approx(0.03, abs=0.004)


def test_all_missing_depth_is_a_refusal_not_an_error(tmp_path, scene):
    frame, inst, _ = scene
    tio.write_rgb(tmp_path / "rgb.png", frame.rgb)
    tio.cv2().imwrite(str(tmp_path / "depth.png"), np.zeros(frame.shape, np.uint16))
    K = frame.intrinsics
    (tmp_path / "k.json").write_text(
        json.dumps({"fx": K.fx, "fy": K.fy, "cx": K.cx, "cy": K.cy, "width": K.width, "height": K.height})
    )
    _ids_png(tmp_path / "ids.png", inst.masks[0])
    out = tmp_path / "out"
    code = main(
        [
            "grasp",
            "--rgb",
            str(tmp_path / "rgb.png"),
            "--depth",
            str(tmp_path / "depth.png"),
            "--intrinsics",
            str(tmp_path / "k.json"),
            "--masks",
            str(tmp_path / "ids.png"),
            "--depth-source",
            "raw",
            "--out",
            str(out),
            "--no-report",
        ]
    )
    assert code == 0
    doc = json.loads((out / "result.json").read_text())
    assert doc["status"] == "refused" and any("no valid pixel" in r for r in doc["reasons"])


def test_the_resolved_config_is_saved_beside_the_result(tmp_path, scene):
    from transgrasp.core.config import load_yaml
    from transgrasp.pipeline import PipelineConfig

    frame, inst, depth = scene
    tio.write_rgb(tmp_path / "rgb.png", frame.rgb)
    tio.cv2().imwrite(str(tmp_path / "depth.png"), np.round(depth * 1000).astype(np.uint16))
    K = frame.intrinsics
    (tmp_path / "k.json").write_text(
        json.dumps({"fx": K.fx, "fy": K.fy, "cx": K.cx, "cy": K.cy, "width": K.width, "height": K.height})
    )
    _ids_png(tmp_path / "ids.png", inst.masks[0])
    inputs = ["--rgb", str(tmp_path / "rgb.png"), "--depth", str(tmp_path / "depth.png"),
              "--intrinsics", str(tmp_path / "k.json"), "--masks", str(tmp_path / "ids.png"), "--depth-source", "raw",
              "--no-report"]
    out = tmp_path / "out"
    assert main(["grasp", *inputs, "--set", "refine.gates.max_tilt_deg=20", "--out", str(out)]) == 0
    saved = load_yaml(PipelineConfig, out / "config.yaml")
    assert saved.segmentation == "given" and saved.depth == "raw" and saved.refine.gates.max_tilt_deg == 20
    assert (out / "result.json").is_file()
    # fed back as --config, the same flags resolve to the same config
    again = tmp_path / "again"
    assert main(["grasp", *inputs, "--config", str(out / "config.yaml"), "--out", str(again)]) == 0
    assert load_yaml(PipelineConfig, again / "config.yaml") == saved


def test_malformed_input_is_a_clear_error(tmp_path, capsys):
    (tmp_path / "rgb.png").write_bytes(b"garbage")
    code = main(
        [
            "grasp",
            "--rgb",
            str(tmp_path / "rgb.png"),
            "--depth",
            str(tmp_path / "d.png"),
            "--intrinsics",
            str(tmp_path / "k.json"),
            "--out",
            str(tmp_path / "out"),
        ]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert "cannot decode" in err and "Traceback" not in err
    assert not (tmp_path / "out" / "result.json").exists()
