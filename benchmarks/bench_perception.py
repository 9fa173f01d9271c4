"""Detector: latency per 640x480 frame (lite on 1 and 2 threads, R101), peak memory, parameters, train step.

Target (issue 6): lite <= 0.5 s per frame on 2 cores. Measured on random-weight networks: the latency of
the backbone does not depend on the weights, but the mask/edge heads run once per detection, so an
untrained net that fires ``box_detections_per_img`` boxes (30 for lite, 100 for R101) is the slow case;
``detections`` reports how many it produced.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

from _common import parse_out, peak_rss_mb, time_it, write  # benchmarks/ is on sys.path when run as a script
from transgrasp.checkpoint import save_weights
from transgrasp.perception import Segmenter, build_detector, count_parameters, with_variant
from transgrasp.perception.data import DetExample, example_to_tensors
from transgrasp.training.det import load_run_config

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def _frame(seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 255, (480, 640, 3), dtype=np.uint8)


def _weights_mb(model: torch.nn.Module) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "model.safetensors"
        save_weights(model, path)
        return os.path.getsize(path) / 1e6


def _latency(seg: Segmenter, threads: int, repeats: int) -> dict[str, Any]:
    torch.set_num_threads(threads)
    rgb = _frame()
    n_det = len(seg(rgb))  # also the warm-up run
    stats = time_it(lambda: seg(rgb), repeats=repeats, warmup=0)
    return {**stats, "threads": threads, "detections": n_det}


def _train_step_s(cfg: Any, threads: int) -> float:
    """Seconds of one optimiser step (forward + backward + SGD) on two 640x480 images with 3 instances each."""
    torch.set_num_threads(threads)
    model = build_detector(cfg).train()
    opt = torch.optim.SGD([p for p in model.parameters() if p.requires_grad], lr=1e-3, momentum=0.9)
    masks = np.zeros((3, 480, 640), bool)
    for k, (y, x) in enumerate([(100, 120), (220, 330), (300, 500)]):
        masks[k, y : y + 120, x : x + 70] = True
    batch = [example_to_tensors(DetExample(_frame(i), masks, np.ones(3, np.int64))) for i in range(2)]
    images, targets = [b[0] for b in batch], [b[1] for b in batch]

    def step() -> None:
        loss = sum(model(images, targets).values())
        opt.zero_grad()
        loss.backward()
        opt.step()

    return time_it(step, repeats=3, warmup=1)["median_s"]


def run() -> dict:
    torch.manual_seed(0)
    lite_cfg = load_run_config([CONFIGS / "det_lite.yaml"]).model
    r101_cfg = load_run_config([CONFIGS / "det_r101.yaml"]).model
    out: dict[str, Any] = {"frame": "640x480 RGB", "target_lite_2_threads_s": 0.5}
    out["load_average_1min_at_start"] = round(os.getloadavg()[0], 2)  # the machine is shared: read timings with it

    lite = Segmenter.from_config(lite_cfg)
    lite.config.score_threshold = 0.0
    out["lite"] = {
        "backbone": f"ResNet-{lite_cfg.backbone.depth} FPN{lite_cfg.backbone.fpn_channels}",
        "input_short_side_px": lite_cfg.min_size,
        "latency_1_thread": _latency(lite, 1, repeats=5),
        "latency_2_threads": _latency(lite, 2, repeats=5),
        "parameters": count_parameters(lite.model),
        "weights_mb": round(_weights_mb(lite.model), 2),
        "peak_rss_mb_after": round(peak_rss_mb(), 1),
    }
    out["lite_variants_parameters"] = {
        v: count_parameters(build_detector(with_variant(lite_cfg, v)))["total"]
        for v in ("baseline", "attention", "edge", "full")
    }
    out["lite"]["train_step_2x640x480_s_1_thread"] = round(_train_step_s(lite_cfg, 1), 3)
    del lite

    r101 = Segmenter.from_config(r101_cfg)
    r101.config.score_threshold = 0.0
    out["r101"] = {
        "backbone": f"ResNet-{r101_cfg.backbone.depth} FPN{r101_cfg.backbone.fpn_channels}",
        "input_short_side_px": r101_cfg.min_size,
        "latency_2_threads": _latency(r101, 2, repeats=1),
        "parameters": count_parameters(r101.model),
        "weights_mb": round(_weights_mb(r101.model), 2),
        "peak_rss_mb_after": round(peak_rss_mb(), 1),
    }
    out["load_average_1min_at_end"] = round(os.getloadavg()[0], 2)
    return out


def main() -> None:
    out = parse_out("perception")
    write(out, run())


if __name__ == "__main__":
    main()
