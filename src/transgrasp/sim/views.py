"""Ground-truth depth of simple twin scenes by ray casting (no renderer needed).

Used where a trial needs a camera view but not a photoreal image and no renderer is there — the
liquid transport test (:mod:`transgrasp.trials.liquid`) grasps a lone vessel from its ground-truth
cloud. Rays are cast with trimesh (pure Python/numpy intersector) only through the pixels inside
each mesh's projected bounding box; the table plane z = 0 is intersected analytically.

Convention
----------
OpenCV camera (x right, y down, z forward), ``T_world_cam`` maps camera to world; depth is planar
z in metres, 0 = no hit; instance ids 0 = table/background.
"""

from __future__ import annotations

import numpy as np
import trimesh

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform

__all__ = ["raycast_depth"]


def raycast_depth(
    meshes_world: list[tuple[int, trimesh.Trimesh]],
    intrinsics: CameraIntrinsics,
    T_world_cam: RigidTransform,
    *,
    with_table: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Planar depth (H, W) float32 and instance ids (H, W) int32 of meshes (and the table) seen by a camera.

    Args:
        meshes_world: ``(object_id >= 1, mesh in world coordinates)`` pairs.
        intrinsics: pinhole intrinsics.
        T_world_cam: camera pose (``cam`` -> ``world``).
        with_table: also intersect the table plane z = 0 (id 0).
    """
    if T_world_cam.from_frame != "cam" or T_world_cam.to_frame != "world":
        raise InputError(f"T_world_cam must map 'cam' to 'world', got {T_world_cam.name}")
    H, W = intrinsics.height, intrinsics.width
    depth = np.zeros((H, W), dtype=np.float64)
    ids = np.zeros((H, W), dtype=np.int32)
    u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    rays_cam = np.stack([(u - intrinsics.cx) / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy, np.ones_like(u)], -1)
    R, eye = T_world_cam.rotation, T_world_cam.translation
    if with_table:
        dz = rays_cam @ R[2, :]  # world z component of each ray (per unit planar depth)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = -eye[2] / dz
        hit = np.isfinite(s) & (s > 0)
        depth[hit] = s[hit]
    T_cam_world = T_world_cam.inverse()
    for object_id, mesh in meshes_world:
        box = T_cam_world.apply(
            np.array([[x, y, z] for x in mesh.bounds[:, 0] for y in mesh.bounds[:, 1] for z in mesh.bounds[:, 2]])
        )
        if np.any(box[:, 2] <= 1e-3):
            raise InputError(f"object {object_id} is behind or at the camera; move the camera back")
        uv = box[:, :2] / box[:, 2:3] * [intrinsics.fx, intrinsics.fy] + [intrinsics.cx, intrinsics.cy]
        u0, v0 = np.clip(np.floor(uv.min(0)).astype(int), 0, [W - 1, H - 1])
        u1, v1 = np.clip(np.ceil(uv.max(0)).astype(int), 0, [W - 1, H - 1])
        if u1 < u0 or v1 < v0:
            continue
        sub = rays_cam[v0 : v1 + 1, u0 : u1 + 1].reshape(-1, 3)
        dirs = sub @ R.T
        norms = np.linalg.norm(dirs, axis=1, keepdims=True)
        locs, index_ray, _ = mesh.ray.intersects_location(
            np.repeat(eye[None], len(dirs), 0), dirs / norms, multiple_hits=False
        )
        if len(index_ray) == 0:
            continue
        z_cam = (locs - eye) @ R[:, 2]
        vv = v0 + index_ray // (u1 - u0 + 1)
        uu = u0 + index_ray % (u1 - u0 + 1)
        closer = (depth[vv, uu] == 0) | (z_cam < depth[vv, uu])
        depth[vv[closer], uu[closer]] = z_cam[closer]
        ids[vv[closer], uu[closer]] = int(object_id)
    return depth.astype(np.float32), ids
