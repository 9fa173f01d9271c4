"""A tiny analytic test scene: an upright cylinder on a table, seen from an oblique camera."""

from __future__ import annotations

import numpy as np
import trimesh

from transgrasp.core import CameraIntrinsics, Instances, RGBDFrame, RigidTransform

#: where the cylinder stands on the table (base frame, metres): in front of the arm, within reach
OBJECT_XY = (0.45, 0.0)


def look_at(eye: np.ndarray, target: np.ndarray, up=(0.0, 0.0, 1.0)) -> RigidTransform:
    """T_world_cam of an OpenCV camera (z forward, y down) at ``eye`` looking at ``target``."""
    z = target - eye
    z = z / np.linalg.norm(z)
    x = np.cross(z, np.asarray(up))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return RigidTransform(np.column_stack([x, y, z]), eye, from_frame="cam", to_frame="base")


def cylinder_frame(
    radius_m: float = 0.03,
    height_m: float = 0.10,
    size: tuple[int, int] = (160, 120),
    distance_m: float = 0.55,
    elevation_deg: float = 45.0,
) -> tuple[RGBDFrame, Instances, np.ndarray]:
    """``(frame with T_base_cam, GT instances, GT depth)``; the cylinder stands at ``OBJECT_XY`` in the base frame."""
    W, H = size
    cyl = trimesh.creation.cylinder(radius=radius_m, height=height_m, sections=64)
    cyl.apply_translation([*OBJECT_XY, height_m / 2])
    frame, mask = render_on_table(cyl, OBJECT_XY, height_m / 2, W=W, H=H, elevation_deg=elevation_deg,
                                  distance_m=distance_m)
    inst = Instances(boxes=[[0, 0, W, H]], labels=[1], scores=[1.0], masks=mask[None],
                     edge_map=np.zeros((H, W), np.float32))
    return frame, inst, frame.depth_m


def render_on_table(mesh, xy, target_height_m, W=320, H=240, elevation_deg=50.0, distance_m=0.5):
    """A camera looking at ``xy`` on a 1.2 m table from ``elevation_deg`` and ``distance_m``: the RGB-D frame of
    ``mesh`` (base frame) and its mask, ray-cast with trimesh (the twin tests' view)."""
    K = CameraIntrinsics(fx=615.0 * W / 640, fy=615.0 * W / 640, cx=(W - 1) / 2, cy=(H - 1) / 2, width=W, height=H)
    el = np.radians(elevation_deg)
    target = np.array([xy[0], xy[1], target_height_m])
    eye = target + distance_m * np.array([-np.cos(el), 0.0, np.sin(el)])
    T_base_cam = look_at(eye, target)
    table = trimesh.creation.box(extents=[1.2, 1.2, 0.02])
    table.apply_translation([*xy, -0.01])
    v, u = np.mgrid[0:H, 0:W].astype(np.float64)
    rays_cam = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], -1).reshape(-1, 3)
    dirs = T_base_cam.apply_vectors(rays_cam)
    origins = np.tile(eye, (len(dirs), 1))
    best = np.full(H * W, np.inf)
    ids = np.zeros(H * W, np.int32)
    for oid, m in ((1, mesh), (0, table)):
        locs, ray, _ = m.ray.intersects_location(origins, dirs, multiple_hits=False)
        z = T_base_cam.inverse().apply(locs)[:, 2]
        closer = z < best[ray]
        best[ray[closer]] = z[closer]
        ids[ray[closer]] = oid
    depth = np.where(np.isfinite(best), best, 0).reshape(H, W).astype(np.float32)
    return RGBDFrame(np.full((H, W, 3), 120, np.uint8), depth, K, T_base_cam=T_base_cam), ids.reshape(H, W) == 1


def plan_glass_view(mesh, xy, target_height_m, keep: float = 0.2, seed: int = 0):
    """The twin tests' glass view: ``mesh`` on the table seen by :func:`render_on_table`, the sensor keeping only
    ``keep`` of the object's returns (it sees the bench well and the glass poorly), then the pipeline with the
    given mask and the one-view models, planning for the twin. Returns ``(frame, result)``."""
    from transgrasp.datasets import instances_from_masks
    from transgrasp.geometry import TablePlane
    from transgrasp.pipeline import Pipeline, PipelineConfig
    from transgrasp.sim.trial import default_execution_config

    frame, mask = render_on_table(mesh, xy, target_height_m)
    rng = np.random.default_rng(seed)
    raw = np.where(mask & (rng.random(mask.shape) > keep), 0.0, frame.depth_m).astype(np.float32)
    frame = RGBDFrame(frame.rgb, raw, frame.intrinsics, T_base_cam=frame.T_base_cam)
    cfg = PipelineConfig(segmentation="given", depth="model", depth_fallback="raw",
                         execution=default_execution_config())
    res = Pipeline(cfg)(frame, instances=instances_from_masks(mask[None]),
                        table=TablePlane.from_base_height(0.0, frame.T_base_cam))
    return frame, res
