"""Metrics and the evaluators that apply them: detection, depth and normals, grasp quality, real frames.

Metrics are pure functions: ``det_metrics`` (AP via pycocotools, Boundary IoU AP, Boundary F),
``depth_metrics`` (depth and normal errors), ``grasp_quality`` (top-1 angle and offset, paired tests).
Evaluators run a model over a dataset and score it: ``det`` (Table I), ``depth`` (the depth-completion
table), ``grasp`` (Table III, through a pipeline the caller builds) and ``real`` (pipeline results on real
frames against their truth). Submodules are imported on first use so ``import transgrasp.evaluation``
stays light.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = [
    "boundary_f",
    "boundary_iou",
    "coco_ap",
    "depth_errors",
    "evaluate_depth",
    "evaluate_detections",
    "evaluate_normals",
    "mask_to_boundary",
    "normal_errors",
    "normal_errors_from_depth",
]

_LAZY = {
    "boundary_f": "det_metrics",
    "boundary_iou": "det_metrics",
    "coco_ap": "det_metrics",
    "evaluate_detections": "det_metrics",
    "mask_to_boundary": "det_metrics",
    "depth_errors": "depth_metrics",
    "evaluate_depth": "depth_metrics",
    "evaluate_normals": "depth_metrics",
    "normal_errors": "depth_metrics",
    "normal_errors_from_depth": "depth_metrics",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module = importlib.import_module(f"transgrasp.evaluation.{_LAZY[name]}")
        return getattr(module, name)
    raise AttributeError(f"module 'transgrasp.evaluation' has no attribute {name!r}")
