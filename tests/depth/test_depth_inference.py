"""Completer (any frame size, merging, weights round trip, bad input), letterbox, point cloud, classical fills."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import torch
import yaml
from depth_toys import TINY, toy_intrinsics, toy_scene

from transgrasp.checkpoint import save_weights
from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.config import to_dict
from transgrasp.core.errors import CheckpointError, InputError
from transgrasp.depth import (
    ClassicalCompleter,
    Completer,
    DepthConfig,
    DepthModelConfig,
    Letterbox,
    MissingEdgeMapWarning,
    completed_point_cloud,
    fill_region,
)


def _completer(fusion: str = "egag", **completer_kw) -> Completer:
    cfg = DepthConfig(model=DepthModelConfig(**{**TINY.__dict__, "fusion": fusion}))
    for k, v in completer_kw.items():
        setattr(cfg.completer, k, v)
    return Completer.from_config(cfg)


def test_completer_returns_input_resolution_and_keeps_measured_depth_outside_masks():
    s = toy_scene(0, width=120, height=90)  # neither the network size nor its aspect ratio
    edge = np.zeros((90, 120), np.float32)
    res = _completer().complete(s["rgb"], s["depth_raw_m"], edge, s["masks"])
    assert res.depth_m.shape == (90, 120) and res.depth_m.dtype == np.float32
    assert res.used_edge_map
    assert float(res.depth_m.min()) >= 0.0
    raw = s["depth_raw_m"]
    # kept = valid measurement outside the masks dilated by 3 px; everything else is the network's
    assert np.all(res.depth_m[res.kept_measured] == raw[res.kept_measured])
    assert not np.any(res.kept_measured & s["masks"].any(0))
    assert np.all(res.depth_m[~res.kept_measured] == res.depth_network_m[~res.kept_measured])
    assert res.kept_measured.sum() > 0.8 * (raw > 0).sum()
    glass = s["masks"][0]
    cloud = res.point_cloud(s["intrinsics"], glass)  # back-projection of the completed depth is part of inference
    assert 0 < len(cloud) <= glass.sum() and cloud.normals is not None
    K = s["intrinsics"]
    u = np.rint(K.fx * cloud.points[:, 0] / cloud.points[:, 2] + K.cx).astype(int)
    v = np.rint(K.fy * cloud.points[:, 1] / cloud.points[:, 2] + K.cy).astype(int)
    assert glass[v, u].all()
    np.testing.assert_allclose(cloud.points[:, 2], res.depth_m[v, u], rtol=1e-5)


def test_completer_without_masks_returns_the_network_depth_and_says_so():
    s = toy_scene(1)
    res = _completer().complete(s["rgb"], s["depth_raw_m"], np.zeros((48, 64), np.float32))
    assert not res.kept_measured.any()
    assert any("no object masks" in n for n in res.notes)


def test_missing_edge_map_falls_back_to_no_gating_and_warns():
    s = toy_scene(2)
    completer = _completer()
    with pytest.warns(MissingEdgeMapWarning, match="E_mask = 0"):
        res = completer.complete(s["rgb"], s["depth_raw_m"], None, s["masks"])
    assert not res.used_edge_map and any("no edge map" in n for n in res.notes)
    # the fallback is exactly an all-zero edge map
    zero = completer.complete(s["rgb"], s["depth_raw_m"], np.zeros((48, 64), np.float32), s["masks"])
    np.testing.assert_array_equal(res.depth_network_m, zero.depth_network_m)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _completer("add").complete(s["rgb"], s["depth_raw_m"], None, s["masks"])  # the baseline has no gate


def test_weights_round_trip_and_wrong_architecture(tmp_path):
    cfg = DepthConfig(model=DepthModelConfig(**TINY.__dict__))
    torch.manual_seed(5)
    original = Completer.from_config(cfg)
    run = tmp_path / "run"
    run.mkdir()
    save_weights(original.model, run / "model.safetensors")
    (run / "config.yaml").write_text(yaml.safe_dump({**to_dict(cfg), "train": {"epochs": 1}}))
    loaded = Completer.from_pretrained(run)
    s = toy_scene(4)
    edge = np.zeros((48, 64), np.float32)
    np.testing.assert_array_equal(
        loaded(s["rgb"], s["depth_raw_m"], edge, s["masks"]), original(s["rgb"], s["depth_raw_m"], edge, s["masks"])
    )
    other = tmp_path / "other"
    other.mkdir()
    (other / "config.yaml").write_text(yaml.safe_dump(to_dict(DepthConfig(model=DepthModelConfig(
        **{**TINY.__dict__, "decoder_channels": (24, 8, 8)})))))
    (other / "model.safetensors").write_bytes((run / "model.safetensors").read_bytes())
    with pytest.raises(CheckpointError, match="shape mismatch"):
        Completer.from_pretrained(other)
    lonely = tmp_path / "lonely.safetensors"
    lonely.write_bytes((run / "model.safetensors").read_bytes())
    with pytest.raises(CheckpointError, match=r"no config\.yaml"):
        Completer.from_pretrained(lonely)


@pytest.mark.parametrize(
    ("depth", "rgb_shape", "match"),
    [
        (np.full((48, 64), 734.0, np.float32), (48, 64, 3), "millimetres"),
        (np.full((48, 64), 734, np.uint16), (48, 64, 3), "integer dtype"),
        (np.zeros((48, 64), np.float32), (48, 64, 3), "no valid pixel"),
        (np.full((48, 64), 0.7, np.float32), (40, 64, 3), "register"),
        (np.full((48, 64), np.nan, np.float32), (48, 64, 3), "NaN"),
    ],
)
def test_bad_inputs_give_clear_errors(depth, rgb_shape, match):
    completer = _completer()
    with pytest.raises(InputError, match=match):
        completer(np.zeros(rgb_shape, np.uint8), depth)


def test_bad_edge_map_and_masks():
    s = toy_scene(5)
    completer = _completer()
    with pytest.raises(InputError, match=r"\[0, 1\]"):
        completer(s["rgb"], s["depth_raw_m"], np.full((48, 64), 2.0, np.float32))
    with pytest.raises(InputError, match="edge_map is"):
        completer(s["rgb"], s["depth_raw_m"], np.zeros((24, 32), np.float32))
    with pytest.raises(InputError, match="bool"):
        completer(s["rgb"], s["depth_raw_m"], None, s["masks"].astype(np.float32))


def test_convention_letterbox_maps_pixels_and_intrinsics_consistently():
    K = CameraIntrinsics(900.0, 900.0, 639.5, 359.5, 1280, 720)
    lb = Letterbox.fit(1280, 720, 320, 240)
    assert (lb.scale, lb.inner_w, lb.inner_h, lb.pad_x, lb.pad_y) == (0.25, 320, 180, 0, 30)
    Kn = lb.intrinsics(K)
    p = np.array([0.05, -0.02, 0.6])  # a camera-frame point
    u, v = K.fx * p[0] / p[2] + K.cx, K.fy * p[1] / p[2] + K.cy
    un, vn = Kn.fx * p[0] / p[2] + Kn.cx, Kn.fy * p[1] / p[2] + Kn.cy
    assert un == pytest.approx((u + 0.5) * 0.25 - 0.5)
    assert vn == pytest.approx((v + 0.5) * 0.25 - 0.5 + 30)
    img = np.full((720, 1280), 0.5, np.float32)
    net = lb.to_network(img, "nearest")
    assert net[:30].max() == 0 and net[210:].max() == 0 and np.all(net[30:210] == 0.5)  # zero = missing padding
    np.testing.assert_array_equal(lb.to_frame(net, "linear"), img)


@pytest.mark.parametrize(("size", "interp"), [((160, 120), "max"), ((160, 120), "nearest"), ((40, 30), "max")])
def test_letterbox_edge_maps_survive_padding_only_and_upscaling(size, interp):
    edge = np.zeros((size[1], size[0]), np.float32)
    edge[size[1] // 2, :] = 1.0
    lb = Letterbox.fit(*size, 160, 128)
    net = lb.to_network(edge, interp)
    assert net.shape == (128, 160) and net.max() == 1.0
    assert net[: lb.pad_y].max() == 0.0  # padding carries no contour


def test_letterbox_max_keeps_thin_contours_when_downscaling():
    edge = np.zeros((480, 640), np.float32)
    edge[101, :] = 1.0  # one pixel wide: plain nearest sampling at 1/2 can miss an odd row
    lb = Letterbox.fit(640, 480, 320, 240)
    assert lb.to_network(edge, "max").max() == 1.0
    assert lb.to_network(edge, "nearest").max() == 0.0


def test_point_cloud_of_completed_depth_convention():
    K = toy_intrinsics(64, 48)
    depth = np.full((48, 64), 0.5, np.float32)
    cloud = completed_point_cloud(depth, K)
    assert cloud.frame == "cam" and cloud.normals is not None
    assert np.allclose(cloud.points[:, 2], 0.5)
    np.testing.assert_allclose(cloud.normals, np.tile([0.0, 0.0, -1.0], (len(cloud), 1)), atol=1e-5)
    mask = np.zeros((48, 64), bool)
    mask[20:30, 25:40] = True
    knn = completed_point_cloud(depth, K, mask, normals="knn", k=8)
    assert len(knn) == mask.sum()
    np.testing.assert_allclose(np.abs(knn.normals[:, 2]), 1.0, atol=1e-4)
    assert np.all(knn.normals[:, 2] < 0)  # oriented toward the camera


def test_ipbasic_fills_a_hole_in_a_plane_with_the_plane_depth():
    depth = np.full((60, 80), 0.65, np.float32)
    mask = np.zeros((60, 80), bool)
    mask[20:40, 30:55] = True
    raw = depth.copy()
    raw[mask] = 0.9  # see-through return inside the glass
    raw[25:35, 35:50] = 0.0  # and a hole
    out = fill_region(raw, mask, "ipbasic")
    np.testing.assert_allclose(out[mask], 0.65, atol=1e-6)
    np.testing.assert_array_equal(out[~mask], raw[~mask])


def test_inpaint_fills_a_ramp_and_classical_completer_signature():
    _, u = np.mgrid[0:60, 0:80]
    gt = (0.6 + 0.002 * u).astype(np.float32)
    mask = np.zeros((60, 80), bool)
    mask[20:40, 30:55] = True
    raw = gt.copy()
    raw[mask] = 0.0
    rgb = np.zeros((60, 80, 3), np.uint8)
    out = ClassicalCompleter("inpaint")(rgb, raw, None, mask[None])
    assert np.abs(out[mask] - gt[mask]).max() < 0.01
    out_ip = ClassicalCompleter("ipbasic")(rgb, raw, None, mask[None])
    assert np.abs(out_ip[mask] - gt[mask]).mean() < 0.03  # nearest-surface fill: right level, flat slope
    with pytest.raises(InputError, match="millimetres"):
        ClassicalCompleter()(rgb, raw * 1000, None, mask[None])
    with pytest.raises(InputError, match="unknown classical method"):
        ClassicalCompleter("telea")  # type: ignore[arg-type]


def test_evaluate_methods_table_entries():
    from depth_toys import toy_sample

    from transgrasp.evaluation.depth import METRIC_KEYS, evaluate_methods
    from transgrasp.evaluation.depth_metrics import evaluate_depth

    samples = [toy_sample(20), toy_sample(21)]
    gt_of = {id(s.rgb): s.depth_gt_m for s in samples}
    results = evaluate_methods(samples, {"raw": None, "oracle": lambda rgb, d, e, m: gt_of[id(rgb)]})
    direct = evaluate_depth([s.depth_raw_m for s in samples], [s.depth_gt_m for s in samples],
                            [s.transparent_mask & (s.depth_gt_m > 0) for s in samples])
    for key in METRIC_KEYS[:6]:
        assert results["raw"][key] == pytest.approx(direct[key])
    assert results["oracle"]["rmse"] == 0.0 and results["oracle"]["d105"] == 100.0
    assert results["oracle"]["normal_mean_deg"] == pytest.approx(0.0, abs=1e-3)
    assert results["raw"]["mae"] > 0.01 and results["oracle"]["n_images"] == 2
