"""Cameras for synthetic scenes: D435 intrinsics, eye-in-hand poses, Mitsuba sensors.

Convention
----------
Camera frame is OpenCV (x right, y down, z forward, metres); pixel ``(u, v)`` has its
centre at integer coordinates. ``T_world_cam`` maps camera points to the world
(z up, table top at z = 0). Mitsuba's own camera frame looks down +z with +x to the
*left* and +y *up*, so its ``to_world`` is ``T_world_cam @ diag(-1, -1, 1)``.

Mitsuba facts this module relies on (measured with mitsuba 3.9, ``tests/synth``):

- ``principal_point_offset_x = p`` moves the image by ``-p * width`` pixels in u (y likewise
  with the height), so ``p_x = (width / 2 - 0.5 - cx) / width``.
- The ``aov`` integrator's ``depth`` is the ray distance measured from the near-clip
  plane, so planar depth is ``z = depth_aov / |(x', y', 1)| + near_clip`` with
  ``x' = (u - cx) / fx``, ``y' = (v - cy) / fy``.
- Sensors reject scale in ``to_world``, so fx must equal fy (square pixels).
"""

from __future__ import annotations

import numpy as np

from transgrasp.core.camera import CameraIntrinsics, D435_COLOR_640x480
from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform

__all__ = [
    "NEAR_CLIP_M",
    "aov_depth_to_planar",
    "d435_intrinsics",
    "look_at",
    "mitsuba_sensor_dict",
    "parse_resolution",
    "ray_norms",
    "sample_eye_in_hand_pose",
]

#: Near clip of every synthetic camera; the AOV depth is measured from this plane.
NEAR_CLIP_M = 0.01

_CV_TO_MITSUBA = np.diag([-1.0, -1.0, 1.0])


def parse_resolution(text: str) -> tuple[int, int]:
    """``"640x480"`` -> ``(640, 480)``; rejects zero, negative and malformed sizes."""
    parts = str(text).lower().replace("×", "x").split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise InputError(f"resolution {text!r} must look like WIDTHxHEIGHT, e.g. 640x480")
    width, height = int(parts[0]), int(parts[1])
    if width < 8 or height < 8:
        raise InputError(f"resolution {text!r} is too small; width and height must be at least 8 pixels")
    if width > 8192 or height > 8192:
        raise InputError(f"resolution {text!r} is too large; at most 8192 pixels a side")
    return width, height


def d435_intrinsics(width: int, height: int) -> CameraIntrinsics:
    """RealSense D435 colour intrinsics (640x480, fx = fy = 615) at another resolution.

    A 4:3 size is the same camera resampled (:meth:`CameraIntrinsics.scaled`). Another
    aspect ratio keeps square pixels with the focal length scaled by the height and the
    principal point centred, like a sensor crop.
    """
    base = D435_COLOR_640x480
    if width * base.height == height * base.width:
        return base.scaled(width, height)
    f = base.fy * height / base.height
    return CameraIntrinsics(fx=f, fy=f, cx=width / 2 - 0.5, cy=height / 2 - 0.5, width=width, height=height)


def look_at(eye_world: np.ndarray, target_world: np.ndarray,
            up_world: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 1.0)) -> RigidTransform:
    """``T_world_cam`` of an OpenCV camera at ``eye`` whose +z points at ``target``.

    Image "up" (-y) is as close to ``up_world`` as the view direction allows.
    """
    eye = np.asarray(eye_world, dtype=np.float64)
    z = np.asarray(target_world, dtype=np.float64) - eye
    if np.linalg.norm(z) < 1e-9:
        raise InputError("look_at: eye and target coincide")
    z /= np.linalg.norm(z)
    up = np.asarray(up_world, dtype=np.float64)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-6:  # looking straight down: pick any horizontal x
        x = np.cross(z, np.array([0.0, 1.0, 0.0]))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z], axis=1)
    return RigidTransform(R, eye, from_frame="cam", to_frame="world")


def sample_eye_in_hand_pose(
    rng: np.random.Generator,
    target_world: np.ndarray,
    distance_m: tuple[float, float],
    elevation_deg: tuple[float, float],
    jitter_m: float = 0.03,
) -> RigidTransform:
    """Random ``T_world_cam`` looking at ``target`` from a sphere cap around it.

    Distance uniform in ``distance_m``, elevation (angle of the view ray above the table
    plane) uniform in ``elevation_deg``, azimuth uniform; the look-at point is jittered
    by up to ``jitter_m`` so objects are not always centred.
    """
    d = rng.uniform(*distance_m)
    el = np.radians(rng.uniform(*elevation_deg))
    az = rng.uniform(0.0, 2.0 * np.pi)
    target = np.asarray(target_world, dtype=np.float64) + np.append(rng.uniform(-jitter_m, jitter_m, 2), 0.0)
    eye = target + d * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    return look_at(eye, target)


def ray_norms(intrinsics: CameraIntrinsics) -> np.ndarray:
    """``|(x', y', 1)|`` per pixel, (H, W) float64, with ``x' = (u - cx) / fx``, ``y' = (v - cy) / fy``."""
    u = (np.arange(intrinsics.width) - intrinsics.cx) / intrinsics.fx
    v = (np.arange(intrinsics.height) - intrinsics.cy) / intrinsics.fy
    return np.sqrt(1.0 + u[None, :] ** 2 + v[:, None] ** 2)


def aov_depth_to_planar(depth_aov: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """Mitsuba ``depth`` AOV (ray distance from the near plane, 0 = miss) -> planar z metres, float32."""
    depth_aov = np.asarray(depth_aov, dtype=np.float64)
    z = depth_aov / ray_norms(intrinsics) + NEAR_CLIP_M
    return np.where(depth_aov > 0, z, 0.0).astype(np.float32)


def mitsuba_sensor_dict(
    intrinsics: CameraIntrinsics,
    T_world_cam: RigidTransform,
    *,
    film_width: int | None = None,
    film_height: int | None = None,
    sampler: dict | None = None,
) -> dict:
    """Mitsuba ``perspective`` sensor that reproduces ``intrinsics`` exactly.

    ``film_width``/``film_height`` render the same frustum on a finer film (for
    supersampling); the principal-point offset is a fraction of the film, so it does not
    change with the film size.
    """
    import mitsuba as mi

    if T_world_cam.to_frame != "world" or T_world_cam.from_frame != "cam":
        raise InputError(f"expected T_world_cam, got a transform {T_world_cam.from_frame} -> {T_world_cam.to_frame}")
    if abs(intrinsics.fx - intrinsics.fy) > 1e-6 * intrinsics.fx:
        raise InputError(
            f"the Mitsuba renderer needs square pixels (fx == fy), got fx={intrinsics.fx}, fy={intrinsics.fy}; "
            "use d435_intrinsics(width, height)"
        )
    W, H = intrinsics.width, intrinsics.height
    fov_x_deg = float(np.degrees(2.0 * np.arctan(W / (2.0 * intrinsics.fx))))
    M = np.eye(4)
    M[:3, :3] = T_world_cam.rotation @ _CV_TO_MITSUBA
    M[:3, 3] = T_world_cam.translation
    return {
        "type": "perspective",
        "fov": fov_x_deg,
        "fov_axis": "x",
        "principal_point_offset_x": float((W / 2.0 - 0.5 - intrinsics.cx) / W),
        "principal_point_offset_y": float((H / 2.0 - 0.5 - intrinsics.cy) / H),
        "near_clip": NEAR_CLIP_M,
        "far_clip": 100.0,
        "to_world": mi.ScalarTransform4f(M.tolist()),
        "film": {
            "type": "hdrfilm",
            "width": int(film_width or W),
            "height": int(film_height or H),
            "rfilter": {"type": "box"},
            "pixel_format": "rgb",
            "component_format": "float32",
        },
        "sampler": sampler or {"type": "stratified", "sample_count": 1, "jitter": False},
    }
