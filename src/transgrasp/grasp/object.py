"""One object, end to end: depth + mask -> cloud -> frame -> candidates -> scores -> choice.

The per-object step of the pipeline, usable on its own (evaluation, trials, notebooks).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.grasp import Grasp, GraspGroup
from transgrasp.geometry import ObjectGeometry, PointCloud, TablePlane, backproject, fit_object_frame, knn_normals
from transgrasp.grasp.refine import RefineConfig, Refusal, ScoredGrasps, score_grasps
from transgrasp.grasp.sampler import SamplerConfig, sample_antipodal_grasps, voxel_downsample

__all__ = ["ObjectGrasps", "grasp_object", "object_cloud", "scene_cloud"]


@dataclass(frozen=True)
class ObjectGrasps:
    """Everything the grasp stage knows about one object.

    Attributes:
        object_id: instance id.
        cloud: the object's points and normals; geometry: its fitted frame.
        candidates: raw candidates (score column = S_raw), best raw first.
        scored: all candidates scored and gated.
        choice: the chosen grasp (score = S_final) or a Refusal.
        raw_top1: the generator's own best candidate (None if there were none).
    """

    object_id: int
    cloud: PointCloud
    geometry: ObjectGeometry
    candidates: GraspGroup
    scored: ScoredGrasps
    choice: Grasp | Refusal
    raw_top1: Grasp | None


def object_cloud(
    depth_m: np.ndarray, intrinsics: CameraIntrinsics, mask: np.ndarray, *, k: int = 16, min_points: int = 30
) -> PointCloud:
    """Back-project the masked depth into a camera-frame cloud with k-NN normals (toward the camera)."""
    pts = backproject(depth_m, intrinsics, mask=mask).astype(np.float64)
    if len(pts) < min_points:
        raise InputError(
            f"object mask holds {len(pts)} pixels with depth, need at least {min_points}; "
            "complete the depth (or check the mask) before grasping"
        )
    normals = knn_normals(pts, k=min(k, len(pts))).astype(np.float64)
    return PointCloud(pts, normals / np.linalg.norm(normals, axis=1, keepdims=True), "cam")


def scene_cloud(depth_m: np.ndarray, intrinsics: CameraIntrinsics, voxel_m: float = 0.004) -> np.ndarray:
    """(P, 3) the whole frame's valid depth as points, thinned to ``voxel_m``."""
    pts = backproject(depth_m, intrinsics).astype(np.float64)
    return voxel_downsample(pts, None, voxel_m)[0]


def grasp_object(
    cloud: PointCloud,
    *,
    object_id: int = -1,
    scene_points: np.ndarray | None = None,
    table: TablePlane | None = None,
    candidates: GraspGroup | None = None,
    com: np.ndarray | None = None,
    sampler: SamplerConfig | None = None,
    refine: RefineConfig | None = None,
    geometry: ObjectGeometry | None = None,
) -> ObjectGrasps:
    """Fit the object frame, sample (unless ``candidates`` are given), score and choose.

    ``candidates`` (e.g. from :func:`transgrasp.grasp.from_graspnet`) replace the sampler.
    """
    geo = geometry or fit_object_frame(cloud, up_hint=None if table is None else table.normal)
    if candidates is None:
        candidates = sample_antipodal_grasps(cloud, sampler, scene_points=scene_points, table=table,
                                             object_id=object_id, geometry=geo)
    scored = score_grasps(candidates, cloud, geo, refine, scene_points=scene_points, table=table, com=com)
    raw_top1: Grasp | None = None
    if len(candidates):
        top = candidates[int(np.argmax(candidates.scores))]
        assert isinstance(top, Grasp)
        raw_top1 = top
    return ObjectGrasps(object_id, cloud, geo, candidates, scored, scored.choose(), raw_top1)
