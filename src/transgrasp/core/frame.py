"""One RGB-D observation, validated where it enters the library.

Convention
----------
``rgb``: (H, W, 3) uint8. ``depth_m``: (H, W) float32, planar z in metres along the
camera's +z (not ray length), ``0`` = missing. Intrinsics in pixels with pixel
centres at integer coordinates. ``T_base_cam`` maps camera-frame points to the
robot base (``p_base = T_base_cam @ p_cam``).

Non-finite depth
----------------
Real drivers emit NaN or inf for "no return". A frame never carries them: the
``nonfinite`` policy says what happens on entry — ``"raise"`` (the default:
an error that names the count and the fix) or ``"zero"`` (each NaN/inf becomes
0 = missing, and the count is kept in ``RGBDFrame.n_nonfinite_zeroed``).

Checked once, at the door
-------------------------
The full depth check (:func:`validate_depth_m`: rank, dtype, sign, NaN policy, the
median that catches millimetres) runs once, when the frame is built. Later stages
pass what they produce on as a frame, not a bare array: :meth:`RGBDFrame.with_depth`
(a completed depth: shape, float dtype, finite, >= 0 — no copy of float32, no median)
and :meth:`RGBDFrame.cropped` (a window, intrinsics shifted). Functions that take a
frame (``geometry.backproject``, ``geometry.normals_from_depth``) trust its depth.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform

__all__ = ["MAX_PLAUSIBLE_DEPTH_M", "RGBDFrame", "validate_depth_m", "validate_rgb"]

#: Depth beyond this is not metres from a tabletop RGB-D camera; values this large are
#: almost always millimetres (or raw sensor units) passed as metres.
MAX_PLAUSIBLE_DEPTH_M = 20.0

NonFinitePolicy = Literal["raise", "zero"]


def validate_rgb(rgb: np.ndarray, name: str = "rgb") -> np.ndarray:
    """Check an (H, W, 3) uint8 image; returns it as a C-contiguous array."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        hint = " (drop the alpha channel: rgb[..., :3])" if rgb.ndim == 3 and rgb.shape[2] == 4 else ""
        hint = hint or (" (a grey image: stack it to 3 channels)" if rgb.ndim == 2 else "")
        raise InputError(f"{name} must be (H, W, 3), got shape {rgb.shape}{hint}")
    if rgb.dtype != np.uint8:
        raise InputError(
            f"{name} must be uint8 in [0, 255], got {rgb.dtype}; "
            "convert float images with (np.clip(x, 0, 1) * 255).round().astype(np.uint8)"
        )
    return np.ascontiguousarray(rgb)


def validate_depth_m(
    depth_m: np.ndarray, name: str = "depth_m", nonfinite: NonFinitePolicy = "raise"
) -> tuple[np.ndarray, int]:
    """Check an (H, W) depth image in metres; returns ``(float32 depth, n_nonfinite_zeroed)``.

    Raises:
        InputError: wrong rank, integer dtype (raw sensor units), negative depth,
            values that look like millimetres, or NaN/inf under ``nonfinite="raise"``.
    """
    depth = np.asarray(depth_m)
    if depth.ndim == 3 and depth.shape[2] == 1:
        depth = depth[..., 0]
    if depth.ndim != 2:
        raise InputError(f"{name} must be (H, W), got shape {depth.shape}")
    if not np.issubdtype(depth.dtype, np.floating):
        raise InputError(
            f"{name} has integer dtype {depth.dtype}: that is raw sensor units (usually uint16 millimetres), "
            "not metres; convert with transgrasp.core.io.depth_from_uint16(depth, depth_scale=1000) "
            "or depth.astype(np.float32) / 1000"
        )
    depth = depth.astype(np.float32, copy=True)
    bad = ~np.isfinite(depth)
    n_bad = int(bad.sum())
    if n_bad:
        if nonfinite == "zero":
            depth[bad] = 0.0
        else:
            raise InputError(
                f"{name} has {n_bad} NaN/inf pixels; TransGrasp marks missing depth with 0. "
                "Pass nonfinite='zero' (CLI: --nan-as-missing) to treat them as missing"
            )
    if np.any(depth < 0):
        raise InputError(f"{name} has {int((depth < 0).sum())} negative values; depth must be >= 0 (0 = missing)")
    valid = depth[depth > 0]
    if valid.size:
        med = float(np.median(valid))
        if med > MAX_PLAUSIBLE_DEPTH_M:
            raise InputError(
                f"{name} looks like millimetres, not metres (median valid depth {med:.1f}); "
                "divide by 1000 (CLI: --depth-unit mm) or give the sensor's depth scale"
            )
    return depth, n_bad


@dataclass(frozen=True)
class RGBDFrame:
    """An RGB-D frame with its intrinsics and, optionally, its pose in the robot base.

    Attributes:
        rgb: (H, W, 3) uint8.
        depth_m: (H, W) float32 metres, 0 = missing.
        intrinsics: pinhole intrinsics of both images (registered to colour).
        T_base_cam: optional ``T_base_cam`` (from_frame ``"cam"``, to_frame ``"base"``).
        nonfinite: policy for NaN/inf depth on construction (see module docstring).
    """

    rgb: np.ndarray
    depth_m: np.ndarray
    intrinsics: CameraIntrinsics
    T_base_cam: RigidTransform | None = None
    nonfinite: NonFinitePolicy = "raise"
    n_nonfinite_zeroed: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        if self.nonfinite not in ("raise", "zero"):
            raise InputError(f"nonfinite policy must be 'raise' or 'zero', got {self.nonfinite!r}")
        depth, n_bad = validate_depth_m(self.depth_m, nonfinite=self.nonfinite)
        self._check_rest(depth, n_bad)

    @classmethod
    def from_checked_depth(
        cls,
        rgb: np.ndarray,
        depth_m: np.ndarray,
        intrinsics: CameraIntrinsics,
        T_base_cam: RigidTransform | None = None,
        nonfinite: NonFinitePolicy = "raise",
        n_nonfinite_zeroed: int = 0,
    ) -> RGBDFrame:
        """A frame around a depth that has already been through :func:`validate_depth_m` (a reader's output,
        another frame's depth); everything else is checked as in the constructor."""
        frame = object.__new__(cls)
        for name, value in (("rgb", rgb), ("depth_m", depth_m), ("intrinsics", intrinsics),
                            ("T_base_cam", T_base_cam), ("nonfinite", nonfinite)):
            object.__setattr__(frame, name, value)
        frame._check_rest(np.asarray(depth_m, dtype=np.float32), n_nonfinite_zeroed)
        return frame

    def with_depth(self, depth_m: np.ndarray, name: str = "depth_m") -> RGBDFrame:
        """This frame with the depth a stage produced (a completion, a masked copy).

        Only what a stage can get wrong is checked: the frame's (H, W), a float dtype, finite and >= 0.
        The unit check of the door (the median) is not repeated: a stage's output is in the metres it was given.

        Raises:
            InputError: wrong shape, integer dtype, NaN/inf or negative values.
        """
        depth = np.asarray(depth_m)
        if depth.shape != self.shape:
            raise InputError(f"{name} is {depth.shape} but the frame is {self.shape}")
        if not np.issubdtype(depth.dtype, np.floating):
            raise InputError(f"{name} must be float metres, got {depth.dtype}")
        depth = depth.astype(np.float32, copy=False)
        if not np.isfinite(depth).all():
            raise InputError(f"{name} has {int((~np.isfinite(depth)).sum())} NaN/inf pixels; mark missing depth with 0")
        if (depth < 0).any():
            raise InputError(f"{name} has {int((depth < 0).sum())} negative values; depth must be >= 0 (0 = missing)")
        return RGBDFrame.from_checked_depth(
            self.rgb, depth, self.intrinsics, self.T_base_cam, self.nonfinite, self.n_nonfinite_zeroed
        )

    def cropped(self, x0: int, y0: int, width: int, height: int) -> RGBDFrame:
        """The window ``[y0 : y0 + height, x0 : x0 + width]`` with :meth:`CameraIntrinsics.cropped` intrinsics.

        Back-projecting the window gives the same camera-frame points as the whole frame (the crop moves the
        pixel grid, not the camera), so ``T_base_cam`` is kept.
        """
        intr = self.intrinsics.cropped(x0, y0, width, height)
        x0, y0 = int(x0), int(y0)
        win = np.s_[y0 : y0 + intr.height, x0 : x0 + intr.width]
        return RGBDFrame.from_checked_depth(
            self.rgb[win], self.depth_m[win], intr, self.T_base_cam, self.nonfinite, self.n_nonfinite_zeroed
        )

    def _check_rest(self, depth: np.ndarray, n_bad: int) -> None:
        """Every check but the depth's own: rgb, sizes, intrinsics, pose; then stores the checked arrays."""
        rgb = validate_rgb(self.rgb)
        if rgb.shape[:2] != depth.shape:
            raise InputError(
                f"rgb is {rgb.shape[1]}x{rgb.shape[0]} but depth is {depth.shape[1]}x{depth.shape[0]}; "
                "register/resize depth to the colour image first"
            )
        if not isinstance(self.intrinsics, CameraIntrinsics):
            raise InputError(f"intrinsics must be a CameraIntrinsics, got {type(self.intrinsics).__name__}")
        if self.intrinsics.shape != depth.shape:
            raise InputError(
                f"intrinsics are for {self.intrinsics.width}x{self.intrinsics.height} but the images are "
                f"{depth.shape[1]}x{depth.shape[0]}; use intrinsics.scaled({depth.shape[1]}, {depth.shape[0]})"
            )
        if self.T_base_cam is not None:
            T = self.T_base_cam
            if not isinstance(T, RigidTransform) or T.from_frame != "cam" or T.to_frame != "base":
                name = T.name if isinstance(T, RigidTransform) else type(T).__name__
                raise InputError(f"T_base_cam must be a RigidTransform from 'cam' to 'base', got {name}")
        object.__setattr__(self, "rgb", rgb)
        object.__setattr__(self, "depth_m", depth)
        object.__setattr__(self, "n_nonfinite_zeroed", n_bad)

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)``."""
        return self.depth_m.shape  # type: ignore[return-value]

    @property
    def valid_depth_fraction(self) -> float:
        return float((self.depth_m > 0).mean())
