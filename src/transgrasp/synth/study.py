"""The sensor statistics over generated scenes, next to the real D435 figures they are fitted to."""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.synth.config import SynthConfig
from transgrasp.synth.generate import generate_sample
from transgrasp.synth.sensor import REAL_D435_GLASS, depth_error_statistics

__all__ = ["REAL_CAPTURE_DISTANCE_M", "STAT_KEYS", "sensor_study"]

STAT_KEYS = ("glass_missing_fraction", "glass_behind_1cm_fraction", "glass_median_error_m",
             "glass_large_hole_fraction", "off_glass_median_abs_error_m", "off_glass_missing_fraction")


#: Camera distances (m) of the real D435 glass captures the sensor figures come from (ARCHITECTURE.md).
REAL_CAPTURE_DISTANCE_M = (0.5, 0.7)


def sensor_study(cfg: SynthConfig | None = None, *, n_scenes: int = 50, seed: int = 1000, scenario: str = "clutter",
                 width: int = 320, height: int = 240, render_rgb: bool = False,
                 camera_distance_m: tuple[float, float] | None = None,
                 on_scene: Callable[[int], None] | None = None) -> dict[str, Any]:
    """Per-scene :func:`depth_error_statistics` over ``n_scenes`` generated scenes and their summary.

    The sensor only needs the AOV passes, so by default the path tracer is skipped
    (``render_rgb=False``: flat luminance, the projector's texture only).
    ``camera_distance_m`` overrides the config's camera-distance band, e.g.
    :data:`REAL_CAPTURE_DISTANCE_M` to compare like with like against the real figures.

    Returns ``{"per_scene": [...], "summary": {stat: {"mean", "median", "p10", "p90", "min", "max",
    "real_range", "share_of_scenes_in_real_range"}}, "settings": {...}}``.
    """
    cfg = copy.deepcopy(cfg) if cfg is not None else SynthConfig()
    if camera_distance_m is not None:
        lo, hi = (float(x) for x in camera_distance_m)
        if not 0.0 < lo <= hi:
            raise InputError(f"camera_distance_m must be (lo, hi) with 0 < lo <= hi metres, got {camera_distance_m!r}")
        cfg.scene.camera_distance_m = (lo, hi)
    rows = []
    for k in range(n_scenes):
        s = generate_sample(cfg, seed=seed, index=k, scenario=scenario, width=width, height=height,
                            render_rgb=render_rgb)
        glass = np.isin(s.instance_ids, [o["id"] for o in s.meta["objects"] if o["transparent"]])
        row = depth_error_statistics(s.depth_raw_m, s.depth_gt_m, glass)
        rows.append({**row, "camera_distance_m": _camera_distance(s.meta)})
        if on_scene:
            on_scene(k)
    summary: dict[str, Any] = {}
    for key in STAT_KEYS:
        v = np.array([r[key] for r in rows], dtype=np.float64)
        v = v[np.isfinite(v)]
        real = REAL_D435_GLASS.get(key)
        entry: dict[str, Any] = {"n": int(v.size)}
        if v.size:
            entry.update(mean=float(v.mean()), median=float(np.median(v)), p10=float(np.percentile(v, 10)),
                         p90=float(np.percentile(v, 90)), min=float(v.min()), max=float(v.max()))
        if real is not None and v.size:
            entry["real_range"] = list(real)
            entry["share_of_scenes_in_real_range"] = float(np.mean((v >= real[0]) & (v <= real[1])))
        summary[key] = entry
    return {"per_scene": rows, "summary": summary,
            "settings": {"n_scenes": n_scenes, "seed": seed, "scenario": scenario, "resolution": f"{width}x{height}",
                         "render_rgb": render_rgb, "camera_distance_m": list(cfg.scene.camera_distance_m)}}


def _camera_distance(meta: dict[str, Any]) -> float:
    """Distance (m) from the camera to the point it looks at (the scene's look-at point)."""
    T = np.asarray(meta["T_world_cam"], dtype=np.float64)
    target = np.asarray(meta["randomisation"]["scene"]["look_at_world"], dtype=np.float64)
    return float(np.linalg.norm(T[:3, 3] - target))
