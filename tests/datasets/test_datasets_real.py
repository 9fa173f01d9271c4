"""Real-frame readers on the shared captures: Tracebot truth (poses, rendered depth, axis, bench), load_real."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform
from transgrasp.datasets.real import load_real
from transgrasp.datasets.real_sample import ObjectTruth, RealSample
from transgrasp.datasets.tracebot import (
    TracebotDataset,
    parse_associations,
    read_handeye,
    render_depth,
    revolution_axis,
)


@pytest.fixture(scope="module")
def real_root() -> Path:
    """``shared/real`` beside the repository (CI keeps a copy of shared/ beside the clone)."""
    root = (Path(__file__).resolve().parents[2] / ".." / "shared" / "real").resolve()
    if not (root / "tracebot_d435" / "scenes").is_dir():
        pytest.fail(f"the shared real frames are missing: expected {root}/tracebot_d435 (shared/ beside the repo)")
    return root


@pytest.fixture(scope="module")
def tracebot(real_root: Path) -> TracebotDataset:
    return TracebotDataset(real_root / "tracebot_d435")


@pytest.fixture(scope="module")
def sample0(tracebot: TracebotDataset) -> RealSample:
    return tracebot[0]


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


# ------------------------------------------------------------------ files
def test_associations_without_separator(tmp_path):
    p = tmp_path / "associations.txt"
    p.write_text("1 depth/000001.png1 rgb/000001.png\n5 depth/000005.png 5 rgb/000005.png\n")
    assert parse_associations(p) == [(1, "rgb/000001.png", "depth/000001.png"), (5, "rgb/000005.png",
                                                                                 "depth/000005.png")]
    p.write_text("1 depth/000001.png2 rgb/000002.png\n")
    with pytest.raises(InputError, match="expected"):
        parse_associations(p)


def test_convention_T_cam_obj_hand_computed(tmp_path):
    # camera at world (1, 2, 3) turned 90 deg about world z (scalar-last quaternion), object at world (2, 2, 3):
    # the object is 1 m along world x = along camera -y, so T_cam_obj.t = (0, -1, 0) and R = Rz(-90 deg)
    s = np.sqrt(0.5)
    p = tmp_path / "groundtruth_handeye.txt"
    p.write_text(f"7 1 2 3 0 0 {s} {s}\n")
    T_world_cam = read_handeye(p)[7]
    assert (T_world_cam.from_frame, T_world_cam.to_frame) == ("cam", "world")
    np.testing.assert_allclose(T_world_cam.rotation, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    T_world_obj = RigidTransform(np.eye(3), [2, 2, 3], from_frame="obj", to_frame="world")
    T_cam_obj = T_world_cam.inverse() @ T_world_obj
    np.testing.assert_allclose(T_cam_obj.translation, [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(T_cam_obj.rotation, [[0, 1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-12)


def test_poses_compose_the_files(tracebot, real_root):
    # frame 5 of scene 001: T_cam_obj = inv(T_world_cam) @ T_world_obj, from the raw numbers by hand
    import yaml

    root = real_root / "tracebot_d435"
    line = next(ln for ln in (root / "groundtruth_handeye.txt").read_text().splitlines() if ln.split()[0] == "5")
    t, (x, y, z, w) = np.array(line.split()[1:4], float), np.array(line.split()[4:], float)
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    T_wc = np.eye(4)
    T_wc[:3, :3], T_wc[:3, 3] = R, t
    T_wo = np.array(yaml.safe_load((root / "scenes/001/poses.yaml").read_text())[0]["pose"], float).reshape(4, 4)
    index = tracebot.ids.index("tracebot_d435/001/000005")
    _, [(oid, k, T_cam_obj)] = tracebot.poses(index)
    assert (oid, k, T_cam_obj.from_frame, T_cam_obj.to_frame) == ("container", 0, "obj", "cam")
    np.testing.assert_allclose(T_cam_obj.matrix, np.linalg.inv(T_wc) @ T_wo, atol=1e-6)


# -------------------------------------------------------------- rendering
def test_convention_render_planar_depth_of_a_tilted_plane():
    # the plane z = 0.5 + 0.2 x seen by a pinhole: planar depth at column u is 0.5 / (1 - 0.2 (u - cx) / fx)
    K = CameraIntrinsics(fx=100.0, fy=100.0, cx=20.0, cy=15.0, width=41, height=31)
    xs = np.array([-0.08, 0.08])
    corners = np.array([[x, y, 0.5 + 0.2 * x] for x in xs for y in (-0.06, 0.06)])
    depth, ids = render_depth([(corners, np.array([[0, 1, 3], [0, 3, 2]]))], K)
    u = np.arange(41)
    expect = 0.5 / (1 - 0.2 * (u - K.cx) / K.fx)
    inside = ids[15] == 0
    np.testing.assert_allclose(depth[15, inside], expect[inside], rtol=1e-6)  # float32 output
    # silhouette edges: the square spans x in [-0.08, 0.08] at its depth
    x_of_u = (u - K.cx) * expect / K.fx
    np.testing.assert_array_equal(inside, (x_of_u >= -0.08 - 1e-12) & (x_of_u <= 0.08 + 1e-12))


def test_render_nearest_surface_wins_and_half_pixel_shift():
    K = CameraIntrinsics(fx=100.0, fy=100.0, cx=10.0, cy=10.0, width=21, height=21)
    f = np.array([[0, 1, 2], [0, 2, 3]])
    near = (np.array([[-0.02, -0.02, 0.4], [0.02, -0.02, 0.4], [0.02, 0.02, 0.4], [-0.02, 0.02, 0.4]]), f)
    far = (np.array([[-0.1, -0.1, 1.0], [0.1, -0.1, 1.0], [0.1, 0.1, 1.0], [-0.1, 0.1, 1.0]]), f)
    depth, ids = render_depth([far, near], K)
    assert ids[10, 10] == 1 and depth[10, 10] == pytest.approx(0.4)
    assert ids[10, 4] == 0 and depth[10, 4] == pytest.approx(1.0)
    assert ids[10, 0] == 0 and ids[10, 20] == 0  # the far square spans u in [0, 20] exactly
    _, ids_near = render_depth([near], K)
    assert ids_near[0, 0] == -1
    # near square: u in [10 - 5, 10 + 5] px; with OpenGL centres (+0.5) pixel 4 samples u = 4.5 (out), 15 u = 15.5 (out)
    _, ids_gl = render_depth([near], K, pixel_centre=0.5)
    assert (ids[10, 5], ids[10, 15]) == (1, 1)
    assert (ids_gl[10, 4], ids_gl[10, 5], ids_gl[10, 14], ids_gl[10, 15]) == (-1, 0, 0, -1)


def test_render_matches_trimesh_ray_casting(tracebot):
    _, [(oid, _, T_cam_obj)] = tracebot.poses(0)
    mesh = tracebot.mesh(oid)
    verts = T_cam_obj.apply(mesh.vertices)
    K = tracebot.intrinsics
    depth, ids = render_depth([(verts, mesh.faces)], K)
    rows, cols = np.nonzero(ids >= 0)
    rng = np.random.default_rng(0)
    v = rng.integers(rows.min() - 5, rows.max() + 6, 200)
    u = rng.integers(cols.min() - 5, cols.max() + 6, 200)
    dirs = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones(len(u))], axis=1)
    caster = trimesh.ray.ray_triangle.RayMeshIntersector(trimesh.Trimesh(verts, mesh.faces, process=False))
    locs, ray, _ = caster.intersects_location(np.zeros_like(dirs), dirs, multiple_hits=True)
    z_ray = np.zeros(len(u))
    for r in range(len(u)):
        z = locs[ray == r, 2]
        z_ray[r] = z.min() if len(z) else 0.0
    hit = z_ray > 0
    agree = hit == (depth[v, u] > 0)
    assert agree.mean() >= 0.98  # disagreements only on silhouette edges (ties on a pixel centre)
    both = hit & (depth[v, u] > 0)
    assert both.sum() > 50
    np.testing.assert_allclose(depth[v, u][both], z_ray[both], atol=1e-5)


@pytest.mark.parametrize("name", ["tracebot_d435/001/000001", "tracebot_d435/001/000101"])
def test_render_silhouette_matches_the_given_masks(tracebot, name):
    i = tracebot.ids.index(name)
    sample = tracebot[i]
    _, ids_gl = tracebot.render(i, pixel_centre=0.5)  # the masks were rendered with OpenGL pixel centres
    _, ids_ours = tracebot.render(i, pixel_centre=0.0)
    assert _iou(ids_gl == 0, sample.masks[0]) >= 0.999
    assert _iou(ids_ours == 0, sample.masks[0]) < _iou(ids_gl == 0, sample.masks[0])


# ------------------------------------------------------------------ truth
def test_revolution_axis_of_parametric_solids():
    R = RigidTransform.from_axis_angle([1, 2, 3], 0.7, [0, 0, 0], "a", "b").rotation
    tall = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=64)
    rev = revolution_axis(tall.vertices @ R.T, tall.faces)
    assert rev is not None and rev.axis_index == 2
    assert abs(rev.axis @ R[:, 2]) == pytest.approx(1.0, abs=1e-6)
    assert rev.height_m == pytest.approx(0.1, abs=1e-6)
    assert rev.radius_m == pytest.approx(0.03, rel=3e-3)  # a 64-gon's facets lie up to 0.12% inside the circle
    np.testing.assert_allclose(rev.centre, 0, atol=1e-5)
    flat = trimesh.creation.cylinder(radius=0.05, height=0.01, sections=64)
    rev_flat = revolution_axis(flat.vertices, flat.faces)
    assert rev_flat is not None and rev_flat.axis_index == 0 and abs(rev_flat.axis[2]) == pytest.approx(1, abs=1e-6)
    box = trimesh.creation.box((0.03, 0.05, 0.1))
    assert revolution_axis(box.vertices, box.faces) is None


def test_container_truth(tracebot, sample0):
    rev = tracebot.mesh("container").revolution
    assert rev is not None and rev.axis_index == 2
    assert abs(rev.axis[2]) > 0.999  # the scanned mesh's axis is about 1.4 deg off its z
    assert rev.height_m == pytest.approx(0.120, abs=0.002)
    assert rev.radius_m == pytest.approx(0.0227, abs=0.001)
    truth = sample0.truths[0]
    assert isinstance(truth, ObjectTruth) and truth.name == "003_container"
    assert np.linalg.norm(truth.axis_cam) == pytest.approx(1.0)
    plane = sample0.support_plane
    assert plane is not None and plane.frame == "cam"
    assert truth.axis_cam @ plane.normal > 0.999  # stands upright, pointing up away from the bench
    # the bottom touches the bench: the centre is half the height above it
    assert plane.height_of(truth.centre_cam) == pytest.approx(truth.height_m / 2, abs=0.001)
    assert plane.offset_m > 0  # the camera is above the bench
    # the true profile gives a diameter near the middle between the median and the widest wall
    assert 0.043 < truth.diameter_at(truth.centre_cam) < 0.048


def test_bench_plane_agrees_with_the_raw_depth_around_the_object(sample0):
    from scipy.ndimage import binary_dilation

    from transgrasp.geometry import backproject

    m = sample0.masks[0]
    ring = binary_dilation(m, iterations=40) & ~binary_dilation(m, iterations=10)
    pts = backproject(sample0.frame.depth_m, sample0.frame.intrinsics, mask=ring & (sample0.frame.depth_m > 0))
    assert abs(float(np.median(sample0.support_plane.height_of(pts)))) < 0.004


def test_tracebot_sample(tracebot, sample0):
    assert len(tracebot) == 26 and tracebot.ids[0] == "tracebot_d435/001/000001"
    H, W = sample0.frame.shape
    assert (H, W) == (720, 1280)
    assert sample0.object_names == ("003_container",)
    assert sample0.masks.shape == (1, H, W) and sample0.masks.dtype == bool
    valid = sample0.frame.depth_m[sample0.frame.depth_m > 0]
    assert 0.2 < float(np.median(valid)) < 2.0  # metres, converted from uint16 mm
    gt = sample0.depth_gt_m
    assert gt is not None and gt.dtype == np.float32 and gt.shape == (H, W)
    assert (gt[~sample0.masks[0]] > 0).mean() < 0.01  # defined inside the silhouettes only
    assert (gt[sample0.masks[0]] > 0).mean() > 0.98  # (the masks sit half a pixel off our pixel centres)
    z = gt[gt > 0]
    assert 0.45 < z.min() < z.max() < 0.7
    assert sample0.T_cam_obj[0] is not None and sample0.T_cam_obj[0].name == "T_cam_obj"
    assert "negarl/Transparent-Object-Pose-Refinement" in sample0.source


# -------------------------------------------------------------- load_real
def test_load_real_layouts(real_root, tmp_path):
    root = real_root / "tracebot_d435"
    frames = load_real(root)
    assert frames.layout == "tracebot" and len(frames) == 26
    assert len(load_real(root, scene="001")) == 26
    scene = load_real(root / "scenes" / "001")
    assert scene.names == frames.names
    assert scene.subset([1]).names == ["tracebot_d435/001/000005"]

    cg = load_real(real_root / "cleargrasp_d415_glass")
    assert cg.layout == "cleargrasp-real" and len(cg) == 1
    s = cg[0]
    assert len(s) >= 1 and s.depth_gt_m is not None
    assert not (s.depth_gt_m[~s.masks.any(axis=0)] > 0).any()  # the opaque depth inside the mask only
    assert (s.depth_gt_m[s.masks.any(axis=0)] > 0).mean() > 0.9
    assert all(t.axis_cam is None and t.T_cam_obj is None for t in s.truths)

    kin = load_real(real_root / "kinect_glasses")
    assert kin.layout == "plain" and len(kin) == 1
    k = kin[0]
    assert k.frame.shape == (480, 640) and len(k) == 0 and k.depth_gt_m is None
    assert 0.3 < float(np.median(k.frame.depth_m[k.frame.depth_m > 0])) < 3.0

    with pytest.raises(InputError, match="not a known real layout") as exc:
        load_real(tmp_path)
    assert "\n" not in str(exc.value)
    with pytest.raises(InputError, match="not found"):
        load_real(tmp_path / "missing")
    with pytest.raises(InputError, match="Tracebot root"):
        load_real(real_root / "kinect_glasses", scene="001")
