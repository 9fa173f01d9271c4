"""Evaluation cost: detection metrics (AP box/mask, Boundary IoU AP, Boundary F), depth/normal metrics, reader speed.

Fixed synthetic inputs at 640x480: 20 images with 6 ground-truth vessels (ellipses) and 10
detections each (6 jittered hits + 4 false positives); 20 depth frames. Reader: writing and
reading our synthetic format at 640x480. Timings are medians of repeated runs (seconds).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from _common import parse_out, peak_rss_mb, time_it, write  # benchmarks/ is on sys.path when run as a script
from transgrasp.core.camera import D435_COLOR_640x480
from transgrasp.core.instances import Instances
from transgrasp.datasets import Sample, boxes_from_masks
from transgrasp.datasets.synthetic import SynthDataset, build_coco, write_annotations, write_sample
from transgrasp.evaluation.depth_metrics import CLEARGRASP_EVAL_SIZE, evaluate_depth, normal_errors_from_depth
from transgrasp.evaluation.det_metrics import evaluate_detections

H, W = 480, 640


def _ellipse(rng: np.random.Generator) -> np.ndarray:
    yy, xx = np.mgrid[0:H, 0:W]
    cy, cx = rng.uniform(60, H - 60), rng.uniform(60, W - 60)
    ay, ax = rng.uniform(20, 60), rng.uniform(15, 40)
    return ((yy - cy) / ay) ** 2 + ((xx - cx) / ax) ** 2 <= 1.0


def _detection_set(n_images: int = 20, seed: int = 0) -> tuple[list[Sample], list[Instances]]:
    rng = np.random.default_rng(seed)
    samples, dets = [], []
    for k in range(n_images):
        gts = [_ellipse(rng) for _ in range(6)]
        samples.append(Sample(sample_id=str(k), rgb=np.zeros((H, W, 3), np.uint8), depth_raw_m=None,
                              depth_gt_m=None, normals_gt=None, intrinsics=None, masks=np.array(gts),
                              labels=np.ones(6), object_ids=np.arange(1, 7), label_names=["beaker"] * 6,
                              transparent=np.ones(6, bool)))
        hits = [np.roll(g, tuple(rng.integers(-4, 5, 2)), axis=(0, 1)) for g in gts]
        masks = np.array(hits + [_ellipse(rng) for _ in range(4)])
        dets.append(Instances(boxes_from_masks(masks), np.ones(10), rng.uniform(0.05, 1.0, 10), masks,
                              np.zeros((H, W), np.float32)))
    return samples, dets


def run() -> dict:
    results: dict = {}
    samples, dets = _detection_set()
    metrics = evaluate_detections(samples, dets)
    t = time_it(lambda: evaluate_detections(samples, dets), repeats=3, warmup=0)
    results["detection_20x640x480_s"] = round(t["median_s"], 3)
    results["detection_per_image_ms"] = round(1e3 * t["median_s"] / len(samples), 1)
    results["detection_example_metrics_pct"] = {k: round(v, 2) for k, v in metrics.items() if not k.startswith("n_")}

    rng = np.random.default_rng(1)
    gts = [np.full((H, W), 0.6, np.float32) + rng.normal(0, 0.01, (H, W)).astype(np.float32) for _ in range(20)]
    preds = [g + rng.normal(0, 0.005, (H, W)).astype(np.float32) for g in gts]
    masks = [_ellipse(rng) for _ in range(20)]
    results["depth_20x640x480_s"] = round(time_it(lambda: evaluate_depth(preds, gts, masks))["median_s"], 4)
    results["depth_20_at_256x144_s"] = round(
        time_it(lambda: evaluate_depth(preds, gts, masks, resize_to=CLEARGRASP_EVAL_SIZE))["median_s"], 4
    )
    results["normals_from_depth_per_640x480_s"] = round(
        time_it(lambda: normal_errors_from_depth(preds[0], gts[0], D435_COLOR_640x480, masks[0]))["median_s"], 4
    )

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        ids = np.zeros((H, W), np.uint16)
        ids[masks[0]] = 1
        normals = np.zeros((H, W, 3), np.float32)
        normals[..., 2] = -1.0
        args = dict(rgb=rng.integers(0, 256, (H, W, 3), dtype=np.uint8), depth_raw_m=preds[0], depth_gt_m=gts[0],
                    normals_gt=normals, instance_ids=ids,
                    meta={"intrinsics": D435_COLOR_640x480.to_dict(),
                          "objects": [{"id": 1, "type": "beaker", "transparent": True}]})
        counter = iter(range(10**6))
        t_write = time_it(lambda: write_sample(root, f"{next(counter):06d}", **args), repeats=5)
        write_annotations(root, build_coco(root))
        ds = SynthDataset(root)
        t_read = time_it(lambda: ds[0], repeats=5)
    results["synth_write_sample_640x480_s"] = round(t_write["median_s"], 4)
    results["synth_read_sample_640x480_s"] = round(t_read["median_s"], 4)
    results["peak_rss_mb"] = round(peak_rss_mb(), 1)
    return results


def main() -> None:
    out = parse_out("metrics")
    write(out, run())


if __name__ == "__main__":
    main()
