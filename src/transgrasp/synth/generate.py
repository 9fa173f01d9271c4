"""One synthetic sample from ``(seed, index)``: scene, render, ground truth, sensor, metadata.

Sample ``k`` of a run with seed ``S`` depends only on ``(S, k)`` (and the config): its random
stream is ``SeedSequence([S, k])``, so any subset of indices, any sharding and any number of
workers give the same bytes.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from transgrasp.core.config import to_dict
from transgrasp.core.errors import InputError
from transgrasp.synth.camera import d435_intrinsics
from transgrasp.synth.config import SynthConfig, validate_config
from transgrasp.synth.imaging import denoise_where, form_image, luminance, remove_fireflies
from transgrasp.synth.render import render_ground_truth, render_views, reserve_bsdfs, select_variant
from transgrasp.synth.scene import BenchScene, bsdf_capacity, piece_capacity, sample_scene, scene_pieces
from transgrasp.synth.sensor import simulate_d435_depth

__all__ = ["SCENARIOS", "GeneratedSample", "config_digest", "generate_sample", "sample_id", "sample_rng"]

SCENARIOS = ("single", "clutter")


@dataclass
class GeneratedSample:
    """Arrays and metadata of one sample (what the writer stores) plus timings (not stored)."""

    sample_id: str
    rgb: np.ndarray
    depth_raw_m: np.ndarray
    depth_gt_m: np.ndarray
    normals_gt: np.ndarray
    instance_ids: np.ndarray
    see_through_m: np.ndarray
    meta: dict[str, Any]
    timings_s: dict[str, float] = field(default_factory=dict)


def sample_id(seed: int, index: int) -> str:
    """Folder name of sample ``index`` of a run with ``seed``."""
    return f"s{int(seed)}_{int(index):06d}"


def sample_rng(seed: int, index: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(index)]))


def config_digest(cfg: SynthConfig) -> str:
    """Short hash of the resolved config (a resumed run must use the same one)."""
    return hashlib.sha256(json.dumps(to_dict(cfg), sort_keys=True).encode()).hexdigest()[:16]


def _scene_meta(scene: BenchScene) -> list[dict[str, Any]]:
    """Objects for meta.json; ``type`` is the dataset category (vessel kind or ``distractor``)."""
    from transgrasp.datasets.synthetic import SYNTH_CATEGORIES

    out = []
    for obj in scene.objects:
        if obj.category not in SYNTH_CATEGORIES:
            raise InputError(f"object type {obj.category!r} is not a dataset category {SYNTH_CATEGORIES}")
        out.append(obj.to_meta())
    return out


def generate_sample(
    cfg: SynthConfig,
    *,
    seed: int,
    index: int,
    scenario: str,
    width: int,
    height: int,
    render_rgb: bool = True,
) -> GeneratedSample:
    """Generate sample ``index`` of the run ``seed``.

    ``render_rgb=False`` skips the path tracer (the sensor then sees a flat-textured scene); it
    exists for cheap studies of the depth sensor, whose inputs are AOV passes.
    """
    if scenario not in SCENARIOS:
        raise InputError(f"unknown scenario {scenario!r}; use one of {SCENARIOS}")
    validate_config(cfg)
    variant = select_variant(cfg.render.variant, cfg.render.fallback_variant)
    timings: dict[str, float] = {}
    cpu0 = time.process_time()
    rng = sample_rng(seed, index)
    intr = d435_intrinsics(width, height)
    t0 = time.perf_counter()
    scene = sample_scene(rng, cfg.scene, scenario, intr, timings=timings)
    timings["compose_s"] = time.perf_counter() - t0 - timings.get("settle_s", 0.0)
    cpu1 = time.process_time()
    render_seed = int(rng.integers(2**31 - 1))
    pieces = scene_pieces(scene)
    t0 = time.perf_counter()
    if render_rgb:
        reserve_bsdfs(bsdf_capacity(cfg.scene))  # same BSDF instances in every scene: one kernel for all
        rgb_lin, gt = render_views(pieces, scene.lighting, intr, scene.T_world_cam, spp=cfg.render.spp,
                                   seed=render_seed, max_depth=cfg.render.max_depth, rr_depth=cfg.render.rr_depth,
                                   shape_slots=piece_capacity(cfg.scene), caustics=cfg.render.caustics,
                                   backdrop_indirect=cfg.render.backdrop_indirect)
    else:
        rgb_lin = np.full((height, width, 3), 0.18, dtype=np.float32)
        gt = render_ground_truth(pieces, intr, scene.T_world_cam)
    fireflies = 0
    if render_rgb and cfg.render.firefly_filter:
        rgb_lin, fireflies = remove_fireflies(rgb_lin, ratio=cfg.render.firefly_ratio)
    transparent_ids = [o.object_id for o in scene.objects if o.transparent]
    rgb_for_sensor = rgb_lin  # the sensor measures texture on the render as it was (denoising is for the RGB only)
    if render_rgb and cfg.render.glass_denoise_strength > 0:
        t1 = time.perf_counter()
        glass_mask = np.isin(gt.instance_ids, transparent_ids)
        rgb_lin = denoise_where(rgb_lin, glass_mask, cfg.render.glass_denoise_strength,
                                cfg.render.glass_denoise_margin_px * width / 640.0)
        timings["denoise_s"] = time.perf_counter() - t1
    timings["render_s"] = time.perf_counter() - t0
    cpu2 = time.process_time()
    t0 = time.perf_counter()
    see = render_ground_truth(scene_pieces(scene, see_through=True), intr, scene.T_world_cam)
    timings["aov_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    rgb8, gain, cam_record = form_image(rng, rgb_lin, cfg.camera)
    glass = np.isin(gt.instance_ids, transparent_ids)
    raw, draws = simulate_d435_depth(rng, gt.depth_m, see.depth_m, gt.normals_cam, glass,
                                     luminance(rgb_for_sensor) * gain, intr, cfg.sensor)
    timings["sensor_s"] = time.perf_counter() - t0
    cpu3 = time.process_time()
    # process CPU seconds (all threads) of the scene (settle + compose), render (RGB + its AOV) and the rest
    timings.update(scene_cpu_s=cpu1 - cpu0, render_cpu_s=cpu2 - cpu1, rest_cpu_s=cpu3 - cpu2)
    meta: dict[str, Any] = {
        "intrinsics": intr.to_dict(),
        "T_world_cam": scene.T_world_cam.matrix.tolist(),
        "scenario": scenario,
        "seed": int(seed),
        "index": int(index),
        "objects": _scene_meta(scene),
        "randomisation": {"scene": scene.record, "camera": cam_record, "sensor": draws, "render_seed": render_seed},
        "render": {"variant": variant, "spp": int(cfg.render.spp) if render_rgb else 0,
                   "max_depth": int(cfg.render.max_depth), "rr_depth": int(cfg.render.rr_depth),
                   "caustics": bool(cfg.render.caustics), "backdrop_indirect": bool(cfg.render.backdrop_indirect),
                   "firefly_filter": {"enabled": bool(cfg.render.firefly_filter and render_rgb),
                                      "ratio": float(cfg.render.firefly_ratio), "pixels_replaced": fireflies},
                   "glass_denoise": {"strength": float(cfg.render.glass_denoise_strength) if render_rgb else 0.0,
                                     "margin_px_640": float(cfg.render.glass_denoise_margin_px)}},
        "generator": {"config_digest": config_digest(cfg), "config": to_dict(cfg)},
    }
    return GeneratedSample(sample_id(seed, index), rgb8, raw, gt.depth_m, gt.normals_cam, gt.instance_ids,
                           see.depth_m, meta, timings)
