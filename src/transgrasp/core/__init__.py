"""Core data types: frames, intrinsics, transforms, grasps, instances, IO, configs."""

from transgrasp.core.camera import CameraIntrinsics, D435_COLOR_640x480
from transgrasp.core.errors import CheckpointError, FrameMismatchError, InputError, TransGraspError
from transgrasp.core.frame import RGBDFrame
from transgrasp.core.grasp import Grasp, GraspGroup
from transgrasp.core.instances import Instances
from transgrasp.core.transform import RigidTransform

__all__ = [
    "CameraIntrinsics",
    "CheckpointError",
    "D435_COLOR_640x480",
    "FrameMismatchError",
    "Grasp",
    "GraspGroup",
    "InputError",
    "Instances",
    "RGBDFrame",
    "RigidTransform",
    "TransGraspError",
]
