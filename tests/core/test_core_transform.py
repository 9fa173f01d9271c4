import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from transgrasp.core import FrameMismatchError, InputError, RigidTransform
from transgrasp.core.transform import axis_angle_to_matrix, matrix_to_quat, quat_to_matrix


def test_convention_T_a_b_maps_b_to_a():
    # frame b is frame a shifted by +1 m in x: the origin of b is (1, 0, 0) in a
    T_a_b = RigidTransform(np.eye(3), [1.0, 0.0, 0.0], from_frame="b", to_frame="a")
    assert T_a_b.apply(np.zeros(3)).tolist() == [1.0, 0.0, 0.0]
    assert T_a_b.name == "T_a_b"


def test_compose_checks_frames():
    T_a_b = RigidTransform.from_axis_angle([0, 0, 1], np.pi / 2, [1, 0, 0], "b", "a")
    T_b_c = RigidTransform(np.eye(3), [0, 1, 0], "c", "b")
    T_a_c = T_a_b @ T_b_c
    assert (T_a_c.from_frame, T_a_c.to_frame) == ("c", "a")
    # c origin is (0,1,0) in b; b is rotated 90 deg about z and shifted: (0,1,0)->(-1,0,0)+(1,0,0)
    np.testing.assert_allclose(T_a_c.apply([0.0, 0.0, 0.0]), [0.0, 0.0, 0.0], atol=1e-12)
    T_c_d = RigidTransform(np.eye(3), [0, 0, 0], "d", "c")
    with pytest.raises(FrameMismatchError, match="inner frames differ"):
        T_a_b @ T_c_d


def test_inverse_and_matrix_round_trip(rng):
    R = axis_angle_to_matrix(rng.normal(size=3), 1.1)
    T = RigidTransform(R, rng.normal(size=3), "obj", "cam")
    ident = T @ T.inverse()
    np.testing.assert_allclose(ident.matrix, np.eye(4), atol=1e-12)
    T2 = RigidTransform.from_matrix(T.matrix, "obj", "cam")
    np.testing.assert_allclose(T2.matrix, T.matrix)
    p = rng.normal(size=(5, 3))
    np.testing.assert_allclose(T.inverse().apply(T.apply(p)), p, atol=1e-12)


def test_quaternion_hand_values():
    # 90 degrees about z: w = cos 45, z = sin 45
    q = np.array([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])
    R = quat_to_matrix(q)
    np.testing.assert_allclose(R @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(matrix_to_quat(R), q, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda v: np.linalg.norm(v) > 0.1))
def test_quaternion_round_trip(q):
    q = np.asarray(q) / np.linalg.norm(q)
    back = matrix_to_quat(quat_to_matrix(q))
    # q and -q are the same rotation
    assert min(np.abs(back - q).max(), np.abs(back + q).max()) < 1e-9


def test_axis_angle_round_trip():
    T = RigidTransform.from_axis_angle([1, 1, 0], 0.7, [0, 0, 0], "a", "b")
    axis, angle = T.axis_angle
    assert angle == pytest.approx(0.7)
    np.testing.assert_allclose(axis, np.array([1, 1, 0]) / np.sqrt(2), atol=1e-12)


def test_bad_inits():
    with pytest.raises(InputError, match="not orthonormal"):
        RigidTransform(np.diag([1.0, 1.0, 1.1]), np.zeros(3), "a", "b")
    with pytest.raises(InputError, match="determinant -1"):
        RigidTransform(np.diag([1.0, 1.0, -1.0]), np.zeros(3), "a", "b")
    with pytest.raises(InputError, match="3x3"):
        RigidTransform(np.eye(4), np.zeros(3), "a", "b")
    with pytest.raises(InputError, match="last row"):
        RigidTransform.from_matrix(np.ones((4, 4)), "a", "b")
    with pytest.raises(InputError, match="NaN"):
        RigidTransform(np.eye(3), [np.nan, 0, 0], "a", "b")
    T = RigidTransform.identity("cam")
    with pytest.raises(FrameMismatchError):
        T.apply(np.zeros(3), frame="base")
