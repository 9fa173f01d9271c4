"""Tiny detector configs and generated datasets (bright ellipses on noise, optionally with raw depth of a tilted
bench) shared by the perception tests."""

from __future__ import annotations

import dataclasses

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.datasets.sample import Sample
from transgrasp.perception.config import BackboneConfig, DetModelConfig, EdgeConfig


def tiny_config(size: int = 64, variant_edge: bool = True, variant_attention: bool = True) -> DetModelConfig:
    """A ResNet-18 detector shrunk to run a training step in well under a second on one core."""
    cfg = DetModelConfig(
        min_size=size,
        max_size=size,
        backbone=BackboneConfig(depth=18, fpn_channels=32, norm="gn"),
        anchor_sizes=(8, 16, 32, 64, 128),
        rpn_pre_nms_top_n_train=200,
        rpn_post_nms_top_n_train=50,
        rpn_pre_nms_top_n_test=100,
        rpn_post_nms_top_n_test=20,
        rpn_batch_size_per_image=64,
        box_batch_size_per_image=32,
        box_representation_size=64,
        box_detections_per_img=10,
        mask_layers=(32,),
        edge=EdgeConfig(channels=8, num_convs=1),
    )
    cfg.attention.enabled = variant_attention
    cfg.edge.enabled = variant_edge
    cfg.attention.reduction = 4
    return cfg


def ellipse_sample(seed: int, size: int = 64, n_objects: int = 2, opaque_distractor: bool = False) -> Sample:
    """Noise background with bright filled ellipses (transparent instances) and optionally a dark opaque square."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:size, 0:size]
    rgb = rng.integers(0, 90, size=(size, size, 3)).astype(np.uint8)
    masks = []
    for _ in range(n_objects):
        cy, cx = rng.uniform(0.25 * size, 0.75 * size, 2)
        ry, rx = rng.uniform(0.1 * size, 0.22 * size, 2)
        m = ((yy - cy) / ry) ** 2 + ((xx - cx) / rx) ** 2 <= 1.0
        masks.append(m)
        rgb[m] = np.clip(rgb[m].astype(int) + 150, 0, 255).astype(np.uint8)
    transparent = [True] * n_objects
    if opaque_distractor:
        m = np.zeros((size, size), bool)
        m[2:10, 2:10] = True
        rgb[m] = 0
        masks.append(m)
        transparent.append(False)
    n = len(masks)
    return Sample(
        sample_id=f"{seed:04d}",
        rgb=rgb,
        depth_raw_m=None,
        depth_gt_m=None,
        normals_gt=None,
        intrinsics=None,
        masks=np.stack(masks) if n else np.zeros((0, size, size), bool),
        labels=np.ones(n, dtype=np.int64),
        object_ids=np.arange(1, n + 1),
        label_names=("beaker",) * n,
        transparent=np.array(transparent, dtype=bool),
    )


TOY_K = CameraIntrinsics(60.0, 60.0, 31.5, 31.5, 64, 64)
"""Intrinsics of the 64x64 toy images."""


def plane_depth(K: CameraIntrinsics, normal, offset_m: float, height_m: float = 0.0) -> np.ndarray:
    """Depth (H, W) float32 of the surface ``height_m`` above the plane ``normal . p + offset_m = 0``.

    ``normal`` is unit and points toward the camera (``offset_m`` > 0 is the camera's height above the plane);
    a pixel's ray ``r = ((u - cx) / fx, (v - cy) / fy, 1)`` meets ``normal . (z r) + offset_m = height_m`` at
    ``z = (height_m - offset_m) / (normal . r)``.
    """
    n = np.asarray(normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    v, u = np.mgrid[0 : K.height, 0 : K.width].astype(np.float64)
    rays = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], axis=-1)
    return ((height_m - offset_m) / (rays @ n)).astype(np.float32)


TOY_NORMAL = (0.0, -0.4, -1.0)
"""The toy bench's up direction in the camera frame: tilted toward the camera, which looks down at it."""


def rgbd_sample(seed: int, size: int = 64, n_objects: int = 2) -> Sample:
    """:func:`ellipse_sample` with the raw depth a D435 gives: the tilted bench 0.6 m away, glass pixels missing."""
    s = ellipse_sample(seed, size=size, n_objects=n_objects)
    K = TOY_K if size == 64 else TOY_K.scaled(size, size)
    depth = plane_depth(K, TOY_NORMAL, 0.6)
    if len(s.masks):
        depth[s.masks.any(0)] = 0.0
    return dataclasses.replace(s, depth_raw_m=depth, depth_gt_m=plane_depth(K, TOY_NORMAL, 0.6), intrinsics=K)
