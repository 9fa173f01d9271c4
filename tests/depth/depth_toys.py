"""Tiny synthetic depth scenes for the depth tests: a tilted table plane and upright glass cylinders.

The glass pixels lose their depth the way a RealSense does on glass (ARCHITECTURE.md): about half
are missing in clumps and the rest see through to the table behind.
"""

from __future__ import annotations

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.datasets.sample import Sample
from transgrasp.depth.config import DepthModelConfig

#: A network small enough for one-thread tests at 64x48.
TINY = DepthModelConfig(
    input_width=64,
    input_height=48,
    channels=(8, 16, 32, 64),
    depth_blocks=(1, 1, 1, 1),
    rgb_blocks=(1, 1, 1, 1),
    rgb_heads=(1, 1, 2, 2),
    window_size=3,
    decoder_channels=(16, 8, 8),
    decoder_convs=1,
    head_channels=8,
)



def toy_intrinsics(width: int, height: int) -> CameraIntrinsics:
    f = 615.0 * width / 640.0
    return CameraIntrinsics(f, f, (width - 1) / 2, (height - 1) / 2, width, height)


def toy_scene(seed: int, width: int = 64, height: int = 48, n_cyl: int = 1) -> dict:
    """Arrays of one scene: rgb, depth_gt_m, depth_raw_m, masks (N, H, W), intrinsics."""
    rng = np.random.default_rng(seed)
    K = toy_intrinsics(width, height)
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    a = (u - K.cx) / K.fx
    b = (v - K.cy) / K.fy
    # table plane tilted toward the camera: z = z0 + tilt * y  (y down in the camera frame)
    z0, tilt = rng.uniform(0.7, 0.8), rng.uniform(0.3, 0.6)
    z_table = z0 / (1.0 - tilt * b)
    depth = z_table.copy()
    masks = []
    for _ in range(n_cyl):
        r = rng.uniform(0.03, 0.045)
        zc = rng.uniform(0.45, 0.55)
        xc = rng.uniform(-0.06, 0.06)
        top, bottom = rng.uniform(-0.06, -0.02), rng.uniform(0.03, 0.06)
        # ray (a z, b z, z) against the vertical cylinder (x - xc)^2 + (z - zc)^2 = r^2
        qa = a * a + 1.0
        qb = -2.0 * (a * xc + zc)
        qc = xc * xc + zc * zc - r * r
        disc = qb * qb - 4 * qa * qc
        hit = disc > 0
        z_cyl = np.where(hit, (-qb - np.sqrt(np.maximum(disc, 0.0))) / (2 * qa), np.inf)
        y = b * z_cyl
        hit &= (y > top) & (y < bottom) & (z_cyl < depth)
        depth = np.where(hit, z_cyl, depth)
        masks.append(hit)
    masks_arr = np.array(masks, dtype=bool)
    glass = masks_arr.any(axis=0)
    raw = depth.copy()
    blobs = rng.random((max(2, height // 8), max(2, width // 8)))
    import cv2

    clumps = cv2.resize(blobs.astype(np.float32), (width, height), interpolation=cv2.INTER_LINEAR) > 0.5
    raw[glass & clumps] = 0.0
    raw[glass & ~clumps] = z_table[glass & ~clumps]
    raw[rng.random(raw.shape) < 0.01] = 0.0
    table_tex = (0.5 + 0.25 * np.sin(u / 3.0) * np.cos(v / 4.0))[..., None] * np.array([200, 170, 120])
    rgb = table_tex.copy()
    rgb[glass] = rgb[glass] * 0.7 + 60
    rgb = np.clip(rgb + rng.normal(0, 3, rgb.shape), 0, 255).astype(np.uint8)
    return {
        "rgb": rgb,
        "depth_gt_m": depth.astype(np.float32),
        "depth_raw_m": raw.astype(np.float32),
        "masks": masks_arr,
        "intrinsics": K,
    }


def toy_sample(seed: int, width: int = 64, height: int = 48) -> Sample:
    s = toy_scene(seed, width, height)
    n = len(s["masks"])
    return Sample(
        sample_id=f"toy{seed}",
        rgb=s["rgb"],
        depth_raw_m=s["depth_raw_m"],
        depth_gt_m=s["depth_gt_m"],
        normals_gt=None,
        intrinsics=s["intrinsics"],
        masks=s["masks"],
        labels=np.ones(n, np.int64),
        object_ids=np.arange(1, n + 1),
        label_names=("beaker",) * n,
        transparent=np.ones(n, bool),
    )
