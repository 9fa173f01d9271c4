"""``core.transform``: hand-computed rotations, every rejection and the frame bookkeeping (mutation tests)."""

from __future__ import annotations

import numpy as np
import pytest

from transgrasp.core import FrameMismatchError, InputError, RigidTransform
from transgrasp.core.transform import (
    axis_angle_to_matrix,
    check_rotation,
    matrix_to_axis_angle,
    matrix_to_quat,
    quat_to_matrix,
)

S = np.sqrt(0.5)
RZ90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # +90 deg about z


# ------------------------------------------------------------------ check_rotation
def test_check_rotation_boundaries() -> None:
    R = check_rotation([[1, 0, 0], [0, 1, 0], [0, 0, 1]])
    assert R.dtype == np.float64 and R.shape == (3, 3)
    # |R^T R - I| = 2e + e^2: e = 4.9e-6 passes the 1e-5 tolerance, e = 5.1e-6 fails it
    ok = np.diag([1.0 + 4.9e-6, 1.0, 1.0])
    check_rotation(ok)
    with pytest.raises(InputError, match=r"rotation is not orthonormal \(max \|R\^T R - I\| = 1\.02e-05 > 1e-05\)"):
        check_rotation(np.diag([1.0 + 5.1e-6, 1.0, 1.0]))
    with pytest.raises(InputError, match=r"re-orthonormalise it \(e\.g\. with an SVD\) before use$"):
        check_rotation(np.diag([1.1, 1.0, 1.0]))
    check_rotation(np.diag([1.0 + 5.1e-6, 1.0, 1.0]), tol=2e-5)
    with pytest.raises(InputError, match=r"^R_x has determinant -1 \(a reflection, not a rotation\); flip one axis$"):
        check_rotation(np.diag([1.0, 1.0, -1.0]), name="R_x")
    with pytest.raises(InputError, match=r"^R_x must be a 3x3 matrix, got shape \(2, 2\)$"):
        check_rotation(np.eye(2), name="R_x")
    bad = np.eye(3)
    bad[1, 2] = np.inf
    with pytest.raises(InputError, match=r"^R_x contains NaN or inf$"):
        check_rotation(bad, name="R_x")
    with pytest.raises(InputError, match=r"^rotation contains NaN or inf$"):
        check_rotation(np.full((3, 3), np.nan))


# ------------------------------------------------------------------ quaternions
def test_quat_to_matrix_by_hand() -> None:
    np.testing.assert_allclose(quat_to_matrix([S, 0, 0, S]), RZ90, atol=1e-15)
    np.testing.assert_allclose(quat_to_matrix([2, 0, 0, 2]), RZ90, atol=1e-15)  # normalised first
    np.testing.assert_allclose(quat_to_matrix([0, 1, 0, 0]), np.diag([1.0, -1.0, -1.0]), atol=1e-15)
    # 120 deg about (1, 1, 1)/sqrt(3) cycles the axes x -> y -> z
    np.testing.assert_allclose(quat_to_matrix([0.5, 0.5, 0.5, 0.5]), [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-15)
    # every entry differs for this one: q = (0.5, 0.5, 0.5, -0.5) ... and a general one
    q = np.array([0.9, 0.3, -0.2, 0.25])
    w, x, y, z = q / np.linalg.norm(q)
    expected = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    np.testing.assert_allclose(quat_to_matrix(q), expected, atol=1e-15)
    np.testing.assert_allclose(quat_to_matrix(q) @ quat_to_matrix(q).T, np.eye(3), atol=1e-12)


def test_quat_rejections() -> None:
    with pytest.raises(InputError, match=r"quaternion must have 4 entries \(w, x, y, z\), got shape \(3,\)"):
        quat_to_matrix([1, 0, 0])
    with pytest.raises(InputError, match=r"quaternion \[0\.0, 0\.0, 0\.0, 0\.0\] has zero or non-finite norm"):
        quat_to_matrix([0, 0, 0, 0])
    with pytest.raises(InputError, match="has zero or non-finite norm"):
        quat_to_matrix([np.nan, 0, 0, 1])
    with pytest.raises(InputError, match="has zero or non-finite norm"):
        quat_to_matrix([1e-13, 0, 0, 0])
    np.testing.assert_allclose(quat_to_matrix([2e-12, 0, 0, 0]), np.eye(3))


@pytest.mark.parametrize(
    ("R", "q"),
    [
        (np.eye(3), [1.0, 0.0, 0.0, 0.0]),  # trace branch
        (RZ90, [S, 0.0, 0.0, S]),
        (np.diag([1.0, -1.0, -1.0]), [0.0, 1.0, 0.0, 0.0]),  # R00 largest
        (np.diag([-1.0, 1.0, -1.0]), [0.0, 0.0, 1.0, 0.0]),  # R11 largest
        (np.diag([-1.0, -1.0, 1.0]), [0.0, 0.0, 0.0, 1.0]),  # R22 largest
    ],
)
def test_matrix_to_quat_each_branch(R, q) -> None:
    np.testing.assert_allclose(matrix_to_quat(R), q, atol=1e-15)


@pytest.mark.parametrize("axis", [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 2, 3], [-3, 1, 0.5], [0.2, -0.1, -1.0]])
@pytest.mark.parametrize("angle", [0.3, 2.0, 3.0, np.pi - 1e-3])
def test_matrix_to_quat_round_trips_in_every_branch(axis, angle) -> None:
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    q_true = np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * k])
    q = matrix_to_quat(quat_to_matrix(q_true))
    np.testing.assert_allclose(q, q_true, atol=1e-12)
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-15)


def test_matrix_to_quat_keeps_w_non_negative() -> None:
    # rotation by 350 deg about z == -10 deg: q = (cos 5deg, 0, 0, -sin 5deg)
    R = axis_angle_to_matrix([0, 0, 1], np.radians(350.0))
    q = matrix_to_quat(R)
    np.testing.assert_allclose(q, [np.cos(np.radians(5)), 0, 0, -np.sin(np.radians(5))], atol=1e-12)
    # R00 branch with a negative w candidate: 190 deg about x -> w = cos 95deg < 0, flipped
    R = axis_angle_to_matrix([1, 0, 0], np.radians(190.0))
    q = matrix_to_quat(R)
    assert q[0] >= 0
    np.testing.assert_allclose(q, [np.sin(np.radians(5)), -np.cos(np.radians(5)), 0, 0], atol=1e-12)


# ------------------------------------------------------------------ axis-angle
def test_axis_angle_by_hand() -> None:
    np.testing.assert_allclose(axis_angle_to_matrix([0, 0, 2], np.pi / 2), RZ90, atol=1e-15)
    np.testing.assert_allclose(axis_angle_to_matrix([1, 0, 0], np.pi / 2), [[1, 0, 0], [0, 0, -1], [0, 1, 0]],
                               atol=1e-15)
    np.testing.assert_allclose(axis_angle_to_matrix([0, 1, 0], np.pi / 2), [[0, 0, 1], [0, 1, 0], [-1, 0, 0]],
                               atol=1e-15)
    np.testing.assert_allclose(axis_angle_to_matrix([1, 1, 1], 2 * np.pi / 3), [[0, 0, 1], [1, 0, 0], [0, 1, 0]],
                               atol=1e-15)
    np.testing.assert_allclose(axis_angle_to_matrix([1e-11, 0, 0], 0.5), axis_angle_to_matrix([1, 0, 0], 0.5))
    with pytest.raises(InputError, match=r"^rotation axis must have 3 entries, got shape \(2,\)$"):
        axis_angle_to_matrix([1, 0], 0.1)
    with pytest.raises(InputError, match=r"^rotation axis has zero length$"):
        axis_angle_to_matrix([0, 0, 0], 0.1)
    with pytest.raises(InputError, match=r"^rotation axis has zero length$"):
        axis_angle_to_matrix([1e-13, 0, 0], 0.1)


def test_matrix_to_axis_angle_by_hand() -> None:
    axis, ang = matrix_to_axis_angle(RZ90)
    np.testing.assert_allclose(axis, [0, 0, 1], atol=1e-15)
    assert ang == pytest.approx(np.pi / 2, abs=1e-15)
    axis, ang = matrix_to_axis_angle(axis_angle_to_matrix([0, -1, 0], 0.25))
    np.testing.assert_allclose(axis, [0, -1, 0], atol=1e-14)
    assert ang == pytest.approx(0.25, abs=1e-14)
    axis, ang = matrix_to_axis_angle(np.eye(3))
    assert axis.tolist() == [0.0, 0.0, 1.0] and ang == 0.0 and isinstance(ang, float)
    # a tiny rotation keeps its axis (no arccos of the trace)
    axis, ang = matrix_to_axis_angle(axis_angle_to_matrix([1, 0, 0], 1e-8))
    np.testing.assert_allclose(axis, [1, 0, 0], atol=1e-6)
    assert ang == pytest.approx(1e-8, rel=1e-6)


# ------------------------------------------------------------------ RigidTransform
def test_construction_defaults_and_checks() -> None:
    T = RigidTransform()
    assert (T.from_frame, T.to_frame) == ("unassigned", "world")
    np.testing.assert_array_equal(T.rotation, np.eye(3))
    np.testing.assert_array_equal(T.translation, np.zeros(3))
    assert T.translation.dtype == np.float64 and not T.translation.flags.writeable
    assert not T.rotation.flags.writeable
    t = RigidTransform([[1, 0, 0], [0, 1, 0], [0, 0, 1]], [[1], [2], [3]], "b", "a")  # any shape holding 3 entries
    assert t.translation.tolist() == [1.0, 2.0, 3.0] and t.translation.dtype == np.float64
    assert isinstance(t.rotation, np.ndarray) and t.rotation.dtype == np.float64 and not t.rotation.flags.writeable
    with pytest.raises(InputError, match=r"^translation must have 3 entries \(metres\), got shape \(2,\)$"):
        RigidTransform(np.eye(3), [1.0, 2.0], "b", "a")
    with pytest.raises(InputError, match=r"^translation contains NaN or inf$"):
        RigidTransform(np.eye(3), [1.0, np.nan, 0.0], "b", "a")
    with pytest.raises(InputError, match="rotation of T_a_b has determinant -1"):
        RigidTransform(np.diag([1.0, 1.0, -1.0]), np.zeros(3), "b", "a")
    for frames in (("", "a"), ("b", ""), (None, "a"), ("b", 3)):
        with pytest.raises(InputError, match=r"^from_frame and to_frame must be non-empty strings$"):
            RigidTransform(np.eye(3), np.zeros(3), *frames)  # type: ignore[arg-type]


def test_builders() -> None:
    I = RigidTransform.identity("cam")
    assert (I.from_frame, I.to_frame) == ("cam", "cam")
    np.testing.assert_array_equal(I.matrix, np.eye(4))
    M = np.eye(4)
    M[:3, :3] = RZ90
    M[:3, 3] = [1.0, 2.0, 3.0]
    T = RigidTransform.from_matrix(M, "b", "a")
    assert (T.from_frame, T.to_frame, T.name) == ("b", "a", "T_a_b")
    np.testing.assert_array_equal(T.matrix, M)
    np.testing.assert_array_equal(RigidTransform.from_matrix(M.astype(int), "b", "a").rotation, RZ90)
    Tq = RigidTransform.from_quaternion([S, 0, 0, S], [1, 2, 3], "b", "a")
    np.testing.assert_allclose(Tq.matrix, M, atol=1e-15)
    assert (Tq.from_frame, Tq.to_frame) == ("b", "a") and Tq.translation.dtype == np.float64
    Ta = RigidTransform.from_axis_angle([0, 0, 1], np.pi / 2, [1, 2, 3], "b", "a")
    np.testing.assert_allclose(Ta.matrix, M, atol=1e-15)
    assert (Ta.from_frame, Ta.to_frame) == ("b", "a")
    d = T.to_dict()
    assert d == {"from_frame": "b", "to_frame": "a", "matrix": M.tolist()}
    back = RigidTransform.from_dict(d)
    np.testing.assert_array_equal(back.matrix, M)
    assert (back.from_frame, back.to_frame) == ("b", "a")
    np.testing.assert_allclose(Tq.quaternion, [S, 0, 0, S], atol=1e-15)
    axis, ang = Ta.axis_angle
    np.testing.assert_allclose(axis, [0, 0, 1], atol=1e-15)
    assert ang == pytest.approx(np.pi / 2)


def test_from_matrix_rejections() -> None:
    with pytest.raises(InputError, match=r"^homogeneous transform must be 4x4, got shape \(3, 4\)$"):
        RigidTransform.from_matrix(np.zeros((3, 4)), "b", "a")
    M = np.eye(4)
    M[3, 0] = 2e-9
    with pytest.raises(InputError, match=r"last row of a rigid 4x4 transform must be \[0, 0, 0, 1\], got \[2e-09"):
        RigidTransform.from_matrix(M, "b", "a")
    M[3, 0] = 1e-9  # rounding up to 1e-9 is accepted
    assert RigidTransform.from_matrix(M, "b", "a").name == "T_a_b"
    M = np.eye(4)
    M[3, 3] = 1.0 - 2e-9
    with pytest.raises(InputError, match="last row"):
        RigidTransform.from_matrix(M, "b", "a")


def test_matrix_is_a_fresh_copy() -> None:
    T = RigidTransform(RZ90, [1.0, 2.0, 3.0], "b", "a")
    m = T.matrix
    m[0, 3] = 99.0
    assert T.matrix[0, 3] == 1.0
    assert T.matrix[3].tolist() == [0.0, 0.0, 0.0, 1.0]


def test_inverse_and_compose_by_hand() -> None:
    T_a_b = RigidTransform(RZ90, [1.0, 2.0, 3.0], "b", "a")
    T_b_a = T_a_b.inverse()
    assert (T_b_a.from_frame, T_b_a.to_frame) == ("a", "b")
    np.testing.assert_allclose(T_b_a.rotation, RZ90.T)
    np.testing.assert_allclose(T_b_a.translation, [-2.0, 1.0, -3.0])  # -R^T t
    T_b_c = RigidTransform(np.eye(3), [0.5, 0.0, 0.0], "c", "b")
    T_a_c = T_a_b @ T_b_c
    assert (T_a_c.from_frame, T_a_c.to_frame) == ("c", "a")
    np.testing.assert_allclose(T_a_c.translation, [1.0, 2.5, 3.0])  # R t_bc + t_ab
    np.testing.assert_allclose(T_a_c.rotation, RZ90)
    T_c_d = RigidTransform(RZ90, [0.0, 0.0, 1.0], "d", "c")
    T_b_d = T_b_c @ T_c_d
    np.testing.assert_allclose(T_b_d.rotation, RZ90)
    np.testing.assert_allclose((T_a_b @ T_b_d).rotation, RZ90 @ RZ90, atol=1e-15)
    with pytest.raises(FrameMismatchError,
                       match=r"cannot compose T_a_b @ T_a_b: inner frames differ \('b' vs 'a'\); T_a_b @ T_b_c needs"):
        T_a_b @ T_a_b
    assert T_a_b.__matmul__(3) is NotImplemented  # type: ignore[operator]


def test_apply_by_hand() -> None:
    T = RigidTransform(RZ90, [1.0, 2.0, 3.0], "b", "a")
    np.testing.assert_allclose(T.apply(np.array([1.0, 0.0, 0.0])), [1.0, 3.0, 3.0])
    np.testing.assert_allclose(T.apply([[0, 1, 0], [0, 0, 1]], frame="b"), [[0.0, 2.0, 3.0], [1.0, 2.0, 4.0]])
    np.testing.assert_allclose(T.apply(np.zeros((2, 2, 3)))[1, 1], [1.0, 2.0, 3.0])
    with pytest.raises(FrameMismatchError, match=r"^T_a_b maps points from 'b', got points in 'a'$"):
        T.apply(np.zeros(3), frame="a")
    with pytest.raises(InputError, match=r"^points must have shape \(\.\.\., 3\), got \(2, 2\)$"):
        T.apply(np.zeros((2, 2)))
    np.testing.assert_allclose(T.apply_vectors(np.array([1.0, 0.0, 0.0])), [0.0, 1.0, 0.0])
    np.testing.assert_allclose(T.apply_vectors([[0, 0, 2]]), [[0.0, 0.0, 2.0]])
    with pytest.raises(InputError, match=r"^vectors must have shape \(\.\.\., 3\), got \(4,\)$"):
        T.apply_vectors(np.zeros(4))


def test_repr_names_frames_translation_and_rotation() -> None:
    T = RigidTransform(RZ90, [0.123456, 0.0, 1.0], "b", "a")
    assert repr(T) == "RigidTransform(T_a_b, t=[0.1235 0.     1.    ] m, rot=90.00 deg about [0.0, 0.0, 1.0])"
    # the axis is shown to 3 decimals: (1, 2, 2) / 3
    T2 = RigidTransform.from_axis_angle([1, 2, 2], 0.5, [0, 0, 0], "b", "a")
    assert repr(T2).endswith("rot=28.65 deg about [0.333, 0.667, 0.667])")



def test_norms_of_exactly_1e_12_are_accepted() -> None:
    np.testing.assert_allclose(axis_angle_to_matrix([1e-12, 0, 0], 0.5), axis_angle_to_matrix([1, 0, 0], 0.5))
    np.testing.assert_allclose(quat_to_matrix([1e-12, 0, 0, 0]), np.eye(3))


@pytest.mark.parametrize("main", [0, 1, 2])
@pytest.mark.parametrize("eps", [1e-8, -1e-8, 3e-7])
def test_matrix_to_quat_is_accurate_near_half_turns(main: int, eps: float) -> None:
    # about 180 deg around one axis with a tiny component along another: only the branch of the largest
    # diagonal entry divides by a large number; any other branch loses ~1e-9 of accuracy
    for other in range(3):
        if other == main:
            continue
        v = np.zeros(3)
        v[main] = 1.0
        v[other] = eps
        q = np.concatenate([[2e-3], v])
        q /= np.linalg.norm(q)
        np.testing.assert_allclose(matrix_to_quat(quat_to_matrix(q)), q, atol=1e-13, rtol=0)
        np.testing.assert_allclose(matrix_to_quat(quat_to_matrix(q * [1, 1, 1, 1])), q, atol=1e-13, rtol=0)
