"""Reading a user's camera frame from files (or a live RealSense) into an :class:`RGBDFrame`.

Handles the layouts of the public datasets unchanged: ClearGrasp (JPG/PNG + EXR depth +
``camera_intrinsics.yaml``), TransCG (PNG + uint16 mm depth + ``camIntrinsics-*.npy``) and
GraspNet-1Billion (``color.png`` + ``depth.png`` + ``meta.mat`` with ``intrinsic_matrix`` and
``factor_depth``, which then gives the depth scale).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.frame import RGBDFrame
from transgrasp.core.instances import Instances
from transgrasp.core.io import cv2, imread_checked, load_npy, read_depth, read_graspnet_factor_depth, read_rgb
from transgrasp.core.transform import RigidTransform

__all__ = ["capture_realsense", "instances_from_id_image", "load_frame", "load_intrinsics_for", "load_transform"]


def load_intrinsics_for(path: str | Path, width: int, height: int) -> tuple[CameraIntrinsics, list[str]]:
    """Intrinsics from ``path`` for an image of ``width x height`` (rescaled when the file is for another size)."""
    notes: list[str] = []
    if Path(path).suffix.lower() in (".npy", ".mat"):
        # a bare K (TransCG .npy, GraspNet meta.mat) belongs to the image it is shipped with
        return CameraIntrinsics.from_file(path, width=width, height=height), notes
    try:
        intr = CameraIntrinsics.from_file(path)
    except InputError as exc:
        if "no image size" not in str(exc):
            raise
        intr = CameraIntrinsics.from_file(path, width=width, height=height)
    if intr.shape != (height, width):
        if not np.isclose(intr.width / width, intr.height / height, rtol=1e-3):
            raise InputError(
                f"{path} is for {intr.width}x{intr.height} but the image is {width}x{height} "
                "(a different aspect ratio: crop, not resize, the image or give matching intrinsics)"
            )
        notes.append(f"intrinsics rescaled from {intr.width}x{intr.height} to the image's {width}x{height}")
        intr = intr.scaled(width, height)
    return intr, notes


def load_transform(path: str | Path, from_frame: str = "cam", to_frame: str = "base") -> RigidTransform:
    """A 4x4 transform from ``.npy``, ``.txt`` (4 rows of 4 numbers) or ``.json``.

    JSON holds a 4x4 list or ``{"matrix": ...}`` (as :meth:`RigidTransform.to_dict` writes).
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"transform file not found: {path}")
    suffix = path.suffix.lower()
    try:
        if suffix == ".npy":
            T = load_npy(path, "transform")  # raises its own InputError
        elif suffix == ".json":
            data = json.loads(path.read_text())
            T = data["matrix"] if isinstance(data, dict) else data
        else:
            T = np.loadtxt(path, dtype=float)
        T = np.asarray(T, dtype=float)
    except InputError:
        raise
    except (ValueError, TypeError, KeyError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read a 4x4 matrix ({exc}); write 16 numbers, row-major") from exc
    return RigidTransform.from_matrix(T.reshape(4, 4) if T.size == 16 else T, from_frame, to_frame)


def instances_from_id_image(path: str | Path, shape: tuple[int, int]) -> Instances:
    """Instances from an instance-id PNG (0 = background, each other value one object), ids in increasing order."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"mask file not found: {path}")
    ids = imread_checked(path, cv2().IMREAD_UNCHANGED, "an instance-id image")
    if ids.ndim == 3:
        raise InputError(
            f"{path}: an instance-id image must be single-channel (8 or 16 bit), got {ids.shape[2]} channels"
        )
    if ids.dtype.kind not in "iu":
        raise InputError(f"{path}: instance ids must be integers (8 or 16 bit), got {ids.dtype}")
    if ids.shape != shape:
        raise InputError(f"{path} is {ids.shape[1]}x{ids.shape[0]} but the frame is {shape[1]}x{shape[0]}")
    values = [int(v) for v in np.unique(ids) if v != 0]
    if not values:
        raise InputError(
            f"{path} holds no instance (every pixel is 0 = background); give each object its own id 1, 2, ... "
            "or drop --masks to use the detector"
        )
    masks = np.stack([ids == v for v in values]) if values else np.zeros((0, *shape), bool)
    from transgrasp.datasets import instances_from_masks

    return instances_from_masks(masks)


def load_frame(
    rgb_path: str | Path,
    depth_path: str | Path,
    intrinsics_path: str | Path,
    *,
    depth_scale: float | None = None,
    depth_unit: str | None = None,
    nan_as_missing: bool = False,
    T_base_cam_path: str | Path | None = None,
) -> tuple[RGBDFrame, list[str]]:
    """Read RGB, depth and intrinsics files into a validated frame; returns ``(frame, notes)``.

    With a GraspNet ``meta.mat`` as intrinsics and no ``depth_scale``/``depth_unit``, the
    depth scale is the file's ``factor_depth``.
    """
    notes: list[str] = []
    rgb = read_rgb(rgb_path)
    intr_path = Path(intrinsics_path)
    factor_depth = None
    if depth_scale is None and depth_unit is None and intr_path.suffix.lower() == ".mat":
        factor_depth = read_graspnet_factor_depth(intr_path)
        notes.append(f"depth scale {factor_depth:g} units/m from {intr_path.name} (factor_depth)")
    depth = read_depth(
        depth_path,
        depth_scale=depth_scale,
        depth_unit=depth_unit,
        nonfinite="zero" if nan_as_missing else "raise",
        integer_scale=factor_depth,
    )
    if depth.shape != rgb.shape[:2]:
        raise InputError(
            f"depth {Path(depth_path).name} is {depth.shape[1]}x{depth.shape[0]} but rgb {Path(rgb_path).name} is "
            f"{rgb.shape[1]}x{rgb.shape[0]}; register the depth to the colour image"
        )
    intr, more = load_intrinsics_for(intr_path, rgb.shape[1], rgb.shape[0])
    notes += more
    T = load_transform(T_base_cam_path) if T_base_cam_path is not None else None
    # read_depth checked the depth (naming the file); the frame checks the rest
    frame = RGBDFrame.from_checked_depth(rgb, depth, intr, T, nonfinite="zero" if nan_as_missing else "raise")
    return frame, notes


def capture_realsense(width: int = 640, height: int = 480, warmup_frames: int = 15) -> RGBDFrame:
    """One aligned colour + depth frame from an attached Intel RealSense through ``pyrealsense2``.

    Raises:
        InputError: ``pyrealsense2`` is not installed, or no camera answers.
    """
    try:
        import pyrealsense2 as rs  # type: ignore[import-not-found]
    except ImportError as exc:
        raise InputError(
            "--realsense needs the pyrealsense2 package (pip install pyrealsense2) and an attached camera"
        ) from exc
    pipe = rs.pipeline()
    cfg = rs.config()
    cfg.enable_stream(rs.stream.color, width, height, rs.format.rgb8, 30)
    cfg.enable_stream(rs.stream.depth, width, height, rs.format.z16, 30)
    try:
        profile = pipe.start(cfg)
    except RuntimeError as exc:
        raise InputError(f"no RealSense camera answered ({exc}); check the USB 3 connection") from exc
    try:
        scale_m = profile.get_device().first_depth_sensor().get_depth_scale()
        align = rs.align(rs.stream.color)
        for _ in range(warmup_frames):  # auto-exposure settles over the first frames
            pipe.wait_for_frames()
        frames = align.process(pipe.wait_for_frames())
        color, depth = frames.get_color_frame(), frames.get_depth_frame()
        i = color.profile.as_video_stream_profile().intrinsics
        intr = CameraIntrinsics(fx=i.fx, fy=i.fy, cx=i.ppx, cy=i.ppy, width=i.width, height=i.height)
        rgb = np.asanyarray(color.get_data()).copy()
        depth_m = (np.asanyarray(depth.get_data()).astype(np.float64) * scale_m).astype(np.float32)
    finally:
        pipe.stop()
    return RGBDFrame(rgb, depth_m, intr)
