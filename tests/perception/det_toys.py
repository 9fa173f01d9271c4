"""Tiny detector configs and generated datasets (bright ellipses on noise) shared by the perception tests."""

from __future__ import annotations

import numpy as np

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
