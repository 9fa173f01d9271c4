"""Back-projection of depth images and projection of points.

Convention
----------
OpenCV camera frame (x right, y down, z forward), metres. Pixel ``(u, v)`` is
column ``u`` and row ``v`` with its centre at integer coordinates; depth is planar
``z`` (not ray length), so pixel ``(u, v)`` with depth ``z`` back-projects to
``((u - cx) z / fx, (v - cy) z / fy, z)``. Depth 0 = missing.

>>> import numpy as np
>>> from transgrasp.core.camera import CameraIntrinsics
>>> K = CameraIntrinsics(fx=100.0, fy=100.0, cx=2.0, cy=1.0, width=5, height=3)
>>> d = np.full((3, 5), 0.5, np.float32)
>>> backproject(d, K, organized=True)[1, 2].tolist()
[0.0, 0.0, 0.5]
"""

from __future__ import annotations

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.frame import RGBDFrame, validate_depth_m

__all__ = ["backproject", "check_mask", "checked_depth", "pixel_grid", "project"]


def pixel_grid(height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """``(u, v)`` float64 arrays of shape (H, W): column and row index of each pixel centre."""
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    return u, v


def check_mask(mask: np.ndarray | None, shape: tuple[int, int], name: str = "mask") -> np.ndarray | None:
    """Validate an (H, W) bool mask against an image shape; ``None`` passes through."""
    if mask is None:
        return None
    mask = np.asarray(mask)
    if mask.shape != shape:
        raise InputError(f"{name} has shape {mask.shape} but the image is {shape}")
    if mask.dtype != bool:
        raise InputError(f"{name} must be bool, got {mask.dtype}; use mask > 0 for an id or soft mask")
    return mask


def backproject(
    depth_m: np.ndarray | RGBDFrame,
    intrinsics: CameraIntrinsics | None = None,
    mask: np.ndarray | None = None,
    organized: bool = False,
) -> np.ndarray:
    """Depth image -> camera-frame points.

    Args:
        depth_m: (H, W) float32 metres, 0 = missing; or an :class:`~transgrasp.core.frame.RGBDFrame`,
            whose depth was checked when it was built and is trusted here (no second check).
        intrinsics: the depth image's intrinsics (same size); omitted for a frame, which carries its own.
        mask: optional (H, W) bool; only these pixels are returned (flat) or kept (organised).
        organized: ``True`` returns an (H, W, 3) float32 array with NaN where depth is
            missing or outside ``mask``; ``False`` returns (N, 3) float32 of the valid pixels
            in row-major order.

    Raises:
        InputError: bad depth (see :func:`validate_depth_m`), size mismatch with the
            intrinsics, a non-bool mask, or a mask that selects no valid depth
            (flat output only: an empty object cloud is a user-visible problem).
    """
    depth, intrinsics = checked_depth(depth_m, intrinsics)
    if depth.shape != intrinsics.shape:
        raise InputError(
            f"depth is {depth.shape[1]}x{depth.shape[0]} but intrinsics are for "
            f"{intrinsics.width}x{intrinsics.height}; scale the intrinsics with .scaled()"
        )
    mask = check_mask(mask, depth.shape)
    valid = depth > 0
    if mask is not None:
        valid &= mask
    if organized:
        u, v = pixel_grid(*depth.shape)
        z = depth.astype(np.float64)
        out = np.stack(
            [(u - intrinsics.cx) * z / intrinsics.fx, (v - intrinsics.cy) * z / intrinsics.fy, z], axis=-1
        ).astype(np.float32)
        out[~valid] = np.nan
        return out
    if mask is not None and not valid.any():
        raise InputError(
            f"the mask selects {int(mask.sum())} pixels but none has valid depth; "
            "complete the depth first or check that mask and depth are registered"
        )
    # only the selected pixels, row-major: an object mask is a small part of the frame. The table's background
    # cloud is most of it (~850k points at 1280x720), so the float64 columns go straight into the float32 output
    # (the same values as stacking them and casting, without two full-size temporaries; 2-3x faster)
    flat = np.flatnonzero(valid)
    vs, us = np.divmod(flat, depth.shape[1])
    z = depth.ravel()[flat].astype(np.float64)
    out = np.empty((len(flat), 3), dtype=np.float32)
    out[:, 0] = (us - intrinsics.cx) * z / intrinsics.fx
    out[:, 1] = (vs - intrinsics.cy) * z / intrinsics.fy
    out[:, 2] = z
    return out


def checked_depth(
    depth_m: np.ndarray | RGBDFrame, intrinsics: CameraIntrinsics | None
) -> tuple[np.ndarray, CameraIntrinsics]:
    """``(depth float32 (H, W), intrinsics)``: a frame's own (trusted), or a raw array through :func:`validate_depth_m`.

    Raises:
        InputError: a frame with other intrinsics, a raw array without intrinsics, or bad raw depth.
    """
    if isinstance(depth_m, RGBDFrame):
        if intrinsics is not None and intrinsics != depth_m.intrinsics:
            raise InputError("a frame carries its own intrinsics; pass frame.with_depth(...) or frame.cropped(...) "
                             "instead of other intrinsics")
        return depth_m.depth_m, depth_m.intrinsics
    if intrinsics is None:
        raise InputError("a bare depth array needs its intrinsics (or pass an RGBDFrame)")
    depth, _ = validate_depth_m(depth_m)
    return depth, intrinsics


def project(points_cam: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """Camera-frame points (N, 3) -> pixel coordinates (N, 2) ``(u, v)`` float64.

    Points with ``z <= 0`` (behind the camera) project to NaN.
    """
    pts = np.asarray(points_cam, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise InputError(f"points must be (N, 3), got {pts.shape}")
    z = pts[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = intrinsics.fx * pts[:, 0] / z + intrinsics.cx
        v = intrinsics.fy * pts[:, 1] / z + intrinsics.cy
    uv = np.stack([u, v], axis=1)
    uv[z <= 0] = np.nan
    return uv
