import numpy as np
import pytest

from transgrasp.core import FrameMismatchError, Grasp, GraspGroup, InputError, RigidTransform
from transgrasp.core.transform import axis_angle_to_matrix


def _group(rng, n=6):
    R = np.stack([axis_angle_to_matrix(rng.normal(size=3), rng.uniform(0, 3)) for _ in range(n)])
    t = rng.uniform(-0.2, 0.2, size=(n, 3))
    return GraspGroup.from_poses(R, t, widths_m=rng.uniform(0.02, 0.08, n), scores=rng.uniform(0, 1, n), object_ids=3)


def test_npy_round_trip_bit_exact(tmp_path, rng):
    g = _group(rng)
    # graspnetAPI writes float64 (N, 17); ours must read and write the same bytes
    path = tmp_path / "grasps.npy"
    np.save(path, g.array)
    loaded = GraspGroup.from_npy(path)
    out = tmp_path / "out.npy"
    loaded.save_npy(out)
    assert out.read_bytes() == path.read_bytes()
    assert np.array_equal(np.load(out), g.array)


def test_named_accessors_follow_graspnet_layout():
    arr = np.arange(17, dtype=float)
    arr[4:13] = np.eye(3).reshape(-1)
    g = GraspGroup(arr)
    assert g.scores[0] == 0 and g.widths[0] == 1 and g.heights[0] == 2 and g.depths[0] == 3
    np.testing.assert_array_equal(g.translations[0], [13, 14, 15])
    assert g.object_ids[0] == 16
    single = g[0]
    assert isinstance(single, Grasp)
    np.testing.assert_array_equal(single.approach, [1, 0, 0])
    np.testing.assert_array_equal(single.closing_axis, [0, 1, 0])


def test_sort_and_slice(rng):
    g = _group(rng)
    s = g.sort_by_score()
    assert np.all(np.diff(s.scores) <= 0)
    assert len(s[:2]) == 2


def test_nms_keeps_higher_of_close_pair_and_both_of_far_pair():
    R0 = np.eye(3)
    R10 = axis_angle_to_matrix([0, 0, 1], np.deg2rad(10))
    close = GraspGroup.from_poses(
        np.stack([R0, R10]), np.array([[0, 0, 0], [0.01, 0, 0]]), widths_m=0.05, scores=np.array([0.4, 0.9])
    )
    kept = close.nms()
    assert len(kept) == 1 and kept.scores[0] == 0.9
    far = GraspGroup.from_poses(
        np.stack([R0, R10]), np.array([[0, 0, 0], [0.05, 0, 0]]), widths_m=0.05, scores=np.array([0.4, 0.9])
    )
    assert len(far.nms()) == 2
    # same place, 40 degrees apart: both kept (rotation threshold 30 degrees)
    rot = GraspGroup.from_poses(
        np.stack([R0, axis_angle_to_matrix([0, 0, 1], np.deg2rad(40))]),
        np.zeros((2, 3)),
        widths_m=0.05,
        scores=np.array([0.4, 0.9]),
    )
    assert len(rot.nms()) == 2


def test_transform_to_base_frame(rng):
    g = _group(rng, 3)
    T_base_cam = RigidTransform.from_axis_angle([1, 0, 0], np.pi, [0.5, 0, 0.8], "cam", "base")
    gb = g.transformed(T_base_cam)
    assert gb.frame == "base"
    np.testing.assert_allclose(gb.translations, T_base_cam.apply(g.translations))
    np.testing.assert_allclose(gb.rotations[0], T_base_cam.rotation @ g.rotations[0])
    with pytest.raises(FrameMismatchError):
        gb.transformed(T_base_cam)


def test_bad_grasp_input(tmp_path):
    with pytest.raises(InputError, match=r"\(N, 17\)"):
        GraspGroup(np.zeros((2, 16)))
    with pytest.raises(InputError, match="NaN"):
        GraspGroup(np.full((1, 17), np.nan))
    with pytest.raises(InputError, match="not orthonormal"):
        GraspGroup.from_poses(np.ones((1, 3, 3)), np.zeros((1, 3)), widths_m=0.05)
    with pytest.raises(InputError, match="not found"):
        GraspGroup.from_npy(tmp_path / "none.npy")
    np.save(tmp_path / "obj.npy", np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(InputError, match="plain numeric"):
        GraspGroup.from_npy(tmp_path / "obj.npy")
