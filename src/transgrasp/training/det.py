"""The detector as a :class:`~transgrasp.training.Task` and its run config (Table I: :mod:`transgrasp.evaluation.det`).

A det run YAML has three sections: ``model:`` (:class:`DetModelConfig`), ``data:`` (:class:`DetDataConfig`)
and ``train:`` (:class:`TrainConfig`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from torch import nn

from transgrasp.core.config import load_layered
from transgrasp.core.errors import InputError
from transgrasp.evaluation.det import gt_view, predict_dataset
from transgrasp.perception.config import DetModelConfig, resolve_model_config
from transgrasp.perception.data import (
    AugmentConfig,
    DetExample,
    augment_example,
    example_from_sample,
    example_to_tensors,
)
from transgrasp.perception.model import CONV1_KEY, build_detector
from transgrasp.training.config import TrainConfig
from transgrasp.training.loop import MapDataset, Task

__all__ = ["DetDataConfig", "DetRunConfig", "DetTask", "load_run_config"]


@dataclass
class DetDataConfig:
    """Which instances are targets, the validation split and augmentation."""

    label_mode: Literal["transparent", "category"] = "transparent"
    """``transparent``: transparent instances are class 1, the rest background; ``category``: dataset ids."""
    kind: str = ""
    """Dataset layout for ``transgrasp.datasets.open_dataset`` ("" = detect from the folder)."""
    val_fraction: float = 0.1
    """Share of ``--data`` held out for evaluation when no ``--val-data`` is given (seeded by id hash)."""
    split_seed: int = 0
    """Seed of that split."""
    eval_max_images: int = 0
    """Evaluate on at most this many held-out images during training (0 = all)."""
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    """Training augmentation."""


@dataclass
class DetRunConfig:
    """A full detector training run."""

    model: DetModelConfig = field(default_factory=DetModelConfig)
    """The network."""
    data: DetDataConfig = field(default_factory=DetDataConfig)
    """Targets and augmentation."""
    train: TrainConfig = field(default_factory=TrainConfig)
    """The shared loop's settings."""


def load_run_config(paths: Sequence[str | Path], overrides: Sequence[str] = ()) -> DetRunConfig:
    """Defaults, then each YAML file deep-merged in order (later files win), then ``a.b=value`` overrides."""
    return load_layered(DetRunConfig, paths, overrides)


class DetTask(Task):
    """TransGraspNet-Det for the shared loop; the loss is ``L_cls + L_box + L_mask + λ L_edge`` (+ the RPN's)."""

    name = "det"
    find_unused_parameters = True

    def __init__(
        self,
        config: DetRunConfig,
        train_data: MapDataset,
        val_data: MapDataset | None = None,
        backbone_weights: str | Path | None = None,
    ):
        self.config = dataclasses.replace(
            config, model=resolve_model_config(config.model, has_backbone_weights=backbone_weights is not None)
        )
        self.train_data = train_data
        self.val_data = val_data
        self.backbone_weights = backbone_weights
        # an RGB-D detector may start from RGB weights (--init): its stem conv is widened with zero weights
        self.init_widen = (CONV1_KEY,) if self.config.model.input_channels == "rgbd" else ()

    def build_model(self) -> nn.Module:
        return build_detector(self.config.model, backbone_weights=self.backbone_weights)

    def train_dataset(self) -> MapDataset:
        return self.train_data

    def val_dataset(self) -> MapDataset | None:
        if self.val_data is None:
            return None
        limit = self.config.data.eval_max_images
        if limit > 0 and len(self.val_data) > limit:
            return [self.val_data[i] for i in range(limit)]
        return self.val_data

    def augment(self, sample: Any, rng: np.random.Generator) -> DetExample:
        if self.config.model.input_channels == "rgbd" and (
            getattr(sample, "depth_raw_m", None) is None or getattr(sample, "intrinsics", None) is None
        ):
            raise InputError(
                f"sample {getattr(sample, 'sample_id', '?')!r} has no raw depth or intrinsics, but "
                "model.input_channels=rgbd trains on them; use an RGB-D dataset (our synthetic format, ClearGrasp, "
                "TransCG, ...) or model.input_channels=rgb"
            )
        return augment_example(example_from_sample(sample, self.config.data.label_mode), self.config.data.augment, rng)

    def collate(self, samples: list[DetExample]) -> tuple[list[torch.Tensor], list[dict[str, torch.Tensor]]]:
        pairs = [example_to_tensors(s, self.config.model.input_channels) for s in samples]
        return [p[0] for p in pairs], [p[1] for p in pairs]

    def loss(self, model: nn.Module, batch: Any) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        images, targets = batch
        parts = model(images, targets)
        return sum(parts.values()), {k: v.detach() for k, v in parts.items()}  # type: ignore[return-value]

    def evaluate(self, model: nn.Module, dataset: MapDataset, device: torch.device) -> dict[str, float]:
        from transgrasp.evaluation.det_metrics import evaluate_detections

        samples = [dataset[i] for i in range(len(dataset))]
        dets = predict_dataset(model, samples, self.config.model, device)
        gts = [gt_view(s, self.config.data.label_mode) for s in samples]
        return {k: float(v) for k, v in evaluate_detections(gts, dets).items()}


