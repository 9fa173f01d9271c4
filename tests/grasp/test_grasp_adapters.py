"""graspnetAPI arrays round-trip; Contact-GraspNet poses map to the same physical gripper pose."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from transgrasp.core.errors import InputError
from transgrasp.core.grasp import GraspGroup
from transgrasp.grasp import (
    CGN_GRIPPER_DEPTH_M,
    from_contact_graspnet_poses,
    from_graspnet,
    load_contact_graspnet_npz,
    to_contact_graspnet_poses,
)


def _graspnet_rows(n: int = 5, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    rows = np.zeros((n, 17))
    for i in range(n):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        q *= np.sign(np.linalg.det(q))
        rows[i, 4:13] = q.reshape(-1)
    rows[:, 0] = rng.uniform(0.1, 0.9, n)
    rows[:, 1] = rng.uniform(0.02, 0.08, n)
    rows[:, 2] = 0.02
    rows[:, 3] = rng.choice([0.01, 0.02, 0.03, 0.04], n)
    rows[:, 13:16] = rng.normal(0, 0.2, (n, 3))
    rows[:, 16] = rng.integers(0, 88, n)
    return rows


def test_graspnet_arrays_round_trip(tmp_path: Path) -> None:
    rows = _graspnet_rows()
    g = from_graspnet(rows)
    np.testing.assert_array_equal(g.array, rows)
    path = tmp_path / "grasps.npy"
    np.save(path, rows)
    back = from_graspnet(path)
    np.testing.assert_array_equal(back.array, rows)
    back.save_npy(tmp_path / "again.npy")
    np.testing.assert_array_equal(np.load(tmp_path / "again.npy"), rows)


def test_graspnet_scores_above_one_are_normalised() -> None:
    rows = _graspnet_rows()
    rows[:, 0] = [0.5, 1.8, 0.9, -0.1, 1.2]
    g = from_graspnet(rows)
    np.testing.assert_allclose(g.scores, [0.5 / 1.8, 1.0, 0.9 / 1.8, 0.0, 1.2 / 1.8])
    np.testing.assert_array_equal(g.array[:, 1:], rows[:, 1:])
    with pytest.raises(InputError, match="17"):
        from_graspnet(np.zeros((3, 16)))


def test_contact_graspnet_pose_is_the_same_physical_gripper_pose() -> None:
    # Hand-built: a top-down grasp in the camera frame. Our grasp: approach +z (away from the camera),
    # closing along x, centre between the pads at c. Contact-GraspNet describes the same gripper with
    # z = approach, x = closing, y = z × x = +y, origin at the gripper base 0.1034 m behind the centre.
    c = np.array([0.1, 0.2, 0.5])
    T_cgn = np.eye(4)
    T_cgn[:3, 0] = [1.0, 0.0, 0.0]
    T_cgn[:3, 1] = [0.0, 1.0, 0.0]
    T_cgn[:3, 2] = [0.0, 0.0, 1.0]
    T_cgn[:3, 3] = c - CGN_GRIPPER_DEPTH_M * np.array([0.0, 0.0, 1.0])
    g = from_contact_graspnet_poses(T_cgn[None], scores=np.array([0.7]), widths_m=np.array([0.05]))
    np.testing.assert_allclose(g.translations[0], c, atol=1e-12)
    np.testing.assert_allclose(g.approaches[0], [0, 0, 1])
    np.testing.assert_allclose(g.closing_axes[0], [1, 0, 0])
    np.testing.assert_allclose(g.rotations[0][:, 2], [0, 1, 0])  # height axis = approach × closing
    assert g.widths[0] == pytest.approx(0.05) and g.scores[0] == pytest.approx(0.7)
    # a second, rotated example round-trips through the inverse
    a = np.array([0.0, np.sin(0.4), np.cos(0.4)])
    x = np.array([1.0, 0.0, 0.0])
    T2 = np.eye(4)
    T2[:3, :3] = np.stack([x, np.cross(a, x), a], axis=1)
    T2[:3, 3] = [0.0, -0.1, 0.4]
    g2 = from_contact_graspnet_poses(np.stack([T_cgn, T2]))
    np.testing.assert_allclose(to_contact_graspnet_poses(g2), np.stack([T_cgn, T2]), atol=1e-12)
    np.testing.assert_allclose(g2.translations[1], T2[:3, 3] + CGN_GRIPPER_DEPTH_M * a, atol=1e-12)


def test_contact_graspnet_npz_plain_and_pickled(tmp_path: Path) -> None:
    T = np.tile(np.eye(4), (3, 1, 1))
    T[:, :3, 3] = [[0, 0, 0.3], [0.05, 0, 0.3], [0.1, 0, 0.3]]
    plain = tmp_path / "plain.npz"
    np.savez(plain, pred_grasps_cam=T, scores=np.array([0.2, 0.9, 0.4]), gripper_openings=np.array([0.03, 0.04, 0.05]))
    g = load_contact_graspnet_npz(plain)
    assert len(g) == 3 and isinstance(g, GraspGroup)
    np.testing.assert_allclose(g.widths, [0.03, 0.04, 0.05])
    pickled = tmp_path / "predictions_0.npz"
    np.savez(pickled, pred_grasps_cam={1: T[:2], 4: T[2:]}, scores={1: np.array([0.5, 0.6]), 4: np.array([0.9])},
             contact_pts={1: np.zeros((2, 3)), 4: np.zeros((1, 3))})
    with pytest.raises(InputError, match="allow_pickle"):
        load_contact_graspnet_npz(pickled)
    g2 = load_contact_graspnet_npz(pickled, allow_pickle=True)
    np.testing.assert_array_equal(np.sort(g2.object_ids), [1, 1, 4])
    only4 = load_contact_graspnet_npz(pickled, allow_pickle=True, segment=4, default_width_m=0.06)
    assert len(only4) == 1 and only4.widths[0] == pytest.approx(0.06)
    with pytest.raises(InputError, match="pred_grasps_cam"):
        np.savez(tmp_path / "other.npz", foo=np.zeros(3))
        load_contact_graspnet_npz(tmp_path / "other.npz")
    with pytest.raises(InputError, match="4, 4"):
        from_contact_graspnet_poses(np.zeros((2, 3, 3)))
