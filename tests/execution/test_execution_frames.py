"""Frame conventions of the execution room, checked against hand-computed poses."""

import numpy as np
import pytest

from transgrasp.core.errors import FrameMismatchError, InputError
from transgrasp.core.grasp import Grasp
from transgrasp.core.transform import RigidTransform
from transgrasp.execution import (
    HandEyeConfig,
    T_base_grasp_eye_in_hand,
    T_base_grasp_fixed_camera,
    T_grasp_tool,
    base_grasp,
    flange_pose,
    grasp_to_tool,
    tool_to_grasp,
)

RY180 = np.diag([-1.0, 1.0, -1.0])


def test_convention_top_down_grasp_gives_flange_down_tool():
    # approach -z, closing +y, height = a x c = (1, 0, 0): columns of the grasp rotation
    a, c = np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0])
    h = np.cross(a, c)
    np.testing.assert_allclose(h, [1.0, 0.0, 0.0])
    T_base_grasp = RigidTransform(np.stack([a, c, h], axis=1), [0.5, 0.1, 0.05], "grasp", "base")
    T_base_tool = grasp_to_tool(T_base_grasp)
    assert (T_base_tool.from_frame, T_base_tool.to_frame) == ("tool", "base")
    np.testing.assert_allclose(T_base_tool.rotation, RY180, atol=1e-12)
    np.testing.assert_allclose(T_base_tool.translation, [0.5, 0.1, 0.05])
    back = tool_to_grasp(T_base_tool)
    np.testing.assert_allclose(back.matrix, T_base_grasp.matrix, atol=1e-12)


def test_convention_tool_axes_follow_grasp_axes():
    rng = np.random.default_rng(0)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.linalg.det(q))
    T_base_tool = grasp_to_tool(RigidTransform(q, [0.0, 0.0, 0.0], "grasp", "base"))
    R = T_base_tool.rotation
    np.testing.assert_allclose(R[:, 2], q[:, 0], atol=1e-12)  # tool z = approach
    np.testing.assert_allclose(R[:, 1], q[:, 1], atol=1e-12)  # tool y = closing
    np.testing.assert_allclose(R[:, 0], -q[:, 2], atol=1e-12)  # tool x = -height
    np.testing.assert_allclose(T_grasp_tool().rotation, [[0, 0, 1], [0, 1, 0], [-1, 0, 0]])


def test_convention_eye_in_hand_hand_computed():
    T_base_ee = RigidTransform(RY180, [0.4, 0.0, 0.5], "ee", "base")
    T_ee_cam = RigidTransform(np.eye(3), [0.0, -0.06, 0.03], "cam", "ee")
    # grasp 0.4 m in front of the camera, approaching along the optical axis, closing along cam x
    R_cam_grasp = np.stack([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], axis=1)
    T_cam_grasp = RigidTransform(R_cam_grasp, [0.0, 0.0, 0.4], "grasp", "cam")
    T_base_grasp = T_base_grasp_eye_in_hand(T_base_ee, T_ee_cam, T_cam_grasp)
    # camera in base: (0.4, 0, 0.5) + diag(-1,1,-1) (0, -0.06, 0.03) = (0.4, -0.06, 0.47); grasp 0.4 m below it
    np.testing.assert_allclose(T_base_grasp.translation, [0.4, -0.06, 0.07], atol=1e-12)
    np.testing.assert_allclose(T_base_grasp.rotation[:, 0], [0.0, 0.0, -1.0], atol=1e-12)  # approach down
    np.testing.assert_allclose(T_base_grasp.rotation[:, 1], [-1.0, 0.0, 0.0], atol=1e-12)  # closing = -x_base

    grasp = Grasp.from_pose(R_cam_grasp, [0.0, 0.0, 0.4], width_m=0.05, frame="cam")
    cfg = HandEyeConfig(mode="eye_in_hand", translation_m=(0.0, -0.06, 0.03))
    np.testing.assert_allclose(base_grasp(grasp, cfg, T_base_ee=T_base_ee).matrix, T_base_grasp.matrix, atol=1e-12)


def test_fixed_camera_variant():
    T_base_cam = RigidTransform(RY180, [0.5, 0.0, 0.8], "cam", "base")
    T_cam_grasp = RigidTransform(np.eye(3), [0.0, 0.0, 0.7], "grasp", "cam")
    T = T_base_grasp_fixed_camera(T_base_cam, T_cam_grasp)
    np.testing.assert_allclose(T.translation, [0.5, 0.0, 0.1], atol=1e-12)
    cfg = HandEyeConfig(mode="fixed", translation_m=(0.5, 0.0, 0.8), quaternion_wxyz=(0.0, 0.0, 1.0, 0.0))
    grasp = Grasp.from_pose(np.eye(3), [0.0, 0.0, 0.7], width_m=0.05)
    np.testing.assert_allclose(base_grasp(grasp, cfg).matrix, T.matrix, atol=1e-12)


def test_mismatched_frames_raise():
    T_base_ee = RigidTransform(np.eye(3), [0.4, 0.0, 0.5], "ee", "base")
    T_ee_cam = RigidTransform(np.eye(3), [0.0, 0.0, 0.0], "cam", "ee")
    T_base_grasp = RigidTransform(np.eye(3), [0.0, 0.0, 0.4], "grasp", "base")
    with pytest.raises(FrameMismatchError, match="T_cam_grasp"):
        T_base_grasp_eye_in_hand(T_base_ee, T_ee_cam, T_base_grasp)
    with pytest.raises(FrameMismatchError, match="T_ee_cam"):
        T_base_grasp_eye_in_hand(T_base_ee, T_ee_cam.inverse(), T_base_grasp)
    with pytest.raises(FrameMismatchError, match="T_base_cam"):
        T_base_grasp_fixed_camera(T_ee_cam, RigidTransform(np.eye(3), [0, 0, 0.4], "grasp", "cam"))
    with pytest.raises(FrameMismatchError, match="inner frames differ"):
        grasp_to_tool(RigidTransform(np.eye(3), [0, 0, 0], "tool", "base"))
    # a camera-frame Grasp composed straight with the base (no hand-eye) is caught by the core composition
    with pytest.raises(FrameMismatchError):
        T_base_ee @ Grasp.from_pose(np.eye(3), [0, 0, 0.4], width_m=0.05).pose()


def test_eye_in_hand_without_flange_pose_is_a_clear_error():
    grasp = Grasp.from_pose(np.eye(3), [0.0, 0.0, 0.4], width_m=0.05)
    with pytest.raises(InputError, match="T_base_ee"):
        base_grasp(grasp, HandEyeConfig())
    with pytest.raises(InputError, match="unit quaternion"):
        HandEyeConfig(quaternion_wxyz=(2.0, 0.0, 0.0, 0.0)).transform()


def test_flange_is_behind_the_tcp():
    T_base_tool = RigidTransform(RY180, [0.5, 0.0, 0.1], "tool", "base")
    T_base_ee = flange_pose(T_base_tool, 0.105)
    assert (T_base_ee.from_frame, T_base_ee.to_frame) == ("ee", "base")
    np.testing.assert_allclose(T_base_ee.translation, [0.5, 0.0, 0.205], atol=1e-12)
    with pytest.raises(InputError):
        flange_pose(T_base_tool, -0.1)
