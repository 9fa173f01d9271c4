"""The depth network as a :class:`~transgrasp.training.Task` of the shared loop, and its run config.

:class:`DepthTask` turns :class:`transgrasp.datasets.Sample` objects (RGB, raw depth, ground-truth
depth, intrinsics, instance masks) into letterboxed 320x240 tensors, builds the network of a
:class:`DepthRunConfig` (with partial freezing), and computes the loss of
:func:`transgrasp.depth.losses.depth_completion_loss`. Evaluation reports depth errors inside the
transparent masks through :mod:`transgrasp.evaluation.depth_metrics`.

The edge map the network sees in training is the ground-truth contour of the transparent instances
(``mask - erosion``, the detector's supervision target), widened by ``data.edge_dilate_px`` and
dropped entirely with probability ``data.edge_dropout`` so the no-edge fallback (E = 0) is in
distribution.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import torch
from torch import nn

from transgrasp.core.config import from_dict, load_yaml
from transgrasp.core.errors import InputError
from transgrasp.core.io import cv2
from transgrasp.depth.config import CompleterConfig, DepthLossConfig, DepthModelConfig
from transgrasp.depth.letterbox import Letterbox
from transgrasp.depth.losses import depth_completion_loss
from transgrasp.depth.model import build_depth_net, freeze_encoder_stages
from transgrasp.training.config import TrainConfig
from transgrasp.training.loop import Task

__all__ = ["DepthDataConfig", "DepthRunConfig", "DepthTask", "collate_depth", "prepare_sample"]


@dataclass
class DepthDataConfig:
    """How samples become training tensors."""

    val_fraction: float = 0.2
    """Share of the samples held out for evaluation (seeded split by sample id)."""
    split_seed: int = 0
    """Seed of the train/validation split."""
    hflip: bool = True
    """Random horizontal flips (the principal point is mirrored with the image)."""
    color_jitter: float = 0.2
    """Brightness/contrast jitter amplitude (0 = off)."""
    edge_dilate_px: int = 1
    """Widen the ground-truth contour by this many pixels before it is used as ``E_mask``."""
    edge_dropout: float = 0.1
    """Probability of training a sample with no edge map (E = 0), the inference fallback."""


@dataclass
class DepthRunConfig:
    """A depth run's YAML: the depth sections, the data handling, and the shared loop's ``train:``."""

    model: DepthModelConfig = field(default_factory=DepthModelConfig)
    """Network architecture (``fusion: egag`` ours, ``add`` the TDCNet baseline)."""
    loss: DepthLossConfig = field(default_factory=DepthLossConfig)
    """Loss weights."""
    freeze_stages: int = 0
    """Freeze the first N encoder stages of both branches (the paper's fine-tuning: 3)."""
    completer: CompleterConfig = field(default_factory=CompleterConfig)
    """Inference options saved with the weights."""
    data: DepthDataConfig = field(default_factory=DepthDataConfig)
    """Sample preparation and augmentation."""
    train: TrainConfig = field(default_factory=TrainConfig)
    """Shared training-loop settings (optimiser, schedule, batch size, checkpoints)."""

    @classmethod
    def load(cls, path: str) -> DepthRunConfig:
        return load_yaml(cls, path)

    @classmethod
    def from_mapping(cls, data: dict[str, Any]) -> DepthRunConfig:
        return from_dict(cls, data)


def prepare_sample(sample: Any, model_cfg: DepthModelConfig, edge_dilate_px: int = 1) -> dict[str, np.ndarray]:
    """A :class:`~transgrasp.datasets.Sample` as network-resolution arrays.

    Returns ``rgb`` (3, h, w) float32 in [0, 1], ``depth_raw_m`` / ``depth_gt_m`` / ``obj_mask`` /
    ``edge`` (1, h, w) float32, and ``K`` (3, 3) float32 intrinsics of the letterboxed input.

    Raises:
        InputError: the sample lacks raw depth, ground-truth depth or intrinsics.
    """
    from transgrasp.datasets.sample import edge_map_from_masks

    sid = getattr(sample, "sample_id", "?")
    for name in ("depth_raw_m", "depth_gt_m", "intrinsics"):
        if getattr(sample, name) is None:
            raise InputError(
                f"sample {sid!r} has no {name}: depth completion trains on raw + ground-truth depth with intrinsics "
                "(synthetic, ClearGrasp or TransCG layouts)"
            )
    H, W = sample.rgb.shape[:2]
    lb = Letterbox.fit(W, H, model_cfg.input_width, model_cfg.input_height)
    masks = sample.masks[sample.transparent] if len(sample.masks) else sample.masks
    obj = masks.any(axis=0) if len(masks) else np.zeros((H, W), bool)
    edge = edge_map_from_masks(masks, (H, W))
    if edge_dilate_px > 0 and edge.any():
        k = 2 * edge_dilate_px + 1
        edge = cv2().dilate(edge, np.ones((k, k), np.uint8))
    return {
        "rgb": (lb.to_network(sample.rgb, "linear").astype(np.float32) / 255.0).transpose(2, 0, 1),
        "depth_raw_m": lb.to_network(sample.depth_raw_m, "nearest")[None],
        "depth_gt_m": lb.to_network(sample.depth_gt_m, "nearest")[None],
        "obj_mask": lb.to_network(obj, "nearest")[None].astype(np.float32),
        "edge": lb.to_network(edge.astype(np.float32), "max")[None],
        "K": lb.intrinsics(sample.intrinsics).K.astype(np.float32),
    }


def augment_prepared(
    item: dict[str, np.ndarray], rng: np.random.Generator, cfg: DepthDataConfig
) -> dict[str, np.ndarray]:
    """Flip / colour-jitter / edge-dropout a prepared sample (uses only ``rng``)."""
    out = {k: v.copy() for k, v in item.items()}
    if cfg.hflip and rng.random() < 0.5:
        for key in ("rgb", "depth_raw_m", "depth_gt_m", "obj_mask", "edge"):
            out[key] = np.ascontiguousarray(out[key][..., ::-1])
        width = out["rgb"].shape[-1]
        out["K"][0, 2] = (width - 1) - out["K"][0, 2]
    if cfg.color_jitter > 0:
        gain = 1.0 + rng.uniform(-cfg.color_jitter, cfg.color_jitter)
        bias = rng.uniform(-cfg.color_jitter, cfg.color_jitter) * 0.5
        mean = out["rgb"].mean()
        out["rgb"] = np.clip((out["rgb"] - mean) * gain + mean + bias, 0.0, 1.0).astype(np.float32)
    if cfg.edge_dropout > 0 and rng.random() < cfg.edge_dropout:
        out["edge"] = np.zeros_like(out["edge"])
    return out


def collate_depth(items: list[dict[str, np.ndarray]]) -> dict[str, torch.Tensor]:
    """Stack prepared samples into a batch of tensors (B, ...)."""
    return {k: torch.from_numpy(np.stack([it[k] for it in items])) for k in items[0]}


class _Prepared:
    """Map-style view: sample ``i`` prepared (letterboxed) on first access and cached."""

    def __init__(self, samples: Any, model_cfg: DepthModelConfig, edge_dilate_px: int) -> None:
        self.samples, self.model_cfg, self.edge_dilate_px = samples, model_cfg, edge_dilate_px
        self._cache: dict[int, dict[str, np.ndarray]] = {}

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, i: int) -> dict[str, np.ndarray]:
        if i not in self._cache:
            self._cache[i] = prepare_sample(self.samples[i], self.model_cfg, self.edge_dilate_px)
        return self._cache[i]


class DepthTask(Task):
    """TransGraspNet-Depth for :func:`transgrasp.training.fit`.

    Args:
        cfg: the run config.
        train_samples: map-style dataset (``len`` and ``[i]``) of :class:`~transgrasp.datasets.Sample`.
        val_samples: held-out samples for :meth:`evaluate` (optional).
    """

    name = "depth"

    def __init__(self, cfg: DepthRunConfig, train_samples: Any, val_samples: Any | None = None):
        self.cfg = cfg
        self._train = _Prepared(train_samples, cfg.model, cfg.data.edge_dilate_px)
        self._val = None if val_samples is None else _Prepared(val_samples, cfg.model, cfg.data.edge_dilate_px)

    def build_model(self) -> nn.Module:
        model = build_depth_net(self.cfg.model)
        if self.cfg.freeze_stages:
            freeze_encoder_stages(model, self.cfg.freeze_stages)
        return model

    def train_dataset(self) -> Sequence[Any]:
        return cast(Sequence[Any], self._train)

    def val_dataset(self) -> Sequence[Any] | None:
        return None if self._val is None else cast(Sequence[Any], self._val)

    def augment(self, sample: Any, rng: np.random.Generator) -> Any:
        return augment_prepared(sample, rng, self.cfg.data)

    def collate(self, samples: list[Any]) -> Any:
        return collate_depth(samples)

    def loss(self, model: nn.Module, batch: Any) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        pred = model(batch["rgb"], batch["depth_raw_m"], batch["edge"])
        total, terms = depth_completion_loss(pred, batch, self.cfg.loss)
        return total, {k: torch.tensor(v) for k, v in terms.items() if k != "total"}

    def evaluate(self, model: nn.Module, dataset: Sequence[Any], device: torch.device) -> dict[str, float]:
        """Mean per-image depth errors inside the transparent masks (network resolution)."""
        from transgrasp.evaluation.depth_metrics import depth_errors

        rows = []
        for i in range(len(dataset)):
            batch = {k: v.to(device) for k, v in collate_depth([dataset[i]]).items()}
            pred = model(batch["rgb"], batch["depth_raw_m"], batch["edge"])[0, 0].cpu().numpy()
            mask = batch["obj_mask"][0, 0].cpu().numpy() > 0.5
            gt = batch["depth_gt_m"][0, 0].cpu().numpy()
            if (mask & (gt > 0)).any():
                rows.append(depth_errors(pred, gt, mask))
        if not rows:
            return {}
        return {f"val_{k}": float(np.mean([r[k] for r in rows])) for k in ("rmse", "mae", "rel")}

    def run_config(self) -> dict[str, Any]:
        """The resolved run config as plain data (saved as ``RUN/config.yaml``)."""
        from transgrasp.core.config import to_dict

        return to_dict(self.cfg)


