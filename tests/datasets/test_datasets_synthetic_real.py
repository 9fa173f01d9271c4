"""Our synthetic format read as benchmark frames (load_real -> RealSample), checked by independent sums."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from transgrasp.cli import main
from transgrasp.core.errors import InputError
from transgrasp.datasets.real import load_real
from transgrasp.datasets.synthetic import build_coco, write_annotations, write_sample
from transgrasp.geometry import backproject
from transgrasp.labware import make_vessel

W, H, F = 160, 120, 200.0
SEED = 777


def _pose(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def _camera() -> np.ndarray:
    """T_world_cam: 0.45 m from the origin, looking down at 45 deg along world +y (OpenCV camera axes)."""
    s = c = np.sqrt(0.5)
    R = np.stack([[1.0, 0, 0], [0, -s, -c], [0, c, -s]], axis=1)  # columns: cam x, y (down), z (forward)
    return _pose(R, np.array([0.0, -0.32, 0.32]))


def _raycast(T_world_cam: np.ndarray, cylinders: list[tuple[np.ndarray, float, float]]) -> tuple[np.ndarray, ...]:
    """Planar depth and ids of closed cylinders (pose T_world_obj, radius, height; axis = obj z from z = 0)
    on the table z = 0; id k + 1 for cylinder k."""
    u, v = np.meshgrid(np.arange(W), np.arange(H))
    d_cam = np.stack([(u - (W - 1) / 2) / F, (v - (H - 1) / 2) / F, np.ones((H, W))], -1)  # z = 1: t = depth
    d_world = d_cam @ T_world_cam[:3, :3].T
    o_world = T_world_cam[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        best = np.where(d_world[..., 2] < 0, -o_world[2] / d_world[..., 2], np.inf)
    ids = np.zeros((H, W), np.uint16)
    for k, (T_wo, r, h) in enumerate(cylinders):
        R, t = T_wo[:3, :3], T_wo[:3, 3]
        o, d = R.T @ (o_world - t), d_world @ R  # rays in the object frame
        hits = []
        a = d[..., 0] ** 2 + d[..., 1] ** 2
        b = 2 * (o[0] * d[..., 0] + o[1] * d[..., 1])
        disc = b**2 - 4 * a * (o[0] ** 2 + o[1] ** 2 - r**2)
        with np.errstate(divide="ignore", invalid="ignore"):
            for sign in (-1, 1):
                ts = (-b + sign * np.sqrt(np.maximum(disc, 0))) / (2 * a)
                z = o[2] + ts * d[..., 2]
                hits.append(np.where((disc >= 0) & (ts > 0) & (z >= 0) & (z <= h), ts, np.inf))
            for zc in (0.0, h):
                tc = (zc - o[2]) / d[..., 2]
                x, y = o[0] + tc * d[..., 0], o[1] + tc * d[..., 1]
                hits.append(np.where((tc > 0) & (x**2 + y**2 <= r**2), tc, np.inf))
        t_obj = np.min(hits, axis=0)
        nearer = t_obj < best
        ids[nearer] = k + 1
        best = np.where(nearer, t_obj, best)
    depth = np.where(np.isfinite(best), best, 0.0).astype(np.float32)
    return depth, ids


def _scene() -> tuple[np.ndarray, list[dict]]:
    """T_world_cam and the meta objects: an upright beaker (id 1), a test tube lying along world x (id 2), an
    opaque distractor (id 3) and a transparent test tube out of sight below the bench (id 4: no pixels)."""
    beaker, tube = make_vessel("beaker_100ml"), make_vessel("test_tube_16x150")
    yaw = np.radians(30)
    Rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    Ry = np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # obj z -> world x: lying along world x
    r_tube = tube.max_outer_radius_m
    objects = [
        {"id": 1, "type": "beaker", "catalogue_name": beaker.name, "transparent": True, "upright": True,
         "dims": dict(beaker.dims), "vessel": beaker.to_dict(), "max_outer_radius_m": beaker.max_outer_radius_m,
         "T_world_obj": _pose(Rz, np.array([0.0, 0.04, 0.0])).tolist()},
        {"id": 2, "type": "test_tube", "catalogue_name": tube.name, "transparent": True, "upright": False,
         "dims": dict(tube.dims), "vessel": tube.to_dict(), "max_outer_radius_m": r_tube,
         "T_world_obj": _pose(Ry, np.array([-0.07, -0.03, r_tube])).tolist()},
        {"id": 3, "type": "distractor", "catalogue_name": "bottle", "transparent": False, "upright": True,
         "dims": {"radius_m": 0.02, "height_m": 0.08},
         "T_world_obj": _pose(np.eye(3), np.array([0.07, -0.02, 0.0])).tolist()},
        {"id": 4, "type": "test_tube", "catalogue_name": tube.name, "transparent": True, "upright": True,
         "dims": dict(tube.dims), "T_world_obj": _pose(np.eye(3), np.array([0.0, 0.0, -0.5])).tolist()},
    ]
    return _camera(), objects


def _cylinders(objects: list[dict]) -> list[tuple[np.ndarray, float, float]]:
    out = []
    for o in objects[:3]:
        d = o["dims"]
        r = d["outer_diameter_m"] / 2 if "outer_diameter_m" in d else d["radius_m"]
        out.append((np.asarray(o["T_world_obj"]), r, d["height_m"]))
    return out


@pytest.fixture(scope="module")
def synth_root(tmp_path_factory) -> Path:
    """A two-sample synthetic dataset written with the package's writer (s0: the scene; s1: without the
    vessel records, so sizes come from ``dims``)."""
    root = tmp_path_factory.mktemp("synth")
    T_world_cam, objects = _scene()
    depth_gt, ids = _raycast(T_world_cam, _cylinders(objects))
    raw = depth_gt.copy()
    raw[ids == 1] = 0.0  # glass: no return (the sensor model's usual hole)
    rng = np.random.default_rng(0)
    for sid, objs in (("s0", objects), ("s1", [{k: v for k, v in o.items() if k != "vessel"} for o in objects])):
        meta = {"intrinsics": {"fx": F, "fy": F, "cx": (W - 1) / 2, "cy": (H - 1) / 2, "width": W, "height": H},
                "T_world_cam": T_world_cam.tolist(), "scenario": "clutter", "seed": SEED, "objects": objs}
        write_sample(root, sid, rgb=rng.integers(0, 256, (H, W, 3), dtype=np.uint8), depth_raw_m=raw,
                     depth_gt_m=depth_gt, normals_gt=np.full((H, W, 3), np.nan, np.float32), instance_ids=ids,
                     meta=meta)
    write_annotations(root, build_coco(root))
    return root


def test_synthetic_layout_is_recognised(synth_root, tmp_path):
    frames = load_real(synth_root)
    assert frames.layout == "synthetic" and frames.names == ["synthetic/s0", "synthetic/s1"]
    assert f"seed {SEED}" in frames.source and frames.source.startswith("TransGrasp synthetic")
    one = load_real(synth_root / "s1")
    assert one.layout == "synthetic" and one.names == ["synthetic/s1"] and one[0].name == "synthetic/s1"
    s = frames[0]
    assert s.name == "synthetic/s0" and f"seed {SEED}" in s.source
    with pytest.raises(InputError, match="Tracebot root"):
        load_real(synth_root, scene="001")
    # merged shards keep their samples one folder deeper
    import shutil

    shutil.copytree(synth_root / "s1", tmp_path / "merged" / "shard_a" / "s1")
    merged = load_real(tmp_path / "merged")
    assert merged.layout == "synthetic" and merged.names == ["synthetic/shard_a/s1"] and len(merged[0]) == 2
    (tmp_path / "empty" / "sub").mkdir(parents=True)
    with pytest.raises(InputError, match="not a known real layout") as exc:
        load_real(tmp_path / "empty")
    assert "TransGrasp synthetic dataset" in str(exc.value)


def test_synthetic_masks_are_the_transparent_instances(synth_root):
    ids = cv2.imread(str(synth_root / "s0" / "instances.png"), cv2.IMREAD_UNCHANGED)
    s = load_real(synth_root)[0]
    assert (ids == 1).sum() > 200 and (ids == 2).sum() > 50 and (ids == 3).sum() > 50  # all three are seen
    # the distractor (3) and the object without pixels (4) are not true objects
    assert s.masks.shape == (2, H, W) and s.masks.dtype == bool
    np.testing.assert_array_equal(s.masks[0], ids == 1)
    np.testing.assert_array_equal(s.masks[1], ids == 2)
    assert s.object_names == ("001_beaker_100ml", "002_test_tube_16x150")
    assert s.meta["opaque_objects"] == [{"id": 3, "category": "distractor", "pixels": int((ids == 3).sum())}]
    # frame = the raw depth (the hole on the glass), truth = depth_gt.png
    raw = cv2.imread(str(synth_root / "s0" / "depth_raw.png"), cv2.IMREAD_UNCHANGED) / 1000.0
    np.testing.assert_allclose(s.frame.depth_m, raw, atol=1e-6)
    assert not (s.frame.depth_m[ids == 1] > 0).any()
    gt = cv2.imread(str(synth_root / "s0" / "depth_gt.png"), cv2.IMREAD_UNCHANGED) / 1000.0
    assert s.depth_gt_m is not None and (s.depth_gt_m[ids == 1] > 0).all()
    np.testing.assert_allclose(s.depth_gt_m, gt, atol=1e-6)


def test_synthetic_truth_by_independent_sums(synth_root):
    T_world_cam, objects = _scene()
    R_wc, t_wc = T_world_cam[:3, :3], T_world_cam[:3, 3]
    s = load_real(synth_root)[0]
    beaker, tube = s.truths
    # upright: the axis is the world's z seen from the camera
    np.testing.assert_allclose(beaker.axis_cam, R_wc.T @ [0.0, 0.0, 1.0], atol=1e-9)
    # T_cam_obj = inv(T_world_cam) @ T_world_obj, with numpy
    T_cam_obj = np.linalg.inv(T_world_cam) @ np.asarray(objects[0]["T_world_obj"])
    np.testing.assert_allclose(beaker.T_cam_obj.matrix, T_cam_obj, atol=1e-12)
    assert (beaker.T_cam_obj.from_frame, beaker.T_cam_obj.to_frame) == ("obj", "cam")
    # the centre: the axis point at mid-height, in the mask when projected
    h = objects[0]["dims"]["height_m"]
    assert beaker.height_m == pytest.approx(h, abs=1e-9)
    np.testing.assert_allclose(beaker.centre_cam, T_cam_obj[:3, :3] @ [0, 0, h / 2] + T_cam_obj[:3, 3], atol=1e-12)
    for truth, mask in zip(s.truths, s.masks):
        x, y, z = truth.centre_cam
        u, v = F * x / z + (W - 1) / 2, F * y / z + (H - 1) / 2
        assert mask[round(v), round(u)], truth.name
    # the bench: the foot of the standing vessel lies on it, the lying tube's axis is level at its radius
    plane = s.support_plane
    assert plane is not None and plane.frame == "cam"
    assert plane.height_of(beaker.centre_cam - beaker.axis_cam * h / 2) == pytest.approx(0.0, abs=1e-9)
    assert plane.height_of(beaker.centre_cam) == pytest.approx(h / 2, abs=1e-9)
    r_tube = objects[1]["max_outer_radius_m"]
    assert abs(float(plane.normal @ tube.axis_cam)) < 1e-9
    assert plane.height_of(tube.centre_cam) == pytest.approx(r_tube, abs=1e-9)
    np.testing.assert_allclose(tube.axis_cam, R_wc.T @ [1.0, 0.0, 0.0], atol=1e-9)  # obj z = world x
    # ... and the table pixels of the true depth lie on it (camera points -> world z = 0)
    ids = cv2.imread(str(synth_root / "s0" / "instances.png"), cv2.IMREAD_UNCHANGED)
    on_table = (s.depth_gt_m > 0) & (ids == 0)
    pts = backproject(s.depth_gt_m, s.frame.intrinsics, mask=on_table)
    assert len(pts) > 1000
    np.testing.assert_allclose(plane.height_of(pts), 0.0, atol=2e-3)  # depth_gt.png keeps whole millimetres
    np.testing.assert_allclose((pts @ R_wc.T + t_wc)[:, 2], 0.0, atol=2e-3)
    # sizes: the vessel's outer profile (s0) or outer_diameter / 2 without a vessel record (s1)
    assert beaker.radius_m == pytest.approx(objects[0]["dims"]["outer_diameter_m"] / 2, rel=0.03)
    prof = beaker.radius_profile_m
    assert prof is not None and prof.shape[1] == 2 and prof[0, 0] == 0.0 and prof[-1, 0] == pytest.approx(h)
    assert prof[:, 1].max() == pytest.approx(objects[0]["max_outer_radius_m"], rel=0.02)
    assert beaker.diameter_at(beaker.centre_cam) == pytest.approx(2 * beaker.radius_m, rel=0.03)
    plain = load_real(synth_root)[1].truths[0]
    assert plain.radius_m == pytest.approx(objects[0]["dims"]["outer_diameter_m"] / 2, abs=1e-12)
    assert plain.radius_profile_m is None and plain.height_m == pytest.approx(h)


def test_cli_eval_real_on_synthetic_frames(synth_root, tmp_path):
    out = tmp_path / "x.json"
    rc = main(["eval", "real", "--data", str(synth_root), "--masks", "given", "--depth-source", "given",
               "--out", str(out)])
    assert rc == 0
    doc = json.loads(out.read_text())
    assert doc["settings"]["layout"] == "synthetic" and doc["source"]["citation"].startswith("TransGrasp synthetic")
    assert [f["name"] for f in doc["frames"]] == ["synthetic/s0", "synthetic/s1"]
    totals = doc["totals"]
    assert totals["n_frames"] == 2 and totals["n_error"] == 0
    masks = totals["masks"]
    assert masks["n_true"] == 4 and masks["n_detected"] == 4 and masks["n_false_positives"] == 0
    assert masks["iou"]["median"] == pytest.approx(1.0)
    assert totals["depth"]["rmse_m"]["max"] == pytest.approx(0.0, abs=1e-6)  # the pipeline saw the true depth
    assert set(totals) >= {"grasp", "fits", "grasps_chosen"}
    for f in doc["frames"]:
        assert f["status"] in ("ok", "refused")
        assert [t["name"] for t in f["truth"]] == ["001_beaker_100ml", "002_test_tube_16x150"]
        assert f["support_plane"]["frame"] == "cam"
        if f.get("grasp"):  # a grasp on the beaker's mask: the stated axis is where the pipeline found it
            assert f["grasp"]["true_object"] == 0 and f["grasp"]["centre_to_axis_m"] < 0.01
