"""From a camera-frame grasp to the tool (TCP) pose in the robot base frame.

Convention
----------
Frames: ``base`` (robot base, z up), ``ee`` (the flange), ``cam`` (OpenCV camera: x right, y down,
z forward), ``grasp`` (graspnetAPI: x = approach, y = closing axis, z = height axis, origin = centre
between the fingers) and ``tool`` (the TCP).

Tool frame, as on most robot flanges: **tool z = approach** (out of the flange toward the object),
**tool y = closing axis** (the direction the fingers move along), **tool x = y × z = −grasp height
axis**. The TCP origin is the grasp centre, so the tool and grasp frames share their origin and::

    T_grasp_tool = Ry(+90°):  R = [[0, 0, 1],
                                   [0, 1, 0],
                                   [-1, 0, 0]]      (columns: tool x, y, z in grasp coordinates)

A top-down grasp (approach = −z_base, closing = +y_base) therefore gives ``R_base_tool = Ry(180°)
= diag(-1, 1, -1)``, the usual "flange pointing down" pose. The flange sits ``flange_to_tcp_m``
behind the TCP along −tool z: ``T_base_ee = T_base_tool @ T_tool_ee`` with ``T_tool_ee`` a pure
translation ``(0, 0, -flange_to_tcp_m)``.
"""

from __future__ import annotations

import numpy as np

from transgrasp.core.errors import FrameMismatchError, InputError
from transgrasp.core.grasp import Grasp
from transgrasp.core.transform import RigidTransform
from transgrasp.execution.config import HandEyeConfig

__all__ = [
    "R_GRASP_TOOL",
    "T_base_grasp_eye_in_hand",
    "T_base_grasp_fixed_camera",
    "T_grasp_tool",
    "base_grasp",
    "flange_pose",
    "grasp_to_tool",
    "tool_to_grasp",
]

R_GRASP_TOOL = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
"""Rotation of the tool frame in the grasp frame: columns are tool x (= −height), y (= closing), z (= approach)."""


def _expect(T: RigidTransform, to_frame: str, from_frame: str, role: str) -> None:
    if (T.to_frame, T.from_frame) != (to_frame, from_frame):
        raise FrameMismatchError(
            f"{role} must be T_{to_frame}_{from_frame} (from {from_frame!r} to {to_frame!r}), got {T.name}; "
            "pass the transform with the right frames (or invert it)"
        )


def T_grasp_tool() -> RigidTransform:
    """``T_grasp_tool``: same origin, axes as in the module convention (Ry(+90°))."""
    return RigidTransform(R_GRASP_TOOL, np.zeros(3), from_frame="tool", to_frame="grasp")


def grasp_to_tool(T_x_grasp: RigidTransform) -> RigidTransform:
    """``T_x_tool = T_x_grasp @ T_grasp_tool`` for any frame ``x`` (usually ``base``)."""
    return T_x_grasp @ T_grasp_tool()


def tool_to_grasp(T_x_tool: RigidTransform) -> RigidTransform:
    """Inverse of :func:`grasp_to_tool`: ``T_x_grasp = T_x_tool @ T_tool_grasp``."""
    return T_x_tool @ T_grasp_tool().inverse()


def flange_pose(T_base_tool: RigidTransform, flange_to_tcp_m: float) -> RigidTransform:
    """``T_base_ee`` (flange) for a TCP pose: the flange is ``flange_to_tcp_m`` behind the TCP along −tool z."""
    if not np.isfinite(flange_to_tcp_m) or flange_to_tcp_m < 0:
        raise InputError(f"flange_to_tcp_m must be a finite distance >= 0, got {flange_to_tcp_m!r}")
    T_tool_ee = RigidTransform(np.eye(3), np.array([0.0, 0.0, -flange_to_tcp_m]), from_frame="ee", to_frame="tool")
    return T_base_tool @ T_tool_ee


def T_base_grasp_eye_in_hand(
    T_base_ee: RigidTransform, T_ee_cam: RigidTransform, T_cam_grasp: RigidTransform
) -> RigidTransform:
    """``T_base_grasp = T_base_ee @ T_ee_cam @ T_cam_grasp`` for a camera riding on the flange.

    Args:
        T_base_ee: flange pose in the base frame *at the moment the frame was captured*.
        T_ee_cam: hand–eye calibration (camera in the flange frame).
        T_cam_grasp: the grasp in the camera frame (``Grasp.pose()``).

    Raises:
        FrameMismatchError: an argument is not between the frames its name says (e.g. a grasp in
            ``base`` passed as ``T_cam_grasp``, or ``T_cam_ee`` instead of ``T_ee_cam``).
    """
    _expect(T_base_ee, "base", "ee", "T_base_ee")
    _expect(T_ee_cam, "ee", "cam", "T_ee_cam")
    _expect(T_cam_grasp, "cam", "grasp", "T_cam_grasp")
    return T_base_ee @ T_ee_cam @ T_cam_grasp


def T_base_grasp_fixed_camera(T_base_cam: RigidTransform, T_cam_grasp: RigidTransform) -> RigidTransform:
    """``T_base_grasp = T_base_cam @ T_cam_grasp`` for a camera fixed in the cell (extrinsic calibration).

    Raises:
        FrameMismatchError: an argument is not between the frames its name says.
    """
    _expect(T_base_cam, "base", "cam", "T_base_cam")
    _expect(T_cam_grasp, "cam", "grasp", "T_cam_grasp")
    return T_base_cam @ T_cam_grasp


def base_grasp(
    grasp: Grasp,
    hand_eye: HandEyeConfig,
    *,
    T_base_ee: RigidTransform | None = None,
    T_base_cam: RigidTransform | None = None,
) -> RigidTransform:
    """The grasp pose in the base frame, using the mounting in ``hand_eye``.

    Args:
        grasp: a grasp in the camera frame (``grasp.frame == "cam"``) or already in ``base``.
        hand_eye: mode ``eye_in_hand`` needs ``T_base_ee`` (flange pose when the image was taken);
            mode ``fixed`` uses ``T_base_cam`` when given, else the transform in ``hand_eye``.

    Returns:
        ``T_base_grasp`` (from ``grasp`` to ``base``).
    """
    if grasp.frame == "base":
        return grasp.pose("grasp")
    T_cam_grasp = grasp.pose("grasp")
    if hand_eye.mode == "eye_in_hand":
        if T_base_ee is None:
            raise InputError(
                "eye-in-hand mounting needs T_base_ee, the flange pose when the image was captured "
                "(read it from the robot with the frame), or set hand_eye.mode='fixed'"
            )
        return T_base_grasp_eye_in_hand(T_base_ee, hand_eye.transform(), T_cam_grasp)
    return T_base_grasp_fixed_camera(T_base_cam if T_base_cam is not None else hand_eye.transform(), T_cam_grasp)
