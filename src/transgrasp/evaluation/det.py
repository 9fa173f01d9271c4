"""Table I: a detector's AP, mask AP, Boundary IoU AP and Boundary F on ground-truth samples.

:func:`evaluate_detector` scores a :class:`~transgrasp.perception.Segmenter`; :func:`predict_dataset` and
:func:`gt_view` are the two halves the training loop's periodic evaluation shares with it
(:class:`transgrasp.training.det.DetTask`). Metrics come from :mod:`transgrasp.evaluation.det_metrics`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torch import nn

from transgrasp.core.errors import InputError
from transgrasp.core.instances import Instances
from transgrasp.perception.config import DetModelConfig
from transgrasp.perception.data import model_input
from transgrasp.perception.inference import detections_to_instances

__all__ = ["TABLE_KEYS", "evaluate_detector", "gt_view", "predict_dataset"]


def gt_view(sample: Any, label_mode: str) -> Any:
    """The ground truth a detector trained with ``label_mode`` is scored against (a Sample of its targets)."""
    keep = _kept_indices(sample, label_mode)
    if label_mode == "transparent":
        labels, names = np.ones(len(keep), dtype=np.int64), ("transparent",) * len(keep)
    else:
        labels, names = sample.labels[keep], tuple(sample.label_names[i] for i in keep)
    return dataclasses.replace(
        sample,
        masks=sample.masks[keep],
        labels=labels,
        object_ids=sample.object_ids[keep],
        label_names=names,
        transparent=sample.transparent[keep],
        iscrowd=sample.iscrowd[keep],
    )


def _kept_indices(sample: Any, label_mode: str) -> np.ndarray:
    masks = np.asarray(sample.masks, dtype=bool)
    keep = ~np.asarray(sample.iscrowd, dtype=bool) & masks.any(axis=(1, 2))
    if label_mode == "transparent":
        keep &= np.asarray(sample.transparent, dtype=bool)
    return np.flatnonzero(keep)


@torch.no_grad()
def predict_dataset(
    model: nn.Module, samples: Sequence[Any], cfg: DetModelConfig, device: torch.device, progress: Any = None
) -> list[Instances]:
    """Run an eval-mode detector on every sample, one image at a time.

    An RGB-D detector (``cfg.input_channels == "rgbd"``) gets each sample's raw sensor depth
    (``depth_raw_m``) and intrinsics; a sample without them raises :class:`InputError`.
    """
    out = []
    for s in samples:
        depth, K = getattr(s, "depth_raw_m", None), getattr(s, "intrinsics", None)
        if cfg.input_channels == "rgbd" and (depth is None or K is None):
            raise InputError(
                f"sample {getattr(s, 'sample_id', '?')!r} has no raw depth or intrinsics, but the detector is the "
                "RGB-D variant (model.input_channels=rgbd); evaluate it on an RGB-D dataset"
            )
        img = model_input(s.rgb, depth, K, cfg.input_channels).to(device)
        pred = model([img])[0]
        out.append(detections_to_instances(pred, s.image_size, cfg.score_threshold, cfg.mask_threshold))
        if progress is not None:
            progress()
    return out


TABLE_KEYS = ("ap_box", "ap_mask", "boundary_iou_ap", "boundary_f")
"""Metrics of the Table I output, in percent."""


def evaluate_detector(
    segmenter: Any, samples: Sequence[Any], label_mode: str = "transparent", progress: Any = None
) -> dict[str, float]:
    """All detection metrics (percent) of a :class:`~transgrasp.perception.Segmenter` on ground-truth samples."""
    from transgrasp.evaluation.det_metrics import evaluate_detections

    if len(samples) == 0:
        raise InputError("no images to evaluate; check --data")
    dets = predict_dataset(segmenter.model, samples, segmenter.config, segmenter.device, progress)
    gts = [gt_view(s, label_mode) for s in samples]
    return {k: float(v) for k, v in evaluate_detections(gts, dets).items()}
